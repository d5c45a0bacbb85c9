"""Spring constant from the bench's spring test [TMECH12 Fig. 4]."""

import numpy as np
import pytest

from rsea_design.bench import run_experiment
from rsea_design.errors import IdentificationError, InputError
from rsea_design.identify.spring import SpringFit, identify_spring
from rsea_design.io import Log
from rsea_design.params import load_params


@pytest.mark.parametrize("k,seed", [(12.0, 1), (7.5, 2), (20.0, 3)])
def test_bench_spring_within_1_percent_and_3_stderr(k, seed):
    # truth values other than the shipped 12 N m/rad too (issue 3: not tuned to one log)
    params = load_params("kong2012_crsea").replace(spring_k_Nm_per_rad=k)
    log = run_experiment("spring", params=params, seed=seed)
    truth = float(log.metadata["truth_spring_k_Nm_per_rad"])
    fit = identify_spring(log)
    assert fit.model.startswith("crsea")
    assert abs(fit.k_Nm_per_rad / truth - 1) < 0.01  # issue 3: within 1 %
    assert abs(fit.k_Nm_per_rad - truth) < 3 * fit.stderr_k_Nm_per_rad
    assert 0 < fit.linearity_percent < 2.0  # a linear spring: deviation from noise and counts only
    assert SpringFit.from_json(fit.to_json()) == fit


def test_linearity_of_a_stiffening_spring_closed_form():
    # tau = k x + c3 x^3 over x in [-1, 1]: the line's max deviation in % of the range is known
    x = np.linspace(-1, 1, 2001)
    tau = 5.0 * x + 0.5 * x**3
    fit = identify_spring(Log({"theta_m": x, "tau_o": tau}))
    # LS line of x^3 on [-1, 1]: slope 3/5, residual x^3 - 0.6 x, max |.| = 0.4 at x = 1 -> 0.5*0.4
    assert fit.k_Nm_per_rad == pytest.approx(5.0 + 0.5 * 0.6, rel=1e-4)
    # (continuum values; the 2001-point grid shifts them by O(1/N) = 1e-3 relative -> rel 3e-3)
    assert fit.linearity_percent == pytest.approx(100 * 0.5 * 0.4 / 11.0, rel=3e-3)


def test_spring_errors():
    with pytest.raises(InputError, match=r"s.csv: missing column\(s\) tau_o for the spring constant"):
        identify_spring(Log({"theta_m": np.zeros(20)}, {}, "s.csv"))
    with pytest.raises(IdentificationError, match=r"the deflection never changed; missing excitation"):
        identify_spring(Log({"theta_m": np.zeros(20), "tau_o": np.arange(20.0)}, {}, "s.csv"))

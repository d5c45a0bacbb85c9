"""Spring constant from the bench's spring test [TMECH12 Fig. 4]."""

import numpy as np
import pytest

from rsea_design.bench import run_experiment
from rsea_design.errors import ConfigError, IdentificationError, InputError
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
    fit = identify_spring(Log({"theta_m": x, "tau_o": tau}), model="rsea")
    # LS line of x^3 on [-1, 1]: slope 3/5, residual x^3 - 0.6 x, max |.| = 0.4 at x = 1 -> 0.5*0.4
    assert fit.k_Nm_per_rad == pytest.approx(5.0 + 0.5 * 0.6, rel=1e-4)
    # (continuum values; the 2001-point grid shifts them by O(1/N) = 1e-3 relative -> rel 3e-3)
    assert fit.linearity_percent == pytest.approx(100 * 0.5 * 0.4 / 11.0, rel=3e-3)


def test_spring_errors():
    with pytest.raises(InputError, match=r"s.csv: missing column\(s\) tau_o for the spring constant"):
        identify_spring(Log({"theta_m": np.zeros(20)}, {}, "s.csv"), model="rsea")
    with pytest.raises(IdentificationError, match=r"the deflection never changed; missing excitation"):
        identify_spring(Log({"theta_m": np.zeros(20), "tau_o": np.arange(20.0)}, {}, "s.csv"),
                        model="rsea")


def test_the_gear_ratios_are_never_guessed():
    # issue 26: a cRSEA spring test whose log names no shipped set was fitted with the RSEA
    # form (3.33 printed for k = 25). The bench's log without its
    # `actuator` and `truth_*` metadata is such a log.
    params = load_params("kong2012_crsea").replace(spring_k_Nm_per_rad=25.0, name="mine")
    full = run_experiment("spring", params=params, seed=4)
    meta = {k: v for k, v in full.metadata.items() if k != "actuator" and not k.startswith("truth_")}
    bare = Log(dict(full.columns), meta, "mine_spring.csv")
    with pytest.raises(ConfigError, match=r"mine_spring.csv: which actuator is this spring test of"):
        identify_spring(bare)
    named = Log(dict(full.columns), {**meta, "actuator": "mine"}, "mine_spring.csv")
    with pytest.raises(ConfigError, match=r"metadata actuator: 'mine' is not a shipped parameter set"):
        identify_spring(named)
    for fit in (identify_spring(bare, params=params), identify_spring(named, n_worm=10, n_spur=6)):
        assert fit.model.startswith("crsea")
        assert fit.k_Nm_per_rad == pytest.approx(25.0, rel=0.01)      # issue 3's 1 %
    rsea_form = identify_spring(bare, model="rsea").k_Nm_per_rad
    # theta_h = 0: x = N_S theta_m / N_W, so the RSEA form gives k N_S / N_W (the issue: 25 x 4/30)
    assert rsea_form == pytest.approx(25.0 * 6 / 10, rel=0.01)


def test_identify_spring_cli_takes_the_parameter_set(tmp_path, capsys):
    from rsea_design.cli import main
    from rsea_design.io import write_log

    full = run_experiment("spring", params=load_params("kong2012_crsea"), seed=4)
    meta = {k: v for k, v in full.metadata.items() if k != "actuator" and not k.startswith("truth_")}
    log = write_log(tmp_path / "s.csv", Log(dict(full.columns), meta))
    assert main(["identify", "spring", str(log)]) == 2
    err = capsys.readouterr().err
    assert "which actuator is this spring test of" in err and "--params" in err
    assert main(["identify", "spring", str(log), "--params", "kong2012_crsea", "--json"]) == 0
    import json
    assert json.loads(capsys.readouterr().out)["k"] == pytest.approx(12.0, rel=0.01)

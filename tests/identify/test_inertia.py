"""Extended inertia from open-loop FRFs: closed forms, the bench, the real motor-bench multisine."""

from pathlib import Path

import numpy as np
import pytest

from rsea_design.bench import run_experiment
from rsea_design.errors import IdentificationError, InputError
from rsea_design.identify import frf as F
from rsea_design.identify import inertia as IN
from rsea_design.io import Frf, Log, write_frf

MOTORBENCH = (Path(__file__).resolve().parents[2] / "data" / "real" / "frf" / "motorbench_flexible_coupling"
              / "MultisineTypeA_timeseries.csv")


def test_rigid_body_and_viscous_closed_form():
    w = np.geomspace(5, 500, 60)
    ie, b = 4.255e-4, 2e-3  # [TMECH12] I_E; b an arbitrary viscous term
    frf = Frf(w, 1 / (ie * (1j * w) ** 2 + b * 1j * w), np.ones(w.size), {"input": "tau_m"})
    fit = IN.fit_inertia(frf, viscous=True)
    assert fit.IE_kg_m2 == pytest.approx(ie, rel=1e-6) and fit.b_Nm_s_per_rad == pytest.approx(b, rel=1e-5)
    # a current input with a torque constant: I_E = K_t / (|H| w^2)  (0.0302 N m/A, Maxon RE40)
    kt = 0.0302
    frf_i = Frf(w, kt / (ie * (1j * w) ** 2), None, {"input": "i_m"})
    per_unit = IN.fit_inertia(frf_i)
    assert not per_unit.input_gain_known and np.isnan(per_unit.IE_kg_m2)
    assert "per unit of input" in per_unit.per_unit_note
    assert per_unit.IE_per_input_unit == pytest.approx(ie / kt, rel=1e-12)
    assert IN.fit_inertia(frf_i, input_gain=kt).IE_kg_m2 == pytest.approx(ie, rel=1e-12)
    # a known first-order current lag tau: the model 1/(I s^2 (1 + s tau)) is fitted exactly
    tau = 1e-3
    frf_l = Frf(w, 1 / (ie * (1j * w) ** 2 * (1 + 1j * w * tau)), None, {"input": "tau_m"})
    assert IN.fit_inertia(frf_l, lag_s=tau).IE_kg_m2 == pytest.approx(ie, rel=1e-12)


@pytest.mark.parametrize("seed", [1, 4])
def test_bench_inertia_within_3_percent_and_3_stderr(seed, tmp_path):
    log = run_experiment("inertia", seed=seed)
    truth = float(log.metadata["truth_extended_inertia_kg_m2"])  # the rig's effective I_E
    fit = IN.identify_inertia(log)
    assert abs(fit.IE_kg_m2 / truth - 1) < 0.03  # issue 3: within 3 %
    assert abs(fit.IE_kg_m2 - truth) < 3 * fit.stderr_IE_kg_m2
    assert fit.band_rad_s[0] >= 6.0 - 1e-9 and fit.band_rad_s[1] <= 300.0  # the excited band
    # the same through an FRF file
    frf = IN.inertia_frf(log)
    path = write_frf(tmp_path / "open_loop.csv", frf)
    again = IN.identify_inertia(path, lag_s=fit.lag_s)
    assert again.IE_kg_m2 == pytest.approx(fit.IE_kg_m2, rel=1e-9)
    assert IN.InertiaFit.from_json(fit.to_json()).to_json() == fit.to_json()


def _motorbench_frf():
    d = np.loadtxt(MOTORBENCH, delimiter=",", skiprows=1)
    log = Log({"t": d[:, 0], "i_m": d[:, 2], "theta_m": d[:, 3]}, {}, str(MOTORBENCH))
    # SOURCE.md: 2500 samples per period, lines 11..250 Hz at 1 Hz, 20 periods, drop the last
    return F.mean_periodic_frf(log, "i_m", "theta_m", 2500, lines=np.arange(11, 251), drop_last=True)


def test_motorbench_rigid_body_and_two_mass():
    frf = _motorbench_frf()
    assert frf.metadata["periods"] == "19"
    np.testing.assert_allclose(frf.w_rad_s[[0, -1]], 2 * np.pi * np.array([11.0, 250.0]))
    low = (2 * np.pi * 11, 2 * np.pi * 15)
    level = IN.rigid_body_level(frf, low)
    assert 100 < level < 110  # SOURCE.md: about 105-111 rad/s^2/A at 11-13 Hz
    rb = IN.fit_inertia(frf, band=low, coherence_min=0.0)
    # issue 3: 1/J within 3 % of the mean of |H| (2 pi f)^2 over 11-15 Hz
    assert abs(1 / rb.IE_per_input_unit / level - 1) < 0.03
    assert rb.summary()["per_unit"] is True
    tm = IN.fit_two_mass(frf, (2 * np.pi * 11, 2 * np.pi * 150))
    f = frf.w_rad_s / (2 * np.pi)
    g = np.abs(frf.response) * frf.w_rad_s**2
    band = (f >= 11) & (f <= 150)
    f_min, f_max = f[band][np.argmin(g[band])], f[band][np.argmax(g[band])]
    assert abs(f_min - 53) <= 1 and abs(f_max - 77) <= 1  # SOURCE.md: near 53 and 77 Hz
    # issue 3: anti-resonance and resonance within 2 Hz of the data's min and max
    assert abs(tm.fz_Hz - f_min) <= 2.0 and abs(tm.fp_Hz - f_max) <= 2.0
    assert abs(tm.rigid_level_per_input_unit / level - 1) < 0.05


def test_inertia_errors():
    w = np.geomspace(5, 500, 10)
    frf = Frf(w, 1 / (1e-3 * (1j * w) ** 2), np.full(10, 0.3), {"input": "tau_m"}, "g.csv")
    with pytest.raises(IdentificationError, match=r"g.csv: 0 line\(s\) with coherence >= 0.8 in the band"):
        IN.fit_inertia(frf)
    with pytest.raises(InputError, match=r"input_gain: found -1"):
        IN.fit_inertia(frf, input_gain=-1.0, coherence_min=0)
    with pytest.raises(InputError, match=r"band: found \[50, 10\] rad/s"):
        IN.fit_inertia(frf, band=(50.0, 10.0))
    with pytest.raises(InputError, match="no such file"):
        IN.identify_inertia("/no/such/log.csv")


def test_inertia_refuses_a_response_that_is_not_a_rigid_body():
    # A rigid body 1/(I s^2) falls at 40 dB/decade; a closed-loop torque FRF (flat, ~0 dB/decade
    # at low frequency on the bench) cannot give an inertia and is refused with the slope found.
    from pathlib import Path

    from rsea_design.errors import IdentificationError
    from rsea_design.identify.frf import sine_dwell_frf
    from rsea_design.identify.inertia import identify_inertia
    from rsea_design.io import read_log

    root = Path(__file__).resolve().parents[2]
    frf = sine_dwell_frf(read_log(root / "data/logs/closed_loop_frf_0.2Nm.csv"))
    with pytest.raises(IdentificationError, match=r"falls at -?\d+\.\d dB/decade .* expected about 40"):
        identify_inertia(frf)

"""Two-mass benches: the rigid-body band found by ``identify inertia``, and ``identify two-mass``.

A synthetic two-mass log with known truth (simulated here by scipy's lsim, not by the
project's rig) and the real motor-bench multisine (data/real/frf/motorbench_flexible_coupling,
SOURCE.md: rigid level about 105-111 rad/s^2/A at 11-13 Hz, anti-resonance near 53 Hz,
resonance near 77 Hz).
"""

from __future__ import annotations

import json
import math
from pathlib import Path

import numpy as np
import pytest

from rsea_design.cli import main
from rsea_design.errors import IdentificationError
from rsea_design.identify import inertia as IN
from rsea_design.io import Log, write_log

MOTORBENCH = (Path(__file__).resolve().parents[2] / "data" / "real" / "frf"
              / "motorbench_flexible_coupling" / "MultisineTypeA_timeseries.csv")

# truth: motor J_m, load J_l [kg m^2], coupling k [N m/rad], damping c [N m s/rad]
J_M, J_L, K, C = 2e-4, 6e-4, 8.0, 4e-3
KT = 0.05                                  # N m/A: the logged input is a current
WZ = math.sqrt(K / J_L)                    # anti-resonance 115.5 rad/s (18.4 Hz)
WP = math.sqrt(K * (J_M + J_L) / (J_M * J_L))  # resonance 115.5 rad/s
ZZ = C / (2 * math.sqrt(K * J_L))
ZP = C * (J_M + J_L) / (2 * math.sqrt(K * (J_M + J_L) * J_M * J_L))  # 0.029, 0.050


def two_mass_log(seed: int = 0, periods: int = 8, fs: float = 1000.0) -> Log:
    """Current multisine (lines 1..100 Hz, 1 s period) into a two-mass drive; motor angle out."""
    from scipy import signal

    rng = np.random.default_rng(seed)
    n = int(fs)
    t = np.arange(periods * n) / fs
    k = np.arange(1, 101)
    ph = -np.pi * k * (k - 1) / k.size          # Schroeder phases
    period = np.sum(np.cos(2 * np.pi * k[:, None] * t[None, :n] + ph[:, None]), axis=0)
    i_m = np.tile(period / np.max(np.abs(period)), periods)
    # theta_m / tau = (J_l s^2 + c s + k) / (s^2 (J_m J_l s^2 + c (J_m + J_l) s + k (J_m + J_l)))
    num = [J_L, C, K]
    den = np.polymul([1.0, 0.0, 0.0], [J_M * J_L, C * (J_M + J_L), K * (J_M + J_L)])
    _, theta, _ = signal.lsim((num, den), KT * i_m, t)
    theta = theta + 1e-6 * rng.standard_normal(t.size)   # encoder-level noise
    i_meas = i_m + 1e-3 * rng.standard_normal(t.size)
    return Log({"t": t, "i_m": i_meas, "theta_m": theta},
               {"input": "i_m", "output": "theta_m", "period_samples": str(n)}, "two_mass.csv")


def test_inertia_on_a_two_mass_log_finds_the_rigid_band_and_warns():
    log = two_mass_log()
    with pytest.warns(IN.InertiaFitWarning, match="anti-resonance near"):
        fit = IN.identify_inertia(log, input_gain=KT)
    # below half the anti-resonance, where |H| w^2 is within 0.5 dB of its low level
    assert fit.band_rad_s[1] <= WZ / 2 and fit.band_source.startswith("automatic")
    assert abs(fit.first_mode_rad_s / WZ - 1) < 0.05
    # truth: the whole drive's inertia; the rigid-body bias below w is about (w/wz)^2 - (w/wp)^2,
    # 0.2 % at the lowest line (6.3 rad/s), 2 % at 3 Hz: within 3 %
    assert abs(fit.IE_kg_m2 / (J_M + J_L) - 1) < 0.03
    assert fit.rms_residual_db < IN.RESIDUAL_BOUND_DB
    # the whole band (what the default gave before): far off, and the residual bound warns
    with pytest.warns(IN.InertiaFitWarning, match=r"rms residual .* exceeds 1 dB"):
        whole = IN.identify_inertia(log, input_gain=KT, band=(1.0, 1e4))
    assert abs(whole.IE_kg_m2 / (J_M + J_L) - 1) > 0.3
    assert any("exceeds 1 dB" in d for d in whole.diagnostics)


def test_two_mass_fit_recovers_the_truth_within_2_percent():
    fit = IN.identify_two_mass(two_mass_log(seed=3), input_gain=KT)
    assert abs(fit.rigid_level_per_input_unit / (KT / (J_M + J_L)) - 1) < 0.02
    assert abs(2 * math.pi * fit.fz_Hz / WZ - 1) < 0.02
    assert abs(2 * math.pi * fit.fp_Hz / WP - 1) < 0.02
    # dampings: within 10 %
    assert abs(fit.zeta_z / ZZ - 1) < 0.1 and abs(fit.zeta_p / ZP - 1) < 0.1
    summ = fit.summary()
    assert summ["J"] == pytest.approx(J_M + J_L, rel=0.02) and summ["per_unit"] is False
    assert set(summ["stderr"]) >= {"rigid_level", "J", "fz_Hz", "zeta_z", "fp_Hz", "zeta_p"}
    assert summ["band_rad_s"][1] == pytest.approx(2 * WP, rel=0.05)
    assert IN.TwoMassFit.from_json(fit.to_json()).to_json() == fit.to_json()


def test_two_mass_refuses_a_rigid_body():
    w = np.geomspace(5, 500, 60)
    frf = IN.Frf(w, 1 / (1e-3 * (1j * w) ** 2), np.ones(w.size), {"input": "tau_m"}, "rigid.csv")
    with pytest.raises(IdentificationError, match=r"rigid.csv: no mode: .* use 'identify inertia'"):
        IN.identify_two_mass(frf)


@pytest.fixture(scope="module")
def motorbench_log(tmp_path_factory):
    out = tmp_path_factory.mktemp("mb") / "mb.csv"
    assert main(["import", "motorbench", str(MOTORBENCH), "--out", str(out)]) == 0
    return out


def test_motorbench_cli_inertia_and_two_mass(motorbench_log, capsys):
    capsys.readouterr()
    assert main(["identify", "inertia", str(motorbench_log), "--input", "i_m", "--json"]) == 0
    cap = capsys.readouterr()
    rb = json.loads(cap.out)
    # the mode is found and said on stderr; the band stops below half of it (53 Hz, SOURCE.md)
    assert "warning:" in cap.err and "anti-resonance near" in cap.err
    assert rb["band_rad_s"][1] < 2 * math.pi * 53 / 2 and rb["diagnostics"]
    assert abs(rb["first_mode_rad_s"] / (2 * math.pi * 53) - 1) < 0.03
    assert main(["identify", "two-mass", str(motorbench_log), "--json"]) == 0
    tm = json.loads(capsys.readouterr().out)
    assert abs(tm["fz_Hz"] - 53) <= 2 and abs(tm["fp_Hz"] - 77) <= 2     # SOURCE.md
    assert 0 < tm["zeta_z"] < 0.2 and 0 < tm["zeta_p"] < 0.2
    assert tm["rms_residual_db"] < 1.0 and tm["per_unit"] is True
    # the rigid-body fit and the two-mass rigid level agree within 3 % (the two-mass model
    # removes the mode's bias; SOURCE.md: |H| w^2 about 105-111 at 11-13 Hz)
    assert abs(1 / rb["IE"] / tm["rigid_level"] - 1) < 0.03
    assert 95 < tm["rigid_level"] < 111
    for key in ("rigid_level", "fz_Hz", "fp_Hz", "zeta_z", "zeta_p"):
        assert 0 < tm["stderr"][key] < 0.1 * abs(tm[key])   # stated, finite, not wild
    assert main(["identify", "two-mass", str(motorbench_log)]) == 0
    text = capsys.readouterr().out
    assert "anti-resonance" in text and "resonance" in text and "Hz" in text

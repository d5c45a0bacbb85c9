"""Steady-state friction maps: closed-form recovery and the measured TRO2021 drives."""

from pathlib import Path

import numpy as np
import pytest

from rsea_design.errors import IdentificationError, InputError
from rsea_design.identify import friction_map as FM

ROOT = Path(__file__).resolve().parents[2] / "data" / "real" / "friction" / "tro2021"


def test_linear_law_recovered_exactly_and_stribeck_not_chosen_on_noise():
    rng = np.random.default_rng(0)
    w = np.r_[-np.geomspace(0.5, 20, 10), np.geomspace(0.5, 20, 10)]
    tau = 0.3 + 0.9 * np.sign(w) + 0.05 * w
    fit = FM.fit_friction_map(w, tau, stribeck=False)
    assert (fit.a1_Nm, fit.a2_Nm, fit.a3_Nm_s_per_rad) == pytest.approx((0.3, 0.9, 0.05), rel=1e-10)
    # white noise only: the 2 extra Stribeck parameters must not pass the rule (25 % lower RMS, p < 0.01)
    noisy = tau + 0.01 * rng.standard_normal(w.size)
    fit = FM.fit_friction_map(w, noisy, np.full(w.size, 0.01))
    assert fit.chosen == "coulomb_viscous" and fit.stribeck is not None
    # stderr from sigma^2 (A^T W A)^-1 is calibrated: over 300 noise draws the spread of
    # (estimate - truth) / stderr is 1 (a t distribution with 17 dof: 1.06), tolerance 0.9..1.2
    z = []
    for seed in range(300):
        r = np.random.default_rng(seed)
        f = FM.fit_friction_map(w, tau + 0.01 * r.standard_normal(w.size), np.full(w.size, 0.01),
                                stribeck=False)
        z.append([(f.a1_Nm - 0.3) / f.stderr["a1_Nm"], (f.a2_Nm - 0.9) / f.stderr["a2_Nm"],
                  (f.a3_Nm_s_per_rad - 0.05) / f.stderr["a3_Nm_s_per_rad"]])
    spread = np.std(z, axis=0)
    assert np.all((spread > 0.9) & (spread < 1.2)), spread


def test_stribeck_chosen_and_recovered_when_present():
    w = np.r_[-np.geomspace(0.1, 20, 15), np.geomspace(0.1, 20, 15)]
    truth = (0.2, 0.8, 0.04, 1.3, 1.5)   # a1, a2, a3, a_s, w_s
    tau = FM.stribeck_torque(w, *truth)
    fit = FM.fit_friction_map(w, tau)
    assert fit.chosen == "stribeck"
    s = fit.stribeck
    np.testing.assert_allclose([s.a1_Nm, s.a2_Nm, s.a3_Nm_s_per_rad, s.as_Nm, s.ws_rad_s], truth, rtol=1e-5)
    assert FM.FrictionMapFit.from_json(fit.to_json()).to_json() == fit.to_json()


@pytest.mark.parametrize("drive", ["driveNo1", "driveNo3"])
def test_tro2021_drive_residual_below_10_percent_of_coulomb_and_start_stop(drive):
    fit = FM.fit_friction_map_files(ROOT / drive / "steady_state" / "0.096kg")
    assert fit.n_runs >= 30
    # issue 3: RMS residual below 10 % of the fitted Coulomb term (measured: 4.5 % and 6.0 %)
    assert fit.rms_residual_percent_of_coulomb < 10.0
    # SOURCE.md: Coulomb about 1.4-4.8 mN m
    assert 1.0e-3 < fit.a2_Nm < 5e-3
    # the start-stop runs predicted by the quasi-static law at the measured speed (samples in
    # motion); measured 6-12 % of the RMS measured torque, bound 15 %
    preds = FM.predict_files(fit, sorted((ROOT / drive / "start_stop").glob("*.csv")))
    assert len(preds) == 2
    for p in preds:
        assert p.n_samples > 100 and p.error_percent < 15.0, (p.source, p.error_percent)


def test_drive1_stribeck_chosen_drive3_not():
    # drive 1 (lead screw) dips below its breakaway level up to a few rad/s; drive 3 does not
    f1 = FM.fit_friction_map_files(ROOT / "driveNo1" / "steady_state" / "0.096kg")
    f3 = FM.fit_friction_map_files(ROOT / "driveNo3" / "steady_state" / "0.096kg")
    assert f1.chosen == "stribeck" and f1.stribeck.as_Nm > f1.stribeck.a2_Nm
    assert f3.chosen == "coulomb_viscous"


def test_map_errors():
    with pytest.raises(IdentificationError, match=r"covers the positive direction only: missing excitation"):
        FM.fit_friction_map([1.0, 2.0, 3.0], [1.0, 1.1, 1.2])
    with pytest.raises(InputError, match=r"3 speeds and 2 torques"):
        FM.fit_friction_map([1.0, 2.0, 3.0], [1.0, 1.1])
    with pytest.raises(InputError, match=r"no such file or folder"):
        FM.steady_state_files("/no/such/folder")


def _map_draws(sig_true, common, mis, n_draws, seed0=0):
    """Estimates and z-scores of the chosen fit and of plain WLS on simulated maps with known truth.

    Run i's mean torque errs by sig_true[i] (heteroscedastic) plus a common run-to-run error of
    std ``common``; the reported torque_std is sig_true[i] times a lognormal factor exp(mis N(0,1))
    (a run's own scatter misestimates the error of its mean).
    """
    w = np.r_[-np.geomspace(0.1, 20, 16), np.geomspace(0.1, 20, 16)]
    truth = np.array([0.3e-3, 1.4e-3, 1.2e-5])
    out = {"fgls": [], "wls": [], "ols": []}
    for k in range(n_draws):
        r = np.random.default_rng(seed0 + k)
        tau = (truth[0] + truth[1] * np.sign(w) + truth[2] * w + sig_true * r.standard_normal(w.size)
               + common * r.standard_normal(w.size))
        std = sig_true * np.exp(mis * r.standard_normal(w.size))
        f = FM.fit_friction_map(w, tau, std, stribeck=False)
        est = np.array([f.a1_Nm, f.a2_Nm, f.a3_Nm_s_per_rad])
        se = np.array([f.stderr[k] for k in ("a1_Nm", "a2_Nm", "a3_Nm_s_per_rad")])
        out["fgls"].append(np.r_[est - truth, (est - truth) / se])
        for name in ("wls", "ols"):
            a = f.alternatives[name]
            e2 = np.array([a["a1"], a["a2"], a["a3"]])
            s2 = np.array([a["stderr"][k] for k in ("a1", "a2", "a3")])
            out[name].append(np.r_[e2 - truth, (e2 - truth) / s2])
    return {k: np.array(v) for k, v in out.items()}


@pytest.mark.parametrize("scenario", ["hetero_misestimated", "common_error_misestimated"])
def test_map_weighting_chosen_on_maps_with_known_truth(scenario):
    # issue 17 item 2: weights robust to a run's own noise estimate. Simulated maps (32 runs,
    # per-run error std spread over ~10x, reported std off by a lognormal factor of sd 0.7;
    # second scenario: plus a common run-to-run error as large as the typical run error).
    # Measured with _map_draws over 2000 draws: plain WLS covers 2 sigma in 53-80 %,
    # the chosen FGLS + HC3 in 93-96 %, with an RMS error 0.73-0.98 of OLS (WLS: 0.43-2.0).
    sig = 2e-5 * np.exp(1.2 * np.random.default_rng(0).standard_normal(32))
    if scenario == "hetero_misestimated":
        d = _map_draws(sig, 0.0, 0.7, 300)
    else:
        d = _map_draws(0.5 * sig, 2e-5, 0.7, 300)
    cover2 = {k: np.mean(np.abs(v[:, 3:]) <= 2, axis=0) for k, v in d.items()}
    rmse = {k: np.sqrt(np.mean(v[:, :3] ** 2, axis=0)) for k, v in d.items()}
    # the chosen fit: 2-sigma coverage >= 90 % per parameter (binomial sd at 95 %, 300 draws: 1.3 %)
    assert np.all(cover2["fgls"] >= 0.90), cover2
    # the plain 1/std^2 weights do not cover (the test can fail): below 85 % for some parameter
    assert np.min(cover2["wls"]) < 0.85, cover2
    # and the chosen fit is no worse than OLS (5 % slack for 300 draws)
    assert np.all(rmse["fgls"] <= 1.05 * rmse["ols"]), (rmse["fgls"] / rmse["ols"])


def test_map_alternatives_in_json_and_real_maps_reported():
    fit = FM.fit_friction_map_files(ROOT / "driveNo3" / "steady_state" / "0.096kg", stribeck=False)
    out = fit.summary()
    assert out["weighting"] == "fgls" and set(out["alternatives"]) == {"wls", "ols"}
    assert set(out["variance_model"]) == {"lambda", "tau_Nm"}
    for alt in out["alternatives"].values():
        # each alternative within 4 of its own standard errors of the chosen estimate on a real map
        for k in ("a1", "a2", "a3"):
            assert abs(alt[k] - out[k]) < 4 * max(alt["stderr"][k], out["stderr"][k]), (k, alt, out)
    assert FM.FrictionMapFit.from_json(fit.to_json()).to_json() == fit.to_json()

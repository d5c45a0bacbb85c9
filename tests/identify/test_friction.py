"""Friction and inertia identification on bench logs (truth known) and on the estimator's own model."""

import numpy as np
import pytest

from rsea_design.errors import IdentificationError, InputError
from rsea_design.identify import friction as Fr
from rsea_design.io import Log

from .conftest import TRUTHS, make_friction_log, multisine_friction_log, truth_vector


def _se(fit):
    return np.array([fit.stderr[f] for f in Fr.PARAM_FIELDS])


def _check_truth(fit, truth, rel=0.03, n_se=3.0):
    tv = truth_vector(truth)
    err = fit.params / tv - 1
    # issue 3 "Done when": within 3 % of the bench truth, truth within 3 standard errors
    assert np.all(np.abs(err) < rel), (fit.method, err)
    assert np.all(np.abs(fit.params - tv) <= n_se * _se(fit)), (fit.method, (fit.params - tv) / _se(fit))


def test_parity_smoothed_model_recovers_to_1e_6():
    # noise-free log from the estimator's own smoothed model (same eps, substeps, lag, delay):
    # the simulation-error fit must recover the parameters to 1e-6 relative (issue 3; CasADi's
    # sysid example reaches 1e-8 this way)
    truth = np.array([0.8, 0.5, 0.12, 0.025])
    h, n = 1e-3, 6000
    t = np.arange(n) * h
    u = 0.8 + 2.5 * np.sin(2 * np.pi * 0.9 * t) + 1.5 * np.sin(2 * np.pi * 2.3 * t + 1)
    eps = 0.05
    th = Fr.simulate_smooth(truth, u, h, [0.0, 0.0], eps, substeps=2, lag_s=1e-3, delay_s=1e-3)
    log = Log({"t": t, "tau_m": u, "theta_m": th},
              {"rig_current_lag_s": "0.001", "rig_delay_samples": "1", "rig_sample_time_s": "0.001"}, "parity.csv")
    fit = Fr.friction_simulation(log, eps_schedule=[0.5, eps], substeps=2)
    np.testing.assert_allclose(fit.params, truth, rtol=1e-6)
    assert fit.solver_status == "Solve_Succeeded" and fit.rms_angle_residual_rad < 1e-9
    assert fit.lag_s == 1e-3 and fit.delay_s == 1e-3


def test_simulation_error_on_bench_log_within_3_percent_and_3_stderr():
    truth = TRUTHS["A"]
    log = make_friction_log(truth, seed=3, level_s=0.6)
    fit = Fr.identify_friction(log)
    assert fit.method == "simulation" and fit.start.method == "regression"
    _check_truth(fit, truth)
    _check_truth(fit.start, truth)
    # diagnostics: speeds both ways, samples used, fit data for the figure
    assert fit.speed_min_rad_s < 0 < fit.speed_max_rad_s and fit.n_positive > 0 and fit.n_negative > 0
    assert 0 < len(fit.fit_speed_rad_s) == len(fit.fit_torque_Nm) <= 2000
    assert fit.r2 > 0.99 and 0 < fit.rms_residual_Nm < 0.1 * truth["friction_a2_Nm"]
    back = Fr.FrictionFit.from_json(fit.to_json())
    assert back.to_json() == fit.to_json() and back.start.params.tolist() == fit.start.params.tolist()


@pytest.mark.slow
@pytest.mark.parametrize("key,seed", [("A", 0), ("A", 1), ("B", 2), ("B", 5)])
def test_both_methods_on_bench_logs_several_seeds(key, seed):
    truth = TRUTHS[key]
    log = make_friction_log(truth, seed=seed)
    fit = Fr.friction_simulation(log)
    _check_truth(fit, truth)
    reg = fit.start
    _check_truth(reg, truth)


@pytest.mark.slow
@pytest.mark.parametrize("key", ["A", "B"])
def test_regression_and_simulation_agree_within_stderr_on_clean_logs(key):
    # clean: no angle noise (the encoder still quantizes); multisine torque on the same rig blocks.
    # The comparison uses the simulation's statistical and smoothing errors only (its reported
    # stderr also holds |simulation - regression|, which would make this test vacuous).
    log = multisine_friction_log(TRUTHS[key], seed=4, duration_s=10.0, noise_mult=0.0)
    sim = Fr.friction_simulation(log)
    reg = sim.start
    se_sim = np.hypot([sim.stderr_statistical[f] for f in Fr.PARAM_FIELDS],
                      [sim.stderr_smoothing[f] for f in Fr.PARAM_FIELDS])
    z = (reg.params - sim.params) / np.hypot(_se(reg), se_sim)
    assert np.all(np.abs(z) <= 3.0), z


@pytest.mark.slow
def test_simulation_error_with_5x_angle_noise_within_5_percent():
    truth = TRUTHS["A"]
    log = make_friction_log(truth, seed=6, noise_mult=5.0)
    fit = Fr.friction_simulation(log)
    assert np.all(np.abs(fit.params / truth_vector(truth) - 1) < 0.05)  # issue 3: within 5 %


# --------------------------------------------------------------------------- error cases

def _log(tau, theta, h=1e-3, name="bad.csv"):
    t = np.arange(len(tau)) * h
    return Log({"t": t, "tau_m": np.asarray(tau, float), "theta_m": np.asarray(theta, float)}, {}, name)


def _turning(n=4000, both=True):
    t = np.arange(n) * 1e-3
    w = 5 * np.sin(2 * np.pi * 0.5 * t) + (0.0 if both else 6.0)
    theta = np.cumsum(w) * 1e-3
    tau = 1.0 + 0.1 * w + 0.5 * np.sign(w) + 0.02 * np.gradient(w, 1e-3)
    return tau, theta


def test_error_one_direction_only():
    tau, theta = _turning(both=False)
    with pytest.raises(IdentificationError, match=r"bad.csv: the motor turned in the positive direction "
                       r"only.*Coulomb term a2 cannot be told from the bias a1"):
        Fr.friction_regression(_log(tau, theta))


def test_error_never_moved():
    n = 3000
    tau = 0.5 * np.sin(np.arange(n) * 1e-3 * 6)
    with pytest.raises(IdentificationError, match=r"bad.csv: the motor never moved.*missing excitation"):
        Fr.friction_simulation(_log(tau, np.zeros(n)))


def test_error_torque_constant():
    _, theta = _turning()
    with pytest.raises(IdentificationError, match=r"torque 'tau_m' is constant at 2 N m; missing excitation"):
        Fr.friction_regression(_log(np.full(theta.size, 2.0), theta))


def test_error_torque_saturated():
    tau, theta = _turning()
    tau = np.where(np.arange(tau.size) % 10 < 7, 15.0, -15.0)
    with pytest.raises(IdentificationError, match=r"torque 'tau_m' saturated at \+-15 N m in 100 % of the samples"):
        Fr.friction_regression(_log(tau, theta))


def test_error_too_few_samples_in_motion():
    n = 4000
    w = np.zeros(n)
    k = np.arange(160)
    w[2000:2160] = 4.0 * np.sin(2 * np.pi * k / 160)     # one short swing each way, then rest
    theta = np.cumsum(w) * 1e-3
    tau = 1.0 + 0.1 * w + 0.5 * np.sign(w) + 0.02 * np.gradient(w, 1e-3)
    with pytest.raises(IdentificationError, match=r"bad.csv: only \d+ samples in motion .*too few samples "
                       r"in motion, expected at least 200"):
        Fr.friction_regression(_log(tau, theta))
    with pytest.raises(IdentificationError, match=r"50 samples; too few samples"):
        Fr.friction_regression(_log(tau[:50], theta[:50]))


def test_error_no_speed_change_names_the_inertia():
    # motion at constant speed levels both ways (square-wave speed): the inertia is not identifiable
    n = 6000
    w = np.where((np.arange(n) // 1000) % 2 == 0, 3.0, -3.0) * np.where((np.arange(n) // 2000) % 2, 2.0, 1.0)
    theta = np.cumsum(w) * 1e-3
    tau = 1.0 + 0.5 * np.sign(w) + 0.1 * w
    with pytest.raises(IdentificationError, match=r"inertia I \(it needs changes of speed"):
        Fr.friction_regression(_log(tau, theta))


def test_error_bad_columns_and_method():
    log = Log({"t": np.arange(200) * 1e-3, "tau_m": np.ones(200)}, {}, "x.csv")
    with pytest.raises(InputError, match=r"x.csv: missing column\(s\) theta_m for friction identification"):
        Fr.friction_regression(log)
    tau, theta = _turning()
    with pytest.raises(InputError, match=r"method: found 'newton', expected 'regression' or 'simulation'"):
        Fr.identify_friction(_log(tau, theta), method="newton")


@pytest.mark.slow
def test_statistical_stderr_calibrated_when_the_model_is_exact():
    # the estimator's own smoothed model + white angle noise (2 mrad): the Jacobian standard
    # errors (largest of sigma^2 (J^T J)^-1, the segment-cluster and the HAC sandwich) must describe the
    # spread of the estimates: over 8 noise draws |z| < 3.5 and the spread of z within 0.3..1.6
    # (measured 0.5..0.9: the max of the two covariances is slightly conservative)
    truth = np.array([0.8, 0.5, 0.12, 0.025])
    h, n = 1e-3, 5000
    t = np.arange(n) * h
    u = 0.8 + 2.5 * np.sin(2 * np.pi * 0.9 * t) + 1.5 * np.sin(2 * np.pi * 2.3 * t + 1)
    th = Fr.simulate_smooth(truth, u, h, [0.0, 0.0], 0.05, substeps=2)
    z = []
    for seed in range(8):
        rng = np.random.default_rng(seed)
        log = Log({"t": t, "tau_m": u, "theta_m": th + 2e-3 * rng.standard_normal(n)}, {}, "mc.csv")
        fit = Fr.friction_simulation(log, eps_schedule=[0.5, 0.05], substeps=2)
        z.append((fit.params - truth) / np.array([fit.stderr_statistical[f] for f in Fr.PARAM_FIELDS]))
    z = np.array(z)
    assert np.all(np.abs(z) < 3.5), z
    assert np.all((z.std(axis=0) > 0.3) & (z.std(axis=0) < 1.6)), z.std(axis=0)

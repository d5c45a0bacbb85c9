"""Coverage of the friction estimators' standard errors on logs of an independent simulator.

``independent_sim`` shares no code with the bench or the estimator (closed-form event
integrator, truncating encoder, unlogged torque ripple, other truth values). Issue 17: at least
90 % of the 3-sigma intervals cover the truth, per parameter (a1, a2, a3, I_E), for the
regression and for the simulation-error fit.
"""

import math

import numpy as np
import pytest
from scipy.integrate import solve_ivp

from rsea_design.identify import friction as Fr

from . import independent_sim as S


def _z(fit, truth):
    se = np.array([fit.stderr[f] for f in Fr.PARAM_FIELDS])
    return (fit.params - truth.vector) / se


def _logs(n_per_truth, duration_s):
    for key in ("C", "D"):
        for seed in range(n_per_truth):
            h = 1e-3 if seed % 2 == 0 else 2e-3       # two log rates
            yield S.TRUTHS[key], S.friction_log(S.TRUTHS[key], seed, duration_s=duration_s, h=h)


def test_independent_simulator_matches_a_numerical_integrator():
    # while the speed keeps its sign the model is linear: the closed form against scipy's
    # DOP853 (rtol 1e-10) on the same held, delayed, lagged torque, to 1e-8 rad
    p = S.Truth(a1=0.2, a2=0.3, a3=0.05, I=0.01)
    h, lag, n = 1e-3, 6e-4, 150
    u = 1.0 + 0.3 * np.sin(np.arange(n) * h * 2 * np.pi * 3)       # always above a1 + a2
    th = S.simulate(p, u, h, lag, 1)
    c = np.concatenate([[u[0]], u[:-1]])

    def rhs(t, x):
        k = min(int(t / h), n - 1)
        return [x[1], (x[2] - p.a1 - p.a2 * math.copysign(1.0, x[1]) - p.a3 * x[1]) / p.I,
                (c[k] - x[2]) / lag]

    # start: at rest with |i - a1| > a2, it breaks away at once in the positive direction
    ref = [0.0]
    x = np.array([0.0, 1e-300, u[0]])
    for k in range(n - 1):
        sol = solve_ivp(rhs, (k * h, (k + 1) * h), x, method="DOP853", rtol=1e-10, atol=1e-13)
        x = sol.y[:, -1]
        ref.append(x[0])
    np.testing.assert_allclose(th, ref, atol=1e-8)
    # it sticks: from rest under |tau - a1| <= a2 the angle stays 0
    assert np.all(S.simulate(p, np.full(50, 0.45), h, lag, 1) == 0.0)


def test_regression_stderr_covers_on_independent_logs():
    # 8 logs (2 truths x 4 seeds, 10 s, 1 and 2 ms): every 3-sigma interval covers (>= 90 % with 8
    # logs means all). Measured on 20 other logs (seeds 100-109): max |z| 2.96, spread of z 0.9-1.0.
    z = np.array([_z(Fr.friction_regression(log), tr) for tr, log in _logs(4, 10.0)])
    cover = np.mean(np.abs(z) <= 3.0, axis=0)
    assert np.all(cover >= 0.9), (cover, z)


def test_simulation_stderr_covers_on_independent_logs_fast():
    # the fast version: 2 logs of 6 s (one per truth), every 3-sigma interval covers
    z = []
    for key in ("C", "D"):
        tr = S.TRUTHS[key]
        fit = Fr.friction_simulation(S.friction_log(tr, 11, duration_s=6.0))
        z.append(_z(fit, tr))
    assert np.all(np.abs(np.array(z)) <= 3.0), z


@pytest.mark.slow
def test_both_stderrs_cover_on_independent_logs_many_seeds():
    # 2 truths x 6 seeds, 10 s: >= 90 % of 3-sigma intervals cover per parameter, both methods
    # (measured on 20 other logs: regression 100 %, simulation 95-100 %)
    zr, zs = [], []
    for tr, log in _logs(6, 10.0):
        sim = Fr.friction_simulation(log)
        zr.append(_z(sim.start, tr))
        zs.append(_z(sim, tr))
    for name, z in (("regression", zr), ("simulation", zs)):
        cover = np.mean(np.abs(np.array(z)) <= 3.0, axis=0)
        assert np.all(cover >= 0.9), (name, cover, np.round(z, 2))

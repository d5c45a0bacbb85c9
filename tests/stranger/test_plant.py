"""The stranger's plant against closed forms, and the ctypes harness against the Python reference."""

from __future__ import annotations

import dataclasses
import math

import numpy as np
import pytest

from plant import KONG, StrangerDrive, StrangerPlant, close_loop
from rsea_design.controller.step import run_reference
from rsea_design.export.examples import paper_design
from rsea_design.export.verify import sine_trajectory

#: the mechanics alone: no friction, no cogging or ripple, a lossless worm
FREE = dataclasses.replace(KONG, eta_forward=1.0, eta_back=1.0, coulomb_Nm=0.0, static_Nm=0.0,
                           viscous_Nm_s_per_rad=0.0, cogging_Nm=0.0, ripple_fraction=0.0)


def _hold(plant, u, n, th_h=0.0):
    out = []
    for _ in range(n):
        plant.advance(u, th_h, th_h)
        out.append(list(plant.x))
    return np.array(out)


def test_spring_mode_frequency():
    # knee fixed: J ddth = -k th / N_W^2, w = sqrt(k / (N_W^2 J)) = 16.79 rad/s (closed form)
    drive = StrangerDrive(sample_time_s=1e-3, delay_samples=0, current_lag_s=0.0)
    pl = StrangerPlant(FREE, drive)
    pl.x = [0.1, 0.0, 0.0, 0.0]
    x = _hold(pl, 0.0, 3000)
    th = x[:, 0]
    up = np.flatnonzero((th[:-1] < 0) & (th[1:] >= 0))
    # zero crossings located by linear interpolation between samples
    tc = (up + th[up] / (th[up] - th[up + 1]) + 1) * 1e-3
    w = 2 * math.pi / np.mean(np.diff(tc))
    w_exact = math.sqrt(KONG.spring_k_Nm_per_rad / (KONG.n_worm ** 2 * KONG.inertia_kg_m2))
    assert w == pytest.approx(w_exact, rel=1e-4)
    assert np.max(np.abs(th)) == pytest.approx(0.1, rel=1e-6)      # no damping: RK4 at 4e-3 rad/step


def test_stick_slip_holds_below_the_static_level():
    act = dataclasses.replace(KONG, cogging_Nm=0.0, ripple_fraction=0.0)
    drive = StrangerDrive(sample_time_s=1e-3, delay_samples=0, current_lag_s=0.0)
    pl = StrangerPlant(act, drive)
    x = _hold(pl, 0.9 * act.static_Nm, 200)       # below F_s: the motor holds
    assert np.all(x[:, 0] == 0.0) and np.all(x[:, 1] == 0.0)
    x = _hold(pl, 1.5 * act.static_Nm, 200)       # above: it breaks away
    assert x[-1, 0] > 1e-4
    # then the spring's reaction (k th / N_W^2 / eta) grows to the command and the motor sticks
    # again, short of the frictionless equilibrium N_W^2 u / k
    x = _hold(pl, 1.5 * act.static_Nm, 3000)
    assert np.all(x[-100:, 1] == 0.0)
    assert 0 < x[-1, 0] < act.n_worm ** 2 * 1.5 * act.static_Nm / act.spring_k_Nm_per_rad


@pytest.mark.parametrize("delay,moved_after", [(0.0, 1), (1.0, 2), (1.5, 2), (2.0, 3)])
def test_transport_delay(delay, moved_after):
    # the command issued at sample 0 acts from t = delay T: the motor is still at rest at the end
    # of sample interval ``moved_after - 1`` and moving at the end of ``moved_after``
    drive = StrangerDrive(sample_time_s=1e-3, delay_samples=delay, current_lag_s=0.0)
    pl = StrangerPlant(FREE, drive)
    th = []
    for k in range(4):
        pl.advance(0.05 if k == 0 else 0.0, 0.0, 0.0)
        th.append(pl.x[0])
    assert all(v == 0.0 for v in th[:moved_after - 1])
    assert th[moved_after - 1] > 0.0
    if delay == 1.5:     # half a sample of push: a quarter of the 1-sample case's distance
        ref = StrangerPlant(FREE, dataclasses.replace(drive, delay_samples=1.0))
        ref.advance(0.05, 0.0, 0.0)
        ref.advance(0.0, 0.0, 0.0)
        assert th[1] == pytest.approx(0.25 * ref.x[0], rel=1e-3)


def test_current_loop_is_second_order():
    # step response of w_c^2 / (s^2 + 2 zeta w_c s + w_c^2), zeta = 0.7: overshoot
    # exp(-pi zeta / sqrt(1 - zeta^2)) = 4.60 % (closed form)
    drive = StrangerDrive(sample_time_s=2e-6, delay_samples=0, current_lag_s=2e-4)
    pl = StrangerPlant(FREE, drive)
    tm = _hold(pl, 1.0, 2000)[:, 2]
    assert tm.max() - 1.0 == pytest.approx(math.exp(-math.pi * 0.7 / math.sqrt(1 - 0.49)), abs=2e-4)
    assert tm[-1] == pytest.approx(1.0, abs=1e-3)


def test_ctypes_step_is_the_exported_c(build):
    """The harness runs the exported law: bit-identical to the Python reference in double."""
    d = paper_design(kp=2.0)
    fw = build(d, "double")
    tr = sine_trajectory(d, duration_s=1.0)
    ref = run_reference(d, tr)
    step = fw.fresh()
    got = [step(float(a), float(b), float(c)) for a, b, c in
           zip(tr.motor_angle_rad, tr.spring_deflection_rad, tr.desired_torque_Nm)]
    assert np.max(np.abs(np.array(got) - ref)) == 0.0
    assert np.ptp(ref) > 0.1


def test_close_loop_is_fast_enough(build):
    # not a timing assertion: the plant takes 4 RK4 steps per sample whatever the drive
    drive = StrangerDrive(sample_time_s=1e-3, delay_samples=1.0, current_lag_s=2e-4)
    assert StrangerPlant(KONG, drive).n_sub == 4
    d = paper_design(kp=2.0)
    t = np.arange(500) * 1e-3
    run = close_loop(StrangerPlant(KONG, drive), build(d).fresh(), t, np.sin(5 * t), 0 * t)
    assert len(run.u_Nm) == 500 and all(math.isfinite(v) for v in run.tau_o_Nm)

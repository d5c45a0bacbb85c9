"""Re-looped FRFs (rsea_design.synthesis.reloop): the algebra against the toolkit's independent
state-space loop (python-control ``interconnect`` of controller.linear.torque_loop_linear), the
equality case, and the refusals by name."""

from __future__ import annotations

import dataclasses

import numpy as np
import pytest

from rsea_design.analysis.discrete import bench_rig, discrete_loop
from rsea_design.identify.frf import LoopController, frf_controller
from rsea_design.io import Frf
from rsea_design.params import load_params
from rsea_design.synthesis.reloop import reloop_frfs

P = load_params("kong2012_crsea")
W = np.logspace(np.log10(2.0), np.log10(400.0), 24)     # the bench's dwell grid


def _ctl(pid, ts, wd, wa, za=0.7, ci=1.0):
    return LoopController(pid[0], pid[1], pid[2], ts, wd, wa, za, ci, P.extended_inertia_kg_m2)


def _model_frf(c: LoopController, mu=0.0, delay=0, lag=5e-5, name="m") -> Frf:
    rig = dataclasses.replace(bench_rig(c.sample_time_s, c.derivative_filter_cutoff_rad_s,
                                        c.accel_filter_cutoff_rad_s, c.accel_filter_damping),
                              delay_samples=delay, current_lag_s=lag)
    sys = discrete_loop(P, rig, (c.kp, c.ki_per_s, c.kd_s), mu=mu, ie_scale=c.inertia_compensation)
    z = np.exp(1j * W * c.sample_time_s)
    g = np.array([complex(np.squeeze(sys(zi))) for zi in z])
    return Frf(W.copy(), g, np.ones(W.size), {}, name)


@pytest.mark.parametrize("delay,lag,mu", [(0, 5e-5, 0.0), (1, 2e-4, 0.0), (1, 1e-4, 0.2)])
def test_reloop_matches_the_state_space_loop_of_the_new_controller(delay, lag, mu):
    # truth: the loop of C1 built directly (python-control interconnect of the firmware's
    # difference equations); the re-loop sees only C0's loop. Tolerance 1e-8: rounding of
    # two double-precision evaluations of a loop with |G| up to ~30
    ts = 1e-3
    c0 = _ctl((5.0, 25.1, 0.251), ts, 3000.0, 785.0)
    c1 = _ctl((0.8, 12.0, 0.02), ts, 2000.0, 600.0, za=0.8, ci=0.6)
    g0 = _model_frf(c0, mu, delay, lag)
    g1 = _model_frf(c1, mu, delay, lag)
    out, rep = reloop_frfs([g0], c1, P, stated=c0)
    assert rep.relooped and not rep.warnings
    err = np.max(np.abs(out[0].response - g1.response))
    assert err < 1e-8, err
    assert rep.max_change > 1e-3          # the two loops do differ


def test_the_same_controller_leaves_the_frfs_as_they_are():
    c = _ctl((5.0, 25.1, 0.251), 2.5e-4, 3000.0, 3000.0)
    g = _model_frf(c)
    out, rep = reloop_frfs([g], dataclasses.replace(c, source="design"), P, stated=c)
    assert out[0] is g and not rep.relooped and rep.max_change == 0.0 and not rep.warnings


def test_unknown_controller_and_other_sample_time_are_named():
    c = _ctl((5.0, 25.1, 0.251), 2.5e-4, 3000.0, 3000.0)
    g = _model_frf(c, name="user.csv")
    out, rep = reloop_frfs([g], c, P)
    assert out[0] is g and not rep.relooped
    assert len(rep.warnings) == 1 and rep.warnings[0].startswith("FRF controller unknown: user.csv")
    c_fast = dataclasses.replace(c, sample_time_s=1e-3, kd_s=0.1)
    out, rep = reloop_frfs([g], c_fast, P, stated=c)
    assert out[0] is g and rep.warnings[0].startswith("FRF not re-looped: user.csv")


def test_the_bench_logs_record_their_controller():
    from rsea_design.bench import run_experiment
    from rsea_design.identify.frf import sine_dwell_frf

    log = run_experiment("closed_loop_frf", amplitude_Nm=0.2)
    c = frf_controller(sine_dwell_frf(log))
    assert (c.kp, c.ki_per_s, c.kd_s) == (P.pid_kp, P.pid_ki, P.pid_kd)
    assert (c.inertia_compensation, c.extended_inertia_kg_m2) == (1.0, P.extended_inertia_kg_m2)
    assert (c.sample_time_s, c.derivative_filter_cutoff_rad_s) == (2.5e-4, 3000.0)

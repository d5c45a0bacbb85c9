"""The designs the stranger's plant runs, made with the toolkit's API as a user would.

- the new user's compact RSEA of issue 22: worm 30, spur 4, k = 25 N m/rad, I_E = 6.2e-5 kg m^2
  (rotor 1e-5 kg m^2 assumed, I_ww = (I_E - I_M) N_W^2), the shipped set's worm geometry with
  r_ww/r_wg scaled so that A(phi, 0) = N_W = 30, a 1 kHz controller; everything else is the
  shipped set's (motor: the RE40's 2.29 N m stall torque is the firmware's clamp);
- its PID by ``pid: optimize`` on the bench's drive at 1 kHz (50 us current lag, no delay: what
  the toolkit assumed in the issue), which gives K_P 0.4647, K_I 10.27, K_D 0.01112 (the issue:
  0.479, 10.9, 0.0111; the gains are fixed here so the test does not re-run the optimizer, 30 s);
- its Q(s) of order 2 synthesized under W(s) = s / (s + 100) (assumed: a weight that reaches
  0 dB above 100 rad/s, as measured FRFs spread there) at the 15 dB margin: a Q at about 27 rad/s
  (the issue's: 22 rad/s);
- the design made with the delay stated: the parameter set with its drive stated
  (:func:`stated_params`: one sample of delay, 0.2 ms current lag, ``Params.with_drive``) and
  ``synthesis.pid: {method: optimize, inertia_compensation: 0}`` through the study's one design
  function (``study.stages.design_pid_and_ci``: the sampled loop on that drive under the default
  margin targets, delay margin >= 1 sample, gain margin >= 6 dB, phase margin >= 30 deg):
  K_P 0.08305, K_I 2.785, K_D 0.00153 (fixed here, the optimizer takes 70 s; the slow test
  re-runs it), and the same Q synthesis as above;
- a paper-style PID ([TMECH12]'s pole placement, p1 = p2 = 10 rad/s) without inertia
  cancellation (c_I = 0) and without the Q loop, the user's own kind of controller.
"""

from __future__ import annotations

import dataclasses
import math

from rsea_design.controller.torque_law import NO_Q
from rsea_design.export import load_design
from rsea_design.export.examples import PAPER_W_DEN, PAPER_W_NUM, pole_placement_pid, results_doc
from rsea_design.params import load_params
from rsea_design.study.schema import DiscretizationSection, PidSection
from rsea_design.study.stages import design_pid_and_ci
from rsea_design.synthesis import PidGains, design_torque_controller

#: ``pid: optimize`` for the new actuator on the bench's 1 kHz drive (see the module docstring)
ZERO_DELAY_PID = PidGains(KP=0.464714, KI=10.2674, KD=0.0111197)
#: ``pid: optimize`` (c_I = 0) with the user's drive stated (see the module docstring)
STATED_DELAY_PID = PidGains(KP=0.083054, KI=2.78511, KD=0.00152994)
#: the user's drive as the parameter set states it
USER_DRIVE = dict(delay_samples=1.0, current_lag_s=2e-4)
#: the assumed weight of the new actuator's Q synthesis
NEW_W = ((1.0, 0.0), (1.0, 100.0))
#: the filters of a 1 kHz firmware (the toolkit's 1 kHz rig, ``default_rig("crsea_1khz")``)
FILTERS = dict(derivative_cutoff_rad_s=300.0, accel_filter_cutoff_rad_s=300.0,
               accel_filter_damping=0.7)


def new_params():
    """The new user's cRSEA parameter set (see the module docstring)."""
    base = load_params("kong2012_crsea")
    im = 1.0e-5
    return base.replace(name="stranger_crsea", n_worm=30.0, n_spur=4.0, spring_k_Nm_per_rad=25.0,
                        extended_inertia_kg_m2=6.2e-5, motor_inertia_kg_m2=im,
                        worm_wheel_inertia_kg_m2=(6.2e-5 - im) * 900.0,
                        worm_radius_ratio=30.0 / math.tan(base.worm_angle_rad),
                        sample_time_s=1e-3)


def stated_params():
    """:func:`new_params` with the user's drive stated (:data:`USER_DRIVE`)."""
    return new_params().with_drive("issue 22: the user's drive", **USER_DRIVE)


def stated_pid(inertia_compensation=0.0):
    """``synthesis.pid: optimize`` on the stated drive, as the study and ``synthesize`` run it."""
    sec = PidSection(method="optimize", inertia_compensation=inertia_compensation)
    disc = DiscretizationSection(sample_time_s=1e-3, derivative_filter_cutoff_rad_s=300.0,
                                 accel_filter_cutoff_rad_s=300.0)
    return design_pid_and_ci(sec, stated_params(), 1e-3, 0.0, disc)


def as_design(tc, params):
    """The ControllerDesign that ``rsea-design export`` would read from a results file."""
    return load_design(results_doc("stranger", "stranger", actuator=params, synthesis=tc))


def torque_design(pid, params, weight=NEW_W, order: int = 2, inertia_compensation: float = 1.0,
                  n_starts: int = 2, **kw):
    tc = design_torque_controller(weight, None, pid, order=order, margin_db=15.0,
                                  ts=params.sample_time_s, params=params, n_starts=n_starts,
                                  inertia_compensation=inertia_compensation, **{**FILTERS, **kw})
    return as_design(tc, params)


def paper_style_pid(params, kp: float):
    """[TMECH12]'s pole placement (p1 = p2 = 10 rad/s) at ``kp``, c_I = 0, no Q loop."""
    g = pole_placement_pid(kp, n_spur=params.n_spur, n_worm=params.n_worm)
    # the PID discretized by the synthesis (the paper's Q only to get there, then removed)
    d = torque_design(PidGains(KP=g["KP"], KI=g["KI"], KD=g["KD"]), params,
                      weight=(PAPER_W_NUM, PAPER_W_DEN), inertia_compensation=0.0,
                      use_paper_q=True)
    return dataclasses.replace(d, q_sos=NO_Q)

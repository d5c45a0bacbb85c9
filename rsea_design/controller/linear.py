"""The linearized sampled closed loop of the torque controller, from the firmware's equations.

One implementation, used by the export's stability check
(:func:`rsea_design.export.discrete_closed_loop`) and by the analysis
(:func:`rsea_design.analysis.discrete_loop`, with the bench's current lag, delay
and viscous friction). The controller is the difference equations of
:func:`rsea_design.controller.torque_law.law_function` without saturation; the
plant, knee fixed, zero-order hold at the sample time T::

    theta_M = z^-nd P_zoh(z) u      P(s) = 1 / ((J s^2 + a3 s + k/(N_W A)) (tau_c s + 1))
    tau_O   = (N_S k / N_W) theta_M
    u       = r/(N_S N_W) + K_P e + i + d + c_I I_E F(z) (1 - z^-1)^2 / T^2 theta_M
    i       = (i_b0 + i_b1 z^-1) / (1 - z^-1) e,   d = d_b (1 - z^-1) / (1 - d_a z^-1) e
    r       = tau_D - z^-1 Q(z) (tau_O - r)      (one-sample delay of the Q loop)

with ``e = r - tau_O``, J the motor-side inertia I_ww/(N_W A) + I_M at the worm
amplification A, F(z) the design's ``accel_sos`` and Q(z) its ``q_sos`` (no
sections: no Q loop, ``r = tau_D``).

A transport delay ``nd`` need not be whole samples (:func:`zoh_delayed`): with ``nd = m + f``,
``0 <= f < 1``, the command computed at sample k acts from ``(k + m + f) T``, so over one
sample the plant sees the previous command for ``f T`` and this one for ``(1 - f) T``::

    x[k+1] = Phi x[k] + Gamma0 u[k-m] + Gamma1 u[k-m-1]
    Gamma0 = int_0^{(1-f)T} e^{A s} ds B,   Gamma1 = e^{A (1-f) T} int_0^{f T} e^{A s} ds B

(the modified z-transform; Franklin, Powell & Workman, Digital Control, sec. 4.3.4), exact
for a command held between samples.

:func:`torque_loop_open_at_command` is the same loop broken at the motor command (where the
delay acts), for the margins (:mod:`rsea_design.analysis.margins`).
"""

from __future__ import annotations

import math

import numpy as np
import scipy.linalg

from .. import LazyModule
from .design import TorqueLoopDesign

control = LazyModule("control")   # python-control loads on first use


def _tf(num, den, dt):
    return control.tf([float(v) for v in np.atleast_1d(num)], [float(v) for v in np.atleast_1d(den)],
                      dt)


def zoh_delayed(num, den, ts: float, delay_samples: float) -> control.StateSpace:
    """P(s) = num/den under a zero-order hold at ``ts``, its input delayed by ``delay_samples``
    (fractional allowed; see the module docstring), as a discrete StateSpace.

    Whole samples: python-control's ZOH times z^-m (as before). A fraction f adds one state
    (the previous command) and the two input matrices Gamma0, Gamma1, from one matrix
    exponential of [[A, B], [0, 0]] over (1 - f) T and f T.

    >>> sys = zoh_delayed([1.0], [1.0, 0.0], 0.1, 0.5)      # an integrator, half a sample late
    >>> y = control.forced_response(sys, T=[0, 0.1, 0.2, 0.3], U=[1.0, 0, 0, 0]).outputs
    >>> [round(float(v), 12) for v in y]                   # the pulse acts on [0.05, 0.1) s
    [0.0, 0.05, 0.1, 0.1]
    """
    d = float(delay_samples)
    if not (math.isfinite(d) and d >= 0):
        raise ValueError(f"delay_samples: found {delay_samples!r}, expected >= 0")
    m = int(math.floor(d))
    f = d - m
    ct = control.tf([float(v) for v in np.atleast_1d(num)], [float(v) for v in np.atleast_1d(den)])
    if f < 1e-12:
        pz = control.sample_system(ct, ts, method="zoh")
    else:
        c = control.ss(ct)
        a, b = np.asarray(c.A), np.asarray(c.B)
        n = a.shape[0]
        aug = np.zeros((n + 1, n + 1))
        aug[:n, :n], aug[:n, n:] = a, b

        def phi_gamma(t):
            e = scipy.linalg.expm(aug * t)
            return e[:n, :n], e[:n, n:]

        phi0, g0 = phi_gamma((1.0 - f) * ts)
        phi1, g1 = phi_gamma(f * ts)
        phi = phi0 @ phi1
        gamma1 = phi0 @ g1
        # state (x, u_prev): x+ = Phi x + Gamma0 u + Gamma1 u_prev, u_prev+ = u
        big_a = np.block([[phi, gamma1], [np.zeros((1, n)), np.zeros((1, 1))]])
        big_b = np.vstack([g0, np.ones((1, 1))])
        big_c = np.hstack([np.asarray(c.C), np.zeros((1, 1))])
        pz = control.ss(big_a, big_b, big_c, np.asarray(c.D), ts)
    if m:
        pz = pz * _tf([1.0], [1.0] + [0.0] * m, ts)
    return pz


def torque_loop_linear(design: TorqueLoopDesign, amplification: float | None = None,
                       effective_inertia_kg_m2: float | None = None,
                       viscous_Nm_s_per_rad: float = 0.0, current_lag_s: float = 0.0,
                       delay_samples: float = 0, q_z=None) -> control.StateSpace:
    """The linear discrete closed loop tau_D -> tau_O (python-control StateSpace, dt = T).

    Parameters
    ----------
    design : TorqueLoopDesign
        The controller (PID, derivative filter, inertia term, Q sections, constants).
    amplification : float, optional
        Worm amplification A of the plant (default N_W: the ideal worm, mu = 0).
    effective_inertia_kg_m2 : float, optional
        Motor-side inertia J of the plant (default the design's I_E).
    viscous_Nm_s_per_rad, current_lag_s, delay_samples
        Plant non-idealities: motor viscous friction a3, first-order current-loop lag,
        transport delay in samples, fractional allowed (:func:`zoh_delayed`; default none).
    q_z : (num_z, den_z), optional
        Q(z) as one transfer function (descending powers of z) in place of the
        design's ``q_sos`` (the same filter, unfactored).

    Examples
    --------
    >>> from rsea_design.export.examples import paper_design
    >>> sys = torque_loop_linear(paper_design(kp=2.0))
    >>> bool(max(abs(np.linalg.eigvals(sys.A))) < 1)
    True
    """
    blocks = _loop_blocks(design, amplification, effective_inertia_kg_m2, viscous_Nm_s_per_rad,
                          current_lag_s, delay_samples, q_z, "u")
    return control.interconnect(blocks, inplist="tau_d", outlist="tau_o", dt=design.sample_time_s)


def torque_loop_open_at_command(design: TorqueLoopDesign, amplification: float | None = None,
                                effective_inertia_kg_m2: float | None = None,
                                viscous_Nm_s_per_rad: float = 0.0, current_lag_s: float = 0.0,
                                delay_samples: float = 0, q_z=None) -> control.StateSpace:
    """The loop of :func:`torque_loop_linear` broken at the motor command: the loop gain
    ``L(z)`` from the plant's input (the command as applied, after the delay) back to the
    controller's command ``u``, with tau_D = 0 and the sign such that the closed loop is
    ``1 / (1 + L)`` (negative feedback). Same arguments as :func:`torque_loop_linear`.

    >>> from rsea_design.export.examples import paper_design
    >>> l = torque_loop_open_at_command(paper_design(kp=2.0))
    >>> l.ninputs, l.noutputs
    (1, 1)
    """
    blocks = _loop_blocks(design, amplification, effective_inertia_kg_m2, viscous_Nm_s_per_rad,
                          current_lag_s, delay_samples, q_z, "u_applied")
    # tau_d is left open (zero): the loop gain has the plant's input as its only input
    g = control.interconnect(blocks, inplist="u_applied", outlist="u", dt=design.sample_time_s,
                             check_unused=False)
    return -g


def torque_loop_motor_disturbance(design: TorqueLoopDesign, amplification: float | None = None,
                                  effective_inertia_kg_m2: float | None = None,
                                  viscous_Nm_s_per_rad: float = 0.0, current_lag_s: float = 0.0,
                                  delay_samples: float = 0, q_z=None) -> control.StateSpace:
    """The closed loop of :func:`torque_loop_linear` (tau_D = 0) from a torque added at the
    plant's input (friction, cogging: the motor's own torques) to the motor angle theta_M, i.e.
    ``P S`` with ``S = 1 / (1 + L)`` of :func:`torque_loop_open_at_command`. Same arguments.
    (The added torque goes through the plant's delay and current lag as the command does: at the
    frequencies of a friction cycle, a few Hz, that is a fraction of a degree.)"""
    blocks = _loop_blocks(design, amplification, effective_inertia_kg_m2, viscous_Nm_s_per_rad,
                          current_lag_s, delay_samples, q_z, "u_plant")
    blocks.append(control.summing_junction(["u", "d"], "u_plant", name="sum_d",
                                           dt=design.sample_time_s))
    return control.interconnect(blocks, inplist="d", outlist="th", dt=design.sample_time_s,
                                check_unused=False)


def _loop_blocks(design, amplification, effective_inertia_kg_m2, viscous_Nm_s_per_rad,
                 current_lag_s, delay_samples, q_z, plant_input: str) -> list:
    """The blocks of the torque loop; the plant's input signal is ``plant_input`` (``u``: the
    closed loop; another name: the loop broken at the command)."""
    d = design
    ts = d.sample_time_s
    a = d.n_worm if amplification is None else float(amplification)
    j = d.extended_inertia_kg_m2 if effective_inertia_kg_m2 is None else float(effective_inertia_kg_m2)
    den = np.array([j, float(viscous_Nm_s_per_rad), d.spring_k_Nm_per_rad / (d.n_worm * a)])
    if current_lag_s > 0:
        den = np.polymul(den, [float(current_lag_s), 1.0])
    pz = zoh_delayed([1.0], den, ts, delay_samples)
    plant = control.ss(pz, inputs=plant_input, outputs="th", name="plant")
    pid_tf = (_tf([d.pid_kp], [1.0], ts)
              + _tf([d.pid_i_b0, d.pid_i_b1], [1.0, -1.0], ts)
              + _tf([d.pid_d_b, -d.pid_d_b], [1.0, -d.pid_d_a], ts))
    pid = control.ss(pid_tf, inputs="e", outputs="uc", name="pid")
    b0, b1, b2, a1, a2 = d.accel_sos
    comp = control.ss(
        _tf(np.array([1.0, -2.0, 1.0]) * d.inertia_compensation * d.extended_inertia_kg_m2 / ts**2,
            [1.0, 0.0, 0.0], ts) * _tf([b0, b1, b2], [1.0, a1, a2], ts),
        inputs="th", outputs="ua", name="inertia")
    gain = control.ss([], [], [], [[d.n_spur * d.spring_k_Nm_per_rad / d.n_worm]], ts,
                      inputs="th", outputs="tau_o", name="spring")
    ff = control.ss([], [], [], [[1.0 / (d.n_spur * d.n_worm)]], ts, inputs="r", outputs="uf",
                    name="ff")
    blocks = [plant, gain, pid, comp, ff,
              control.summing_junction(["r", "-tau_o"], "e", name="sum_e", dt=ts),
              control.summing_junction(["uf", "uc", "ua"], "u", name="sum_u", dt=ts)]
    if q_z is not None or d.q_sos:
        q_tf = _tf([1.0], [1.0, 0.0], ts)          # the one-sample delay of the Q loop
        if q_z is not None:
            q_tf = q_tf * _tf(q_z[0], q_z[1], ts)
        for s0, s1, s2, r1, r2 in (d.q_sos if q_z is None else ()):
            q_tf = q_tf * _tf([s0, s1, s2], [1.0, r1, r2], ts)
        blocks += [control.ss(q_tf, inputs="eq", outputs="qo", name="q"),
                   control.summing_junction(["tau_d", "-qo"], "r", name="sum_r", dt=ts),
                   control.summing_junction(["tau_o", "-r"], "eq", name="sum_q", dt=ts)]
    else:
        blocks += [control.summing_junction(["tau_d"], "r", name="sum_r", dt=ts)]
    return blocks


def max_pole_modulus(sys: control.StateSpace) -> float:
    """Largest |z| of the closed-loop poles (0 for a static system)."""
    if not sys.nstates:
        return 0.0
    return float(np.max(np.abs(np.linalg.eigvals(sys.A))))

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
"""

from __future__ import annotations

import control
import numpy as np

from .design import ControllerDesign


def _tf(num, den, dt):
    return control.tf([float(v) for v in np.atleast_1d(num)], [float(v) for v in np.atleast_1d(den)],
                      dt)


def torque_loop_linear(design: ControllerDesign, amplification: float | None = None,
                       effective_inertia_kg_m2: float | None = None,
                       viscous_Nm_s_per_rad: float = 0.0, current_lag_s: float = 0.0,
                       delay_samples: int = 0, q_z=None) -> control.StateSpace:
    """The linear discrete closed loop tau_D -> tau_O (python-control StateSpace, dt = T).

    Parameters
    ----------
    design : ControllerDesign
        The controller (PID, derivative filter, inertia term, Q sections, constants).
    amplification : float, optional
        Worm amplification A of the plant (default N_W: the ideal worm, mu = 0).
    effective_inertia_kg_m2 : float, optional
        Motor-side inertia J of the plant (default the design's I_E).
    viscous_Nm_s_per_rad, current_lag_s, delay_samples
        Plant non-idealities: motor viscous friction a3, first-order current-loop lag,
        whole samples of transport delay (default none).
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
    d = design
    ts = d.sample_time_s
    a = d.n_worm if amplification is None else float(amplification)
    j = d.extended_inertia_kg_m2 if effective_inertia_kg_m2 is None else float(effective_inertia_kg_m2)
    den = np.array([j, float(viscous_Nm_s_per_rad), d.spring_k_Nm_per_rad / (d.n_worm * a)])
    if current_lag_s > 0:
        den = np.polymul(den, [float(current_lag_s), 1.0])
    pz = control.sample_system(_tf([1.0], den, 0), ts, method="zoh")
    if delay_samples:
        pz = pz * _tf([1.0], [1.0] + [0.0] * int(delay_samples), ts)
    plant = control.ss(pz, inputs="u", outputs="th", name="plant")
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
    return control.interconnect(blocks, inplist="tau_d", outlist="tau_o", dt=ts)


def max_pole_modulus(sys: control.StateSpace) -> float:
    """Largest |z| of the closed-loop poles (0 for a static system)."""
    if not sys.nstates:
        return 0.0
    return float(np.max(np.abs(np.linalg.eigvals(sys.A))))

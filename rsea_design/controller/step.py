"""Python discrete reference of the firmware controller step.

The torque loop below does exactly what ``rsea_controller.c`` (generated from
``rsea_design/export/templates/rsea_controller.c.j2``) does, operation for
operation and in the same order, so that the double-precision C step agrees
with it to rounding. The sliding mode is not written here: it is the CasADi Function
whose generated C the firmware runs.

Torque loop of the compact RSEA [TMECH12] (:func:`torque_loop_step`)::

    tau_O = N_S k delta,  delta = theta_M / N_W - theta_S   measured output torque
            (the spring deflection, from the two encoders: in firmware best in integer
            counts, so that a float controller keeps its precision at large angles)
    r     = tau_D - q                                  eq. 15, q = Q(z) (tau_O - r), one sample old
    e     = r - tau_O
    u     = r/(N_S N_W) + K_P e + i + d + c_I I_E a     eq. 11 (PID, see design.py;
            a = F(z) of the double difference of theta_M)
    u     = clamp(u, -limit, limit); the integrator holds while u is clamped
            and the error would drive it further (conditional integration)
    q     = Q(z) (tau_O - r)                           DF2T cascade, used at the next sample;
            in C always in double (``rsea_acc_t``): the loop's mode at z = 1
            integrates rounding

Gait-phase sliding mode of the RSEA [JMD11] (:func:`smc_step`): the CasADi Function of
:mod:`rsea_design.controller.smc_law` (the one definition of the law, which the SMC stage
simulates and the export code-generates), evaluated sample by sample.

The first call sets every past sample to the current one (no start-up spike).
"""

from __future__ import annotations

import dataclasses

import numpy as np

from . import smc_law
from .design import ControllerDesign


@dataclasses.dataclass
class ControllerState:
    """Mutable state of the step (the C ``rsea_controller_state_t``)."""

    n_sections: int
    started: bool = False
    q_state: list = dataclasses.field(default_factory=list)
    q_out: float = 0.0
    acc_state: list = dataclasses.field(default_factory=lambda: [[0.0, 0.0]])
    integ: float = 0.0
    deriv: float = 0.0
    err_prev: float = 0.0
    th_m1: float = 0.0
    th_m2: float = 0.0
    #: the sliding mode's state (:data:`~.smc_law.STATE_NAMES`)
    smc_x: list = dataclasses.field(default_factory=lambda: list(smc_law.INITIAL_STATE))
    #: the law's parameters, set from the design at the first sample
    smc_p: list | None = None

    def __post_init__(self):
        if not self.q_state:
            self.q_state = [[0.0, 0.0] for _ in range(self.n_sections)]


def controller_init(design: ControllerDesign) -> ControllerState:
    """A fresh state (``rsea_controller_init``)."""
    return ControllerState(n_sections=len(design.q_sos))


def _clamp(x: float, lo: float, hi: float) -> float:
    if x > hi:
        return hi
    if x < lo:
        return lo
    return x


def _sos_df2t(sos, state, x: float) -> float:
    """Cascade of DF2T biquads: y = b0 x + s1; s1 = b1 x - a1 y + s2; s2 = b2 x - a2 y."""
    for (b0, b1, b2, a1, a2), s in zip(sos, state):
        y = b0 * x + s[0]
        s[0] = b1 * x - a1 * y + s[1]
        s[1] = b2 * x - a2 * y
        x = y
    return x


def torque_loop_step(d: ControllerDesign, st: ControllerState, motor_angle_rad: float,
                     spring_deflection_rad: float, desired_torque_Nm: float) -> float:
    """One sample of the Q-filter torque loop with PID [TMECH12]; returns tau_M [N m]."""
    inv_ts2 = 1.0 / (d.sample_time_s * d.sample_time_s)
    tau_o_gain = d.n_spur * d.spring_k_Nm_per_rad
    ff_gain = 1.0 / (d.n_spur * d.n_worm)
    comp_gain = d.inertia_compensation * d.extended_inertia_kg_m2
    lim = d.torque_limit_Nm

    th = motor_angle_rad
    tau_o = tau_o_gain * spring_deflection_rad
    r = desired_torque_Nm - st.q_out
    e = r - tau_o
    if not st.started:
        st.started = True
        st.err_prev = e
        st.th_m1 = th
        st.th_m2 = th
    integ_new = st.integ + d.pid_i_b0 * e + d.pid_i_b1 * st.err_prev
    st.deriv = d.pid_d_a * st.deriv + d.pid_d_b * (e - st.err_prev)
    acc = _sos_df2t((d.accel_sos,), st.acc_state,
                    ((th - st.th_m1) - (st.th_m1 - st.th_m2)) * inv_ts2)
    u_lin = ff_gain * r + d.pid_kp * e + st.deriv + comp_gain * acc
    u_new = u_lin + integ_new
    if not ((u_new > lim and e > 0.0) or (u_new < -lim and e < 0.0)):
        st.integ = integ_new
    u = _clamp(u_lin + st.integ, -lim, lim)
    # tau_O - r written as (tau_O - tau_D) + q: the C code runs this in double (rsea_acc_t)
    st.q_out = _sos_df2t(d.q_sos, st.q_state, (tau_o - desired_torque_Nm) + st.q_out)
    st.err_prev = e
    st.th_m2 = st.th_m1
    st.th_m1 = th
    return u


def smc_step(d: ControllerDesign, st: ControllerState, motor_angle_rad: float,
             knee_angle_rad: float, desired_torque_Nm: float, desired_torque_rate_Nm_s: float,
             desired_torque_accel_Nm_s2: float, ground_force_N: float, contact: int) -> float:
    """One sample of the gait-phase sliding-mode control [JMD11] eq. 25; returns tau_M [N m].

    Evaluates :func:`~.smc_law.law_function` on the state ``st.smc_x`` and the design's
    parameters (:func:`~.smc_law.design_parameters`).
    """
    if st.smc_p is None:
        st.smc_p = list(smc_law.design_parameters(d).values())
    m = [motor_angle_rad, knee_angle_rad, desired_torque_Nm, desired_torque_rate_Nm_s,
         desired_torque_accel_Nm_s2, ground_force_N, float(contact)]
    x_next, u, _, _ = smc_law.law_function()(st.smc_x, m, st.smc_p)
    st.smc_x = x_next.nonzeros()
    return float(u)


def controller_step(d: ControllerDesign, st: ControllerState, motor_angle_rad: float,
                    knee_angle_rad: float, spring_deflection_rad: float, desired_torque_Nm: float,
                    desired_torque_rate_Nm_s: float = 0.0, desired_torque_accel_Nm_s2: float = 0.0,
                    ground_force_N: float = 0.0, contact: int = -1) -> float:
    """``rsea_controller_step``: the design's controller (``d.controller``) for one sample."""
    if d.controller == "smc":
        return smc_step(d, st, motor_angle_rad, knee_angle_rad, desired_torque_Nm,
                        desired_torque_rate_Nm_s, desired_torque_accel_Nm_s2, ground_force_N,
                        contact)
    return torque_loop_step(d, st, motor_angle_rad, spring_deflection_rad, desired_torque_Nm)


@dataclasses.dataclass(frozen=True)
class Trajectory:
    """Sampled measurements fed to the step, one array per input of ``rsea_measurement_t``.

    ``contact`` holds 1 (stance), 0 (swing) or -1 (no contact sensor: the step
    uses ``ground_force_N``). Arrays are float64 of equal length.
    """

    name: str
    t_s: np.ndarray
    motor_angle_rad: np.ndarray
    knee_angle_rad: np.ndarray
    spring_deflection_rad: np.ndarray
    desired_torque_Nm: np.ndarray
    desired_torque_rate_Nm_s: np.ndarray
    desired_torque_accel_Nm_s2: np.ndarray
    ground_force_N: np.ndarray
    contact: np.ndarray

    #: the columns in the order of the C harness's input lines
    COLUMNS = ("motor_angle_rad", "knee_angle_rad", "spring_deflection_rad", "desired_torque_Nm",
               "desired_torque_rate_Nm_s",
               "desired_torque_accel_Nm_s2", "ground_force_N", "contact")

    @property
    def n_samples(self) -> int:
        return int(self.t_s.size)

    def rounded(self, precision: str) -> "Trajectory":
        """The trajectory as a ``precision`` (``float``/``double``) controller receives it."""
        if precision == "double":
            return self
        f32 = {c: np.asarray(getattr(self, c), dtype=np.float32).astype(np.float64)
               for c in self.COLUMNS if c != "contact"}
        return dataclasses.replace(self, **f32)


def run_reference(design: ControllerDesign, traj: Trajectory) -> np.ndarray:
    """Run :func:`controller_step` over a trajectory; returns tau_M [N m] per sample.

    >>> from rsea_design.export.examples import paper_design
    >>> n = 3
    >>> z, one = np.zeros(n), np.ones(n)
    >>> tr = Trajectory("step", 1e-3 * np.arange(n), z, z, z, 0.1 * one, z, z, z,
    ...                 -np.ones(n, dtype=int))
    >>> d = paper_design(kp=2.0)
    >>> u = run_reference(d, tr)
    >>> # first sample: r/(N_S N_W) + K_P e + K_I T e with e = r = 0.1 N m, tau_O = 0
    >>> bool(abs(u[0] - (0.1 / 60 + 2.0 * 0.1 + d.pid_ki_per_s * 1e-3 * 0.1)) < 1e-12)
    True
    """
    st = controller_init(design)
    cols = [np.asarray(getattr(traj, c), dtype=float) for c in Trajectory.COLUMNS[:-1]]
    con = np.asarray(traj.contact, dtype=int)
    out = np.empty(traj.n_samples)
    for k in range(traj.n_samples):
        out[k] = controller_step(design, st, float(cols[0][k]), float(cols[1][k]),
                                 float(cols[2][k]), float(cols[3][k]), float(cols[4][k]),
                                 float(cols[5][k]), float(cols[6][k]), int(con[k]))
    return out

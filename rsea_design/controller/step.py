"""Python discrete reference of the firmware controller step.

Neither law is written here: each is a CasADi Function (the one definition of the law,
which the simulation runs and the export code-generates into the firmware C), evaluated
here sample by sample.

Torque loop of the compact RSEA [TMECH12] (:func:`torque_loop_step`): PID with inertia
cancellation (eq. 11) inside the Q(z) loop (eq. 15), the Function of
:mod:`rsea_design.controller.torque_law`, which the bench's simulation
(:mod:`rsea_design.bench.sim`) runs between its sensor and plant blocks.

Gait-phase sliding mode of the RSEA [JMD11] (:func:`smc_step`): the Function of
:mod:`rsea_design.controller.smc_law`, which the SMC stage simulates.

The first call sets every past sample to the current one (no start-up spike).
"""

from __future__ import annotations

import dataclasses

import numpy as np

from . import smc_law, torque_law
from .design import ControllerDesign, SlidingModeDesign, TorqueLoopDesign


@dataclasses.dataclass
class ControllerState:
    """Mutable state of the step (the C ``rsea_controller_state_t``)."""

    n_sections: int
    #: the torque loop's state (:func:`~.torque_law.state_names`)
    law_x: list = dataclasses.field(default_factory=list)
    #: the torque loop's parameters, set from the design at the first sample
    law_p: list | None = None
    #: the sliding mode's state (:data:`~.smc_law.STATE_NAMES`)
    smc_x: list = dataclasses.field(default_factory=lambda: list(smc_law.INITIAL_STATE))
    #: the law's parameters, set from the design at the first sample
    smc_p: list | None = None

    def __post_init__(self):
        if not self.law_x:
            self.law_x = torque_law.initial_state(self.n_sections)


def controller_init(design: ControllerDesign) -> ControllerState:
    """A fresh state (``rsea_controller_init``)."""
    return ControllerState(n_sections=torque_law.n_sections(design)
                           if isinstance(design, TorqueLoopDesign) else len(torque_law.NO_Q))


def torque_loop_step(d: TorqueLoopDesign, st: ControllerState, motor_angle_rad: float,
                     spring_deflection_rad: float, desired_torque_Nm: float) -> float:
    """One sample of the Q-filter torque loop with PID [TMECH12]; returns tau_M [N m].

    Evaluates :func:`~.torque_law.law_function` on the state ``st.law_x`` and the design's
    parameters (:func:`~.torque_law.design_parameters`).
    """
    if st.law_p is None:
        st.law_p = torque_law.design_parameters(d)
    m = [motor_angle_rad, spring_deflection_rad, desired_torque_Nm]
    x_next, u, _, _ = torque_law.law_function(st.n_sections, *torque_law.exact_terms(d))(
        st.law_x, m, st.law_p)
    st.law_x = x_next.nonzeros()
    return float(u)


def smc_step(d: SlidingModeDesign, st: ControllerState, motor_angle_rad: float,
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
    """``rsea_controller_step``: the design's controller (its type) for one sample."""
    if isinstance(d, SlidingModeDesign):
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

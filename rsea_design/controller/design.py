"""The complete discrete controller that firmware runs: every number, in SI units.

:class:`ControllerDesign` holds what every design carries (provenance, actuator constants,
torque limit); :class:`TorqueLoopDesign` adds the PID and Q(z) of [TMECH12] (:mod:`.torque_law`),
:class:`SlidingModeDesign` the gait-phase sliding mode of [JMD11] (:mod:`.smc_law`). The type
is the kind (``isinstance``; ``controller`` only names it in outputs). No design is computed
here: the synthesis and SMC stages make the numbers, :mod:`rsea_design.export.adapter` reads
them into these objects.

The discrete PID (error ``e = r - tau_O``, sample ``k``)::

    i[k] = i[k-1] + pid_i_b0 * e[k] + pid_i_b1 * e[k-1]         (integrator, N m)
    d[k] = pid_d_a * d[k-1] + pid_d_b * (e[k] - e[k-1])        (derivative, N m)
    a[k] = F(z) (theta_M[k] - 2 theta_M[k-1] + theta_M[k-2]) / T^2   (acceleration)
    u    = r / (N_S N_W) + K_P e + i + d + c_I I_E a[k]         (TMECH12 eq. 11)

``F(z)`` is one biquad ``accel_sos`` (the bench's Tustin low-pass of the double
difference; ``(1, 0, 0, 0, 0)`` for none) and ``c_I`` the inertia-cancellation
gain (1: the paper's law).

Backward Euler gives ``pid_i_b0 = K_I T``, ``pid_i_b1 = 0``; Tustin
``pid_i_b0 = pid_i_b1 = K_I T / 2``. The bench's first-order derivative filter
``d[k] = alpha d[k-1] + (1 - alpha) (e[k] - e[k-1]) / T`` (times K_D),
``alpha = exp(-w_d T)``, gives ``pid_d_a = alpha``, ``pid_d_b = K_D (1 - alpha) / T``
(no filter: ``0`` and ``K_D / T``).

The sliding mode ([JMD11] eq. 25) uses speeds from first-order filtered
backward differences, ``w[k] = a w[k-1] + (1 - a) (theta[k] - theta[k-1]) / T``
with ``a = exp(-2 pi f_c T)`` (``smc_speed_filter_a``; knee acceleration
likewise with ``smc_accel_filter_a``), as the SMC stage's simulation does; the
desired-torque rate goes through the speeds' filter too, so that ``de`` is the
filtered rate of the error (an unfiltered reference rate against a filtered motor
speed biases S by the filter lag times the motor acceleration).

The Coulomb sign in f_hat is ``tanh(w / smc_sign_width_rad_s)`` when the width is
positive (as the SMC stage runs it), evaluated by the rational approximation of
:func:`rsea_design.controller.smc_law.tanh_rational` (no libm), else ``sgn(w)``.

The torque loop is verified (:func:`rsea_design.export.check_design`) on the
plant with worm friction ``plant_worm_mu`` (amplification A(phi, mu) of
[TMECH12] eq. 3 in the inertia and the spring term), the identified one when the
study identified the effective inertia.

Q(z) is a cascade of second-order sections ``(b0, b1, b2, a1, a2)`` with
``a0 = 1``: ``H(z) = (b0 + b1 z^-1 + b2 z^-2) / (1 + a1 z^-1 + a2 z^-2)``.
"""

from __future__ import annotations

import dataclasses
import math
from typing import ClassVar

from ..params import ParamSet
from ..results import Result


@dataclasses.dataclass(frozen=True, kw_only=True)
class ControllerDesign(Result):
    """What every firmware design carries: provenance and actuator constants."""

    kind = "controller_design"
    #: the controller's name in outputs (the header's RSEA_CONTROLLER_*, reports' JSON)
    controller: ClassVar[str] = ""
    #: fields outside the NaN/inf check (:meth:`numbers`): the set, the provenance text, a torque
    #: loop's mu range, margins and margin targets (``target_*``; NaN: not recorded)
    _NOT_NUMBERS: ClassVar[tuple[str, ...]] = ("params", "identified", "plant_mu_range",
                                               "margin_db", "margin_required_db")

    # provenance
    toolkit_version: str
    study_name: str
    config_hash: str
    actuator: str
    # actuator constants
    sample_time_s: float
    n_spur: float
    n_worm: float
    spring_k_Nm_per_rad: float
    extended_inertia_kg_m2: float
    friction_a1_Nm: float
    friction_a2_Nm: float
    friction_a3_Nm_s_per_rad: float
    torque_limit_Nm: float
    #: what the study identified (value +- standard error, unit, stage), for the header's
    #: provenance (comments only; the law uses the fields above)
    identified: tuple[str, ...] = ()
    #: the parameter set the design was made for (its content, from the results): the
    #: citation, the motor's torque limit and the worm geometry of the check come from it
    params: ParamSet | None = None

    def numbers(self) -> dict[str, float]:
        """Every float the firmware uses, by field name (for the NaN/inf check)."""
        out: dict[str, float] = {}
        for f in dataclasses.fields(self):
            v = getattr(self, f.name)
            if isinstance(v, (bool, str)) or f.name in self._NOT_NUMBERS \
                    or f.name.startswith("target_"):
                continue
            if isinstance(v, (int, float)):
                out[f.name] = float(v)
            elif isinstance(v, tuple):
                for i, c in enumerate(v):
                    if isinstance(c, tuple):
                        out.update((f"{f.name}[{i}][{j}]", float(x)) for j, x in enumerate(c))
                    else:
                        out[f"{f.name}[{i}]"] = float(c)
        return out


@dataclasses.dataclass(frozen=True, kw_only=True)
class TorqueLoopDesign(ControllerDesign):
    """The torque loop of [TMECH12], PID + Q(z) (module docstring), and its verified plant."""

    kind = "torque_loop_design"
    controller: ClassVar[str] = "torque_loop"

    #: [N m] bound R of the torque loop's reference, |r| <= R (anti-windup of the Q loop,
    #: :mod:`.torque_law`): the parameter set's ``output_torque_range_Nm``; inf: no clamp
    output_torque_range_Nm: float = math.inf
    pid_kp: float
    pid_ki_per_s: float
    pid_kd_s: float
    pid_i_b0: float
    pid_i_b1: float
    pid_d_a: float
    pid_d_b: float
    pid_method: str = ""
    inertia_compensation: float
    accel_sos: tuple[float, ...] = (1.0, 0.0, 0.0, 0.0, 0.0)
    q_method: str = ""
    q_cont_num: tuple[float, ...] = ()
    q_cont_den: tuple[float, ...] = ()
    q_num: tuple[float, ...] = ()
    q_den: tuple[float, ...] = ()
    q_sos: tuple[tuple[float, ...], ...] = ()
    margin_db: float = math.nan
    margin_required_db: float = math.nan
    #: worm friction mu of the plant the torque loop is verified on (0: the ideal worm,
    #: A = N_W); a study that identifies the effective inertia carries the identified mu
    plant_worm_mu: float = 0.0
    #: where ``plant_worm_mu`` comes from (empty: the parameter set's nominal value)
    plant_worm_mu_source: str = ""
    #: worm friction coefficients at which the torque loop must also be stable (the study's
    #: plant range; empty: the plant's mu only)
    plant_mu_range: tuple[float, ...] = ()
    #: the plant's non-idealities the study's sampled-loop check used (its DiscreteCheck):
    #: first-order current-loop lag, whole samples of transport delay, motor viscous friction;
    #: the export's check evaluates that very loop. ``plant_nonidealities_source`` empty: not
    #: recorded (an older result, a hand-made design): the idealized plant (none of them)
    plant_current_lag_s: float = 0.0
    #: the drive's transport delay [samples], fractional allowed
    plant_delay_samples: float = 0.0
    plant_motor_viscous_Nm_s_per_rad: float = 0.0
    plant_nonidealities_source: str = ""
    #: the margin targets of the study's sampled-loop check (its ``margin_targets``): the export
    #: refuses a loop below them; NaN: not recorded (an older result, a hand-made design): the
    #: margins are not checked
    target_delay_margin_samples: float = math.nan
    target_gain_margin_db: float = math.nan
    target_phase_margin_deg: float = math.nan
    target_peak_sensitivity_db: float = math.nan


@dataclasses.dataclass(frozen=True, kw_only=True)
class SlidingModeDesign(ControllerDesign):
    """The gait-phase sliding mode of [JMD11] (module docstring)."""

    kind = "sliding_mode_design"
    controller: ClassVar[str] = "smc"

    phi_swing_rad_s: float
    phi_stance_rad_s: float
    phi_transition_s: float
    phi_shape: str = "smoothstep"
    smc_lambda_per_s: float
    smc_k_rad_per_s2: float
    smc_model_inertia_kg_m2: float
    smc_inertia_hat_kg_m2: float
    smc_speed_filter_a: float
    smc_accel_filter_a: float
    smc_sign_width_rad_s: float
    stance_grf_fraction: float
    body_weight_N: float


#: the design type of each controller name (``export.controller``, ``--controller``)
DESIGN_TYPES: dict[str, type[ControllerDesign]] = {
    cls.controller: cls for cls in (TorqueLoopDesign, SlidingModeDesign)}

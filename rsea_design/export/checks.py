"""Checks a design must pass before it is written as firmware (nothing is written otherwise).

:func:`check_design` refuses, with :class:`~rsea_design.errors.ExportError`, any NaN or
infinite number the firmware would use (:func:`check_finite`), and per design type:

- :func:`check_torque_loop` [TMECH12]: bad constants or a verified margin below the required
  one (:func:`check_torque_constants`); a discrete closed loop with a pole on or outside the
  unit circle on the design's plant (worm friction ``plant_worm_mu``: the identified one
  when the study identified the effective inertia, else the parameter set's, 0 = the ideal
  worm) or at any worm friction of the study's range (:func:`plant_cases`); a sampled loop
  whose margins at the motor command (:mod:`rsea_design.analysis.margins`) fall below the
  targets the study's check recorded (one line naming the margin, its value, the target and
  the remedy);
- :func:`check_sliding_mode` [JMD11]: a non-positive layer, lambda, gain, inertia or spring
  constant, a transition shape that needs libm at run time, or a layer so thin that inside it
  the sampled loop ``S[k+1] = (1 - K T / Phi) S[k]`` is not contractive (``K T / Phi >= 2``).

The discrete closed loop is the firmware's difference equations, linearized, around the
zero-order-hold sampled plant of [TMECH12] with the knee fixed (``I_eff ddtheta_M = tau_M - k
theta_M / (N_W A)``, ``tau_O = N_S k theta_M / N_W``, ``I_eff = I_ww/(N_W A) + I_M``;
:func:`rsea_design.controller.linear.torque_loop_linear`). It is the loop the study's
``discrete_check`` stage evaluated (:func:`rsea_design.analysis.sampled_loop_check`): when the
design records that check's current-loop lag, transport delay and motor viscous friction
(and its mu grid as ``plant_mu_range``), the plant has them, with A and J from
:func:`rsea_design.analysis.discrete.worm_plant_inertia` at every mu, so the export's
largest |z| is the stage's. A design without them is checked on the idealized plant, with a
note in :class:`DesignCheck` ``notes`` saying so. The ideal worm (A = N_W, mu = 0) is always
evaluated too: when the plant's mu is not 0 its result is a diagnostic (``ideal_worm_*``,
``notes``), not a refusal.
"""

from __future__ import annotations

import dataclasses
import math

import numpy as np

from .. import LazyModule
from ..controller import smc_law
from ..controller.design import ControllerDesign, SlidingModeDesign, TorqueLoopDesign
from ..controller.linear import max_pole_modulus, torque_loop_linear, torque_loop_open_at_command
from ..errors import ExportError
from ..analysis.discrete import worm_plant_inertia
from ..analysis.margins import LoopMargins, MarginTargets, loop_margins, shortfall_lines, worst_margins
from ..results import Result
from .bounds import check_bounds

control = LazyModule("control")   # python-control loads on first use

#: a verified margin this far below the requirement still passes: the synthesis optimizes to
#: the constraint itself, and its solver tolerance leaves ~1e-8 dB (1e-3 dB is far below any
#: physical meaning of a margin)
MARGIN_TOL_DB = 1e-3


@dataclasses.dataclass(frozen=True)
class DesignCheck(Result):
    """What :func:`check_design` verified."""

    kind = "design_check"
    controller: str
    max_pole_modulus: float
    mu_checked: tuple[float, ...]
    margin_db: float
    margin_required_db: float
    smc_layer_contraction: float
    #: worm friction of the plant checked as nominal, and its largest closed-loop |z|
    plant_worm_mu: float = 0.0
    plant_max_pole_modulus: float = math.nan
    #: the ideal worm (A = N_W, mu = 0): largest |z| and whether that loop is stable
    ideal_worm_max_pole_modulus: float = math.nan
    ideal_worm_stable: bool = True
    #: diagnostics in words (e.g. a design that only the rig's worm friction stabilizes)
    notes: tuple[str, ...] = ()
    #: the worst margins of the loop broken at the motor command over the checked plants, and
    #: the targets they met (None: the design records no targets)
    margins: LoopMargins | None = None
    margin_targets: MarginTargets | None = None


def plant_recorded(design: TorqueLoopDesign) -> bool:
    """Whether the design carries the plant non-idealities of the study's sampled-loop check."""
    return bool(design.plant_nonidealities_source)


def discrete_closed_loop(design: TorqueLoopDesign, amplification: float | None = None,
                         effective_inertia_kg_m2: float | None = None) -> control.StateSpace:
    """The linearized sampled closed loop tau_D -> tau_O of the exported torque loop.

    Plant ``1 / (I_eff s^2 + k / (N_W A))`` (ZOH at the sample time; default A = N_W,
    I_eff = I_E), controller the firmware's difference equations: the PID
    (integrator, derivative), the feed-forward r / (N_S N_W), the inertia term
    c_I I_E (1 - z^-1)^2 / T^2 theta_M, and the Q loop ``r = tau_D - z^-1 Q(z) (tau_O - r)``
    (:func:`rsea_design.controller.linear.torque_loop_linear`).

    When the design records the plant non-idealities of the study's check
    (:func:`plant_recorded`), the plant has them too: current-loop lag, transport delay and
    motor viscous friction, ``P(s) = 1 / ((J s^2 + a3 s + k/(N_W A)) (tau_c s + 1))``.
    """
    if not plant_recorded(design):
        return torque_loop_linear(design, amplification, effective_inertia_kg_m2)
    return torque_loop_linear(design, amplification, effective_inertia_kg_m2,
                              viscous_Nm_s_per_rad=design.plant_motor_viscous_Nm_s_per_rad,
                              current_lag_s=design.plant_current_lag_s,
                              delay_samples=float(design.plant_delay_samples))


def design_targets(design: TorqueLoopDesign) -> MarginTargets | None:
    """The margin targets the design records (None: none recorded, the margins are not checked)."""
    vals = (design.target_delay_margin_samples, design.target_gain_margin_db,
            design.target_phase_margin_deg, design.target_peak_sensitivity_db)
    if not all(math.isfinite(v) for v in vals):
        return None
    return MarginTargets(*vals)


def design_margins(design: TorqueLoopDesign, amplification: float | None = None,
                   effective_inertia_kg_m2: float | None = None) -> LoopMargins:
    """The margins of the exported loop broken at the motor command, on the recorded drive
    (:func:`rsea_design.analysis.margins.loop_margins`)."""
    return loop_margins(torque_loop_open_at_command(
        design, amplification, effective_inertia_kg_m2,
        viscous_Nm_s_per_rad=design.plant_motor_viscous_Nm_s_per_rad,
        current_lag_s=design.plant_current_lag_s, delay_samples=float(design.plant_delay_samples)))


def _worm_case(design: TorqueLoopDesign, p, mu: float) -> tuple[float | None, float | None]:
    """(A, I_eff) of the plant at worm friction ``mu`` (None, None: the ideal worm at mu = 0 of
    a design that records no plant; one that does gets the check's own A(phi, 0) and J)."""
    if (mu == 0.0 and not plant_recorded(design)) or not _worm_geometry(p):
        return None, None
    return worm_plant_inertia(p, mu)


def nominal_closed_loop(design: TorqueLoopDesign) -> control.StateSpace:
    """:func:`discrete_closed_loop` on the design's nominal plant (worm friction
    ``plant_worm_mu``), the first loop :func:`check_design` evaluates; what the design predicts."""
    return discrete_closed_loop(design, *_worm_case(design, design.params,
                                                    float(design.plant_worm_mu)))


def check_design(design: ControllerDesign, mu_values=()) -> DesignCheck:
    """Refuse (ExportError) a design that must not reach firmware; see the module docstring.

    Parameters
    ----------
    design : TorqueLoopDesign or SlidingModeDesign
    mu_values : sequence of float
        Worm friction coefficients at which the torque loop must also be stable.

    Examples
    --------
    >>> from rsea_design.export.examples import paper_design
    >>> chk = check_design(paper_design(kp=2.0))      # K_P = 2, poles at -10, -10 rad/s
    >>> chk.max_pole_modulus < 1.0
    True
    >>> check_design(paper_design())                    # doctest: +ELLIPSIS
    Traceback (most recent call last):
    ...
    rsea_design.errors.ExportError: discrete closed loop unstable at nominal plant (worm mu = 0: ...
    >>> import dataclasses
    >>> chk = check_design(dataclasses.replace(paper_design(), plant_worm_mu=0.2))
    >>> chk.max_pole_modulus < 1.0, chk.ideal_worm_stable    # the rig's worm friction stabilizes it
    (True, False)
    """
    check_finite(design)
    if isinstance(design, TorqueLoopDesign):
        return check_torque_loop(design, mu_values)
    return DesignCheck(controller=design.controller, max_pole_modulus=0.0, mu_checked=(),
                       margin_db=math.nan, margin_required_db=math.nan,
                       smc_layer_contraction=check_sliding_mode(design))


def check_finite(design: ControllerDesign) -> None:
    """Every number the firmware uses finite and within its bounds (:mod:`.bounds`)."""
    bad = {k: v for k, v in design.numbers().items() if not math.isfinite(v)}
    if bad:
        first = ", ".join(f"{k} = {v}" for k, v in list(bad.items())[:4])
        raise ExportError(f"design holds non-finite numbers: {first}"
                          f"{' ...' if len(bad) > 4 else ''}; expected finite values everywhere")
    check_bounds(design)        # positive sample time, limit, gears, spring, inertias, layers


def check_torque_constants(design: TorqueLoopDesign) -> None:
    """Q(z) present and a verified margin at least the required one."""
    if not design.q_sos:
        raise ExportError("torque loop: Q(z) has no sections")
    if not math.isfinite(design.margin_db):
        raise ExportError(f"margin_db: found {design.margin_db}; the design carries no verified "
                          "robust-stability margin")
    if design.margin_db < design.margin_required_db - MARGIN_TOL_DB:
        raise ExportError(
            f"margin_db: the verified robust-stability margin {design.margin_db:.3f} dB is below "
            f"the required {design.margin_required_db:.3f} dB (min |W^-1/Q|); re-run the "
            "synthesis with a smaller Q bandwidth, or lower the requirement")


def _worm_geometry(p) -> bool:
    return p is not None and hasattr(p, "worm_angle_rad")


def plant_cases(design: TorqueLoopDesign, mu_values) -> list[tuple[str, float | None, float | None]]:
    """(label, A, I_eff) of the plants the torque loop is checked on: the nominal one (worm
    friction ``plant_worm_mu``), then each of ``mu_values``."""
    p, mu0 = design.params, float(design.plant_worm_mu)     # in [0, 1]: check_finite
    if (mu0 > 0 or plant_recorded(design)) and not _worm_geometry(p):
        raise ExportError(f"plant_worm_mu = {mu0:g}: the parameter set '{design.actuator}' has no "
                          "worm geometry to evaluate A(phi, mu); expected a compact-RSEA set")
    a0, ie0 = _worm_case(design, p, mu0)
    src = f" ({design.plant_worm_mu_source})" if design.plant_worm_mu_source else ""
    cases = [(f"nominal plant (worm mu = {mu0:g}, A = {a0:.3f}){src}" if mu0 > 0
              else "nominal plant (worm mu = 0: the ideal worm, A = N_W)", a0, ie0)]
    for mu in (mu_values if _worm_geometry(p) else ()):
        a, ieff = _worm_case(design, p, float(mu))
        cases.append((f"worm friction mu = {mu:g} (A = {a if a is not None else design.n_worm:.3f})",
                      a, ieff))
    return cases


def _unstable(design: TorqueLoopDesign, sys, m: float, label: str) -> ExportError:
    """The refusal of a loop with a pole |z| = ``m`` >= 1 at plant ``label``."""
    poles = np.linalg.eigvals(sys.A)
    worst = poles[int(np.argmax(np.abs(poles)))]
    w_c = (design.pid_kd_s * design.n_spur * design.spring_k_Nm_per_rad
           / (design.n_worm * design.extended_inertia_kg_m2))
    hint = (f"; the derivative term crosses over near K_D N_S k/(N_W I_E) = {w_c:.0f} "
            f"rad/s, above the Nyquist frequency pi/T = {math.pi / design.sample_time_s:.0f}"
            " rad/s: lower K_D (and K_P) or sample faster"
            if w_c > math.pi / design.sample_time_s else "")
    return ExportError(
        f"discrete closed loop unstable at {label}: pole {worst.real:.6f}"
        f"{worst.imag:+.6f}j, |z| = {m:.6f} (expected every |z| < 1) with the PID "
        f"(K_P {design.pid_kp:g}, K_I {design.pid_ki_per_s:g}, K_D {design.pid_kd_s:g}), "
        f"Q(z) and T = {design.sample_time_s:g} s{hint}")


def check_torque_loop(design: TorqueLoopDesign, mu_values=()) -> DesignCheck:
    """The torque loop's checks: constants and margin (:func:`check_torque_constants`), a
    stable sampled loop at every plant of :func:`plant_cases` with the recorded margin targets
    met, and the ideal worm as a diagnostic."""
    check_torque_constants(design)
    cases = plant_cases(design, mu_values)
    targets = design_targets(design) if plant_recorded(design) else None
    max_mod, plant_mod, worst = 0.0, math.nan, None
    for label, a, ieff in cases:
        sys = discrete_closed_loop(design, a, ieff)
        m = max_pole_modulus(sys)
        if not m < 1.0 - 1e-9:
            raise _unstable(design, sys, m, label)
        plant_mod = m if math.isnan(plant_mod) else plant_mod
        max_mod = max(max_mod, m)
        if targets is not None:
            lm = design_margins(design, a, ieff)
            worst = lm if worst is None else worst_margins([worst, lm])
            lines = shortfall_lines(lm, targets, label)
            if lines:
                raise ExportError(f"sampled loop on the drive (delay {design.plant_delay_samples:g} "
                                  f"samples, current lag {design.plant_current_lag_s:g} s): "
                                  f"{lines[0]}")
    mu0 = float(design.plant_worm_mu)
    ideal = plant_mod if mu0 == 0.0 else max_pole_modulus(
        discrete_closed_loop(design, *_worm_case(design, design.params, 0.0)))
    return DesignCheck(controller=design.controller, max_pole_modulus=max_mod,
                       mu_checked=tuple(float(mu) for _, mu in zip(cases[1:], mu_values)),
                       margin_db=design.margin_db, margin_required_db=design.margin_required_db,
                       smc_layer_contraction=math.nan, plant_worm_mu=mu0,
                       plant_max_pole_modulus=plant_mod, ideal_worm_max_pole_modulus=ideal,
                       ideal_worm_stable=ideal < 1.0 - 1e-9,
                       notes=_torque_notes(design, ideal, plant_mod), margins=worst,
                       margin_targets=targets)


def _torque_notes(design: TorqueLoopDesign, ideal: float, plant_mod: float) -> tuple[str, ...]:
    notes: tuple[str, ...] = ()
    if not plant_recorded(design):
        notes += ("the plant non-idealities (current-loop lag, transport delay, motor viscous "
                  "friction) were not recorded with this design: the loop was checked on the "
                  "idealized plant (none of them), which the study's sampled-loop check did "
                  "not evaluate; re-run the study with this toolkit (rsea-design run "
                  "--force: its discrete_check stage records them) or synthesize --out, and "
                  "export that to check the same loop",)
    if not ideal < 1.0 - 1e-9:
        src = f" ({design.plant_worm_mu_source})" if design.plant_worm_mu_source else ""
        notes += (f"with an ideal worm (mu = 0, A = N_W) this design is unstable at "
                  f"{1.0 / design.sample_time_s:g} Hz: |z| = {ideal:.4f}; the plant's worm "
                  f"friction mu = {float(design.plant_worm_mu):.4g}{src} stabilizes it (|z| = "
                  f"{plant_mod:.4f}): do not run it on a worm with much less friction",)
    return notes


def check_sliding_mode(design: SlidingModeDesign) -> float:
    """The sliding mode's checks beyond the bounds (module docstring); returns the layer's
    contraction K T / Phi."""
    if design.phi_shape not in smc_law.SHAPES:     # a result of an older toolkit
        raise ExportError(f"phi_shape: found {design.phi_shape!r}, expected one of "
                          f"{', '.join(smc_law.SHAPES)} (the shapes the law implements); "
                          "re-run the smc stage with this toolkit")
    phi_min = min(design.phi_swing_rad_s, design.phi_stance_rad_s)
    contraction = design.smc_k_rad_per_s2 * design.sample_time_s / phi_min
    if not contraction < 2.0:
        raise ExportError(
            f"sliding layer too thin for the sample time: K T / Phi = {contraction:.3g} "
            f"(K {design.smc_k_rad_per_s2:g} rad/s^2, T {design.sample_time_s:g} s, Phi "
            f"{phi_min:g} rad/s), expected < 2 so that S[k+1] = (1 - K T/Phi) S[k] contracts")
    return contraction

"""Checks a design must pass before it is written as firmware (nothing is written otherwise).

:func:`check_design` refuses, with :class:`~rsea_design.errors.ExportError`:

- any NaN or infinite number the firmware would use (named by field);
- torque loop [TMECH12]: a discrete closed loop with a pole on or outside the
  unit circle, or a verified margin below the required one;
- sliding mode [JMD11]: a non-positive layer, lambda, gain, inertia or spring
  constant, a transition shape that needs libm at run time, or a layer so thin
  that inside it the sampled loop ``S[k+1] = (1 - K T / Phi) S[k]`` (nominal
  model) is not contractive (``K T / Phi >= 2``).

The discrete closed loop is built from the very difference equations the
firmware runs (:mod:`rsea_design.controller.step`), linearized (no saturation,
no friction), around the zero-order-hold sampled plant of [TMECH12] with the
knee fixed: ``I_eff ddtheta_M = tau_M - k theta_M / (N_W A)``,
``tau_O = N_S k theta_M / N_W``, at A = N_W (nominal) and at every worm friction
coefficient asked for.
"""

from __future__ import annotations

import dataclasses
import math

import control
import numpy as np

from ..controller.design import ControllerDesign
from ..errors import ExportError
from ..results import Result

#: a verified margin this far below the requirement still passes: the synthesis optimizes to
#: the constraint itself, and its solver tolerance leaves ~1e-8 dB (1e-3 dB is far below any
#: physical meaning of a margin)
MARGIN_TOL_DB = 1e-3
#: transition shapes the firmware can run without libm
FIRMWARE_SHAPES = ("smoothstep", "linear")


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


def _crsea_params(design: ControllerDesign):
    from ..params import load_params

    from ..errors import RseaError

    try:
        return load_params(design.actuator)
    except (RseaError, OSError):   # an unknown set: the design's own numbers only
        return None


def discrete_closed_loop(design: ControllerDesign, amplification: float | None = None,
                         effective_inertia_kg_m2: float | None = None) -> control.StateSpace:
    """The linearized sampled closed loop tau_D -> tau_O of the exported torque loop.

    Plant ``1 / (I_eff s^2 + k / (N_W A))`` (ZOH at the sample time), controller the
    firmware's difference equations: the PID (integrator, derivative), the
    feed-forward r / (N_S N_W), the inertia term c_I I_E (1 - z^-1)^2 / T^2 theta_M,
    and the Q loop ``r = tau_D - z^-1 Q(z) (tau_O - r)``.
    """
    d = design
    ts = d.sample_time_s
    a = d.n_worm if amplification is None else float(amplification)
    ie = d.extended_inertia_kg_m2 if effective_inertia_kg_m2 is None else effective_inertia_kg_m2
    plant = control.sample_system(
        control.tf([1.0], [ie, 0.0, d.spring_k_Nm_per_rad / (d.n_worm * a)]), ts, method="zoh")
    plant = control.ss(plant, inputs="u", outputs="th", name="plant")
    g = d.n_spur * d.spring_k_Nm_per_rad / d.n_worm
    zi = lambda *c: list(c)  # noqa: E731 - coefficient lists in descending powers of z
    # PID: (i_b0 z + i_b1)/(z - 1) + d_b (z - 1)/(z - d_a) + K_P
    c_tf = (control.tf([d.pid_kp], [1.0], ts)
            + control.tf(zi(d.pid_i_b0, d.pid_i_b1), zi(1.0, -1.0), ts)
            + control.tf(zi(d.pid_d_b, -d.pid_d_b), zi(1.0, -d.pid_d_a), ts))
    pid = control.ss(c_tf, inputs="e", outputs="uc", name="pid")
    b0, b1, b2, a1, a2 = d.accel_sos
    comp = control.ss(control.tf(
        np.array([1.0, -2.0, 1.0]) * d.inertia_compensation * d.extended_inertia_kg_m2 / ts**2,
        [1.0, 0.0, 0.0], ts) * control.tf([b0, b1, b2], [1.0, a1, a2], ts),
        inputs="th", outputs="ua", name="inertia")
    q_tf = control.tf([1.0], [1.0, 0.0], ts)          # the one-sample delay of the Q loop
    for b0, b1, b2, a1, a2 in d.q_sos:
        q_tf = q_tf * control.tf([b0, b1, b2], [1.0, a1, a2], ts)
    qf = control.ss(q_tf, inputs="eq", outputs="qo", name="q")
    gain = control.ss([], [], [], [[g]], ts, inputs="th", outputs="tau_o", name="spring")
    s_r = control.summing_junction(["tau_d", "-qo"], "r", name="sum_r", dt=ts)
    s_e = control.summing_junction(["r", "-tau_o"], "e", name="sum_e", dt=ts)
    s_q = control.summing_junction(["tau_o", "-r"], "eq", name="sum_q", dt=ts)
    ff = control.ss([], [], [], [[1.0 / (d.n_spur * d.n_worm)]], ts, inputs="r", outputs="uf",
                    name="ff")
    s_u = control.summing_junction(["uf", "uc", "ua"], "u", name="sum_u", dt=ts)
    return control.interconnect([plant, gain, pid, comp, qf, s_r, s_e, s_q, ff, s_u],
                                inplist="tau_d", outlist="tau_o", dt=ts)


def check_design(design: ControllerDesign, mu_values=()) -> DesignCheck:
    """Refuse (ExportError) a design that must not reach firmware; see the module docstring.

    Parameters
    ----------
    design : ControllerDesign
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
    rsea_design.errors.ExportError: discrete closed loop unstable at nominal (A = N_W): ...
    """
    bad = {k: v for k, v in design.numbers().items() if not math.isfinite(v)}
    if bad:
        first = ", ".join(f"{k} = {v}" for k, v in list(bad.items())[:4])
        raise ExportError(f"design holds non-finite numbers: {first}"
                          f"{' ...' if len(bad) > 4 else ''}; expected finite values everywhere")
    if design.sample_time_s <= 0:
        raise ExportError(f"sample_time_s: found {design.sample_time_s}, expected > 0 [s]")
    if design.torque_limit_Nm <= 0:
        raise ExportError(f"torque_limit_Nm: found {design.torque_limit_Nm}, expected > 0 [N m]")
    max_mod, mus, contraction = 0.0, (), math.nan
    if design.controller == "torque_loop":
        if not design.q_sos:
            raise ExportError("torque loop: Q(z) has no sections")
        for name in ("n_spur", "n_worm", "spring_k_Nm_per_rad", "extended_inertia_kg_m2"):
            if getattr(design, name) <= 0:
                raise ExportError(f"{name}: found {getattr(design, name)}, expected > 0")
        if not math.isfinite(design.margin_db):
            raise ExportError(f"margin_db: found {design.margin_db}; the design carries no verified "
                              "robust-stability margin")
        if design.margin_db < design.margin_required_db - MARGIN_TOL_DB:
            raise ExportError(
                f"margin_db: the verified robust-stability margin {design.margin_db:.3f} dB is below "
                f"the required {design.margin_required_db:.3f} dB (min |W^-1/Q|); re-run the "
                "synthesis with a smaller Q bandwidth, or lower the requirement")
        cases: list[tuple[str, float | None, float | None]] = [("nominal (A = N_W)", None, None)]
        p = _crsea_params(design)
        for mu in mu_values:
            if p is None or not hasattr(p, "worm_angle_rad"):
                break
            from ..models.worm import worm_amplification

            a = float(worm_amplification(p.worm_angle_rad, mu, p.worm_radius_ratio))
            ieff = p.worm_wheel_inertia_kg_m2 / (p.n_worm * a) + p.motor_inertia_kg_m2
            cases.append((f"worm friction mu = {mu:g} (A = {a:.3f})", a, ieff))
            mus = (*mus, float(mu))
        for label, a, ieff in cases:
            sys = discrete_closed_loop(design, a, ieff)
            poles = np.linalg.eigvals(sys.A) if sys.nstates else np.zeros(0)
            m = float(np.max(np.abs(poles))) if poles.size else 0.0
            if not m < 1.0 - 1e-9:
                worst = poles[int(np.argmax(np.abs(poles)))]
                w_c = (design.pid_kd_s * design.n_spur * design.spring_k_Nm_per_rad
                       / (design.n_worm * design.extended_inertia_kg_m2))
                hint = (f"; the derivative term crosses over near K_D N_S k/(N_W I_E) = {w_c:.0f} "
                        f"rad/s, above the Nyquist frequency pi/T = {math.pi / design.sample_time_s:.0f}"
                        " rad/s: lower K_D (and K_P) or sample faster"
                        if w_c > math.pi / design.sample_time_s else "")
                raise ExportError(
                    f"discrete closed loop unstable at {label}: pole {worst.real:.6f}"
                    f"{worst.imag:+.6f}j, |z| = {m:.6f} (expected every |z| < 1) with the PID "
                    f"(K_P {design.pid_kp:g}, K_I {design.pid_ki_per_s:g}, K_D {design.pid_kd_s:g}), "
                    f"Q(z) and T = {design.sample_time_s:g} s{hint}")
            max_mod = max(max_mod, m)
    else:
        for name in ("phi_swing_rad_s", "phi_stance_rad_s", "smc_lambda_per_s",
                     "smc_model_inertia_kg_m2", "smc_inertia_hat_kg_m2", "spring_k_Nm_per_rad"):
            if not getattr(design, name) > 0:
                raise ExportError(f"{name}: found {getattr(design, name)}, expected > 0")
        if design.smc_k_rad_per_s2 < 0:
            raise ExportError(f"smc_k_rad_per_s2: found {design.smc_k_rad_per_s2}, expected >= 0")
        if design.phi_transition_s < 0:
            raise ExportError(f"phi_transition_s: found {design.phi_transition_s}, expected >= 0 [s]")
        if design.phi_shape not in FIRMWARE_SHAPES:
            raise ExportError(f"phi_shape: found {design.phi_shape!r}, expected one of "
                              f"{', '.join(FIRMWARE_SHAPES)} (the firmware step uses no libm)")
        for name in ("smc_speed_filter_a", "smc_accel_filter_a"):
            if not 0.0 <= getattr(design, name) < 1.0:
                raise ExportError(f"{name}: found {getattr(design, name)}, expected in [0, 1)")
        phi_min = min(design.phi_swing_rad_s, design.phi_stance_rad_s)
        contraction = design.smc_k_rad_per_s2 * design.sample_time_s / phi_min
        if not contraction < 2.0:
            raise ExportError(
                f"sliding layer too thin for the sample time: K T / Phi = {contraction:.3g} "
                f"(K {design.smc_k_rad_per_s2:g} rad/s^2, T {design.sample_time_s:g} s, Phi "
                f"{phi_min:g} rad/s), expected < 2 so that S[k+1] = (1 - K T/Phi) S[k] contracts")
    return DesignCheck(controller=design.controller, max_pole_modulus=max_mod, mu_checked=mus,
                       margin_db=design.margin_db, margin_required_db=design.margin_required_db,
                       smc_layer_contraction=contraction)

"""What the export recomputes instead of believing, and the physical ranges it accepts.

A ``results.json`` is untrusted input (it can be hand-edited or shared). The export
re-derives every verdict it prints from the design's own numbers:

- the robust-stability margin ``min_w -20 log10 |W(jw) Q(jw)|`` ([TMECH12] small gain, the
  synthesis's :func:`rsea_design.synthesis.qfilter.verify_q` on the weight) from the design's
  Q(s) and the W(s) the results record (:func:`verified_margin`); the stored ``margin_db`` and
  ``verification.margin_w_db`` are compared with it and a stored value above it is refused;
  Q(z) must be a discretization of Q(s) (:data:`Q_MISMATCH_DB`);
- the sampled closed loop's poles and the SMC layer's contraction (:mod:`.checks`);
- saturation: the firmware's clamp ``torque_limit_Nm`` may not exceed what the recorded
  actuator's motor can give (its parameter set's stall torque / motor torque limit);
- every number against the ranges of :data:`BOUNDS` (:func:`check_bounds`).

Ranges (one place, with the reason for each). They bound an actuator of the size these
papers build (a knee orthosis: motor torques of N m, springs of 1..1e3 N m/rad, 1 kHz
control); a value outside is a corrupted or hostile file, not a design:
"""

from __future__ import annotations

import dataclasses
import math

import numpy as np

from ..controller.design import SlidingModeDesign, TorqueLoopDesign
from ..errors import ExportError, RseaError
from ..synthesis.discretize import max_mismatch_db
from ..synthesis.qfilter import verify_q

#: field: (low, high, low inclusive, reason)
BOUNDS: dict[str, tuple[float, float, bool, str]] = {
    "sample_time_s": (1e-5, 0.1, True, "a digital controller of a joint actuator runs at "
                      "10 Hz to 100 kHz"),
    "n_spur": (1e-2, 1e3, True, "gear ratios of one stage stay within 1:100 .. 1000:1"),
    "n_worm": (1e-2, 1e3, True, "gear ratios of one stage stay within 1:100 .. 1000:1"),
    "spring_k_Nm_per_rad": (1e-3, 1e5, True, "a series elastic spring is softer than 1e5 N m/rad "
                            "(stiffer is a rigid joint) and stiffer than 1e-3 N m/rad"),
    "extended_inertia_kg_m2": (1e-9, 10.0, True, "motor-side or output-side inertias of such "
                               "actuators are 1e-7 .. 1 kg m^2"),
    "smc_model_inertia_kg_m2": (1e-9, 10.0, True, "as extended_inertia_kg_m2"),
    "smc_inertia_hat_kg_m2": (1e-9, 10.0, True, "as extended_inertia_kg_m2"),
    "friction_a1_Nm": (-100.0, 100.0, True, "friction torques are far below 100 N m"),
    "friction_a2_Nm": (-100.0, 100.0, True, "friction torques are far below 100 N m"),
    "friction_a3_Nm_s_per_rad": (-100.0, 100.0, True, "viscous friction far below 100 N m s/rad"),
    "torque_limit_Nm": (0.0, 1e3, False, "a motor torque command limit is positive and below "
                        "1000 N m (and below the recorded motor's own limit)"),
    "pid_kp": (-1e4, 1e4, True, "a torque-loop gain [1] beyond 1e4 amplifies encoder counts "
               "into the motor limit"),
    "pid_ki_per_s": (-1e6, 1e6, True, "integral gains beyond 1e6 1/s integrate faster than any "
                     "sample rate"),
    "pid_kd_s": (-1e3, 1e3, True, "derivative gains beyond 1e3 s"),
    "pid_i_b0": (-1e4, 1e4, True, "K_I T, bounded as K_P"),
    "pid_i_b1": (-1e4, 1e4, True, "K_I T, bounded as K_P"),
    "pid_d_a": (0.0, 1.0, True, "a first-order filter pole exp(-w T) lies in [0, 1)"),
    "pid_d_b": (-1e7, 1e7, True, "K_D (1 - alpha) / T with the bounds above"),
    "inertia_compensation": (0.0, 2.0, True, "c_I: 0 none, 1 the paper's cancellation; more than "
                             "twice the inertia is not a cancellation"),
    "plant_worm_mu": (0.0, 1.0, True, "a worm drive's friction coefficient (0.01 lubricated .. "
                      "0.8 dry steel)"),
    "phi_swing_rad_s": (0.0, 1e4, False, "a layer in units of S [rad/s] thicker than any motor "
                        "speed (~2000 rad/s) never switches"),
    "phi_stance_rad_s": (0.0, 1e4, False, "as phi_swing_rad_s"),
    "phi_transition_s": (0.0, 10.0, True, "a change between layers within one stride (~1 s); "
                         "10 s is generous"),
    "smc_lambda_per_s": (0.0, 1e4, False, "the surface's pole; lambda T < 2 is also required"),
    "smc_k_rad_per_s2": (0.0, 1e7, True, "switching gain; K T / Phi < 2 is also required"),
    "smc_speed_filter_a": (0.0, 1.0, True, "a first-order filter pole in [0, 1)"),
    "smc_accel_filter_a": (0.0, 1.0, True, "a first-order filter pole in [0, 1)"),
    "smc_sign_width_rad_s": (0.0, 1e3, True, "a tanh width for the Coulomb sign, 0 for sgn"),
    "stance_grf_fraction": (0.0, 1.0, True, "a fraction of body weight"),
    "body_weight_N": (0.0, 5000.0, True, "a person (with load) weighs less than 5000 N; 0: the "
                      "contact flag decides the phase"),
    "margin_required_db": (0.0, 80.0, True, "a robust-stability margin in [0, 80) dB, as "
                           "synthesize accepts"),
    # the margin targets of the sampled loop (synthesis.margins), as the study accepts them
    "target_delay_margin_samples": (0.0, 100.0, True, "a delay-margin target in samples"),
    "target_gain_margin_db": (0.0, 60.0, True, "a gain-margin target in dB"),
    "target_phase_margin_deg": (0.0, 90.0, True, "a phase-margin target in deg"),
    "target_peak_sensitivity_db": (0.0, 40.0, False, "a peak-sensitivity target in dB"),
}
#: open upper ends (a filter pole of 1 is an integrator; a margin requirement of 80 dB is none)
_OPEN_HIGH = {"pid_d_a", "smc_speed_filter_a", "smc_accel_filter_a", "margin_required_db"}
#: a stored margin this far above the recomputed one is a false claim (the recomputation uses the
#: synthesis's own grid; 0.01 dB leaves room for a different grid density)
MARGIN_MATCH_DB = 0.01
#: Q(z) may differ from Q(s) by at most this much up to a tenth of the Nyquist frequency
Q_MISMATCH_DB = 1.0

__doc__ += "\n" + "\n".join(
    f"- ``{k}``: {'[' if v[2] else '('}{v[0]:g}, {v[1]:g}{')' if k in _OPEN_HIGH else ']'}: {v[3]}"
    for k, v in BOUNDS.items()) + "\n"


def check_number(name: str, value: float, label: str | None = None) -> float:
    """``value`` if finite and inside ``BOUNDS[name]``, else ExportError naming the field
    (``label``, default ``name``)."""
    lo, hi, lo_incl, why = BOUNDS[name]
    v = float(value)
    label = label or name
    if not math.isfinite(v):
        raise ExportError(f"{label}: found {v}, expected a finite number")
    ok_lo = v >= lo if lo_incl else v > lo
    ok_hi = v < hi if name in _OPEN_HIGH else v <= hi
    if not (ok_lo and ok_hi):
        raise ExportError(f"{label}: found {v:g}, expected {'[' if lo_incl else '('}{lo:g}, {hi:g}"
                          f"{')' if name in _OPEN_HIGH else ']'} ({why})")
    return v


def check_bounds(design) -> None:
    """Every number of ``design`` the firmware uses within :data:`BOUNDS`; the sampled
    surface contraction ``lambda T < 2``; the clamp within the recorded motor's limit."""
    if isinstance(design, TorqueLoopDesign):
        check_number("margin_required_db", design.margin_required_db)
    own = {f.name for f in dataclasses.fields(design)}
    for f in BOUNDS:
        if f in own and f != "margin_required_db" and not f.startswith("target_"):
            check_number(f, getattr(design, f))
    if isinstance(design, SlidingModeDesign) and \
            not design.smc_lambda_per_s * design.sample_time_s < 2.0:
        raise ExportError(f"smc_lambda_per_s: lambda T = {design.smc_lambda_per_s * design.sample_time_s:g}"
                          f" (lambda {design.smc_lambda_per_s:g} 1/s, T {design.sample_time_s:g} s), "
                          "expected < 2 so that the sampled surface e[k+1] = (1 - lambda T) e[k] "
                          "contracts")
    limit, what = motor_limit(design.params)
    if limit is not None and design.torque_limit_Nm > limit * (1 + 1e-9) \
            and not same_in_float(design.torque_limit_Nm, limit):
        raise ExportError(f"torque_limit_Nm: found {design.torque_limit_Nm:g} N m, above the "
                          f"{what} {limit:g} N m of the parameter set '{design.actuator}': the clamp "
                          "would never saturate where the motor does")


def same_in_float(a: float, b: float) -> bool:
    """True when ``a`` and ``b`` are one float (a float export holds the limit it was given as
    the nearest float, which may lie just above it: 0.6 is 0.60000002f).

    >>> same_in_float(float(np.float32(0.6)), 0.6), same_in_float(0.6000001, 0.6)
    (True, False)
    """
    return bool(np.float32(a) == np.float32(b))


def motor_limit(params) -> tuple[float | None, str]:
    """The motor torque limit [N m] of a parameter set (None without a set)."""
    for attr, what in (("motor_stall_torque_Nm", "motor stall torque"),
                       ("motor_torque_limit_Nm", "motor torque limit")):
        v = getattr(params, attr, None)
        if isinstance(v, (int, float)) and math.isfinite(v) and v > 0:
            return float(v), what
    return None, ""


def verified_margin(q_num, q_den, q_num_z, q_den_z, ts: float, weight, stored_db: float,
                    stored_w_db: float | None, where: str) -> float:
    """The margin the export may state: recomputed ``min |W^-1/Q|`` on Q(s) and W(s), or the
    stored ``margin_db`` when that is lower (a stored value may be more conservative, e.g. on
    measured FRF points, never more optimistic); ExportError on any mismatch or missing input."""
    if weight is None:
        raise ExportError(f"{where}.margin_db: the results record no uncertainty weight W(s) "
                          "(weight_num/weight_den of the synthesis result, 'weight' of "
                          "`synthesize --json`), so the stored margin cannot be verified; export "
                          "a study's results.json, or the JSON of `synthesize --json`/`--out` of "
                          "this toolkit")
    if not q_num or not q_den:
        raise ExportError(f"{where}.Q: the results give no continuous Q(s) (num, den) to verify "
                          "the margin on")
    try:
        ver = verify_q(list(q_num), list(q_den), weight, basis="weight")
        mism = max_mismatch_db(list(q_num), list(q_den), list(q_num_z), list(q_den_z), ts,
                               0.1 * math.pi / ts)
    except (RseaError, ValueError, ZeroDivisionError, ArithmeticError) as err:
        raise ExportError(f"{where}: cannot verify the margin from Q(s) and W(s): "
                          f"{str(err).splitlines()[0][:200]}") from None
    mw = float(ver.margin_w_db)
    if not math.isfinite(mw):
        raise ExportError(f"{where}: the recomputed margin of Q(s) against W(s) is {mw}")
    if stored_w_db is not None and math.isfinite(stored_w_db) \
            and abs(stored_w_db - mw) > MARGIN_MATCH_DB:
        raise ExportError(f"{where}.verification.margin_w_db: the results state {stored_w_db:.2f} dB, "
                          f"but min |W^-1/Q| recomputed from Q(s) and W(s) is {mw:.2f} dB (at "
                          f"{ver.margin_w_at_rad_s:.3g} rad/s); a stored verification is compared, "
                          "not believed")
    if math.isfinite(stored_db) and stored_db > mw + MARGIN_MATCH_DB:
        raise ExportError(f"{where}.margin_db: the results state {stored_db:.2f} dB, but min "
                          f"|W^-1/Q| recomputed from Q(s) and W(s) is {mw:.2f} dB (at "
                          f"{ver.margin_w_at_rad_s:.3g} rad/s); a stored verification is compared, "
                          "not believed")
    if not (math.isfinite(mism) and mism <= Q_MISMATCH_DB):
        raise ExportError(f"{where}.discrete.Q_num/Q_den: Q(z) differs from Q(s) by {mism:.3g} dB "
                          f"below {0.1 * math.pi / ts:.0f} rad/s (expected <= {Q_MISMATCH_DB:g} dB): "
                          "the exported filter is not the one whose margin was verified")
    return min(mw, stored_db) if math.isfinite(stored_db) else mw

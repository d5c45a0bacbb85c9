"""The two papers' published numbers, as data with their source, for the report's comparisons.

Every value restates ``shared/reference/seed-papers.md`` (the summary of [JMD11]
and [TMECH12] this project works from). ``ours`` lists where the same quantity
lives in a study's results, as ``"<stage>:<field path>"`` candidates tried in
order (the first one present is shown); a value with no match in a study is
shown with an empty "ours" cell, never left out.

>>> v = by_key()["jmd11.a1"]
>>> v.value, v.unit
(1.509, 'N m')
"""

from __future__ import annotations

import dataclasses
import math

JMD11 = ("J. Bae, K. Kong, M. Tomizuka, \"Gait Phase-Based Control for a Rotary Series Elastic "
         "Actuator Assisting the Knee Joint\", ASME J. Medical Devices 5(3) 031010, 2011")
TMECH12 = ("K. Kong, J. Bae, M. Tomizuka, \"A Compact Rotary Series Elastic Actuator for Human "
           "Assistive Systems\", IEEE/ASME Trans. Mechatronics 17(2):288-297, 2012")


@dataclasses.dataclass(frozen=True)
class PaperValue:
    """One published number, where it is printed, and where ours is in the results."""

    key: str
    label: str
    value: float
    unit: str
    paper: str          # "JMD11" or "TMECH12"
    where: str          # table / figure / section of the paper
    ours: tuple[str, ...] = ()
    note: str = ""      # e.g. "at least", "about"
    #: how ours is compared (:data:`VERDICTS`): "estimate" (an independent computation of the
    #: same quantity, within ``tolerance``), "at_least" (the paper states a bound), "round_trip"
    #: (the bench or the design was built from the paper's value: ours checks it back),
    #: "other_protocol" (ours comes from another experiment: shown, not compared)
    compare: str = "estimate"
    #: relative tolerance of "reproduced" and of a round trip (0.05: within +-5 %)
    tolerance: float = 0.05
    #: round trip: what was built from the paper's value; other protocol: what differs
    protocol: str = ""


#: the bench's friction test is simulated with [JMD11] Table 1's friction
_FRICTION_RT = ("the bench's friction test is simulated with Table 1's values (data/logs/README.md): "
                "identifying them back checks the identifier, not the paper")
#: [JMD11] Table 2's errors against the bench's
_T2_PROTOCOL = ("the paper's errors are a person walking on a treadmill at about 1.5 km/h with the RSEA "
                "strapped to the knee; ours are the bench with the recorded knee replayed as a position "
                "source, the assumed k = 5 N m/rad and the optimizer's layers (the [JMD11] protocol rows "
                "measure the gap)")

#: [TMECH12]'s walking test against the bench's person (analysis.walking_test)
_WALK_PROTOCOL = ("the paper's subject walked on a treadmill with the hardware; ours is the bench's "
                  "person (Winter's segments, a strap, the recorded walk's inverse dynamics), the walk "
                  "slowed down (analysis.walking_test), a self-locking worm at the study's assumed "
                  "mu and the bench's PID, far faster than the paper's")

PAPER_VALUES: tuple[PaperValue, ...] = (
    # [JMD11] Table 1: resistive torque a1 + a2 sgn(w) + a3 w
    PaperValue("jmd11.a1", "friction bias a1", 1.509, "N m", "JMD11", "Table 1",
               ("identify.friction:a1_Nm", "identify.friction:a1", "smc:friction_a1_Nm"),
               compare="round_trip", protocol=_FRICTION_RT),
    PaperValue("jmd11.a2", "Coulomb friction a2", 0.9572, "N m", "JMD11", "Table 1",
               ("identify.friction:a2_Nm", "identify.friction:a2", "smc:friction_a2_Nm"),
               compare="round_trip", protocol=_FRICTION_RT),
    PaperValue("jmd11.a3", "viscous friction a3", 0.1414, "N m s/rad", "JMD11", "Table 1",
               ("identify.friction:a3_Nm_s_per_rad", "identify.friction:a3",
                "smc:friction_a3_Nm_s_per_rad"), compare="round_trip", protocol=_FRICTION_RT),
    # [JMD11] Table 2: RMS torque error [N m]
    PaperValue("jmd11.t2.fixed.swing", "RMS error, fixed layer, swing", 0.1283, "N m", "JMD11",
               "Table 2", ("smc:fixed.rms_error_Nm.swing",), compare="other_protocol", protocol=_T2_PROTOCOL),
    PaperValue("jmd11.t2.fixed.stance", "RMS error, fixed layer, stance", 0.0558, "N m", "JMD11",
               "Table 2", ("smc:fixed.rms_error_Nm.stance",), compare="other_protocol", protocol=_T2_PROTOCOL),
    PaperValue("jmd11.t2.varying.swing", "RMS error, phase-varying layer, swing", 0.0984, "N m",
               "JMD11", "Table 2", ("smc:rms_error_Nm.swing",), compare="other_protocol", protocol=_T2_PROTOCOL),
    PaperValue("jmd11.t2.varying.stance", "RMS error, phase-varying layer, stance", 0.0507, "N m",
               "JMD11", "Table 2", ("smc:rms_error_Nm.stance",), compare="other_protocol", protocol=_T2_PROTOCOL),
    PaperValue("jmd11.stance_threshold", "stance threshold (fraction of body weight)", 0.05, "1",
               "JMD11", "phase detection (Smart Shoes)", ("actuator:stance_grf_fraction",), tolerance=1e-9,
               compare="round_trip", protocol="the study's stance threshold is the paper's 5 %, an input"),
    # [TMECH12]
    PaperValue("tmech12.ie", "extended inertia I_E (ours: effective, I_ww/(N_W A) + I_M at the "
               "bench's worm friction)", 4.255e-4, "kg m^2", "TMECH12",
               "open-loop FRF fit, Fig. 8",
               ("identify.inertia:IE_kg_m2",), tolerance=0.10, compare="round_trip",
               protocol="the bench's cRSEA is built to give the paper's I_E (its worm-wheel inertia "
               "is chosen for it): identifying it back checks the identifier"),
    PaperValue("tmech12.kp", "PID K_P", 5.0, "1", "TMECH12", "PID from poles p1 = p2 = 10 rad/s",
               ("synthesis:pid.KP", "synthesis:pid.kp"), tolerance=0.01),
    PaperValue("tmech12.kd", "PID K_D", 0.251, "s", "TMECH12", "PID from poles p1 = p2 = 10 rad/s",
               ("synthesis:pid.KD", "synthesis:pid.kd"), tolerance=0.01),
    PaperValue("tmech12.ki", "PID K_I", 25.1, "1/s", "TMECH12", "PID from poles p1 = p2 = 10 rad/s",
               ("synthesis:pid.KI", "synthesis:pid.ki"), tolerance=0.01),
    PaperValue("tmech12.margin", "robust stability margin min |W^-1/Q|", 15.0, "dB", "TMECH12",
               "Fig. 10b (at least 15 dB)", ("synthesis:margin_db",), note="at least",
               compare="round_trip", tolerance=1e-3,
               protocol="the design's constraint is the paper's 15 dB; ours is its verified margin"),
    PaperValue("tmech12.paper_q_margin", "margin of the paper's Q on this study's W and FRFs", 15.0,
               "dB", "TMECH12", "Fig. 10b (at least 15 dB)", ("synthesis.paper_q:margin_db",),
               note="at least", compare="other_protocol", tolerance=1e-3,
               protocol="the paper's bound holds on the hardware's uncertainty; the bench's plant is "
               "the controller's own model with hardly any friction, so its FRFs leave little to "
               "reject and the margin says nothing about the hardware's (issue 25)"),
    PaperValue("tmech12.paper_q_bw", "-3 dB bandwidth of the paper's Q", 50.0, "rad/s", "TMECH12",
               "Q filter design (cutoff 50 rad/s)", ("synthesis.paper_q:q_bandwidth_rad_s",)),
    PaperValue("tmech12.q_cutoff", "-3 dB bandwidth of Q (paper: 2500/(s^2 + 70.5 s + 2500))", 50.0,
               "rad/s", "TMECH12", "Q filter design", ("synthesis:q_bandwidth_rad_s",),
               compare="other_protocol", protocol="ours is Q optimized for bandwidth at exactly the "
               "15 dB margin on the bench's W(s); the paper's is a hand-chosen second-order filter"),
    PaperValue("tmech12.bw_q", "torque-loop bandwidth with the optimized Q loop", 125.7, "rad/s", "TMECH12",
               "about 20 Hz (Fig. 15)", ("synthesis:closed_loop_bandwidth_rad_s",), note="about",
               tolerance=0.25, compare="other_protocol",
               protocol="the paper's about 20 Hz is the -3 dB point of the sensitivity |E/tau_D| while "
               "a subject walks (Fig. 15); ours is the -3 dB point of tau_d -> tau_o on the bench's "
               "FRFs with the optimized Q"),
    # [TMECH12] sec. V, Figs. 14-15: a subject walking with the cRSEA (analysis.walking_test)
    PaperValue("tmech12.walk_rms_q", "walking RMS error, PID + the paper's Q (% of RMS desired "
               "torque)", 5.5, "%", "TMECH12", "Fig. 14",
               ("analysis.walking_test:by_controller.PID + paper's Q.rms_error_pct",),
               compare="other_protocol", protocol=_WALK_PROTOCOL),
    PaperValue("tmech12.walk_rms_q_lp", "walking RMS error after an 8 rad/s low-pass, PID + the "
               "paper's Q", 3.5, "%", "TMECH12", "Fig. 14",
               ("analysis.walking_test:by_controller.PID + paper's Q.rms_error_lowpass_pct",),
               compare="other_protocol", protocol=_WALK_PROTOCOL),
    PaperValue("tmech12.walk_rms_ours", "walking RMS error, PID + our Q (same PID; the paper's "
               "row: its PID + Q)", 5.5, "%", "TMECH12", "Fig. 14",
               ("analysis.walking_test:by_controller.PID + our Q.rms_error_pct",),
               compare="other_protocol", protocol=_WALK_PROTOCOL),
    PaperValue("tmech12.walk_sens_1", "torque sensitivity |E/tau_D| at 1 rad/s while walking, "
               "PID + the paper's Q", -50.0, "dB", "TMECH12", "Fig. 15 (about -50 dB)",
               ("analysis.walking_test:by_controller.PID + paper's Q.sensitivity_at_1_rad_s_db",),
               note="about", compare="other_protocol", protocol=_WALK_PROTOCOL),
)


#: which actuator model each paper is about (rows of the other paper are left out of a study)
PAPER_MODEL = {"JMD11": "rsea", "TMECH12": "crsea"}


VERDICTS = ("reproduced", "round trip", "other protocol", "not reproduced")

#: what each verdict says was compared (the findings page prints these)
DEFINITIONS = {
    "reproduced": "an independent computation agrees with the paper's number within the stated "
                  "tolerance: the bench was not built from that number",
    "round trip": "the bench or the design was built from the paper's value and ours identifies "
                  "or checks it back within the tolerance: a check of the identifier or of the "
                  "design, not of the paper",
    "other protocol": "ours comes from another experiment than the paper's (the reason names "
                      "what differs): the numbers are shown side by side, not compared",
    "not reproduced": "the same comparison gives another number beyond the tolerance, or no "
                      "number; the reason says what was measured",
}


def _rel(pv: PaperValue, ours: float) -> float:
    return (ours - pv.value) / abs(pv.value) if pv.value else (0.0 if ours == 0 else math.inf)


def verdict(pv: PaperValue, ours: float | None) -> tuple[str, str]:
    """``(verdict, reason)`` of our number against the paper's, one of :data:`VERDICTS`, from the
    numbers and the row's stated comparison and tolerance (never typed per row).

    >>> pv = by_key()["tmech12.paper_q_bw"]
    >>> verdict(pv, 50.15)[0], verdict(pv, 30.0)[0], verdict(pv, None)[0]
    ('reproduced', 'not reproduced', 'not reproduced')
    >>> verdict(by_key()["jmd11.a1"], 1.509)[0], verdict(by_key()["jmd11.a1"], 1.2)[0]
    ('round trip', 'not reproduced')
    >>> verdict(by_key()["jmd11.t2.fixed.swing"], 0.0108)[0]
    'other protocol'
    """
    if ours is None or not math.isfinite(ours):
        return "not reproduced", "not computed in this study's results"
    rel = _rel(pv, ours)
    tol = f"{100 * pv.tolerance:.3g} %"
    if pv.compare == "other_protocol":
        return "other protocol", f"{pv.protocol}; ours {100 * rel:+.3g} % from the paper's number"
    if pv.compare == "round_trip":
        if abs(rel) <= pv.tolerance:
            return "round trip", f"{pv.protocol}; back within +-{tol} ({100 * rel:+.3g} %)"
        return "not reproduced", (f"round trip failed: {pv.protocol}; ours {100 * rel:+.3g} %, "
                                  f"beyond the +-{tol} tolerance")
    if pv.compare == "at_least":
        if rel >= -pv.tolerance:
            return "reproduced", f"meets the paper's bound (at least {pv.value:g} {pv.unit}, tolerance {tol})"
        return "not reproduced", f"below the paper's bound of {pv.value:g} {pv.unit} by {-100 * rel:.3g} %"
    if abs(rel) <= pv.tolerance:
        return "reproduced", f"within +-{tol} of the paper's value (an independent computation)"
    return "not reproduced", f"{100 * rel:+.3g} % from the paper's value, beyond the +-{tol} tolerance"


def by_key() -> dict[str, PaperValue]:
    """The paper values by key."""
    return {v.key: v for v in PAPER_VALUES}


def citation(paper: str) -> str:
    """Full citation of ``"JMD11"`` or ``"TMECH12"``."""
    return {"JMD11": JMD11, "TMECH12": TMECH12}[paper]

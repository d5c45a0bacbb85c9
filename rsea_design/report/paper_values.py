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
    #: how ours is compared: "estimate" (the same quantity, within ``tolerance``), "at_least"
    #: (the paper states a bound), "hardware" (the paper's number is a hardware experiment,
    #: ours a bench simulation: not comparable)
    compare: str = "estimate"
    #: relative tolerance of "reproduced" (0.05: within +-5 % of the paper's value)
    tolerance: float = 0.05
    #: which side is an improvement ("higher", "lower" or "" when neither is)
    better: str = ""


PAPER_VALUES: tuple[PaperValue, ...] = (
    # [JMD11] Table 1: resistive torque a1 + a2 sgn(w) + a3 w
    PaperValue("jmd11.a1", "friction bias a1", 1.509, "N m", "JMD11", "Table 1",
               ("identify.friction:a1_Nm", "identify.friction:a1", "smc:friction_a1_Nm")),
    PaperValue("jmd11.a2", "Coulomb friction a2", 0.9572, "N m", "JMD11", "Table 1",
               ("identify.friction:a2_Nm", "identify.friction:a2", "smc:friction_a2_Nm")),
    PaperValue("jmd11.a3", "viscous friction a3", 0.1414, "N m s/rad", "JMD11", "Table 1",
               ("identify.friction:a3_Nm_s_per_rad", "identify.friction:a3",
                "smc:friction_a3_Nm_s_per_rad")),
    # [JMD11] Table 2: RMS torque error [N m]
    PaperValue("jmd11.t2.fixed.swing", "RMS error, fixed layer, swing", 0.1283, "N m", "JMD11",
               "Table 2", ("smc:fixed.rms_error_Nm.swing",), compare="hardware"),
    PaperValue("jmd11.t2.fixed.stance", "RMS error, fixed layer, stance", 0.0558, "N m", "JMD11",
               "Table 2", ("smc:fixed.rms_error_Nm.stance",), compare="hardware"),
    PaperValue("jmd11.t2.varying.swing", "RMS error, phase-varying layer, swing", 0.0984, "N m",
               "JMD11", "Table 2", ("smc:rms_error_Nm.swing",), compare="hardware"),
    PaperValue("jmd11.t2.varying.stance", "RMS error, phase-varying layer, stance", 0.0507, "N m",
               "JMD11", "Table 2", ("smc:rms_error_Nm.stance",), compare="hardware"),
    PaperValue("jmd11.stance_threshold", "stance threshold (fraction of body weight)", 0.05, "1",
               "JMD11", "phase detection (Smart Shoes)", ("actuator:stance_grf_fraction",), tolerance=1e-9),
    # [TMECH12]
    PaperValue("tmech12.ie", "extended inertia I_E (ours: effective, I_ww/(N_W A) + I_M at the "
               "bench's worm friction)", 4.255e-4, "kg m^2", "TMECH12",
               "open-loop FRF fit, Fig. 8",
               ("identify.inertia:IE_kg_m2",), tolerance=0.10),
    PaperValue("tmech12.kp", "PID K_P", 5.0, "1", "TMECH12", "PID from poles p1 = p2 = 10 rad/s",
               ("synthesis:pid.KP", "synthesis:pid.kp"), tolerance=0.01),
    PaperValue("tmech12.kd", "PID K_D", 0.251, "s", "TMECH12", "PID from poles p1 = p2 = 10 rad/s",
               ("synthesis:pid.KD", "synthesis:pid.kd"), tolerance=0.01),
    PaperValue("tmech12.ki", "PID K_I", 25.1, "1/s", "TMECH12", "PID from poles p1 = p2 = 10 rad/s",
               ("synthesis:pid.KI", "synthesis:pid.ki"), tolerance=0.01),
    PaperValue("tmech12.margin", "robust stability margin min |W^-1/Q|", 15.0, "dB", "TMECH12",
               "Fig. 10b (at least 15 dB)", ("synthesis:margin_db",), note="at least",
               compare="at_least", tolerance=1e-3),
    PaperValue("tmech12.paper_q_margin", "margin of the paper's Q on this study's W and FRFs", 15.0,
               "dB", "TMECH12", "Fig. 10b (at least 15 dB)", ("synthesis.paper_q:margin_db",),
               note="at least", compare="at_least", tolerance=1e-3),
    PaperValue("tmech12.paper_q_bw", "-3 dB bandwidth of the paper's Q", 50.0, "rad/s", "TMECH12",
               "Q filter design (cutoff 50 rad/s)", ("synthesis.paper_q:q_bandwidth_rad_s",)),
    PaperValue("tmech12.q_cutoff", "-3 dB bandwidth of Q (paper: 2500/(s^2 + 70.5 s + 2500))", 50.0,
               "rad/s", "TMECH12", "Q filter design", ("synthesis:q_bandwidth_rad_s",), better="higher"),
    PaperValue("tmech12.bw_q", "torque-loop bandwidth with the Q loop", 125.7, "rad/s", "TMECH12",
               "about 20 Hz", ("synthesis:closed_loop_bandwidth_rad_s",), note="about",
               tolerance=0.25, better="higher"),
)


#: which actuator model each paper is about (rows of the other paper are left out of a study)
PAPER_MODEL = {"JMD11": "rsea", "TMECH12": "crsea"}


VERDICTS = ("reproduced", "better", "not reproduced", "not comparable")


def verdict(pv: PaperValue, ours: float | None) -> tuple[str, str]:
    """``(verdict, reason)`` of our number against the paper's, from the numbers and the
    row's stated comparison and tolerance (never typed per row).

    >>> pv = by_key()["tmech12.q_cutoff"]
    >>> verdict(pv, 51.0)[0], verdict(pv, 81.7)[0], verdict(pv, 30.0)[0]
    ('reproduced', 'better', 'not reproduced')
    >>> verdict(by_key()["jmd11.t2.fixed.swing"], 0.0108)
    ('not comparable', "hardware against bench: the paper's number is measured on the hardware (treadmill walking), ours is a bench simulation")
    """
    if ours is None or not math.isfinite(ours):
        return "not comparable", "not in this study's results"
    if pv.compare == "hardware":
        return "not comparable", ("hardware against bench: the paper's number is measured on the "
                                  "hardware (treadmill walking), ours is a bench simulation")
    rel = (ours - pv.value) / abs(pv.value) if pv.value else (0.0 if ours == 0 else math.inf)
    tol = f"{100 * pv.tolerance:.3g} %"
    if pv.compare == "at_least":
        if rel >= -pv.tolerance:
            return "reproduced", f"meets the paper's bound (at least {pv.value:g} {pv.unit}, tolerance {tol})"
        return "not reproduced", f"below the paper's bound of {pv.value:g} {pv.unit} by {-100 * rel:.3g} %"
    if abs(rel) <= pv.tolerance:
        return "reproduced", f"within +-{tol} of the paper's value"
    if (pv.better == "higher" and rel > 0) or (pv.better == "lower" and rel < 0):
        return "better", f"{100 * rel:+.3g} % ({pv.better} is better), beyond the +-{tol} tolerance"
    return "not reproduced", f"{100 * rel:+.3g} % from the paper's value, beyond the +-{tol} tolerance"


def by_key() -> dict[str, PaperValue]:
    """The paper values by key."""
    return {v.key: v for v in PAPER_VALUES}


def citation(paper: str) -> str:
    """Full citation of ``"JMD11"`` or ``"TMECH12"``."""
    return {"JMD11": JMD11, "TMECH12": TMECH12}[paper]

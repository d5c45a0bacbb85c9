"""One verdict on a study's design: "ready to flash", "flash with care" or "do not flash".

:func:`study_verdict` is the one place it is decided, from the design's own checks as the
stages recorded them (nothing is recomputed):

- **sampled loop**: the discrete check of the synthesized loop (stable at the plant's worm
  friction and over the range; its gain, phase, delay margins and peak sensitivity against the
  study's targets). Unstable, or a margin short of the study's targets: *do not flash*; targets
  the study lowered below the toolkit's defaults (:class:`rsea_design.analysis.margins.MarginTargets`)
  and a margin short of those defaults: *flash with care*.
- **robust margin**: min |W^-1/Q| (from W and pointwise from the measured FRFs) against the
  synthesis target: short of it, *do not flash*.
- **Monte Carlo**: every sample stable: pass; at least :data:`MONTE_CARLO_CARE_FRACTION`
  stable: *flash with care*; fewer: *do not flash*.
- **saturation**: a walk on which the SMC motor sits at its limit longer than the stage's
  warning fraction: the design walk *do not flash* (export refuses it), a held-out walk
  *flash with care*.
- **drive**: a drive (sample time, delay, current lag, ...) assumed rather than stated, or a
  drive the closed-loop FRFs disagree with: *flash with care* (every check above ran on it).
- **export**: refused: *do not flash*; its stability check's notes: *flash with care*.

The verdict is the worst outcome; its reasons are the texts of every check that did not pass,
worst first. Every
warning of every stage is ranked (:data:`RANKS`): those of a check that changed the verdict
first, then those about this design, then the stages' notes on what they decided, then those
about candidates the stage discarded (an order of Q not chosen), shown in the report's appendix.

>>> v = study_verdict({"stages": {}}, {})
>>> v.verdict, v.reasons
('do not flash', ('no controller: the study designs neither a PID + Q loop nor a sliding-mode controller',))
"""

from __future__ import annotations

import dataclasses
import math
import re
from typing import Any

from ..results import Result

#: the three verdicts, best first
VERDICTS = ("ready to flash", "flash with care", "do not flash")

#: outcome of a check -> the verdict it asks for
_OUTCOME = {"pass": VERDICTS[0], "care": VERDICTS[1], "stop": VERDICTS[2]}

#: the ranks of a warning, shown in this order (the last in the report's appendix)
RANKS = ("changes the verdict", "about this design", "note", "discarded candidate")

#: a Monte Carlo with at least this fraction of its samples stable (but not all) is a design to
#: flash with care; fewer: most plausible plants include unstable ones, do not flash
MONTE_CARLO_CARE_FRACTION = 0.9

#: a margin counts as met within this much of its target [dB] (the optimizer's tolerance)
MARGIN_TOL_DB = 1e-3


@dataclasses.dataclass(frozen=True)
class VerdictCheck(Result):
    """One check behind the verdict."""

    kind = "verdict_check"
    #: what is checked (``sampled loop``, ``robust margin``, ``Monte Carlo``, ...)
    name: str
    #: ``pass``, ``care`` (flash with care) or ``stop`` (do not flash)
    outcome: str
    #: what was found, against what
    text: str


@dataclasses.dataclass(frozen=True)
class RankedWarning(Result):
    """A warning of a stage with its rank (:data:`RANKS`)."""

    kind = "ranked_warning"
    stage: str
    text: str
    #: one of :data:`RANKS`
    rank: str


@dataclasses.dataclass(frozen=True)
class Verdict(Result):
    """The study's verdict, its reasons, the checks behind it and every warning ranked."""

    kind = "verdict"
    #: one of :data:`VERDICTS`
    verdict: str
    #: the texts of the checks that did not pass, worst first (empty when ready to flash)
    reasons: tuple[str, ...]
    checks: tuple[VerdictCheck, ...]
    #: every warning of every stage, ranked (:data:`RANKS` order)
    warnings: tuple[RankedWarning, ...]

    def line(self) -> str:
        """The verdict in one line (the last line of ``rsea-design run``).

        >>> Verdict("flash with care", ("a", "b"), (), ()).line()
        'verdict: flash with care: a; b'
        """
        return f"verdict: {self.verdict}" + (": " + "; ".join(self.reasons) if self.reasons else "")


def _f(v: Any) -> str:
    return f"{v:.3g}" if isinstance(v, (int, float)) and math.isfinite(v) else str(v)


def _num(v: Any) -> bool:
    return isinstance(v, (int, float)) and not isinstance(v, bool) and math.isfinite(v)


#: margin name -> (label, unit, True when larger is better)
_MARGINS = (("gain_margin_db", "gain margin", "dB", True), ("phase_margin_deg", "phase margin", "deg", True),
            ("delay_margin_samples", "delay margin", "samples", True),
            ("peak_sensitivity_db", "peak sensitivity", "dB", False))


def _short_of(margins, targets) -> list[str]:
    """The margins that miss ``targets``, as text (NaN: an unstable loop misses all)."""
    out = []
    for name, label, unit, larger in _MARGINS:
        m, t = getattr(margins, name, math.nan), getattr(targets, name, math.nan)
        if not _num(t):
            continue
        if not _num(m) or (m < t if larger else m > t):
            out.append(f"{label} {_f(m)} {unit} ({'>=' if larger else '<='} {_f(t)})")
    return out


def _sampled_loop(chk) -> list[VerdictCheck]:
    """Stability of the sampled loop, and its margins against the study's and the default targets."""
    if not (chk.nominal_stable and chk.all_stable):
        return [VerdictCheck("sampled loop", "stop",
                             f"the sampled loop is unstable: max |z| = {_f(chk.nominal_max_pole_abs)} at "
                             f"mu = {_f(chk.nominal_mu)}, stable over mu {_f(chk.stable_mu_min)} to "
                             f"{_f(chk.stable_mu_max)} only")]
    out = [VerdictCheck("sampled loop", "pass", f"stable, max |z| = {_f(chk.nominal_max_pole_abs)}")]
    m, t = getattr(chk, "worst_margins", None), getattr(chk, "margin_targets", None)
    if m is None or t is None:
        return out
    short, default = _short_of(m, t), _short_of(m, type(t)())     # type(t)(): the defaults
    if short:
        out.append(VerdictCheck("sampled-loop margins", "stop", "margins of the sampled loop short of the "
                                "study's targets: " + ", ".join(short)))
    elif default:
        out.append(VerdictCheck("sampled-loop margins", "care", "margins of the sampled loop met only "
                                "against the study's lowered targets; short of the defaults: "
                                + ", ".join(default)))
    else:
        out.append(VerdictCheck("sampled-loop margins", "pass", "every margin of the sampled loop at or "
                                "above the default targets"))
    return out


def _robust_margin(ctl) -> VerdictCheck:
    target = float(ctl.margin_target_db)
    ver = getattr(ctl, "verification", None)
    found = [("from W", ctl.margin_db), ("pointwise from the FRFs", getattr(ver, "margin_frf_db", math.nan))]
    low = [f"{_f(v)} dB {how}" for how, v in found if _num(v) and v < target - MARGIN_TOL_DB]
    if low:
        return VerdictCheck("robust margin", "stop",
                            f"robust-stability margin min |W^-1/Q| {', '.join(low)} below its {target:g} dB target")
    return VerdictCheck("robust margin", "pass", f"min |W^-1/Q| = {_f(ctl.margin_db)} dB (target {target:g} dB)")


def _monte_carlo(mc) -> VerdictCheck:
    n, ok = int(mc.n_samples), int(mc.n_stable)
    ranges = getattr(mc, "ranges", None) or {}
    over = ", ".join(f"{k} {_f(v[0])} to {_f(v[1])}" for k, v in ranges.items()
                     if isinstance(v, (list, tuple)) and len(v) == 2)
    text = f"Monte Carlo: {ok}/{n} samples stable" + (f" over {over}" if over else "")
    if ok == n:
        return VerdictCheck("Monte Carlo", "pass", text)
    frac = ok / n if n else 0.0
    return VerdictCheck("Monte Carlo", "care" if frac >= MONTE_CARLO_CARE_FRACTION else "stop",
                        text + f" ({n - ok} unstable: check that the actuator lies in the stable part "
                              "of that range)")


def _saturation(ev) -> VerdictCheck:
    bad = ev.saturated()
    lim = float(ev.saturation_warn_fraction)
    if not bad:
        worst = max((t.saturated_fraction for t in ev.trials), default=0.0)
        return VerdictCheck("saturation", "pass", f"motor at its limit at most {100 * worst:.2g} % of a walk "
                            f"(allowed {100 * lim:g} %)")
    design = any(t.role == "design" for t in bad)
    return VerdictCheck("saturation", "stop" if design else "care",
                        "motor at its limit " + ", ".join(f"{100 * t.saturated_fraction:.3g} % of the {t.role} "
                                                          f"walk" for t in bad)
                        + f" (above {100 * lim:g} %): the sliding-mode law assumes an unsaturated motor")


def _drive(records: dict, results: dict) -> VerdictCheck | None:
    notes = [str(w) for w in (records.get("actuator") or {}).get("warnings") or ()
             if str(w).startswith("DriveWarning")]
    off = tuple(getattr(results.get("plant"), "drive_warnings", ()) or ())
    if not notes and not off:
        return None
    assumed = re.findall(r"assumed, not stated: ([^(]*)\(", " ".join(notes))
    what = []
    if assumed:
        names = re.findall(r"(\w+) = ", " ".join(assumed))
        what.append("the drive is assumed, not stated (" + ", ".join(names) + "): every check ran "
                    "on it; state the actuator's in its parameter set's drive: section")
    what += [f"the closed-loop FRFs disagree with the drive: {w}" for w in off]
    return VerdictCheck("drive", "care", "; ".join(what))


def _export(doc: dict, results: dict) -> VerdictCheck:
    refused = doc.get("export_refused")
    if refused:
        return VerdictCheck("export", "stop", f"export refused the design: {refused}")
    exp = results.get("export")
    if exp is None:
        return VerdictCheck("export", "pass", "no firmware export in this study")
    notes = tuple(getattr(getattr(exp, "check", None), "notes", ()) or ())
    if notes:
        return VerdictCheck("export", "care", "export check: " + "; ".join(notes))
    return VerdictCheck("export", "pass", "header written, re-checked before writing")


def _checks(doc: dict, results: dict) -> list[VerdictCheck]:
    records = doc.get("stages") or {}
    out = []
    ctl = results.get("synthesis")
    if "discrete_check" in results:
        out += _sampled_loop(results["discrete_check"])
    if ctl is not None and _num(getattr(ctl, "margin_target_db", None)):
        out.append(_robust_margin(ctl))
    mc = results.get("analysis")
    if mc is not None and hasattr(mc, "n_samples"):
        out.append(_monte_carlo(mc))
    ev = results.get("smc.evaluation")
    if ev is not None and hasattr(ev, "saturated"):
        out.append(_saturation(ev))
    if ctl is None and "smc" not in results:
        out.append(VerdictCheck("controller", "stop", "no controller: the study designs neither a PID + Q "
                                                      "loop nor a sliding-mode controller"))
    drive = _drive(records, results)
    if drive is not None:
        out.append(drive)
    out.append(_export(doc, results))
    return out


#: check name -> (the stages, the warning categories) it covers: those warnings rank first when
#: the check sets the verdict (others of the same stage are ranked on their own)
_COVERS = {"sampled loop": (("discrete_check", "synthesis"), ("DesignWarning",)),
           "sampled-loop margins": (("discrete_check", "synthesis"), ("DesignWarning",)),
           "robust margin": (("synthesis",), ("DesignWarning",)),
           "Monte Carlo": (("analysis",), ("DesignWarning",)),
           "saturation": (("smc.evaluation",), ("DesignWarning",)),
           "drive": (("actuator", "plant"), ("DriveWarning",)), "export": (("export",), ("export",))}

_ORDER = re.compile(r"^(\w+): order (\d+):")


def _rank(stage: str, text: str, results: dict, setting: list[VerdictCheck]) -> str:
    cat = text.split(":", 1)[0]
    for c in setting:
        stages, cats = _COVERS.get(c.name, ((), ()))
        if stage in stages and cat in cats:
            return RANKS[0]
    m = _ORDER.match(text)
    chosen = getattr(results.get(stage), "order", None)
    if m and isinstance(chosen, int) and int(m.group(2)) != chosen:
        return RANKS[3]
    if cat == "PlantWarning":       # what the plant stage decided; the checks already use it
        return RANKS[2]
    return RANKS[1]


def study_verdict(doc: dict, results: dict[str, Result]) -> Verdict:
    """The verdict of a study from its results document and its rebuilt results.

    Parameters
    ----------
    doc : dict
        ``results.json`` as the runner writes it (``stages`` with their ``warnings``,
        ``export_refused`` when the export refused the design).
    results : dict
        Stage name -> result.

    Returns
    -------
    Verdict
    """
    checks = _checks(doc, results)
    severity = {"pass": 0, "care": 1, "stop": 2}
    setting = sorted((c for c in checks if c.outcome != "pass"), key=lambda c: -severity[c.outcome])
    verdict = _OUTCOME[setting[0].outcome] if setting else VERDICTS[0]
    reasons = tuple(c.text for c in setting)          # worst first
    raw = [(n, str(w)) for n, rec in (doc.get("stages") or {}).items() for w in (rec or {}).get("warnings") or ()]
    exp = results.get("export")
    raw += [("export", f"export: {n}") for n in getattr(getattr(exp, "check", None), "notes", ()) or ()]
    if doc.get("export_refused"):
        raw.append(("export", f"export: refused, no header written: {doc['export_refused']}"))
    ranked = [RankedWarning(s, t, _rank(s, t, results, setting)) for s, t in raw]
    ranked.sort(key=lambda w: RANKS.index(w.rank))       # stable: stage order within a rank
    return Verdict(verdict=verdict, reasons=reasons, checks=tuple(checks), warnings=tuple(ranked))


__all__ = ["MONTE_CARLO_CARE_FRACTION", "RANKS", "RankedWarning", "VERDICTS", "Verdict",
           "VerdictCheck", "study_verdict"]

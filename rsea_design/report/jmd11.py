"""[JMD11] Table 2 and Fig. 6 beside a study's SMC results, each row with its verdict.

Two protocols, never mixed: the optimizer's (both layers optimized under the study's
chattering limit, :func:`rsea_design.smc.design_smc`) and the paper's own (sec. 4.2: a fixed
layer, then the same width in stance and a thinner one in swing, on the walk slowed to
1.5 km/h; :mod:`rsea_design.smc.protocol`). Only the paper's protocol is compared with the
paper's change (:data:`TABLE2_TOLERANCE_POINTS`); the absolute errors are another experiment
(:data:`~rsea_design.report.paper_values.DEFINITIONS`), and the rows say by how much and why.
"""

from __future__ import annotations

import math
from typing import Any

from ..results import Result, _is_num
from .paper_values import by_key

#: [JMD11] Table 2's effect of the gait-phase layer is reproduced when ours is within this
#: many percentage points of the paper's change (swing -23.3 %, stance -9.1 %)
TABLE2_TOLERANCE_POINTS = 5.0


def _fmt(v: Any) -> str:
    return f"{v:.4g}" if _is_num(v) and math.isfinite(v) else ""


def _pct(x) -> str:
    return "" if x is None else f"{x:+.1f} %"


def _change(new, old):
    return 100 * (new / old - 1) if _is_num(new) and _is_num(old) and old else None


def paper_table2() -> dict[str, tuple[float, float]]:
    """[JMD11] Table 2 (swing, stance) [N m] by layer, from :mod:`.paper_values`."""
    v = by_key()
    return {lay: (v[f"jmd11.t2.{lay}.swing"].value, v[f"jmd11.t2.{lay}.stance"].value)
            for lay in ("fixed", "varying")}


def effect_verdict(paper: tuple[float, float], ours: tuple[Any, Any]) -> tuple[str, str]:
    """Verdict of the varying-against-fixed change per phase [%] (the paper's protocol), within
    :data:`TABLE2_TOLERANCE_POINTS` percentage points in each phase."""
    if not all(_is_num(o) and math.isfinite(o) for o in ours):
        return "not reproduced", "no change computed"
    tol = TABLE2_TOLERANCE_POINTS
    parts = [f"{ph}: ours {o:+.1f} % against the paper's {p:+.1f} % ({o - p:+.1f} points)"
             for ph, p, o in zip(("swing", "stance"), paper, ours)]
    ok = all(abs(o - p) <= tol for p, o in zip(paper, ours))
    return ("reproduced" if ok else "not reproduced"), "; ".join(parts) + f"; tolerance +-{tol:g} points"


def _row(key, layer, paper, ours, verdict, reason) -> dict:
    return {"key": key, "layer": layer, "paper_swing": paper[0], "paper_stance": paper[1],
            "ours_swing": ours[0], "ours_stance": ours[1], "verdict": verdict, "reason": reason}


def _pair(d) -> tuple:
    return (d["swing"], d["stance"])


def table2(results: dict[str, Result]) -> list[dict] | None:
    """[JMD11] Table 2 beside the study (RMS torque error per phase), when it ran SMC."""
    if "smc" not in results:
        return None
    smc = results["smc"]
    paper = paper_table2()
    pc = (_change(paper["varying"][0], paper["fixed"][0]), _change(paper["varying"][1], paper["fixed"][1]))
    pf = lambda p: (_fmt(p[0]), _fmt(p[1]))  # noqa: E731
    t2 = by_key()["jmd11.t2.fixed.swing"].protocol
    fix, var = _pair(smc.fixed.rms_error_Nm), _pair(smc.rms_error_Nm)
    oc = (_change(var[0], fix[0]), _change(var[1], fix[1]))
    rows = [_row("jmd11.t2.fixed", f"fixed, the optimizer's (Phi = {smc.fixed.phi:.3g} rad/s)",
                 pf(paper["fixed"]), pf(fix), "other protocol", t2),
            _row("jmd11.t2.varying", f"varying, the optimizer's (Phi_SW {smc.phi_swing:.3g}, Phi_ST "
                 f"{smc.phi_stance:.3g} rad/s)", pf(paper["varying"]), pf(var), "other protocol", t2),
            _row("jmd11.t2.change.optimizer", "varying against fixed, the optimizer's",
                 (_pct(pc[0]), _pct(pc[1])), (_pct(oc[0]), _pct(oc[1])), "other protocol",
                 "two optima under the study's chattering limit of "
                 f"{smc.chatter_limit_Nm:g} N m per phase, not the paper's thinning of the swing "
                 "layer (sec. 4.2): see the paper's protocol below")]
    ev = results.get("smc.evaluation")
    pr = getattr(ev, "protocol", None)
    if pr is not None:
        rows += _protocol_rows(pr, paper, pc, pf)
    sgn = _pair(smc.sgn.rms_error_Nm)
    sc = (_change(sgn[0], var[0]), _change(sgn[1], var[1]))
    rows.append(_row("jmd11.t2.sgn", "plain sgn (no layer), the design walk", ("", ""), pf(sgn),
                     "other protocol", "not in Table 2; on the walk plain sgn's error is "
                     f"{_pct(sc[0])} (swing) and {_pct(sc[1])} (stance) from the optimized layers': the "
                     "sampled loop's limit cycle; [JMD11] compares sgn on its sine test (Fig. 6 row)"))
    return rows


def _protocol_rows(pr, paper, pc, pf) -> list[dict]:
    """The paper's protocol rows: the recorded walk, 1.5 km/h, and the gap to Table 2."""
    rows = []
    lay = f"Phi_F = {pr.fixed.phi_stance:.3g} rad/s, swing x{pr.swing_ratio:g}"
    for tag, fx, vr, where in (("design", pr.fixed, pr.varying,
                                f"the recorded walk ({pr.walk_speed_km_h:.2g} km/h)"),
                               ("slowed", pr.slowed_fixed, pr.slowed_varying,
                                f"the walk slowed to {pr.speed_km_h:g} km/h (time x{pr.time_stretch:.3g})")):
        f, v = _pair(fx.rms_error_Nm), _pair(vr.rms_error_Nm)
        oc = (_change(v[0], f[0]), _change(v[1], f[1]))
        verdict, why = effect_verdict(pc, oc)
        ch = (_change(vr.chatter_Nm["swing"], fx.chatter_Nm["swing"]),
              _change(vr.input_chatter_Nm["swing"], fx.input_chatter_Nm["swing"]))
        rows.append(_row(f"jmd11.t2.paper_protocol.{tag}", f"varying against fixed, the paper's "
                         f"protocol ({lay}), {where}", (_pct(pc[0]), _pct(pc[1])),
                         (_pct(oc[0]), _pct(oc[1])), verdict,
                         f"{why}; swing chattering {_pct(ch[0])} on the output torque, {_pct(ch[1])} "
                         "on the motor command; the swing cut follows the chosen thinning"))
    f = _pair(pr.slowed_fixed.rms_error_Nm)
    rows.append(_row("jmd11.t2.paper_protocol.fixed", f"fixed, the paper's protocol ({lay}), "
                     f"{pr.speed_km_h:g} km/h", pf(paper["fixed"]), pf(f), "other protocol",
                     f"the paper's errors are {paper['fixed'][0] / f[0]:.3g} x (swing) and "
                     f"{paper['fixed'][1] / f[1]:.3g} x (stance) ours: the spring rows below "
                     "measure the assumed k's share; the rest is the knee replayed as a position "
                     "source (no person, strap or reaction on the bench), not measured here"))
    k0 = pr.gap_k_Nm_per_rad[0] if pr.gap_k_Nm_per_rad else float("nan")
    for k, tr in zip(pr.gap_k_Nm_per_rad[1:], pr.gap_trials[1:]):
        e = _pair(tr.rms_error_Nm)
        rows.append(_row(f"jmd11.t2.gap.k{k:g}", f"fixed, the paper's protocol, {pr.speed_km_h:g} km/h, "
                         f"spring k = {k:g} instead of the assumed {k0:g} N m/rad", pf(paper["fixed"]),
                         pf(e), "other protocol",
                         f"errors x{e[0] / f[0]:.2f} (swing), x{e[1] / f[1]:.2f} (stance) for a "
                         f"spring x{k / k0:g} stiffer (tau error = k x motor-angle error); the paper's "
                         f"are still {paper['fixed'][0] / e[0]:.3g} x and {paper['fixed'][1] / e[1]:.3g} x"))
    return rows


def fig6_rows(results: dict[str, Result]) -> list[dict]:
    """[JMD11] Fig. 6 (1 rad, 1 Hz sine: plain sgn tracks best but chatters) as findings rows
    (the :func:`rsea_design.report.html.paper_rows` format)."""
    pr = getattr(results.get("smc.evaluation"), "protocol", None)
    if pr is None:
        return []
    by = {s.law: s for s in pr.sine}
    sgn, lay, opt = by["sgn"], by["fixed layer"], by["optimized layers"]
    src = "[JMD11] Fig. 6 (bench test)"
    test = f"{pr.sine_amplitude_rad:g} rad, {pr.sine_frequency_hz:g} Hz sine"
    tracks = sgn.rms_error_Nm < lay.rms_error_Nm
    chat = sgn.chatter_Nm > lay.chatter_Nm and sgn.input_chatter_Nm > lay.input_chatter_Nm
    return [
        {"key": "jmd11.fig6.tracking", "label": f"Fig. 6 {test}: RMS error, plain sgn / the fixed layer "
         "/ the optimized layers", "paper": "sgn tracks best", "unit": "", "note": "",
         "ours": f"{sgn.rms_error_Nm:.4g} / {lay.rms_error_Nm:.4g} / {opt.rms_error_Nm:.4g} N m",
         "where": "smc.evaluation:protocol.sine", "diff": "", "source": src,
         "verdict": "reproduced" if tracks else "not reproduced",
         "reason": ("sgn's error is below the fixed layer's" if tracks else
                    "sgn's error is not below the fixed layer's") + " (the paper's comparison); the "
                    f"optimized thin layers track better than sgn ({_pct(_change(opt.rms_error_Nm, sgn.rms_error_Nm))})"},
        {"key": "jmd11.fig6.chattering", "label": f"Fig. 6 {test}: chattering on the output torque "
         "and on the motor command, plain sgn / the fixed layer / the optimized layers",
         "paper": "sgn chatters audibly, the layer removes it", "unit": "", "note": "",
         "ours": f"output {sgn.chatter_Nm:.3g} / {lay.chatter_Nm:.3g} / {opt.chatter_Nm:.3g}; motor "
                 f"command {sgn.input_chatter_Nm:.3g} / {lay.input_chatter_Nm:.3g} / {opt.input_chatter_Nm:.3g} N m",
         "where": "smc.evaluation:protocol.sine", "diff": "", "source": src,
         "verdict": "reproduced" if chat else "not reproduced",
         "reason": "sgn chatters more than the layer on both signals" if chat else
                   "sgn does not chatter more than the layer on both signals"},
    ]


__all__ = ["TABLE2_TOLERANCE_POINTS", "effect_verdict", "fig6_rows", "paper_table2", "table2"]

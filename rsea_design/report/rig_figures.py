"""The cRSEA bench's [TMECH12] figures as findings rows, with their verdicts.

``benchmarks/search_crsea_rig.py --rig NAME --json FILE`` measures the numbers (``figures``:
sampled-loop stability, saturation onset, the paper's Q margin on the FRFs, bandwidths, the
walk, I_E; ``q_gain``: the Q optimization at 15 dB on the same FRFs); :func:`rig_rows` turns
them into rows whose verdicts (:data:`~rsea_design.report.paper_values.VERDICTS`) are computed
here from the numbers, never read from the file. The rig's unprinted values (rate, filters,
current loop, encoders) were searched against the figures the search scores, so those are
round trips; the rest are other protocols, each saying what differs.
"""

from __future__ import annotations

import math
from typing import Any

from .paper_values import by_key

#: why the scored figures are round trips
_SEARCHED = ("the rig's unprinted values were searched to give this figure "
             "(benchmarks/search_crsea_rig.py): a check of the search, not of the paper")
_BW = ("the paper's figure is the -3 dB point of the sensitivity |E/tau_D| while a subject walks "
       "(Fig. 15); the bench's is the -3 dB point of tau_d -> tau_o on its FRFs, where the paper's "
       "own model at A = N_W gives G_RO = 1 (inertia cancellation and 1/(N_S N_W) feedforward), so "
       "saturation sets it")


def _num(figs: dict, key: str) -> float:
    v = figs.get(key)
    if isinstance(v, bool) or not isinstance(v, (int, float)):
        raise ValueError(f"rig figures: '{key}': found {v!r}, expected a number")
    return float(v)


def _hz(w: float, w_max: float) -> str:
    return f"{w / (2 * math.pi):.1f} Hz" if math.isfinite(w) else f"> {w_max / (2 * math.pi):.0f} Hz"


def rig_rows(doc: dict[str, Any]) -> dict[str, Any]:
    """``{"rig", "head", "rows"}`` of a ``search_crsea_rig.py --json`` document."""
    f = doc.get("figures")
    if not isinstance(f, dict):
        raise ValueError("rig figures: no 'figures' mapping")
    rows = []

    def row(key, label, paper, ours, verdict, reason):
        rows.append({"key": f"tmech12.rig.{key}", "label": label, "paper": paper, "ours": ours,
                     "verdict": verdict, "reason": reason})

    mp, gm = _num(f, "max_pole"), _num(f, "gm")
    ok = mp < 1.0 and gm >= 2.0
    row("pid_stable", "paper's PID stable on the nominal sampled plant (mu = 0)", "stable",
        f"max |z| = {mp:.4f}, gain margin x{gm:.2f}", "round trip" if ok else "not reproduced",
        _SEARCHED if ok else "a gain margin below x2 or a pole outside the unit circle")
    if "margin" in f:
        on = _num(f, "sat_onset")
        ok = 140 <= on <= 230
        row("sat_onset", "saturation onset at 1 N m", "near 180 rad/s", f"{on:.0f} rad/s",
            "round trip" if ok else "not reproduced",
            _SEARCHED if ok else "outside 140-230 rad/s: the stall torque must accelerate J")
        row("paper_q_margin_frf", "paper's Q pointwise margin on the bench's FRFs (no W)",
            "at least 15 dB", f"{_num(f, 'margin'):.2f} dB at {_num(f, 'margin_at'):.0f} rad/s",
            "other protocol", f"the bench's plant is the controller's own model: max_i |G_i - 1| = "
            f"{_num(f, 'env_at'):.3g} where |Q| = {_num(f, 'q_at'):.3g}; the paper's margin is on "
            "the hardware's uncertainty (the person, the worm), which the bench has not")
        w_max = _num(f, "w_max")
        row("bw_pid", "torque-loop bandwidth, PID alone, on the bench's FRFs", "about 2 Hz", _hz(_num(f, "bw_pid"), w_max),
            "other protocol", _BW)
        row("bw_q", "torque-loop bandwidth with the paper's Q, on the bench's FRFs", "about 20 Hz", _hz(_num(f, "bw_q"), w_max),
            "other protocol", _BW)
        walk = ("the bench walk runs PID alone on a smooth Fig. 8-like profile with the command "
                f"saturated {100 * _num(f, 'walk_sat'):.0f} % of the time; the paper's was PID + Q "
                "on the fictitious-gain desired torque with a subject walking")
        row("walk_pct", "walking RMS error / RMS desired", "5.5 %",
            f"{_num(f, 'walk_pct'):.2f} % ({_num(f, 'walk_rms_Nm'):.4f} N m)", "other protocol", walk)
        row("walk_filt_pct", "walking RMS error / RMS desired after an 8 rad/s low-pass", "3.5 %",
            f"{_num(f, 'walk_filt_pct'):.2f} %", "other protocol", walk)
    ie, se, ie_paper = _num(f, "ie"), _num(f, "ie_se"), by_key()["tmech12.ie"].value
    ok = abs(ie - ie_paper) <= 2 * se
    row("ie", "open-loop test identifies I_E", f"{ie_paper:.4e} kg m^2",
        f"{ie:.4e} +- {se:.1e} (SE), {100 * (ie / ie_paper - 1):+.2f} %",
        "round trip" if ok else "not reproduced",
        "the bench's cRSEA is built to give the paper's I_E: identifying it back checks the "
        "identifier" if ok else "more than two standard errors from the rig's built-in I_E")
    rows += _q_rows(doc.get("q_gain"))
    return {"rig": str(doc.get("rig", "")), "head": str(doc.get("head", "")), "rows": rows}


def _q_rows(g: Any) -> list[dict]:
    """The Q optimization at 15 dB on the rig's FRFs, against the paper's Q shape scaled to it."""
    if not isinstance(g, dict):
        return []
    order = int(_num(g, "w_order"))
    base = _num(g, "paper_scaled_bw")
    on = f"on the bench's FRFs, W(s) of order {order}"
    # the paper's Q margin on W is the study's row (its own W fit): not repeated here
    rows = [{"key": "tmech12.rig.q_paper_scaled", "label": f"paper's Q shape scaled to 15 dB, "
             f"Q(s/a), a = {_num(g, 'paper_scale'):.3f}, {on}", "paper": "50 rad/s (unscaled)",
             "ours": f"{base:.1f} rad/s at {_num(g, 'paper_scaled_margin_db'):.2f} dB",
             "verdict": "other protocol", "reason": "the reference for the optimized Q at the same margin"}]
    for k, o in sorted((g.get("ours") or {}).items()):
        bw = _num(o, "bw")
        rows.append({"key": f"tmech12.rig.q{k}_bw", "label": f"optimized Q of order {k} (paper's PID), {on}",
                     "paper": "50 rad/s (hand-chosen)",
                     "ours": f"{bw:.1f} rad/s at {_num(o, 'margin_db'):.2f} dB",
                     "verdict": "other protocol",
                     "reason": f"{100 * (bw / base - 1):+.0f} % bandwidth over the paper's Q shape at "
                               "the same 15 dB margin on the same W (the study's row is on its own W fit)"})
    return rows

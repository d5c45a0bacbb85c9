"""Figures of a sweep: bandwidth and worst-case error against the swept margin (torque
loop); the gait-phase layers' error changes against the best fixed layer (SMC).

Drawn from the sweep stage's result alone (a :class:`rsea_design.study.sweep.SweepResult`:
the metrics of each point); a figure whose metrics no point has returns None (not drawn). The
figure functions take it unannotated (the results of this module's stage, ``sweep``): the
report draws what the study wrote and does not import the study package that wires it.
"""

from __future__ import annotations

import itertools
import math

import numpy as np

from .mplfig import finish, subplots


def _x_key(res) -> str:
    for k in res.parameters:
        if k.endswith("margin_db"):
            return k
    return res.parameters[0]


def _series(res, xkey: str):
    """{label of the other parameters' values: [(x, metrics, ok), ...]} in grid order."""
    others = [k for k in res.parameters if k != xkey]
    groups: dict[str, list] = {}
    for p in res.points:
        label = ", ".join(f"{k.split('.')[-1]} = {p.values[k]}" for k in others) or "all"
        groups.setdefault(label, []).append((p.values[xkey], p.metrics, p.ok))
    return groups


def _finite(v) -> bool:
    return isinstance(v, (int, float)) and math.isfinite(v)


def fig_bandwidth_and_error(res, ax=None):
    """Sweep: Q bandwidth and worst-case Monte Carlo RMS error against the margin."""
    if not any("q_bandwidth_rad_s" in p.metrics for p in res.points):
        return None
    xkey = _x_key(res)
    groups = _series(res, xkey)
    has_err = any("worst_walking_rms_error_Nm" in p.metrics for p in res.points)
    own = ax is None
    fig, axes = subplots(ax, 2 if has_err else 1, 1, column="half", height=6.5 if has_err else 3.8,
                         sharex=True, squeeze=False)
    axes = np.asarray(axes, dtype=object).reshape(-1, 1)
    markers = itertools.cycle("osd^v<>p")
    for label, pts in groups.items():
        m = next(markers)
        xs = [x for x, met, ok in pts if ok and _finite(met.get("q_bandwidth_rad_s"))]
        ys = [met["q_bandwidth_rad_s"] for x, met, ok in pts if ok and _finite(met.get("q_bandwidth_rad_s"))]
        line, = axes[0, 0].plot(xs, ys, marker=m, label=label)
        bad = [x for x, met, ok in pts if not ok]
        if bad:
            axes[0, 0].plot(bad, [axes[0, 0].get_ylim()[0]] * len(bad), "x", color=line.get_color(),
                            label=f"{label}: infeasible")
        if has_err:
            xe = [x for x, met, ok in pts if ok and _finite(met.get("worst_walking_rms_error_Nm"))]
            ye = [met["worst_walking_rms_error_Nm"] for x, met, ok in pts
                  if ok and _finite(met.get("worst_walking_rms_error_Nm"))]
            axes[1, 0].plot(xe, ye, marker=m, color=line.get_color(), label=label)
    axes[0, 0].set_ylabel("-3 dB bandwidth of Q [rad/s]")
    axes[0, 0].set_yscale("log")
    axes[0, 0].grid(True, which="both", alpha=0.3)
    axes[0, 0].legend()
    if has_err:
        axes[1, 0].set_ylabel("worst-case RMS torque error, walking [N m]")
        axes[1, 0].grid(True, alpha=0.3)
    axes[-1, 0].set_xlabel(xkey + (" [dB]" if xkey.endswith("_db") else ""))
    axes[0, 0].set_title(f"sweep over {', '.join(k.split('.')[-1] for k in res.parameters)} "
                         f"({len(res.points)} points, executor {res.executor})")
    return finish(fig, own)


def fig_achieved_margin(res, ax=None):
    """Sweep: verified margin against the required one (points on the diagonal meet it exactly)."""
    if not any("margin_db" in p.metrics for p in res.points):
        return None
    xkey = _x_key(res)
    own = ax is None
    fig, ax = subplots(ax, column="half", height=3.8)
    markers = itertools.cycle("osd^v<>p")
    xs_all = []
    for label, pts in _series(res, xkey).items():
        xs = [x for x, met, ok in pts if ok and _finite(met.get("margin_db"))]
        ys = [met["margin_db"] for x, met, ok in pts if ok and _finite(met.get("margin_db"))]
        xs_all += xs
        ax.plot(xs, ys, marker=next(markers), linestyle="none", label=label)
    if xkey.endswith("margin_db") and xs_all:
        lo, hi = min(xs_all), max(xs_all)
        ax.plot([lo, hi], [lo, hi], "k--", lw=0.8, label="required")
    ax.set_xlabel(xkey)
    ax.set_ylabel("verified margin min |W^-1/Q| [dB]")
    ax.grid(True, alpha=0.3)
    ax.legend()
    return finish(fig, own)


def fig_smc_layer_gains(res, ax=None):
    """Sweep: swing and stance RMS-error change of the gait-phase layer against the best fixed
    layer, per point ([JMD11] Table 2: -23 % / -9 %; shaded: swing <= -20 %, stance +-10 %)."""
    pts = [p for p in res.points if p.ok and _finite(p.metrics.get("swing_error_change"))]
    if not pts:
        return None
    own = ax is None
    fig, ax = subplots(ax, column="full", height=5.3)
    lo = min([-0.5] + [p.metrics["swing_error_change"] for p in pts]) * 100 - 5
    ax.axvspan(lo, -20, ymin=0, ymax=1, color="0.9")
    ax.axhspan(-10, 10, color="tab:green", alpha=0.08)
    ax.plot([-23.3], [-9.1], "k*", ms=12, label="[JMD11] Table 2")
    for i, p in enumerate(pts):
        m = p.metrics
        x, y = 100 * m["swing_error_change"], 100 * m["stance_error_change"]
        feasible = bool(m.get("within_chatter_limit", 1.0))
        ordered = m.get("phi_swing_rad_s", 0) < m.get("phi_stance_rad_s", 0)
        ax.plot(x, y, "o" if ordered else "s", ms=7,
                mfc=("tab:blue" if ordered else "tab:orange") if feasible else "none",
                mec="tab:blue" if ordered else "tab:orange")
        ax.annotate(str(i + 1), (x, y), textcoords="offset points", xytext=(4, 3))
    ax.plot([], [], "o", color="tab:blue", label="Phi_SW < Phi_ST")
    ax.plot([], [], "s", color="tab:orange", label="Phi_SW >= Phi_ST")
    ax.plot([], [], "o", mfc="none", mec="0.4", label="above the chattering limit")
    ax.set_xlabel("swing RMS error, varying against fixed layer [%]")
    ax.set_ylabel("stance RMS error, varying against fixed layer [%]")
    n_ok = sum(1 for p in pts if p.metrics.get("jmd11_in_kind") == 1.0)
    ax.set_title(f"{len(pts)} points (numbers: grid order), {n_ok} meet every [JMD11] criterion",
                 fontsize=10)
    ax.grid(True, alpha=0.3)
    ax.legend(loc="best")
    return finish(fig, own)

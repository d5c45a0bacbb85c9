"""Figures of a sweep: bandwidth and worst-case error against the swept margin.

Drawn from :class:`rsea_design.study.sweep.SweepResult` alone (the metrics of each point).
"""

from __future__ import annotations

import itertools
import math

from ..study.sweep import SweepResult


def _x_key(res: SweepResult) -> str:
    for k in res.parameters:
        if k.endswith("margin_db"):
            return k
    return res.parameters[0]


def _series(res: SweepResult, xkey: str):
    """{label of the other parameters' values: [(x, metrics, ok), ...]} in grid order."""
    others = [k for k in res.parameters if k != xkey]
    groups: dict[str, list] = {}
    for p in res.points:
        label = ", ".join(f"{k.split('.')[-1]} = {p.values[k]}" for k in others) or "all"
        groups.setdefault(label, []).append((p.values[xkey], p.metrics, p.ok))
    return groups


def _finite(v) -> bool:
    return isinstance(v, (int, float)) and math.isfinite(v)


def fig_bandwidth_and_error(res: SweepResult):
    """Sweep: Q bandwidth and worst-case Monte Carlo RMS error against the margin."""
    import matplotlib.pyplot as plt

    xkey = _x_key(res)
    groups = _series(res, xkey)
    has_err = any("worst_walking_rms_error_Nm" in p.metrics for p in res.points)
    fig, axes = plt.subplots(2 if has_err else 1, 1, figsize=(7, 6.5 if has_err else 3.8),
                             sharex=True, squeeze=False)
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
    axes[0, 0].legend(fontsize=8)
    if has_err:
        axes[1, 0].set_ylabel("worst-case RMS torque error, walking [N m]")
        axes[1, 0].grid(True, alpha=0.3)
    axes[-1, 0].set_xlabel(xkey + (" [dB]" if xkey.endswith("_db") else ""))
    axes[0, 0].set_title(f"sweep over {', '.join(k.split('.')[-1] for k in res.parameters)} "
                         f"({len(res.points)} points, executor {res.executor})")
    fig.tight_layout()
    return fig


def fig_achieved_margin(res: SweepResult):
    """Sweep: verified margin against the required one (points on the diagonal meet it exactly)."""
    import matplotlib.pyplot as plt

    xkey = _x_key(res)
    fig, ax = plt.subplots(figsize=(6, 4))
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
    ax.legend(fontsize=8)
    fig.tight_layout()
    return fig

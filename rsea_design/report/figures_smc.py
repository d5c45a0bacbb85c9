"""Figures of the sliding-mode stage, drawn from an :class:`~rsea_design.smc.SmcDesign`.

Each ``fig_*`` takes the result (never recomputes a design) and returns a matplotlib Figure
made without pyplot (importing this module switches no backend, so inline figures in a
notebook keep working); ``ax`` draws into the caller's axes instead. Walking traces like
[JMD11] Fig. 9, the Pareto fronts of RMS error against chattering, the layer schedule and
the per-phase curves are in the report; :func:`fig_table2` (the HTML report's table as a
figure, for notebooks) is not.
"""

from __future__ import annotations

import numpy as np
from matplotlib.ticker import FixedLocator, FormatStrFormatter, NullFormatter

from ..smc.design import SmcDesign
from .html import fmt, is_fixed_optimum
from .mplfig import finish, subplots

#: [JMD11] Table 2, RMS torque error [N m]
JMD11_TABLE2 = {"fixed": {"swing": 0.1283, "stance": 0.0558},
                "varying": {"swing": 0.0984, "stance": 0.0507}}


def _shade_stance(ax, t, stance):
    st = np.asarray(stance) > 0.5
    edges = np.flatnonzero(np.diff(np.r_[0, st.astype(int), 0]))
    for a, b in zip(edges[::2], edges[1::2]):
        ax.axvspan(t[a], t[min(b, len(t) - 1)], color="0.92", lw=0)


def fig_walking_traces(design: SmcDesign, ax=None):
    """Knee and motor angle, desired and output torque, error, phase and layer ([JMD11] Fig. 9)."""
    tr = {k: np.asarray(v) for k, v in design.trace.items()}
    t = tr["t_s"]
    own = ax is None
    fig, axs = subplots(ax, 5, 1, column="full", height=8.9, sharex=True)
    for ax in axs:
        _shade_stance(ax, t, tr["stance"])
    axs[0].plot(t, np.rad2deg(tr["theta_h_rad"]), "k")
    axs[0].set_ylabel("knee [deg]")
    axs[1].plot(t, np.rad2deg(tr["theta_m_rad"]), "C0")
    axs[1].set_ylabel("motor [deg]")
    axs[2].plot(t, tr["tau_d_Nm"], "k--", label="desired")
    axs[2].plot(t, tr["tau_o_Nm"], "C1", label="output")
    axs[2].set_ylabel("torque [N m]")
    axs[2].legend(loc="upper right")
    axs[3].plot(t, tr["tau_o_Nm"] - tr["tau_d_Nm"], "C3")
    axs[3].set_ylabel("error [N m]")
    axs[4].plot(t, tr["phi_rad_s"], "C2", label="layer Phi")
    axs[4].set_ylabel("Phi [rad/s]")
    ax2 = axs[4].twinx()
    ax2.step(t, tr["stance"], "k", where="post", lw=0.8)
    ax2.set_ylabel("stance")
    ax2.set_ylim(-0.1, 1.1)
    axs[-1].set_xlabel("time [s] (stance shaded)")
    fig.suptitle(f"Walking with the phase-varying layer (Phi_SW {design.phi_swing:.2f}, "
                 f"Phi_ST {design.phi_stance:.2f} rad/s)")
    return finish(fig, own)


def fig_pareto(design: SmcDesign, ax=None):
    """Pareto fronts of total RMS error against chattering, fixed and phase-varying layers."""
    own = ax is None
    fig, ax = subplots(ax, column="half", height=4.3)
    for kind, style in (("fixed", "o-"), ("varying", "s-")):
        pts = sorted((p.chatter_Nm, p.rms_error_Nm) for p in design.pareto if p.layer == kind)
        if pts:
            c, e = zip(*pts)
            ax.plot(c, e, style, ms=4, label=f"{kind} layers")
    ax.axvline(design.chatter_limit_Nm, color="0.5", ls=":", label="chatter limit (per phase)")
    ax.set_xlabel("chattering: RMS of output torque above cutoff [N m]")
    ax.set_ylabel("RMS torque error [N m]")
    ax.set_title("Error against chattering (whole walk)")
    ax.legend()
    return finish(fig, own)


def fig_layer_schedule(design: SmcDesign, ax=None):
    """The layer Phi(t) over a few strides with the phases and the best fixed layer; when the
    optimum is a fixed layer (Phi_SW = Phi_ST) the figure says so."""
    tr = {k: np.asarray(v) for k, v in design.trace.items()}
    own = ax is None
    fig, ax = subplots(ax, column="full", height=3.2)
    _shade_stance(ax, tr["t_s"], tr["stance"])
    ax.plot(tr["t_s"], tr["phi_rad_s"], "C2", label="phase-varying Phi(t)")
    ax.axhline(design.fixed.phi, color="C0", ls="--", label="best fixed Phi")
    ax.set_xlabel("time [s] (stance shaded)")
    ax.set_ylabel("Phi [rad/s]")
    if is_fixed_optimum(design):
        ax.set_title("Layer schedule: the optimum is a fixed layer", fontsize=10)
        ax.text(0.5, 0.5, f"optimum: Phi_SW = Phi_ST = {design.phi_swing:.4g} rad/s\n"
                          "a fixed layer; the gait phase brings no gain on this walk",
                transform=ax.transAxes, ha="center", va="center", fontsize=10,
                bbox=dict(boxstyle="round", fc="white", ec="0.5"))
    else:
        ax.set_title(f"Layer schedule: Phi_SW {design.phi_swing:.3g}, Phi_ST {design.phi_stance:.3g} "
                     f"rad/s (transition {design.transition_s * 1e3:.0f} ms)", fontsize=10)
    ax.legend(loc="upper right")
    return finish(fig, own)


def fig_phase_curves(design: SmcDesign, ax=None):
    """RMS error and chattering of each phase against a fixed layer Phi: which phase's
    chattering limit binds first, and how fast each phase's error grows with Phi."""
    sc = design.fixed_scan
    if not sc or len(sc["phi_rad_s"]) < 2:
        return None
    phi = np.asarray(sc["phi_rad_s"])
    own = ax is None
    fig, (a0, a1) = subplots(ax, 2, 1, column="half", height=4.9, sharex=True)
    for ph, color in (("swing", "C1"), ("stance", "C0")):
        a0.plot(phi, sc[f"rms_error_{ph}_Nm"], "o-", color=color, ms=4, label=ph)
        a1.plot(phi, sc[f"chatter_{ph}_Nm"], "o-", color=color, ms=4, label=ph)
    for ax in (a0, a1):
        ax.axvline(design.fixed.phi, color="0.5", ls="--", lw=0.8)
        ax.grid(True, which="both", alpha=0.3)
    a1.axhline(design.chatter_limit_Nm, color="k", ls=":", label="chattering limit")
    for ph, ls in (("swing", "-."), ("stance", ":")):
        a1.axhline(design.sgn.chatter_Nm[ph], color="C1" if ph == "swing" else "C0", ls=ls,
                   lw=0.8, label=f"sgn SMC, {ph}")
    a0.set_ylabel("RMS torque error [N m]")
    a1.set_ylabel("chattering index [N m]")
    a1.set_xlabel("fixed boundary layer Phi [rad/s] (dashed: best fixed)")
    a1.set_xscale("log")
    ticks = [t for t in (0.1, 0.2, 0.3, 0.5, 1, 2, 3, 5, 10, 20) if phi[0] <= t <= phi[-1]]
    a1.xaxis.set_major_locator(FixedLocator(ticks))
    a1.xaxis.set_major_formatter(FormatStrFormatter("%g"))
    a1.xaxis.set_minor_formatter(NullFormatter())
    a0.legend()
    a1.legend(ncol=2)
    return finish(fig, own)


def fig_table2(design: SmcDesign, ax=None):
    """[JMD11] Table 2 (RMS torque error per phase) next to this design's, as a figure with the
    HTML report's numbers (4 significant digits, changes to 0.1 %); not drawn in the report."""
    def chg(a, b):
        return f"{100 * (a / b - 1):+.1f} %"

    t2 = JMD11_TABLE2
    rows = [["fixed", fmt(t2["fixed"]["swing"]), fmt(t2["fixed"]["stance"]),
             fmt(design.fixed.rms_error_Nm["swing"]), fmt(design.fixed.rms_error_Nm["stance"])],
            ["varying", fmt(t2["varying"]["swing"]), fmt(t2["varying"]["stance"]),
             fmt(design.rms_error_Nm["swing"]), fmt(design.rms_error_Nm["stance"])],
            ["varying against fixed", chg(t2["varying"]["swing"], t2["fixed"]["swing"]),
             chg(t2["varying"]["stance"], t2["fixed"]["stance"]),
             chg(design.rms_error_Nm["swing"], design.fixed.rms_error_Nm["swing"]),
             chg(design.rms_error_Nm["stance"], design.fixed.rms_error_Nm["stance"])],
            ["plain sgn (no layer)", "", "", fmt(design.sgn.rms_error_Nm["swing"]),
             fmt(design.sgn.rms_error_Nm["stance"])]]
    own = ax is None
    fig, ax = subplots(ax, column="half", height=1.8)
    ax.axis("off")
    tab = ax.table(cellText=rows, colLabels=["layer", "[JMD11] swing", "[JMD11] stance",
                                             "ours swing", "ours stance"], loc="center")
    tab.scale(1, 1.4)
    ax.set_title("RMS torque error [N m]: [JMD11] Table 2 and this simulation", fontsize=10)
    return finish(fig, own)


fig_table2.in_report = False  # the HTML report has this table; a raster copy beside it is noise

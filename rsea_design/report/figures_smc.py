"""Figures of the sliding-mode stage, drawn from an :class:`~rsea_design.smc.SmcDesign`.

Each ``fig_*`` takes the result (never recomputes a design) and returns a matplotlib Figure
(``Agg`` backend): walking traces like [JMD11] Fig. 9, the Pareto fronts of RMS error
against chattering, the layer schedule, and [JMD11] Table 2 next to ours.
"""

from __future__ import annotations

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402
import numpy as np  # noqa: E402

#: [JMD11] Table 2, RMS torque error [N m]
JMD11_TABLE2 = {"fixed": {"swing": 0.1283, "stance": 0.0558},
                "varying": {"swing": 0.0984, "stance": 0.0507}}


def _shade_stance(ax, t, stance):
    st = np.asarray(stance) > 0.5
    edges = np.flatnonzero(np.diff(np.r_[0, st.astype(int), 0]))
    for a, b in zip(edges[::2], edges[1::2]):
        ax.axvspan(t[a], t[min(b, len(t) - 1)], color="0.92", lw=0)


def fig_walking_traces(design):
    """Knee and motor angle, desired and output torque, error, phase and layer ([JMD11] Fig. 9)."""
    tr = {k: np.asarray(v) for k, v in design.trace.items()}
    t = tr["t_s"]
    fig, axs = plt.subplots(5, 1, figsize=(8, 9), sharex=True)
    for ax in axs:
        _shade_stance(ax, t, tr["stance"])
    axs[0].plot(t, np.rad2deg(tr["theta_h_rad"]), "k")
    axs[0].set_ylabel("knee [deg]")
    axs[1].plot(t, np.rad2deg(tr["theta_m_rad"]), "C0")
    axs[1].set_ylabel("motor [deg]")
    axs[2].plot(t, tr["tau_d_Nm"], "k--", label="desired")
    axs[2].plot(t, tr["tau_o_Nm"], "C1", label="output")
    axs[2].set_ylabel("torque [N m]")
    axs[2].legend(loc="upper right", fontsize=8)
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
    fig.tight_layout()
    return fig


def fig_pareto(design):
    """Pareto fronts of total RMS error against chattering, fixed and phase-varying layers."""
    fig, ax = plt.subplots(figsize=(6, 4.5))
    for kind, style in (("fixed", "o-"), ("varying", "s-")):
        pts = sorted((p.chatter_Nm, p.rms_error_Nm) for p in design.pareto if p.layer == kind)
        if pts:
            c, e = zip(*pts)
            ax.plot(c, e, style, ms=4, label=f"{kind} layers")
    ax.axvline(design.chatter_limit_Nm, color="0.5", ls=":", label="chatter limit (per phase)")
    ax.set_xlabel("chattering: RMS of output torque above cutoff [N m]")
    ax.set_ylabel("RMS torque error [N m]")
    ax.set_title("Error against chattering (whole walk)")
    ax.legend(fontsize=8)
    fig.tight_layout()
    return fig


def fig_layer_schedule(design):
    """The layer Phi(t) over a few strides with the phases and the best fixed layer."""
    tr = {k: np.asarray(v) for k, v in design.trace.items()}
    fig, ax = plt.subplots(figsize=(8, 3))
    _shade_stance(ax, tr["t_s"], tr["stance"])
    ax.plot(tr["t_s"], tr["phi_rad_s"], "C2", label="phase-varying Phi(t)")
    ax.axhline(design.fixed.phi, color="C0", ls="--", label="best fixed Phi")
    ax.set_xlabel("time [s] (stance shaded)")
    ax.set_ylabel("Phi [rad/s]")
    ax.set_title(f"Layer schedule (transition {design.transition_s * 1e3:.0f} ms)")
    ax.legend(fontsize=8)
    fig.tight_layout()
    return fig


def fig_phase_curves(design):
    """RMS error and chattering of each phase against a fixed layer Phi: which phase's
    chattering limit binds first, and how fast each phase's error grows with Phi."""
    sc = design.fixed_scan
    if not sc or len(sc["phi_rad_s"]) < 2:
        return None
    phi = np.asarray(sc["phi_rad_s"])
    fig, (a0, a1) = plt.subplots(2, 1, figsize=(7, 6), sharex=True)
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
    from matplotlib.ticker import FixedLocator, FormatStrFormatter, NullFormatter

    ticks = [t for t in (0.1, 0.2, 0.3, 0.5, 1, 2, 3, 5, 10, 20) if phi[0] <= t <= phi[-1]]
    a1.xaxis.set_major_locator(FixedLocator(ticks))
    a1.xaxis.set_major_formatter(FormatStrFormatter("%g"))
    a1.xaxis.set_minor_formatter(NullFormatter())
    a0.legend(fontsize=8)
    a1.legend(fontsize=8, ncol=2)
    fig.tight_layout()
    return fig


def fig_table2(design):
    """[JMD11] Table 2 (RMS torque error per phase) next to this design's numbers."""
    rows = [["fixed", f"{JMD11_TABLE2['fixed']['swing']:.4f}", f"{JMD11_TABLE2['fixed']['stance']:.4f}",
             f"{design.fixed.rms_error_Nm['swing']:.4f}", f"{design.fixed.rms_error_Nm['stance']:.4f}"],
            ["varying", f"{JMD11_TABLE2['varying']['swing']:.4f}",
             f"{JMD11_TABLE2['varying']['stance']:.4f}", f"{design.rms_error_Nm['swing']:.4f}",
             f"{design.rms_error_Nm['stance']:.4f}"]]
    chg = lambda a, b: f"{100 * (a / b - 1):+.0f} %"  # noqa: E731
    rows.append(["change", chg(0.0984, 0.1283), chg(0.0507, 0.0558),
                 chg(design.rms_error_Nm["swing"], design.fixed.rms_error_Nm["swing"]),
                 chg(design.rms_error_Nm["stance"], design.fixed.rms_error_Nm["stance"])])
    rows.append(["sgn", "-", "-", f"{design.sgn.rms_error_Nm['swing']:.4f}",
                 f"{design.sgn.rms_error_Nm['stance']:.4f}"])
    fig, ax = plt.subplots(figsize=(7, 2.2))
    ax.axis("off")
    tab = ax.table(cellText=rows, colLabels=["layer", "[JMD11] swing", "[JMD11] stance",
                                             "ours swing", "ours stance"], loc="center")
    tab.scale(1, 1.4)
    ax.set_title("RMS torque error [N m]: [JMD11] Table 2 and this simulation", fontsize=10)
    fig.tight_layout()
    return fig

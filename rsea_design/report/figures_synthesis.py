"""Figures of the synthesis stage (draw from a TorqueController; never design).

Each ``fig_*`` takes the :class:`~rsea_design.synthesis.qfilter.TorqueController`
(and, where a figure shows measured data, the FRFs it was verified on) and returns a
matplotlib Figure made without pyplot; ``ax`` draws into the caller's axes instead.
The paper's Q (stage ``synthesis.paper_q``) is drawn over ours in the margin and
impedance figures (argument ``paper_q``), not in a second set of figures.
"""

from __future__ import annotations

import numpy as np

from .. import LazyModule
from ..models.worm import worm_amplification
from ..params import DEFAULT_CRSEA, load_params
from ..synthesis.closed_loop import g_ho, g_ho_star, g_ro, response
from ..synthesis.discretize import freq_response_z
from ..synthesis.qproblem import measured_envelope
from ..uncertainty.envelope import nominal_from_key
from ..units import db, from_db
from .figures_identify import frf_label
from .mplfig import finish, subplots

control = LazyModule("control")   # python-control loads on first use


def _db(x):
    return db(np.asarray(x), floor=1e-300)


def _q(ctl, w):
    s = 1j * np.asarray(w, dtype=float)
    return np.polyval(ctl.q_num, s) / np.polyval(ctl.q_den, s)


def _w(ctl, w):
    s = 1j * np.asarray(w, dtype=float)
    return np.polyval(ctl.weight_num, s) / np.polyval(ctl.weight_den, s)


def _grid(frfs=None, lo=0.1, hi=3000.0, n=800):
    if frfs:
        lo = min(lo, min(float(f.w_rad_s[0]) for f in frfs))
        hi = max(hi, max(float(f.w_rad_s[-1]) for f in frfs))
    return np.logspace(np.log10(lo), np.log10(hi), n)


def _is_comparison(ctl, paper_q) -> bool:
    """True for the study's ``synthesis.paper_q`` stage, which is drawn over our Q only.

    A design whose Q *is* the paper's (``q_filter.source: paper``) has no comparison stage and is
    drawn like any other design."""
    return paper_q is not None and ctl is paper_q


def _wrap(deg):
    d = np.degrees(np.unwrap(np.radians(np.asarray(deg, dtype=float))))
    return d - 360.0 * np.round(d[0] / 360.0) if d.size else d


def fig_margin(ctl, frfs=None, paper_q=None, ax=None):
    """Robust-stability margin |W^-1/Q| of our Q and of the paper's Q on the same W and FRFs.

    Top: |Q| of both filters under |W^-1| and the ceiling |W^-1| - margin that |Q| must stay
    below, with 1/envelope at the measured lines; bottom: the margin |W^-1/Q| (lines: from W;
    dots: pointwise from the measured FRFs) against the target, with each filter's
    minimum marked [TMECH12 Fig. 10b]. Drawn once, from the optimized design.

    >>> from rsea_design.synthesis.qfilter import design_torque_controller
    >>> c = design_torque_controller(([0.005, 0.0], [0.002, 1.0]), use_paper_q=True)
    >>> fig_margin(c, paper_q=c) is None   # the comparison stage is drawn over ours only
    True
    >>> fig_margin(c) is None              # a design whose Q is the paper's has its figure
    False
    """
    if _is_comparison(ctl, paper_q):
        return None
    fig, axes = subplots(ax, 2, 1, column="full", height=7.4, sharex=True)
    ax1, ax2 = axes
    w = _grid(frfs)
    target = ctl.margin_target_db
    ctls = [(ctl, "C0", "-", f"our Q ({ctl.source}, order {ctl.order})")]
    if paper_q is not None:
        ctls.append((paper_q, "C1", "--", "paper's Q"))
    shown = []                       # every curve of the top axes, to fit its limits to
    if ctl.weight_num:
        winv = -_db(_w(ctl, w))
        ax1.semilogx(w, winv, "k-", lw=1.4, label="|W^-1|")
        ax1.semilogx(w, winv - target, "k--", lw=1.0,
                     label=f"|W^-1| - {target:g} dB: ceiling of |Q|")
        shown += [winv, winv - target]
    we = env = None
    nominal = nominal_from_key(ctl.weight_nominal_key) if ctl.weight_nominal_key else 1.0
    if frfs and nominal is not None:      # None: a measured nominal FRF, not rebuilt here
        we, env = measured_envelope(frfs, nominal)
        ax1.semilogx(we, -_db(env), "k.", ms=5, label="1/max_i |G_i/G_nom - 1| (measured)")
        shown.append(-_db(env))
    for c, color, ls, label in ctls:
        q = _q(c, w)
        ax1.semilogx(w, _db(q), color=color, ls=ls, label=f"|Q|, {label}")
        if c.weight_num:
            ax2.semilogx(w, -_db(_w(c, w) * q), color=color, ls=ls,
                         label=f"{label}: min {c.margin_db:.2f} dB at {c.margin_at_rad_s:.3g} rad/s")
        if we is not None:
            ax2.semilogx(we, -_db(env * _q(c, we)), ".", color=color, ms=5)
        ax2.plot([c.margin_at_rad_s], [c.margin_db], "o", mfc="none", mec=color, ms=9)
    if we is not None:
        ax2.plot([], [], "k.", label="dots: pointwise from the measured FRFs")
    ax2.axhline(target, color="0.3", ls=":", lw=1.2, label=f"target {target:g} dB")
    ax1.set_ylabel("magnitude [dB]")
    top = max([5.0] + [float(np.max(y)) for y in shown])      # |W^-1| whole, nothing cut off
    bottom = min([-40.0] + [float(np.min(y)) for y in shown])
    ax1.set_ylim(bottom - 5, top + 5)
    ax2.set_ylabel("margin |W^-1/Q| [dB]")
    ax2.set_xlabel("frequency [rad/s]")
    lo = min(c.margin_db for c, *_ in ctls)
    ax2.set_ylim(min(0.0, lo - 5), max(60.0, target + 30))
    ax1.legend(loc="lower left", ncol=2)
    ax2.legend(loc="upper center", bbox_to_anchor=(0.5, -0.22), ncol=1)
    ax1.set_title("Robust stability margin |W^-1/Q| [TMECH12 Fig. 10b]")
    return finish(fig, ax is None)


def fig_impedance(ctl, params=None, mu: float = 0.2, paper_q=None, ax=None):
    """Output impedance |G*_HO| without Q, with our Q and with the paper's Q, at the plant's
    worm friction mu [TMECH12 Fig. 11]."""
    if _is_comparison(ctl, paper_q):
        return None
    p = params if params is not None else load_params(DEFAULT_CRSEA)
    a = float(worm_amplification(p.worm_angle_rad, mu, p.worm_radius_ratio))
    w = np.logspace(-1, 3, 400)
    gr, gh = g_ro(ctl.pid, p.n_spur, p.n_worm, a), g_ho(ctl.pid, p.n_spur, p.n_worm, a)
    fig, ax_ = subplots(ax, column="half", height=3.5)
    ax_.semilogx(w, _db(response(gh, w) / (a * p.n_spur)), "k:", label="PID only (Q = 0)")
    for c, style, label in ((ctl, "C0-", f"with our Q ({ctl.source})"),
                            (paper_q, "C1--", "with the paper's Q")):
        if c is None:
            continue
        q = control.tf(list(c.q_num), list(c.q_den))
        ax_.semilogx(w, _db(response(g_ho_star(gr, gh, q, a, p.n_spur), w)), style, label=label)
    ax_.set_xlabel("frequency [rad/s]")
    ax_.set_ylabel("|G*_HO| [dB]")
    ax_.set_title(f"Output impedance with and without Q, mu = {mu:.3g} [TMECH12 Fig. 11]")
    ax_.grid(True, which="both", alpha=0.3)
    ax_.legend()
    return finish(fig, ax is None)


def fig_tracking(ctl, frfs, paper_q=None, ax=None):
    """Desired-to-output torque of each measured FRF: left without Q (PID only, as measured),
    right with Q, |G_i/(1 - Q + G_i Q)|; magnitude above, phase below [TMECH12 Fig. 12]."""
    if _is_comparison(ctl, paper_q):
        return None
    fig, axes = subplots(ax, 2, 2, column="full", height=4.9, sharex=True, sharey="row")
    axes = np.asarray(axes)
    for i, f in enumerate(frfs):
        w = np.asarray(f.w_rad_s)
        g = np.asarray(f.response)
        q = _q(ctl, w)
        for j, h in enumerate((g, g / (1 - q + g * q))):
            axes[0, j].semilogx(w, _db(h), "o-", ms=3.5, lw=0.9, color=f"C{i}", label=frf_label(f, i))
            axes[1, j].semilogx(w, _wrap(np.degrees(np.angle(h))), "o-", ms=3.5, lw=0.9, color=f"C{i}")
    for j, title in enumerate(("without Q (PID only, measured)", f"with Q ({ctl.source})")):
        a0, a1 = axes[0, j], axes[1, j]
        a0.axhline(-3, color="0.3", ls="--", lw=1, label="-3 dB (bandwidth)")
        a0.set_title(title, fontsize=10)
        a0.set_ylim(-20, 6)
        a1.set_xlabel("frequency [rad/s]")
        for a in (a0, a1):
            a.grid(True, which="both", alpha=0.3)
    axes[0, 0].set_ylabel("|tau_o / tau_d| [dB]")
    axes[1, 0].set_ylabel("phase [deg]")
    axes[0, 1].annotate(f"closed-loop bandwidth {ctl.closed_loop_bandwidth_rad_s:.3g} rad/s",
                        xy=(ctl.closed_loop_bandwidth_rad_s, -3), xytext=(0.03, 0.08),
                        textcoords="axes fraction",
                        arrowprops=dict(arrowstyle="->", color="0.3"))
    axes[0, 0].legend(loc="lower left", title="desired amplitude")
    return finish(fig, ax is None)


def fig_nyquist_wq(ctl, frfs=None, paper_q=None, ax=None):
    """Nyquist plot of W Q and of each (G_i - 1) Q: the design holds while every curve stays
    inside the margin circle of radius 10^(-margin/20); inset: the same curves with the unit
    circle (the small-gain limit)."""
    if _is_comparison(ctl, paper_q):
        return None
    fig, ax_ = subplots(ax, column="half", height=6.4)
    th = np.linspace(0, 2 * np.pi, 400)
    r = from_db(-ctl.margin_target_db)
    curves = []
    w = np.logspace(-2, 4, 2000)
    if ctl.weight_num:
        h = _w(ctl, w) * _q(ctl, w)
        curves.append((h, dict(color="k", lw=1.6, label="W Q (fitted weight), w > 0")))
    for i, f in enumerate(frfs or []):
        h = (np.asarray(f.response) - 1) * _q(ctl, f.w_rad_s)
        curves.append((h, dict(marker=".", ms=4, lw=0.7, color=f"C{i}",
                               label=f"(G_i - 1) Q, {frf_label(f, i)}")))

    def draw(a, legend):
        a.plot(r * np.cos(th), r * np.sin(th), "r--", lw=1.0,
               label=f"margin circle, -{ctl.margin_target_db:g} dB" if legend else None)
        a.plot(np.cos(th), np.sin(th), "0.4", lw=0.8, label="unit circle (small gain)" if legend else None)
        for h, kw in curves:
            a.plot(h.real, h.imag, **(kw if legend else {**kw, "label": None}))
        a.axhline(0, color="0.7", lw=0.5)
        a.axvline(0, color="0.7", lw=0.5)
        a.set_aspect("equal")

    draw(ax_, True)
    ext = max([r] + [float(np.max(np.abs(h))) for h, _ in curves]) * 1.12
    ax_.set_xlim(-ext, ext)
    ax_.set_ylim(-ext, ext)
    ax_.set_xlabel("real part")
    ax_.set_ylabel("imaginary part")
    ax_.set_title("Nyquist of W Q: inside the margin circle")
    ax_.legend(loc="upper center", bbox_to_anchor=(0.5, -0.14), ncol=2)
    ins = ax_.inset_axes([0.66, 0.0, 0.34, 0.34])
    draw(ins, False)
    ins.set_xlim(-1.1, 1.1)
    ins.set_ylim(-1.1, 1.1)
    ins.set_xticks([])
    ins.set_yticks([])
    ins.set_title("with the unit circle")
    return finish(fig, ax is None)


def fig_discrete_bode(ctl, paper_q=None, ax=None):
    """Bode of Q(s) against the discrete Q(z) at the controller's sample time, the magnitude
    axis limited to the useful range (down to 60 dB below the peak), the dotted line at a tenth
    of the Nyquist frequency."""
    if _is_comparison(ctl, paper_q):
        return None
    d = ctl.discrete
    wn = np.pi / d.ts_s
    w = np.logspace(-1, np.log10(wn * 0.999), 600)
    hc = _q(ctl, w)
    hd = freq_response_z(d.q_num, d.q_den, d.ts_s, w)
    fig, axes = subplots(ax, 2, 1, column="half", height=4.7, sharex=True)
    ax1, ax2 = axes
    ax1.semilogx(w, _db(hc), "b-", label="Q(s)")
    ax1.semilogx(w, _db(hd), "r--", label=f"Q(z), {d.method}, T = {d.ts_s:g} s")
    ax2.semilogx(w, np.degrees(np.unwrap(np.angle(hc))), "b-")
    ax2.semilogx(w, np.degrees(np.unwrap(np.angle(hd))), "r--")
    top = float(max(np.max(_db(hc)), np.max(_db(hd))))
    ax1.set_ylim(top - 60, top + 5)
    ax1.text(0.02, 0.04, "clipped 60 dB below the peak",
             transform=ax1.transAxes, color="0.35")
    for a in (ax1, ax2):
        a.axvline(0.1 * wn, color="0.5", ls=":", lw=1)
        a.grid(True, which="both", alpha=0.3)
    ax1.set_ylabel("magnitude [dB]")
    ax2.set_ylabel("phase [deg]")
    ax2.set_xlabel("frequency [rad/s]")
    ax1.legend(loc="upper right")
    ax1.set_title(f"Discrete vs continuous Q (max {d.q_max_mismatch_db:.3f} dB up to "
                  f"{d.q_mismatch_up_to_rad_s:.3g} rad/s)")
    return finish(fig, ax is None)

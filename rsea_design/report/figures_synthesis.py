"""Figures of the synthesis stage (draw from a TorqueController; never design).

Each ``fig_*`` takes the :class:`~rsea_design.synthesis.qfilter.TorqueController`
(and, where a figure shows measured data, the FRFs it was verified on) and returns a
matplotlib Figure (Agg backend).
"""

from __future__ import annotations

import numpy as np


def _plt():
    import matplotlib

    matplotlib.use("Agg", force=False)
    import matplotlib.pyplot as plt

    return plt


def _db(x):
    return 20 * np.log10(np.maximum(np.abs(np.asarray(x)), 1e-300))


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


def fig_margin(ctl, frfs=None):
    """|W^-1| and |Q| and the robust-stability margin |W^-1/Q| in dB [TMECH12 Fig. 10b].

    >>> from rsea_design.synthesis.qfilter import design_torque_controller
    >>> c = design_torque_controller(([0.005, 0.0], [0.002, 1.0]), use_paper_q=True)
    >>> len(fig_margin(c).axes)
    2
    """
    plt = _plt()
    fig, (ax1, ax2) = plt.subplots(2, 1, figsize=(6.4, 6.0), sharex=True)
    w = _grid(frfs)
    q = _q(ctl, w)
    ax1.semilogx(w, _db(q), "b-", label=f"|Q| ({ctl.source})")
    if ctl.weight_num:
        ax1.semilogx(w, -_db(_w(ctl, w)), "r-", label="|W^-1|")
        ax2.semilogx(w, -_db(_w(ctl, w) * q), "r-", label="|W^-1 / Q|")
    if frfs:
        from ..synthesis.qfilter import uncertainty_envelope

        we, env = uncertainty_envelope(frfs)
        ax1.semilogx(we, -_db(env), "k.", label="1/max_i |G_i - 1| (measured)")
        ax2.semilogx(we, -_db(env * _q(ctl, we)), "k.", label="measured, pointwise")
    ax2.axhline(ctl.margin_target_db, color="0.3", ls="--", lw=1, label=f"{ctl.margin_target_db:g} dB")
    ax2.plot([ctl.margin_at_rad_s], [ctl.margin_db], "o", mfc="none", color="m",
             label=f"min {ctl.margin_db:.2f} dB at {ctl.margin_at_rad_s:.3g} rad/s")
    ax1.set_ylabel("magnitude [dB]")
    ax2.set_ylabel("margin [dB]")
    ax2.set_xlabel("frequency [rad/s]")
    ax2.set_ylim(min(0.0, ctl.margin_db - 5), max(60.0, ctl.margin_target_db + 20))
    for ax in (ax1, ax2):
        ax.grid(True, which="both", alpha=0.3)
        ax.legend(fontsize=7)
    ax1.set_title("Robust stability margin |W^-1/Q| [TMECH12 Fig. 10b]")
    fig.tight_layout()
    return fig


def fig_impedance(ctl, params=None, mu: float = 0.2):
    """|G*_HO| with and without Q (mechanical impedance) at worm friction mu [TMECH12 Fig. 11]."""
    from ..models.worm import worm_amplification
    from ..params import load_params
    from ..synthesis.closed_loop import g_ho, g_ho_star, g_ro, response

    plt = _plt()
    p = params if params is not None else load_params("kong2012_crsea")
    a = float(worm_amplification(p.worm_angle_rad, mu, p.worm_radius_ratio))
    w = np.logspace(-1, 3, 400)
    gr, gh = g_ro(ctl.pid, p.n_spur, p.n_worm, a), g_ho(ctl.pid, p.n_spur, p.n_worm, a)
    import control

    q = control.tf(list(ctl.q_num), list(ctl.q_den))
    fig, ax = plt.subplots(figsize=(6.4, 4.2))
    ax.semilogx(w, _db(response(gh, w) / (a * p.n_spur)), "k--", label="PID only (Q = 0)")
    ax.semilogx(w, _db(response(g_ho_star(gr, gh, q, a, p.n_spur), w)), "b-", label=f"with Q ({ctl.source})")
    ax.set_xlabel("frequency [rad/s]")
    ax.set_ylabel("|G*_HO| [dB]")
    ax.set_title(f"Output impedance with and without Q, mu = {mu:g} [TMECH12 Fig. 11]")
    ax.grid(True, which="both", alpha=0.3)
    ax.legend(fontsize=8)
    fig.tight_layout()
    return fig


def fig_tracking(ctl, frfs):
    """|G*_DO| = |G_i/(1 - Q + G_i Q)| with Q and |G_i| without, from measured FRFs [Fig. 12]."""
    plt = _plt()
    fig, ax = plt.subplots(figsize=(6.4, 4.2))
    for i, f in enumerate(frfs):
        g = np.asarray(f.response)
        q = _q(ctl, f.w_rad_s)
        lab = f.metadata.get("amplitude_Nm", str(i)) if hasattr(f, "metadata") else str(i)
        ax.semilogx(f.w_rad_s, _db(g), "--", color=f"C{i}", lw=0.8, label=f"without Q ({lab} N m)")
        ax.semilogx(f.w_rad_s, _db(g / (1 - q + g * q)), "-", color=f"C{i}", label=f"with Q ({lab} N m)")
    ax.axhline(-3, color="0.4", ls=":", lw=1)
    ax.set_xlabel("frequency [rad/s]")
    ax.set_ylabel("|G*_DO| [dB]")
    ax.set_title("Desired-to-output torque, with and without Q [TMECH12 Fig. 12]")
    ax.grid(True, which="both", alpha=0.3)
    ax.legend(fontsize=6, ncol=2)
    fig.tight_layout()
    return fig


def fig_nyquist_wq(ctl, frfs=None):
    """Nyquist plot of W Q (and of (G_i - 1) Q): inside the circle of radius 10^(-margin/20)."""
    plt = _plt()
    fig, ax = plt.subplots(figsize=(5.2, 5.2))
    th = np.linspace(0, 2 * np.pi, 400)
    r = 10 ** (-ctl.margin_target_db / 20)
    ax.plot(np.cos(th), np.sin(th), "k-", lw=0.8, label="unit circle (small gain)")
    ax.plot(r * np.cos(th), r * np.sin(th), "k--", lw=0.8, label=f"-{ctl.margin_target_db:g} dB")
    w = np.logspace(-2, 4, 2000)
    if ctl.weight_num:
        h = _w(ctl, w) * _q(ctl, w)
        ax.plot(h.real, h.imag, "r-", label="W Q")
        ax.plot(h.real, -h.imag, "r:", lw=0.8)
    for i, f in enumerate(frfs or []):
        h = (np.asarray(f.response) - 1) * _q(ctl, f.w_rad_s)
        ax.plot(h.real, h.imag, ".-", ms=3, lw=0.6, color=f"C{i}", label="(G_i - 1) Q" if i == 0 else None)
    ax.set_aspect("equal")
    lim = 1.1
    ax.set_xlim(-lim, lim)
    ax.set_ylim(-lim, lim)
    ax.axhline(0, color="0.7", lw=0.5)
    ax.axvline(0, color="0.7", lw=0.5)
    ax.set_title("Nyquist of W Q")
    ax.legend(fontsize=7, loc="lower left")
    fig.tight_layout()
    return fig


def fig_discrete_bode(ctl):
    """Bode of Q(s) against the discrete Q(z) at the controller's sample time."""
    from ..synthesis.discretize import freq_response_z

    plt = _plt()
    d = ctl.discrete
    wn = np.pi / d.ts_s
    w = np.logspace(-1, np.log10(wn * 0.999), 600)
    hc = _q(ctl, w)
    hd = freq_response_z(d.q_num, d.q_den, d.ts_s, w)
    fig, (ax1, ax2) = plt.subplots(2, 1, figsize=(6.4, 5.6), sharex=True)
    ax1.semilogx(w, _db(hc), "b-", label="Q(s)")
    ax1.semilogx(w, _db(hd), "r--", label=f"Q(z), {d.method}, T = {d.ts_s:g} s")
    ax2.semilogx(w, np.degrees(np.unwrap(np.angle(hc))), "b-")
    ax2.semilogx(w, np.degrees(np.unwrap(np.angle(hd))), "r--")
    for ax in (ax1, ax2):
        ax.axvline(0.1 * wn, color="0.5", ls=":", lw=1)
        ax.grid(True, which="both", alpha=0.3)
    ax1.set_ylabel("magnitude [dB]")
    ax2.set_ylabel("phase [deg]")
    ax2.set_xlabel("frequency [rad/s]")
    ax1.legend(fontsize=8)
    ax1.set_title(f"Discrete vs continuous Q (max {d.q_max_mismatch_db:.3f} dB up to "
                  f"{d.q_mismatch_up_to_rad_s:.3g} rad/s)")
    fig.tight_layout()
    return fig

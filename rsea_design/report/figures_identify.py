"""Figures of the identification stage, drawn from its results only (never re-fitting).

- :func:`fig_friction_law`: resistive torque against speed, data and fitted law [JMD11 Fig. 2];
- :func:`fig_friction_map`: a steady-state map with the linear and Stribeck laws;
- :func:`fig_open_loop_frf`: measured and fitted open-loop FRF, 1/(I_E s^2) [TMECH12 Fig. 8];
- :func:`fig_two_mass`: |H| w^2 of a flexible drive with the two-mass fit;
- :func:`fig_spring`: spring torque against deflection with the fitted line [TMECH12 Fig. 4];
- :func:`fig_frf_bode`: the measured closed-loop FRFs behind W, with their coherence;
- :func:`fig_log`: a log's columns against time (what a good log of an experiment looks like).
"""

from __future__ import annotations

from pathlib import PurePath

import numpy as np

from ..identify.friction import FrictionFit
from ..identify.friction_map import FrictionMapFit
from ..identify.inertia import InertiaFit, TwoMassFit
from ..identify.spring import SpringFit
from ..io.logs import LOG_COLUMNS, Log
from ..units import db, from_db
from .mplfig import finish, subplots


def fig_friction_law(fit: FrictionFit, ax=None):
    """Resistive torque tau - I ddtheta against speed: the samples in motion and the fitted law
    [JMD11 Fig. 2], with the residual (data minus law) below."""
    own = ax is None
    fig, axes = subplots(ax, 2, 1, column="half", height=4.7, sharex=True, height_ratios=(3, 1))
    ax, axr = axes
    w = np.asarray(fit.fit_speed_rad_s)
    tau = np.asarray(fit.fit_torque_Nm)
    ax.plot(w, tau, ".", ms=2.5, alpha=0.5, color="0.45", label="data (tau - I ddtheta, in motion)")
    lo = min(float(w.min()) if w.size else fit.speed_min_rad_s, fit.speed_min_rad_s)
    hi = max(float(w.max()) if w.size else fit.speed_max_rad_s, fit.speed_max_rad_s)
    for part in (np.linspace(lo, -1e-9, 100), np.linspace(1e-9, hi, 100)):
        ax.plot(part, fit.resistive_torque(part), "C3", lw=2)
    se = fit.stderr
    ax.plot([], [], "C3", lw=2, label=(f"a1 = {fit.a1_Nm:.4g} +- {se['a1_Nm']:.1g} N m,\n"
                                       f"a2 = {fit.a2_Nm:.4g} +- {se['a2_Nm']:.1g} N m,\n"
                                       f"a3 = {fit.a3_Nm_s_per_rad:.4g} N m s/rad,\n"
                                       f"I = {fit.IE_kg_m2:.4g} kg m^2 ({fit.method})"))
    ax.axhline(0, color="k", lw=0.5)
    ax.axvline(0, color="k", lw=0.5)
    ax.set_ylabel("resistive torque [N m]")
    ax.set_title("Resistive torque a1 + a2 sgn(w) + a3 w [JMD11 Fig. 2]")
    ax.legend(loc="upper left")
    ax.grid(True, alpha=0.3)
    res = tau - np.asarray(fit.resistive_torque(w)) if w.size else w
    axr.plot(w, res, ".", ms=2.5, alpha=0.5, color="0.45")
    axr.axhline(0, color="C3", lw=1)
    axr.set_ylabel("residual [N m]")
    axr.set_xlabel("motor speed [rad/s]")
    axr.set_title(f"residual: RMS {fit.rms_residual_Nm:.3g} N m, R^2 = {fit.r2:.6f}")
    axr.grid(True, alpha=0.3)
    return finish(fig, own)


def fig_friction_map(fit: FrictionMapFit, ax=None):
    """Steady-state friction map (one point per constant-speed run, +- its scatter) with the
    fitted laws, and each law's residual at the runs below."""
    own = ax is None
    fig, axes = subplots(ax, 2, 1, column="half", height=4.7, sharex=True, height_ratios=(3, 1))
    ax, axr = axes
    w = np.asarray(fit.speed_rad_s)
    tau = np.asarray(fit.torque_Nm)
    ax.errorbar(w, 1e3 * tau, yerr=1e3 * np.asarray(fit.torque_std_Nm), fmt="o", ms=3, color="0.3",
                elinewidth=0.6, label="runs (mean +- std)")
    for part in (np.linspace(w.min(), -1e-9, 200), np.linspace(1e-9, w.max(), 200)):
        ax.plot(part, 1e3 * np.asarray(fit.torque(part, "coulomb_viscous")), "C0", lw=1.8)
        if fit.stribeck is not None:
            ax.plot(part, 1e3 * np.asarray(fit.torque(part, "stribeck")), "C3--", lw=1.5)
    ax.plot([], [], "C0", label=f"a1 + a2 sgn + a3 w: rms {fit.rms_residual_percent_of_coulomb:.1f} % of a2")
    if fit.stribeck is not None:
        ax.plot([], [], "C3--", label=f"Stribeck: rms {1e3 * fit.stribeck.rms_residual_Nm:.3g} mN m")
    ax.set_ylabel("torque [mN m]")
    ax.set_title(f"Steady-state friction map, chosen: {fit.chosen}")
    ax.legend()
    ax.grid(True, alpha=0.3)
    axr.plot(w, 1e3 * (tau - np.asarray(fit.torque(w, "coulomb_viscous"))), "o", ms=3, color="C0",
             label="a1 + a2 sgn + a3 w")
    if fit.stribeck is not None:
        axr.plot(w, 1e3 * (tau - np.asarray(fit.torque(w, "stribeck"))), "s", ms=3, mfc="none",
                 color="C3", label="Stribeck")
    axr.axhline(0, color="k", lw=0.6)
    axr.set_ylabel("residual [mN m]")
    axr.set_xlabel("speed [rad/s]")
    axr.legend()
    axr.grid(True, alpha=0.3)
    return finish(fig, own)


def fig_open_loop_frf(fit: InertiaFit, ax=None):
    """Measured open-loop FRF and the fitted 1/(I_E s^2), magnitude and phase [TMECH12 Fig. 8]."""
    w = np.asarray(fit.w_rad_s)
    used = np.asarray(fit.used, bool)
    mag = np.asarray(fit.mag_db)
    ph = np.asarray(fit.phase_deg)
    own = ax is None
    fig, (a1, a2) = subplots(ax, 2, 1, column="half", height=5.0, sharex=True)
    a1.semilogx(w[~used], mag[~used], "x", ms=3, color="0.6", label="measured (not used)")
    a1.semilogx(w[used], mag[used], "o", ms=3, color="0.2", label="measured (fitted band)")
    wd = np.geomspace(w.min(), w.max(), 400)
    model = fit.model(wd)
    unit = "kg m^2" if fit.input_gain_known else "per unit of input"
    val = fit.IE_kg_m2 if fit.input_gain_known else fit.IE_per_input_unit
    a1.semilogx(wd, db(model), "C3", lw=1.8, label=f"1/(I_E s^2), I_E = {val:.4g} {unit}")
    a1.set_ylabel(f"|theta/{fit.input}| [dB]")
    a1.legend()
    a1.grid(True, which="both", alpha=0.3)
    a1.set_title("Open-loop FRF and rigid-body fit [TMECH12 Fig. 8]")
    def _wrap(deg):
        # unwrapped, shifted so that the first point lies in (-360, 0]
        d = np.degrees(np.unwrap(np.radians(deg)))
        return d - 360.0 * np.ceil(d[0] / 360.0)

    a2.semilogx(w, _wrap(ph), "o", ms=3, color="0.2")
    a2.semilogx(wd, _wrap(np.degrees(np.angle(model))), "C3", lw=1.5)
    a2.set_ylabel("phase [deg]")
    a2.set_xlabel("frequency [rad/s]")
    a2.grid(True, which="both", alpha=0.3)
    return finish(fig, own)


def fig_two_mass(fit: TwoMassFit, ax=None):
    """|H| w^2 of a flexible drive and the two-mass fit, anti-resonance and resonance marked."""
    own = ax is None
    w = np.asarray(fit.w_rad_s)
    g = from_db(fit.mag_db) * w**2
    fig, ax = subplots(ax, column="half", height=3.6)
    f = w / (2 * np.pi)
    ax.semilogy(f, g, "o", ms=3, color="0.3", label="measured |H| (2 pi f)^2")
    ax.semilogy(f, np.abs(fit.model(w)) * w**2, "C3", lw=1.8,
                label=f"two-mass fit: f_z {fit.fz_Hz:.1f} Hz, f_p {fit.fp_Hz:.1f} Hz, "
                      f"1/J {fit.rigid_level_per_input_unit:.4g}")
    for fr in (fit.fz_Hz, fit.fp_Hz):
        ax.axvline(fr, color="C3", lw=0.6, ls=":")
    ax.set_xlabel("frequency [Hz]")
    ax.set_ylabel("|H| w^2 [per unit of input]")
    ax.legend()
    ax.grid(True, which="both", alpha=0.3)
    return finish(fig, own)


def fig_spring(fit: SpringFit, ax=None):
    """Spring torque against deflection with the fitted line [TMECH12 Fig. 4], and the residual
    (load cell minus line) below."""
    own = ax is None
    x = np.asarray(fit.fit_deflection_rad)
    tau = np.asarray(fit.fit_torque_Nm)
    fig, (ax, axr) = subplots(ax, 2, 1, column="half", height=4.8, sharex=True, height_ratios=(3, 1))
    ax.plot(x, tau, ".", ms=2.5, color="0.35", label="load cell tau_o")
    xd = np.linspace(fit.deflection_range_rad[0], fit.deflection_range_rad[1], 2)
    ax.plot(xd, fit.k_Nm_per_rad * xd + fit.offset_Nm, "C3", lw=1.8,
            label=f"k = {fit.k_Nm_per_rad:.4g} +- {fit.stderr_k_Nm_per_rad:.1g} N m/rad, "
                  f"linearity {fit.linearity_percent:.2g} %")
    axr.set_xlabel("deflection [rad]" + (" (N_S (theta_m/N_W - N_S theta_h))" if fit.model.startswith("crsea") else ""))
    ax.set_ylabel("output torque [N m]")
    ax.set_title("Spring torque against deflection [TMECH12 Fig. 4]")
    ax.legend()
    ax.grid(True, alpha=0.3)
    axr.plot(x, tau - (fit.k_Nm_per_rad * x + fit.offset_Nm), ".", ms=2.5, color="0.35")
    axr.axhline(0, color="C3", lw=1)
    axr.set_ylabel("residual [N m]")
    axr.grid(True, alpha=0.3)
    return finish(fig, own)


def frf_label(f, i: int) -> str:
    """A short legend label of a measured FRF: its amplitude, else its file name, else its index."""
    meta = getattr(f, "metadata", None) or {}
    if meta.get("amplitude_Nm") not in (None, ""):
        return f"{meta['amplitude_Nm']} N m"
    src = getattr(f, "source", "") or ""
    return PurePath(str(src)).stem if src else f"FRF {i + 1}"


def fig_frf_bode(frf_set, ax=None):
    """Bode plot of the measured closed-loop FRFs tau_o/tau_d (one per excitation amplitude) that
    W(s) is fitted to, with their coherence below where it was measured."""
    if not hasattr(frf_set, "to_frfs"):
        return None                       # an identify.* result that is not an FRF set
    frfs = frf_set.to_frfs()
    coh = [f for f in frfs if f.coherence is not None]
    own = ax is None
    fig, axes = subplots(ax, 3 if coh else 2, 1, column="half", height=6.2 if coh else 4.8, sharex=True)
    axes = np.asarray(axes).ravel()
    for i, f in enumerate(frfs):
        w, g = np.asarray(f.w_rad_s), np.asarray(f.response)
        kw = dict(ms=3, lw=0.8, color=f"C{i % 10}")
        axes[0].semilogx(w, db(g, floor=1e-300), "o-", label=frf_label(f, i), **kw)
        ph = np.degrees(np.unwrap(np.angle(g)))
        axes[1].semilogx(w, ph - 360.0 * np.round(ph[0] / 360.0) if ph.size else ph, "o-", **kw)
        if f.coherence is not None:
            axes[2].semilogx(w, np.asarray(f.coherence), "o-", **kw)
    axes[0].axhline(-3, color="0.3", ls="--", lw=1, label="-3 dB")
    axes[0].set_ylabel("|tau_o / tau_d| [dB]")
    axes[0].set_title(f"Measured closed-loop FRFs ({len(frfs)})")
    axes[0].legend(loc="lower left", ncol=2)
    axes[1].set_ylabel("phase [deg]")
    if coh:
        axes[2].set_ylabel("coherence")
        axes[2].set_ylim(0, 1.05)
    axes[-1].set_xlabel("frequency [rad/s]")
    return finish(fig, own)


def fig_log(log: Log, columns=None, title: str | None = None, ax=None):
    """A log's columns against time, one axis each (units from the log format), sharing t.

    ``columns``: which (default every column but ``t``); ``title`` default the log's
    ``experiment`` metadata and source.
    """
    own = ax is None
    cols = [c for c in (columns or log.columns) if c != "t"]
    fig, axes = subplots(ax, len(cols), 1, column="half", height=1.35 * len(cols) + 0.9, sharex=True,
                         squeeze=False)
    axes = np.asarray(axes).ravel()
    t = np.asarray(log["t"])
    for a, c in zip(axes, cols):
        a.plot(t, np.asarray(log[c]), lw=0.7, color="C0")
        unit = LOG_COLUMNS.get(c, ("", ""))[0]
        a.set_ylabel(f"{c} [{unit}]" if unit and unit != "1" else c, fontsize=9)
        a.grid(True, alpha=0.3)
    axes[-1].set_xlabel("t [s]")
    axes[0].set_title(title or f"{log.metadata.get('experiment', 'log')}: {log.source}", fontsize=10)
    return finish(fig, own)

"""Figures of the analysis: the Monte Carlo (a RobustnessReport) and [TMECH12]'s walking test
with a person on the bench (a WalkingTest: Figs. 11, 14, 15, 16); they draw, never simulate."""

from __future__ import annotations

import numpy as np

from ..analysis.montecarlo import RobustnessReport
from ..analysis.walking import WalkingTest
from .mplfig import finish, subplots


def fig_monte_carlo(rep: RobustnessReport, ax=None):
    """RMS torque error of every Monte Carlo sample (sine and walking) against each drawn quantity.

    One column per sampled quantity (worm friction mu, I_E error, current lag, friction scale);
    rows: sine and walking desired torque. Unstable samples are drawn as red crosses; the worst
    walking sample is circled.

    >>> samples = tuple({"mu": 0.2 + 0.01 * i, "ie_scale": 1.0, "current_lag_s": 1e-4,
    ...                  "friction_scale": 1.0, "sine_rms_error_Nm": 0.01, "walking_rms_error_Nm": 0.08,
    ...                  "stable": 1.0} for i in range(3))
    >>> rep = RobustnessReport(n_samples=3, n_stable=3, fraction_stable=1.0, n_linear_stable=3,
    ...     sine_rms_error_Nm=(0.01,) * 3, walking_rms_error_Nm=(0.08,) * 3, sine_rms_desired_Nm=0.7,
    ...     walking_rms_desired_Nm=0.4, sine_rms_error_median_Nm=0.01, walking_rms_error_median_Nm=0.08,
    ...     worst_sine_rms_error_Nm=0.01, worst_walking_rms_error_Nm=0.08, worst_sample=samples[0],
    ...     samples=samples, ranges={"mu": (0.2, 0.3)}, executor="local", wall_time_s=1.0,
    ...     samples_per_s=3.0)
    >>> len(fig_monte_carlo(rep).axes)
    8
    """
    keys = [("mu", "worm friction mu", 1.0), ("ie_scale", "I_E: design / true", 1.0),
            ("current_lag_s", "current lag [ms]", 1e3), ("friction_scale", "friction scale", 1.0)]
    rows = [("sine_rms_error_Nm", f"sine: RMS error [N m]\n(desired {rep.sine_rms_desired_Nm:.3g} RMS)"),
            ("walking_rms_error_Nm",
             f"walking: RMS error [N m]\n(desired {rep.walking_rms_desired_Nm:.3g} RMS)")]
    own = ax is None
    fig, axes = subplots(ax, 2, len(keys), column="full", height=4.6, sharey="row", squeeze=False)
    stable = np.array([bool(s.get("stable", 1.0)) for s in rep.samples])
    worst = max(range(len(rep.samples)), key=lambda i: rep.samples[i].get("walking_rms_error_Nm", 0.0))
    for j, (key, label, scale) in enumerate(keys):
        x = np.array([s.get(key, np.nan) for s in rep.samples], dtype=float) * scale
        for i, (ykey, ylabel) in enumerate(rows):
            ax = axes[i][j]
            y = np.array([s.get(ykey, np.nan) for s in rep.samples], dtype=float)
            ax.plot(x[stable], y[stable], ".", color="tab:blue", ms=4, label="stable")
            if (~stable).any():
                ax.plot(x[~stable], y[~stable], "x", color="tab:red", label="unstable")
            if i == 1:
                ax.plot([x[worst]], [y[worst]], "o", mfc="none", mec="k", ms=9, label="worst walk")
                ax.set_xlabel(label)
            if j == 0:
                ax.set_ylabel(ylabel)
            ax.grid(True, alpha=0.3)
    fig.legend(*axes[1][0].get_legend_handles_labels(), loc="lower center", ncol=3)   # below the axes
    fig.suptitle(f"Monte Carlo on the bench: {rep.n_stable}/{rep.n_samples} stable, "
                 f"worst RMS error sine {rep.worst_sine_rms_error_Nm:.3g} N m, "
                 f"walking {rep.worst_walking_rms_error_Nm:.3g} N m ({rep.executor})", fontsize=10)
    return finish(fig, own, rect=(0, 0.07, 1, 1))


def _walk_title(rep: WalkingTest) -> str:
    lock = "self-locking" if rep.worm_friction_mu >= rep.worm_lock_friction and rep.directional_worm else "back-drivable"
    return (f"person {rep.person.name}, worm mu = {rep.worm_friction_mu:.3g} ({lock}), walk "
            f"{rep.slow_down:g}x slower, {rep.duration_s:.0f} s")


def fig_walking_error(rep: WalkingTest, ax=None):
    """Desired and output torque over two strides, per controller, with the RMS errors
    [TMECH12 Fig. 14]."""
    own = ax is None
    n = len(rep.runs)
    fig, axes = subplots(ax, n, 1, column="full", height=2.3 * n + 0.7, sharex=True, squeeze=False)
    for a, r in zip(axes[:, 0], rep.runs):
        t = np.asarray(r.excerpt_t_s)
        a.plot(t, r.excerpt_tau_d_Nm, "k-", lw=1, label="tau_D (fictitious gain)")
        a.plot(t, r.excerpt_tau_o_Nm, "C0--", lw=1, label="tau_O")
        a.set_ylabel("torque [N m]")
        a.set_title(f"{r.controller}: RMS error {r.rms_error_pct:.2f} % ({r.rms_error_lowpass_pct:.2f} % "
                    f"after 8 rad/s low-pass) [paper, PID + Q: {rep.paper['rms_error_pct']:g} % "
                    f"({rep.paper['rms_error_lowpass_pct']:g} %)]")
        a.grid(True, alpha=0.3)
    axes[0, 0].legend()
    axes[-1, 0].set_xlabel("time [s]")
    fig.suptitle(f"Walking test [TMECH12 Fig. 14]: {_walk_title(rep)}", fontsize=9)
    return finish(fig, own)


def _per_run(rep: WalkingTest, ax, values, ylabel, title, w=lambda r: r.sensitivity_w_rad_s, style=".-"):
    own = ax is None
    fig, a = subplots(ax, column="half", height=3.8)
    for i, r in enumerate(rep.runs):
        a.semilogx(w(r), values(r), f"C{i}{style}", label=r.controller)
    a.set_xlabel("frequency [rad/s]")
    a.set_ylabel(ylabel)
    a.grid(True, which="both", alpha=0.3)
    a.legend()
    a.set_title(title, fontsize=9)
    return finish(fig, own)


def fig_walking_sensitivity(rep: WalkingTest, ax=None):
    """|E/tau_D| from the Fourier coefficients over the strides, per controller [TMECH12 Fig. 15]."""
    def label(r):
        if r.sensitivity_bandwidth_rad_s is None:
            return f"above {r.sensitivity_top_rad_s:.3g}"
        return f"{r.sensitivity_bandwidth_rad_s:.3g}"
    title = ("Torque sensitivity while walking [TMECH12 Fig. 15]\n-3 dB point [rad/s]: "
             + ", ".join(f"{r.controller} {label(r)}" for r in rep.runs)
             + "; paper: PID 12.6, PID + Q 126")
    return _per_run(rep, ax, lambda r: r.sensitivity_db, "|E / tau_D| [dB]", title)


def fig_walking_angle_error(rep: WalkingTest, ax=None):
    """|E / theta_L|, knee angle to torque error, per controller [TMECH12 Fig. 16]."""
    return _per_run(rep, ax, lambda r: r.angle_to_error_db, "|E / theta_knee| [dB re 1 N m/rad]",
                    "Knee angle to torque error while walking [TMECH12 Fig. 16]")


def fig_walking_impedance(rep: WalkingTest, ax=None):
    """Output impedance |G*_HO| at the walk's worm friction, per controller [TMECH12 Fig. 11]."""
    return _per_run(rep, ax, lambda r: r.impedance_db, "|G*_HO| [dB]",
                    f"Output impedance, mu = {rep.worm_friction_mu:.3g} [TMECH12 Fig. 11]",
                    w=lambda r: r.impedance_w_rad_s, style="-")

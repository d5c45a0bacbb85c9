"""Figures of the Monte Carlo robustness analysis (draw from a RobustnessReport; never simulate)."""

from __future__ import annotations

import numpy as np

from ..analysis.montecarlo import RobustnessReport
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

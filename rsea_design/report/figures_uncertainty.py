"""Figures of the uncertainty stage (draw from an UncertaintyWeight; never fit)."""

from __future__ import annotations

import re
from pathlib import PurePath

import numpy as np

from ..units import db
from .mplfig import finish, subplots


def short_source(text: str, i: int) -> str:
    """A legend label of an experiment: its file name without folder or extension, plus any
    trailing description (``/a/b/frf_0.2Nm.csv (amplitude_Nm 0.2)`` -> ``frf_0.2Nm (amplitude_Nm 0.2)``).

    >>> short_source("/data/logs/closed_loop_frf_0.2Nm.csv (amplitude_Nm 0.2)", 0)
    'closed_loop_frf_0.2Nm (amplitude_Nm 0.2)'
    >>> short_source("", 2)
    'experiment 3'
    """
    if not text:
        return f"experiment {i + 1}"
    path, sep, rest = str(text).partition(" (")
    return PurePath(path).stem + (f" ({rest}" if sep else "")


def fig_uncertainty_weight(weight, ax=None, n_dense: int = 400):
    """Pointwise uncertainties of each experiment, their envelope at the measured lines W was
    fitted to (open: lines the fit weighted down) and |W(jw)| [TMECH12 Fig. 10a].

    Parameters
    ----------
    weight : UncertaintyWeight
        The fitted weight (holds the envelope and the per-experiment uncertainties).
    ax : matplotlib Axes, optional
        Draw into this axes (default: a new figure).
    n_dense : int
        Points of the dense |W| curve (log spaced over the measured band, half a decade
        beyond it on each side).

    Returns
    -------
    matplotlib.figure.Figure

    >>> from rsea_design.uncertainty import fit_weight
    >>> w = np.logspace(0, 2, 20)
    >>> fig = fig_uncertainty_weight(fit_weight((w, 0.01 * w), order=1))
    >>> len(fig.axes[0].lines) >= 3
    True
    """
    own = ax is None
    fig, ax = subplots(ax, column="full", height=5.2)
    w = np.asarray(weight.w, dtype=float)
    many = len(weight.pointwise) > 8
    for i, row in enumerate(weight.pointwise):
        label = None
        if not many:
            src = short_source(weight.sources[i] if i < len(weight.sources) else "", i)
            amp = re.search(r"amplitude_Nm ([0-9.eE+-]+)", src)
            label = f"{amp.group(1)} N m" if amp else src
        elif i == 0:
            label = f"{len(weight.pointwise)} experiments"
        ax.semilogx(w, db(row, floor=1e-300), ".", ms=3, alpha=0.6, color=f"C{i % 10}" if not many else "0.55",
                    label=label)
    env = db(weight.envelope, floor=1e-300)
    ax.semilogx(w, env, "k-", lw=1.0)
    rho = np.asarray(weight.weights, dtype=float) if len(weight.weights) == w.size else np.ones(w.size)
    full = rho >= 0.999
    ax.semilogx(w[full], env[full], "ko", ms=4, label=f"envelope at the {w.size} lines fitted"
                + (" (full weight)" if not full.all() else ""))
    if not full.all():
        ax.semilogx(w[~full], env[~full], "o", ms=4, mfc="white", mec="k",
                    label="lines weighted down in the fit")
    wd = np.logspace(np.log10(w[0]) - 0.5, np.log10(w[-1]) + 0.5, int(n_dense))
    ax.semilogx(wd, db(weight.magnitude(wd), floor=1e-300), "r-", lw=2,
                label=f"|W|, order {weight.order}, mean excess {weight.mean_excess_db:.2f} dB")
    ax.axhline(0.0, color="0.3", lw=0.8, ls=":")
    ax.axvspan(wd[0], w[0], color="0.92", lw=0, label="outside the measured band")
    ax.axvspan(w[-1], wd[-1], color="0.92", lw=0)
    ax.set_xlim(wd[0], wd[-1])
    ax.set_xlabel("frequency [rad/s]")
    ax.set_ylabel("magnitude [dB]")
    ax.set_title(f"Multiplicative uncertainty |G/G_nom - 1| (nominal: {weight.nominal})")
    ax.legend(loc="upper center", bbox_to_anchor=(0.5, -0.16), ncol=2)
    return finish(fig, own)


def fig_uncertainty_order_scan(weight, ax=None):
    """Mean and max excess against the order (from ``order="auto"``'s ``order_scan``).

    >>> from rsea_design.uncertainty import UncertaintyWeight
    >>> fig = fig_uncertainty_order_scan(UncertaintyWeight((1.0,), (1.0, 1.0), 1, 0.0, 1.0, 2.0,
    ...     (1.0,), (0.5,), order_scan=((1.0, 1.0, 2.0, 0.1), (2.0, 0.5, 1.0, 0.2))))
    >>> len(fig.axes[0].lines)
    2
    """
    own = ax is None
    fig, ax = subplots(ax, column="half", height=4.1)
    scan = np.asarray(weight.order_scan, dtype=float).reshape(-1, 4)
    ax.plot(scan[:, 0], scan[:, 1], "o-", label="mean excess")
    ax.plot(scan[:, 0], scan[:, 2], "s--", label="max excess")
    ax.set_xlabel("order of W")
    ax.set_ylabel("excess over the envelope [dB]")
    ax.grid(True, alpha=0.3)
    ax.legend()
    return finish(fig, own)

"""Figures without pyplot: a :class:`matplotlib.figure.Figure` made directly, or the caller's axes.

A ``Figure`` created directly needs no backend (it is drawn by whatever canvas saves
or displays it), so nothing here switches the backend: inline figures in a notebook
keep working, and the report saves with matplotlib's Agg/SVG canvases on its own.

>>> fig, ax = subplots(figsize=(3, 2))
>>> type(fig).__name__, fig is ax.figure
('Figure', True)
>>> fig2, ax2 = subplots(ax=ax)
>>> fig2 is fig and ax2 is ax
True
"""

from __future__ import annotations

from typing import Any

import numpy as np
from matplotlib.figure import Figure

__all__ = ["finish", "first_axes", "subplots"]


def first_axes(ax: Any):
    """The first Axes of an Axes, a sequence or an array of them."""
    if hasattr(ax, "figure") and not isinstance(ax, np.ndarray):
        return ax
    return np.asarray(ax, dtype=object).flat[0]


def subplots(ax: Any = None, nrows: int = 1, ncols: int = 1, figsize=(6.4, 4.2), **kw):
    """``(figure, axes)``: the figure of ``ax`` and ``ax`` itself, or a new pyplot-free figure.

    Parameters
    ----------
    ax : Axes, sequence or array of Axes, optional
        Axes to draw into (as many as the figure needs, in the shape it would create).
    nrows, ncols, figsize, **kw
        For a new figure: :meth:`matplotlib.figure.Figure.subplots` arguments.
    """
    if ax is not None:
        return first_axes(ax).figure, ax
    fig = Figure(figsize=figsize)
    return fig, fig.subplots(nrows, ncols, **kw)


def finish(fig, own: bool) -> Any:
    """Tight layout when the figure is ours (not the caller's); returns the figure."""
    if own:
        fig.tight_layout()
    return fig

"""Figures without pyplot: a :class:`matplotlib.figure.Figure` made directly, or the caller's axes;
and the one figure style of the report.

The style: a figure is as wide as the report column it is shown in (:data:`COLUMN_IN`:
``"half"``, two side by side on a wide screen, or ``"full"``, still shown at its own size in
an 800 px window), shown at its own size (1 in = 96 CSS px), every text at least
:data:`MIN_FONT_PT` (titles :data:`TITLE_FONT_PT`), legends inside or below their axes, and
the same grid on every axes (:func:`finish` applies it to a figure of ours).

A ``Figure`` created directly needs no backend (it is drawn by whatever canvas saves
or displays it), so nothing here switches the backend: inline figures in a notebook
keep working, and the report saves with matplotlib's Agg/SVG canvases on its own.

>>> fig, ax = subplots(height=2)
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

__all__ = ["COLUMN_IN", "MIN_FONT_PT", "TITLE_FONT_PT", "finish", "first_axes", "style", "subplots"]

#: figure width [in] per report column: half (two side by side within the page's 72em) and
#: full (within an 800 px window: 7.2 in = 691 CSS px)
COLUMN_IN = {"half": 5.2, "full": 7.2}

#: smallest text of a figure shown at its own size [pt], and of titles
MIN_FONT_PT = 9.0
TITLE_FONT_PT = 10.0

#: the grid of every axes (minor lines, fainter, on a log axis)
GRID = {"major": {"alpha": 0.35, "lw": 0.6}, "minor": {"alpha": 0.15, "lw": 0.4}}


def first_axes(ax: Any):
    """The first Axes of an Axes, a sequence or an array of them."""
    if hasattr(ax, "figure") and not isinstance(ax, np.ndarray):
        return ax
    return np.asarray(ax, dtype=object).flat[0]


def subplots(ax: Any = None, nrows: int = 1, ncols: int = 1, column: str = "half",
             height: float = 3.6, **kw):
    """``(figure, axes)``: the figure of ``ax`` and ``ax`` itself, or a new pyplot-free figure.

    Parameters
    ----------
    ax : Axes, sequence or array of Axes, optional
        Axes to draw into (as many as the figure needs, in the shape it would create).
    nrows, ncols, **kw
        For a new figure: :meth:`matplotlib.figure.Figure.subplots` arguments.
    column : {"half", "full"}
        The report column a new figure is drawn for: its width (:data:`COLUMN_IN`).
    height : float
        Its height [in].
    """
    if ax is not None:
        return first_axes(ax).figure, ax
    fig = Figure(figsize=(COLUMN_IN[column], height))
    return fig, fig.subplots(nrows, ncols, **kw)


def style(fig) -> Any:
    """The report's style on ``fig``: no text below :data:`MIN_FONT_PT`, axes titles at
    :data:`TITLE_FONT_PT`, the same grid on every axes with ticks (:data:`GRID`).

    >>> fig, ax = subplots()
    >>> _ = ax.set_title("t"); _ = ax.text(0, 0, "small", fontsize=5)
    >>> _ = style(fig)
    >>> min(t.get_fontsize() for t in fig.findobj(lambda a: hasattr(a, "get_fontsize")))
    9.0
    >>> ax.title.get_fontsize()
    10.0
    """
    titles = {a.title for a in fig.axes} | {getattr(a, "_left_title", None) for a in fig.axes}
    for t in fig.findobj(lambda a: hasattr(a, "get_fontsize") and hasattr(a, "set_fontsize")):
        if t in titles:
            t.set_fontsize(TITLE_FONT_PT)
        elif t.get_fontsize() < MIN_FONT_PT:
            t.set_fontsize(MIN_FONT_PT)
    for a in fig.axes:
        if not (a.get_xticks().size or a.get_yticks().size):
            continue          # an inset without ticks: no grid
        a.grid(True, which="major", **GRID["major"])
        if "log" in (a.get_xscale(), a.get_yscale()):
            a.grid(True, which="minor", **GRID["minor"])
    return fig


def finish(fig, own: bool, rect=None) -> Any:
    """The report's style (:func:`style`) and a tight layout (within ``rect``, figure fractions
    (left, bottom, right, top): room for a figure legend) when the figure is ours (not the
    caller's axes); returns the figure."""
    if own:
        style(fig)
        fig.tight_layout(**({"rect": rect} if rect is not None else {}))
    return fig

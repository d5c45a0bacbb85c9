"""A result in a notebook: its table (HTML and Markdown) and its figure, the report's own.

:meth:`rsea_design.results.Result._repr_html_`, ``_repr_markdown_`` and
:meth:`~rsea_design.results.Result.plot` come here (the results module is a leaf of the
pipeline: it looks this module up by its one fixed name, as it looks up the result modules).
The table is the report's (:func:`rsea_design.report.html.flatten`: one row a scalar field,
nested results by dotted name, long sequences summarized), with each row's value +- its
standard error, its unit (:func:`rsea_design.units.field_unit`, from the field name) and, above
the rows, the transfer functions the result holds written out (``Q(s) = 2500 / (s^2 + ...)``)
and its verdict when it has one. The figure is the one the report draws of that result
(:data:`PLOTS`), into the axes given.

>>> from rsea_design.synthesis.closed_loop import PidGains
>>> print(markdown_table(PidGains(5.0, 25.1, 0.251)))
**PidGains**: PID gains of the cRSEA torque loop: K_P [1], K_I [1/s], K_D [s].
<BLANKLINE>
| field | value | unit |
|---|---|---|
| KP | 5 | 1 |
| KI | 25.1 | 1/s |
| KD | 0.251 | s |
"""

from __future__ import annotations

import dataclasses
import html
import importlib
import inspect
from typing import Any

from .report.html import flatten, fmt, poly
from .results import Result, type_name
from .units import field_unit

#: the figure ``.plot()`` draws of each result type (``module:QualName`` -> the report's
#: ``figures_<stage>`` module and function): the report's own figure of that result
PLOTS: dict[str, tuple[str, str]] = {
    "rsea_design.identify.friction:FrictionFit": ("figures_identify", "fig_friction_law"),
    "rsea_design.identify.friction_map:FrictionMapFit": ("figures_identify", "fig_friction_map"),
    "rsea_design.identify.inertia:InertiaFit": ("figures_identify", "fig_open_loop_frf"),
    "rsea_design.identify.inertia:TwoMassFit": ("figures_identify", "fig_two_mass"),
    "rsea_design.identify.spring:SpringFit": ("figures_identify", "fig_spring"),
    "rsea_design.uncertainty.weight:UncertaintyWeight": ("figures_uncertainty",
                                                         "fig_uncertainty_weight"),
    "rsea_design.synthesis.qfilter:TorqueController": ("figures_synthesis", "fig_margin"),
    "rsea_design.analysis.discrete:DiscreteCheck": ("figures_discrete_check", "fig_pole_modulus"),
    "rsea_design.analysis.montecarlo:RobustnessReport": ("figures_analysis", "fig_monte_carlo"),
    "rsea_design.analysis.walking:WalkingTest": ("figures_analysis", "fig_walking_error"),
    "rsea_design.smc.design:SmcDesign": ("figures_smc", "fig_walking_traces"),
    "rsea_design.study.sweep:SweepResult": ("figures_sweep", "fig_bandwidth_and_error"),
}

#: the longest value shown in a cell (characters)
_MAX_CELL = 120
#: the name a transfer function goes by, from the stem of its ``<stem>num``/``<stem>den`` fields
_TF_NAMES = {"q_": "Q", "q_cont_": "Q", "weight_": "W", "two_stage_q_": "Q (two-stage)", "": ""}
#: a result's own ``num``/``den`` by its class: W(s) of the uncertainty, C(z) of the PID
_OWN_TF = {"UncertaintyWeight": "W", "DiscretePid": "PID"}


def figure_function(result: Result):
    """The report's figure function of ``result``'s type (``None``: the report draws none)."""
    entry = PLOTS.get(type_name(type(result)))
    if entry is None:
        return None
    return getattr(importlib.import_module(f"rsea_design.report.{entry[0]}"), entry[1])


def plot(result: Result, ax=None, **kw):
    """``result``'s figure as the report draws it, into ``ax`` (the figure's own axes when
    None); ``kw`` go to the figure function (e.g. ``frfs=`` for the margin figure). Returns the
    ``matplotlib.figure.Figure``; ``ValueError`` when the report draws no figure of the type or
    the result holds nothing that figure draws."""
    fn = figure_function(result)
    if fn is None:
        drawn = ", ".join(sorted(k.rpartition(":")[2] for k in PLOTS))
        raise ValueError(f"{type(result).__name__}.plot: the report draws no figure of this "
                         f"result type; it draws {drawn}")
    fig = fn(result, ax=ax, **kw)
    if fig is None:
        raise ValueError(f"{type(result).__name__}.plot: {fn.__name__} has nothing to draw in "
                         "this result")
    return fig


# ---------------------------------------------------------------------------------------------
# the table


def transfer_functions(result: Any, prefix: str = "") -> list[tuple[str, str, str]]:
    """``(path, name, text)`` of every transfer function in ``result``: its numerator and
    denominator fields written out in s (or z: a ``_z`` name, or a result with a sample time)."""
    if not dataclasses.is_dataclass(result):
        return []
    names = {f.name for f in dataclasses.fields(result)}
    out = []
    for f in dataclasses.fields(result):
        value = getattr(result, f.name)
        for tail in ("num", "num_z"):
            if not f.name.endswith(tail) or f.name.replace(tail, tail.replace("num", "den"),
                                                           1) not in names:
                continue
            den = getattr(result, f.name[:len(f.name) - len(tail)] + tail.replace("num", "den"))
            stem = f.name[:len(f.name) - len(tail)]
            if not (value and den and all(isinstance(c, (int, float)) for c in (*value, *den))):
                continue
            var = "z" if tail.endswith("_z") or "ts_s" in names else "s"
            label = _TF_NAMES.get(stem, stem.rstrip("_")) or _OWN_TF.get(type(result).__name__,
                                                                          "G")
            text = f"({poly(value, var)}) / ({poly(den, var)})"
            out.append((prefix + f.name, f"{label}({var})", text))
        if isinstance(value, Result):
            out += transfer_functions(value, f"{prefix}{f.name}.")
    return out


def verdict(result: Any) -> str:
    """The result's own verdict, when it has one: a ``verdict`` text, else its pass/fail."""
    v = getattr(result, "verdict", None)
    if isinstance(v, str) and v:
        return v
    if v is not None and not callable(v) and not isinstance(v, str):
        return str(v)
    for name in ("passed", "ok", "all_stable"):
        flag = getattr(result, name, None)
        if isinstance(flag, bool):
            return f"{name.replace('_', ' ')}: {'yes' if flag else 'NO'}"
    return ""


def rows(result: Result) -> list[tuple[str, str, str]]:
    """``(field, value +- standard error, unit)`` of each scalar field, as the report flattens
    them; the numerators and denominators written out above are left out."""
    tf_fields = set()
    for path, _, _ in transfer_functions(result):
        stem, _, last = path.rpartition(".")
        pre = f"{stem}." if stem else ""
        tf_fields |= {pre + last, pre + last.replace("num", "den", 1)}
    out = []
    for path, value, se in flatten(result):
        if path in tf_fields:
            continue
        text = fmt(value)
        if len(text) > _MAX_CELL:
            text = text[:_MAX_CELL - 3] + "..."
        if se is not None:
            text += f" ± {fmt(se)}"
        out.append((path, text, field_unit(path)))
    return out


def _title(result: Result) -> str:
    doc = (inspect.getdoc(type(result)) or "").split("\n\n")[0].replace("\n", " ").strip()
    if doc.startswith(type(result).__name__ + "("):     # the dataclass's own: its signature
        return ""
    if doc and not doc.endswith("."):
        doc += "."
    return doc


def html_table(result: Result) -> str:
    """The result as an HTML table: title, verdict, transfer functions, then the field rows."""
    esc = html.escape
    head = [f"<b>{esc(type(result).__name__)}</b>"]
    if _title(result):
        head.append(f": {esc(_title(result))}")
    v = verdict(result)
    if v:
        head.append(f"<br><b>verdict: {esc(v)}</b>")
    for path, name, text in transfer_functions(result):
        head.append(f"<br><code>{esc(name)} = {esc(text)}</code> <small>({esc(path)})</small>")
    body = "".join(f"<tr><td style='text-align:left'><code>{esc(p)}</code></td>"
                   f"<td style='text-align:right'>{esc(val)}</td>"
                   f"<td style='text-align:left'>{esc(u)}</td></tr>" for p, val, u in rows(result))
    return (f"<table><caption style='text-align:left'>{''.join(head)}</caption>"
            "<tr><th style='text-align:left'>field</th><th>value</th>"
            f"<th style='text-align:left'>unit</th></tr>{body}</table>")


def _md(text: str) -> str:
    return str(text).replace("|", "\\|").replace("\n", " ")


def markdown_table(result: Result) -> str:
    """The result as Markdown: title, verdict, transfer functions, then a table of the fields."""
    out = [f"**{type(result).__name__}**" + (f": {_title(result)}" if _title(result) else "")]
    v = verdict(result)
    if v:
        out += ["", f"verdict: **{_md(v)}**"]
    tfs = transfer_functions(result)
    if tfs:
        out += [""] + [f"- `{name} = {text}` ({path})" for path, name, text in tfs]
    out += ["", "| field | value | unit |", "|---|---|---|"]
    out += [f"| {_md(p)} | {_md(val)} | {_md(u)} |" for p, val, u in rows(result)]
    return "\n".join(out)

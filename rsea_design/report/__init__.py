"""Figures and the HTML report, drawn from stage results (never recomputing a design).

Each stage keeps its figures in ``rsea_design/report/figures_<stage>.py`` as
functions ``fig_<name>(result, ...) -> matplotlib.figure.Figure`` (or ``None`` when the
result has nothing that figure draws, e.g. a sweep without torque-loop points). The first
parameter is the result drawn: annotated with its ``Result`` class, or
unannotated for every result of the module's stage; further parameters are
filled by annotation or by name (``frfs``, ``params``, ``weight``), see
:func:`_plan_calls`. :func:`collect_figures` finds every such function and calls it with the
matching results of a study; :func:`build_report` rebuilds ``DIR/figures/``
and ``DIR/report.html`` from ``DIR/results.json`` alone (the same code path
``rsea-design run`` and ``rsea-design report DIR`` use).

Importing this package does not import matplotlib, and nothing here switches the pyplot
backend: the figure functions build :class:`matplotlib.figure.Figure` objects directly
(:mod:`rsea_design.report.mplfig`), which save through matplotlib's own PNG and SVG canvases.
A function with ``in_report = False`` is left out of the report (still callable).
"""

from __future__ import annotations

import dataclasses
import importlib
import inspect
import io
import pkgutil
import re
import sys
import typing
from pathlib import Path
from typing import Any

from .. import progress
from ..atomic import atomic_write, check_outputs, output_folder
from ..document import load_results, results_path
from ..results import Result
from .html import render_html

__all__ = ["FigureFile", "ReportFiles", "build_report", "caption", "collect_figures",
           "figure_functions", "report_outputs"]


@dataclasses.dataclass
class FigureFile:
    """One drawn figure: its name, the stage it belongs to, its files and PNG bytes."""

    name: str
    stage: str
    title: str
    png: bytes
    svg: str | None
    paths: list[Path]
    error: str | None = None
    #: the width it is shown at [CSS px]: its own size, 1 in = 96 px (the report's style)
    width_px: int = 0


@dataclasses.dataclass
class ReportFiles:
    """What :func:`build_report` wrote."""

    html_path: Path
    figures: list[Path]
    figure_errors: list[str]


def figure_functions() -> list[tuple[str, Any]]:
    """Every ``fig_*`` function of the ``figures_<stage>`` modules: ``(module stage, function)``."""
    out = []
    for info in sorted(pkgutil.iter_modules(__path__), key=lambda i: i.name):
        if not info.name.startswith("figures_"):
            continue
        mod = importlib.import_module(f"{__name__}.{info.name}")
        for name, fn in sorted(vars(mod).items()):
            if name.startswith("fig_") and inspect.isfunction(fn) and fn.__module__ == mod.__name__ \
                    and getattr(fn, "in_report", True):
                out.append((info.name[len("figures_"):], fn))
    return out


def _params(fn) -> list[tuple[str, Any, bool]]:
    """(name, annotated Result classes or None, required) of the positional/keyword parameters."""
    try:
        hints = typing.get_type_hints(fn)
    except Exception:  # noqa: BLE001 - unresolvable annotations: treat as unannotated
        hints = {}
    out = []
    for p in inspect.signature(fn).parameters.values():
        if p.kind in (p.VAR_POSITIONAL, p.VAR_KEYWORD):
            continue
        tp = hints.get(p.name)
        classes = tuple(c for c in (typing.get_args(tp) or (tp,))
                        if isinstance(c, type) and issubclass(c, Result))
        # annotated with no Result class (fig_log's Log): () takes no result
        out.append((p.name, classes if tp is not None else None, p.default is inspect.Parameter.empty))
    return out


def _extra(name: str, results: dict[str, Result]):
    """Data a figure may ask for by parameter name (measured FRFs, the parameter set, W)."""
    if name == "frfs" and "identify.frf" in results:
        frfs = results["identify.frf"]
        return frfs.to_frfs() if hasattr(frfs, "to_frfs") else None
    if name == "params" and "actuator" in results:
        return results["actuator"]
    if name == "weight" and "uncertainty" in results:
        return results["uncertainty"]
    if name == "paper_q" and "synthesis.paper_q" in results:   # drawn over our Q
        return results["synthesis.paper_q"]
    if name == "mu" and "plant" in results:      # the verification plant's worm friction
        return float(results["plant"].worm_friction_mu)
    return None


def _plan_calls(module_stage: str, fn, results: dict[str, Result]) -> list[tuple[str, list, dict]]:
    """The calls to make: ``(stage of the first argument, args, kwargs)`` per matching result.

    The first parameter takes each result of its annotated class or, unannotated, each
    result of the module's stage (``figures_synthesis`` -> ``synthesis``, ``synthesis.*``).
    Further parameters: an annotated one takes the single result of its class; by name,
    ``frfs`` (the study's measured FRFs), ``params`` (the parameter set), ``weight``
    (W) and ``mu`` (the plant stage's worm friction); a required one that cannot be filled drops the figure.
    """
    params = _params(fn)
    if not params:
        return []
    name0, classes0, _ = params[0]
    if classes0 == ():
        return []
    if classes0 is None:
        first = [(n, r) for n, r in results.items()
                 if n == module_stage or n.startswith(module_stage + ".")]
    else:
        first = [(n, r) for n, r in results.items() if isinstance(r, classes0)]
    kwargs = {}
    for name, classes, required in params[1:]:
        value = None
        if classes is not None:
            c = [r for r in results.values() if isinstance(r, classes)]
            value = c[0] if len(c) == 1 else None
        if value is None:
            value = _extra(name, results)
        if value is None:
            if required:
                return []
            continue
        kwargs[name] = value
    return [(n, [r], kwargs) for n, r in first]


_RST = ((re.compile(r":[a-z]+:`~([^`]+)`"), lambda m: m.group(1).rpartition(".")[2]),
        (re.compile(r":[a-z]+:`([^`]+)`"), r"\1"), (re.compile(r"``([^`]+)``"), r"\1"),
        (re.compile(r"`([^`]+)`"), r"\1"))


def caption(fn) -> str:
    """A figure's caption: the first paragraph of its docstring as one sentence, RST roles and
    literals reduced to their text, ending with a full stop.

    >>> def fig_x():
    ...     '''Margin of :class:`~a.Q` with ``W``
    ...     over the band.
    ...
    ...     >>> more'''
    >>> caption(fig_x)
    'Margin of Q with W over the band.'
    """
    doc = inspect.getdoc(fn) or fn.__name__
    para = []
    for line in doc.splitlines():
        if not line.strip() or line.lstrip().startswith(">>>"):
            break
        para.append(line.strip())
    text = " ".join(para)
    for pat, rep in _RST:
        text = pat.sub(rep, text)
    text = text[:1].upper() + text[1:]
    return text if text.endswith((".", "?", "!")) else text + "."


def collect_figures(results: dict[str, Result], formats=("png", "svg"), out_dir: Path | None = None,
                    dpi: int = 200) -> list[FigureFile]:
    """Draw every figure that the study's results allow.

    Parameters
    ----------
    results : dict
        Stage name -> result (as rebuilt from ``results.json``).
    formats : sequence of {"png", "svg"}
        Files written per figure (PNG is always drawn, to embed in the HTML).
    out_dir : Path, optional
        Where ``<stage>-<name>.<ext>`` files go; none: nothing written.
    dpi : int
        PNG resolution.

    Returns
    -------
    list of FigureFile
        One per drawn figure (``title``: its caption, see :func:`caption`); a figure
        function that raises gives an entry with
        ``error`` set (the report shows it), never a silent gap.
    """
    figs: list[FigureFile] = []
    plan = [(fn, call) for module_stage, fn in figure_functions()
            for call in _plan_calls(module_stage, fn, results)]
    for fn, (stage, args, kwargs) in progress.iterate(plan, "report figures", unit="figure"):
        name = f"{stage.replace('.', '-')}-{fn.__name__[4:]}"
        title = caption(fn)
        try:
            fig = fn(*args, **kwargs)
        except Exception as err:  # noqa: BLE001 - a broken figure is reported, not fatal
            figs.append(FigureFile(name, stage, title, b"", None, [],
                                   error=f"{fn.__module__}.{fn.__name__}: "
                                         f"{type(err).__name__}: {err}"))
            continue
        if fig is None:                 # nothing of this kind in the result
            continue
        buf = io.BytesIO()
        fig.savefig(buf, format="png", dpi=dpi, bbox_inches="tight")
        png = buf.getvalue()
        svg = None
        if "svg" in formats:
            sbuf = io.StringIO()
            # a fixed salt for the SVG's element ids (else random per process), so a rebuilt
            # report is byte-identical to the first; matplotlib is imported here, not at the
            # top, so that importing the report (the study runner, sweep workers) stays without it
            import matplotlib

            with matplotlib.rc_context({"svg.hashsalt": "rsea-design"}):
                fig.savefig(sbuf, format="svg", bbox_inches="tight", metadata={"Date": None})
            svg = sbuf.getvalue()
        if "matplotlib.pyplot" in sys.modules:   # a figure made with pyplot: release it
            sys.modules["matplotlib.pyplot"].close(fig)
        paths = []
        if out_dir is not None:
            if "png" in formats:
                paths.append(atomic_write(out_dir / f"{name}.png", png))
            if svg is not None:
                paths.append(atomic_write(out_dir / f"{name}.svg", svg))
        width_px = round(int.from_bytes(png[16:20], "big") / dpi * 96)   # PNG header: width
        figs.append(FigureFile(name, stage, title, png, svg, paths, width_px=width_px))
    return figs


def report_outputs(out_dir: str | Path) -> list[Path]:
    """What :func:`build_report` writes or removes in ``out_dir``: ``report.html``,
    ``figures/`` and the figure files already in it (replaced, or removed when no longer
    drawn); :func:`rsea_design.atomic.check_outputs` refuses any that is a link."""
    out = Path(out_dir)
    fig_dir = out / "figures"
    old = [] if fig_dir.is_symlink() or not fig_dir.is_dir() else \
        sorted([*fig_dir.glob("*.png"), *fig_dir.glob("*.svg")])
    return [out / "report.html", fig_dir, *old]


def build_report(out_dir: str | Path, exported: list[Path] | None = None) -> ReportFiles:
    """Rebuild ``figures/`` and ``report.html`` in ``out_dir`` from its ``results.json``.

    Nothing is recomputed: the results are rebuilt from JSON and handed to the
    figure functions and the HTML template.

    Parameters
    ----------
    out_dir : str or Path
        A folder written by ``rsea-design run``.
    exported : list of Path, optional
        Files the export stage wrote (listed in the report); default: those that
        ``results.json`` lists under ``exported`` and that exist in ``out_dir``.

    Returns
    -------
    ReportFiles
    """
    out = Path(out_dir)
    # the one output rule before anything is drawn
    check_outputs(report_outputs(out), [results_path(out)], root=out)
    fig_dir = out / "figures"
    doc, results = load_results(out)
    rep_cfg = (doc.get("config") or {}).get("report") or {}
    formats = tuple(rep_cfg.get("formats") or ("png", "svg"))
    figs = collect_figures(results, formats=formats, out_dir=output_folder(out, "figures")) \
        if rep_cfg.get("figures", True) else []
    if exported is None:
        exported = [out / n for n in doc.get("exported", []) if (out / n).exists()]
    html = render_html(doc, results, figs, exported=[Path(p).name for p in exported], base=out)
    html_path = atomic_write(out / "report.html", html, root=out)
    paths = [p for f in figs for p in f.paths]
    if fig_dir.is_dir():   # a figure no longer drawn (e.g. smc-table2) must not linger beside the new ones
        keep = {p.name for p in paths}
        for old in list(fig_dir.glob("*.png")) + list(fig_dir.glob("*.svg")):
            if old.name not in keep:
                old.unlink()
    return ReportFiles(html_path, paths, [f.error for f in figs if f.error])

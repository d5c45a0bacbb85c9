"""MkDocs hook: the tutorial page as a notebook, and the guide pages' figures, run at build time.

``docs/tutorial.py`` (percent format, ``# %%`` cells) is executed cell by cell in a fresh
temporary folder, as a notebook would run it: each code cell is shown with what it printed, the
warnings it raised (at its own line: the toolkit warns at the caller's line), the value of its
last expression (a result's Markdown table, ``_repr_markdown_``, else its ``repr``) and the
figures it saved (added to the site as ``images/<name>``). The page ``tutorial.md`` holds the
marker :data:`MARKER` where the cells go. A cell that raises fails the build.

The same run draws the report's figures the guide pages show (``guide/images/fig_<name>.png``,
:data:`GUIDE_FIGURES`), with ``.plot()`` of the tutorial's results: the pages link them, so a
missing one fails ``mkdocs build --strict``.
"""

from __future__ import annotations

import ast
import contextlib
import io
import os
import tempfile
import warnings
from pathlib import Path

from mkdocs.exceptions import PluginError
from mkdocs.structure.files import File

from rsea_design.identify import friction_regression
from rsea_design.io import read_log

#: where docs/tutorial.md takes the executed cells
MARKER = "<!-- tutorial-cells: docs/tutorial.py, run at build time by docs/hooks/tutorial.py -->"
#: the longest warning text shown under a cell (characters; the rest elided)
MAX_WARNING_CHARS = 400

#: guide figure -> how it is drawn from the tutorial's namespace (``ns``) and the checkout
GUIDE_FIGURES = {
    "fig_friction_law": lambda ns, root: friction_regression(
        read_log(root / "data" / "logs" / "friction.csv")).plot(),
    "fig_spring": lambda ns, root: ns["run"].results["identify.spring"].plot(),
    "fig_open_loop_frf": lambda ns, root: ns["run"].results["identify.inertia"].plot(),
    "fig_uncertainty_weight": lambda ns, root: ns["W"].plot(),
    "fig_margin": lambda ns, root: ns["tc"].plot(frfs=ns["frfs"]),
    "fig_pole_modulus": lambda ns, root: ns["run"].results["discrete_check"].plot(),
}

_STATE: dict = {}


def cells(source: str) -> list[tuple[str, str]]:
    """``(kind, text)`` of each cell of a percent-format script (``"markdown"`` or ``"code"``).

    >>> cells("# %% [markdown]\\n# # Title\\n\\n# %%\\nx = 1\\n")
    [('markdown', '# Title'), ('code', 'x = 1')]
    """
    out: list[tuple[str, list[str]]] = []
    for line in source.splitlines():
        if line.startswith("# %%"):
            out.append(("markdown" if "[markdown]" in line else "code", []))
            continue
        if not out:
            continue
        kind, lines = out[-1]
        lines.append((line[2:] if line.startswith("# ") else line.lstrip("#"))
                     if kind == "markdown" else line)
    return [(k, "\n".join(ls).strip("\n")) for k, ls in out if "\n".join(ls).strip()]


def _show(value) -> tuple[str, str]:
    """(``"markdown"``/``"text"``, text) of a cell's last value."""
    md = getattr(value, "_repr_markdown_", None)
    if callable(md):
        return "markdown", md()
    return "text", repr(value)


def _run_cell(code: str, ns: dict, line0: int):
    """(stdout, warnings, last value or None) of one code cell executed in ``ns``."""
    tree = ast.parse(code)
    ast.increment_lineno(tree, line0)
    last = tree.body.pop() if tree.body and isinstance(tree.body[-1], ast.Expr) else None
    out = io.StringIO()
    with warnings.catch_warnings(record=True) as caught, contextlib.redirect_stdout(out):
        warnings.simplefilter("default")
        exec(compile(tree, ns["__file__"], "exec"), ns)
        value = (eval(compile(ast.Expression(last.value), ns["__file__"], "eval"), ns)
                 if last is not None else None)
    shown = []
    for w in caught:
        text = str(w.message)
        text = text if len(text) <= MAX_WARNING_CHARS else text[:MAX_WARNING_CHARS] + " ..."
        where = f"tutorial.py:{w.lineno}" if w.filename == ns["__file__"] else Path(w.filename).name
        shown.append(f"{where}: {w.category.__name__}: {text}")
    return out.getvalue(), shown, value


def run_tutorial(script: Path) -> dict:
    """Execute the tutorial; ``{"markdown": page text, "images": {name: png}, "ns": namespace}``."""
    source = script.read_text(encoding="utf-8")
    ns = {"__file__": str(script), "__name__": "__main__"}
    parts, images = [], {}
    here = os.getcwd()
    with tempfile.TemporaryDirectory(prefix="rsea-tutorial-") as tmp:
        os.chdir(tmp)
        try:
            line = 0
            for kind, text in cells(source):
                if kind == "markdown":      # the page has its title: a cell's H1 goes
                    parts.append("\n".join(ln for ln in text.splitlines()
                                           if not ln.startswith("# ")).strip("\n"))
                    continue
                before = set(Path(tmp).glob("*.png"))
                line = source[:source.find(text)].count("\n")
                try:
                    printed, warned, value = _run_cell(text, ns, line)
                except Exception as err:
                    raise PluginError(f"docs/tutorial.py, the cell at line {line + 1}: "
                                      f"{type(err).__name__}: {err}") from err
                parts.append(f"```python\n{text}\n```")
                if printed.strip() or warned:
                    parts.append("```text\n" + "\n".join([*warned, printed.rstrip()]).strip("\n")
                                 + "\n```")
                if value is not None:
                    how, shown = _show(value)
                    parts.append(shown if how == "markdown" else f"```text\n{shown}\n```")
                for png in sorted(set(Path(tmp).glob("*.png")) - before):
                    images[png.name] = png.read_bytes()
                    parts.append(f"![{png.stem}](images/{png.name})")
        finally:
            os.chdir(here)
    # the checkout's paths as the reader's: relative to the repository root
    text = "\n\n".join(parts).replace(f"{script.resolve().parents[1]}{os.sep}", "")
    return {"markdown": text + "\n", "images": images, "ns": ns}


def _png(fig) -> bytes:
    buf = io.BytesIO()
    fig.savefig(buf, format="png", dpi=90, bbox_inches="tight")
    return buf.getvalue()


def on_files(files, config):
    """Run the tutorial; add its figures and the guide's figures to the site."""
    root = Path(config["docs_dir"]).resolve().parent
    state = run_tutorial(root / "docs" / "tutorial.py")
    _STATE["markdown"] = state["markdown"]
    for name, png in state["images"].items():
        files.append(File.generated(config, f"images/{name}", content=png))
    for name, draw in GUIDE_FIGURES.items():
        files.append(File.generated(config, f"guide/images/{name}.png",
                                    content=_png(draw(state["ns"], root))))
    return files


def on_page_markdown(markdown, page, config, files):
    """The tutorial page: its executed cells in place of the marker."""
    if page.file.src_uri != "tutorial.md":
        return markdown
    if MARKER not in markdown:
        raise PluginError(f"docs/tutorial.md: the marker {MARKER!r} is missing")
    return markdown.replace(MARKER, _STATE["markdown"])

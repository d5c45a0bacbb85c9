"""The package's imports follow the pipeline (issue 14): no function-local import of the
package's own modules to dodge a cycle, no ``except ImportError`` fallback for them, and a
module graph without a cycle, so that every module imports on its own.

The first checks read the source (ast) and take well under a second. The last imports each
module in a fresh state, which executes the package about a hundred times (about 30 s on
two cores): it is marked slow.

The pipeline: errors/limits/results/params/io -> identify -> plant/analysis -> uncertainty
-> synthesis -> controller/smc -> evaluation -> report/export; study wires them; cli parses.
In ``cli/`` a subcommand's handler, or a module-level helper of one, may import the stages'
API in one block at its top (so that ``rsea-design --help`` and the other subcommands do not
load it; measured by ``benchmarks/bench_startup.py``, held by tests/test_startup.py); nothing
else in the package imports inside a function.
"""

from __future__ import annotations

import ast
import functools
import importlib
import subprocess
import sys
import textwrap
from pathlib import Path

import pytest

import rsea_design

ROOT = Path(rsea_design.__file__).resolve().parent
PKG = "rsea_design"

#: function-local imports of the package's own modules allowed outside cli/: ``"<file>:<function>"
#: -> the reason``; keep it empty (an entry needs a reason a reviewer accepts, e.g. a measured
#: start-up cost)
ALLOWED_LOCAL: dict[str, str] = {
    "rsea_design/validate.py:_json_report": "rsea-design validate LOG.csv does not load the weight "
    "fit (uncertainty: 4 modules, 0.025 s of CPU without bytecode; benchmarks/bench_startup.py)"}


def _modules() -> dict[str, tuple[Path, bool]]:
    """``module name -> (file, is a package)`` of every module of the package."""
    out = {}
    for p in sorted(ROOT.rglob("*.py")):
        parts = list(p.relative_to(ROOT.parent).with_suffix("").parts)
        is_pkg = parts[-1] == "__init__"
        if is_pkg:
            parts = parts[:-1]
        out[".".join(parts)] = (p, is_pkg)
    return out


MODULES = _modules()


@functools.cache
def _tree(module: str) -> ast.Module:
    return ast.parse(MODULES[module][0].read_text(encoding="utf-8"))


def _target(node: ast.ImportFrom, module: str, is_pkg: bool) -> str:
    """The absolute module an ``ImportFrom`` reads from."""
    if node.level == 0:
        return node.module or ""
    base = module.split(".") if is_pkg else module.split(".")[:-1]
    base = base[: len(base) - (node.level - 1)]
    return ".".join(base + ([node.module] if node.module else []))


def _own(node, module: str, is_pkg: bool) -> list[str]:
    """The package's modules an import statement names (empty: not the package's)."""
    if isinstance(node, ast.ImportFrom):
        t = _target(node, module, is_pkg)
        if t != PKG and not t.startswith(PKG + "."):
            return []
        # `from . import x` names the module x when it is one, else its package (or, for a
        # name the package loads on first use, the module that defines it)
        return [f"{t}.{a.name}" if f"{t}.{a.name}" in MODULES else
                f"{t}.{_lazy(t)[a.name]}" if a.name in _lazy(t) else t for a in node.names]
    return [a.name for a in node.names if a.name == PKG or a.name.startswith(PKG + ".")]


@functools.cache
def _lazy(package: str) -> dict[str, str]:
    """Name -> submodule of the names a package loads on first use (rsea_design.lazy_names)."""
    if package not in MODULES or "lazy_names(" not in MODULES[package][0].read_text(encoding="utf-8"):
        return {}
    return dict(getattr(importlib.import_module(package).__getattr__, "names", {}))


def _function_local_imports(tree: ast.AST):
    """``(function node, import node)`` for every import inside a function (any depth)."""
    out = []

    def visit(node, fn):
        for child in ast.iter_child_nodes(node):
            inner = child if isinstance(child, (ast.FunctionDef, ast.AsyncFunctionDef,
                                                ast.Lambda)) else fn
            if fn is not None and isinstance(child, (ast.Import, ast.ImportFrom)):
                out.append((fn, child))
            visit(child, inner)

    visit(tree, None)
    return out


def _where(module: str, node) -> str:
    return f"{MODULES[module][0].relative_to(ROOT.parent)}:{node.lineno}: {ast.unparse(node)}"


def test_no_function_local_import_of_the_package_outside_cli():
    found = []
    for module, (path, is_pkg) in MODULES.items():
        if module == f"{PKG}.cli" or module.startswith(f"{PKG}.cli."):
            continue
        for fn, node in _function_local_imports(_tree(module)):
            name = getattr(fn, "name", "lambda")
            if _own(node, module, is_pkg) and \
                    f"{path.relative_to(ROOT.parent)}:{name}" not in ALLOWED_LOCAL:
                found.append(f"{_where(module, node)} (in {name})")
    assert found == [], ("function-local imports of the package's own modules (move them to the "
                         "top; break a cycle by moving the shared piece down the pipeline):\n"
                         + "\n".join(found))


def test_cli_defers_imports_only_in_one_block_at_the_top_of_a_function():
    found = []
    for module, (path, is_pkg) in MODULES.items():
        if not module.startswith(f"{PKG}.cli."):
            continue
        tree = _tree(module)
        module_level = [n for n in tree.body if isinstance(n, ast.FunctionDef)]
        for fn, node in _function_local_imports(tree):
            if not any(fn is f for f in module_level):
                found.append(f"{_where(module, node)} (in the nested {getattr(fn, 'name', 'lambda')})")
                continue
            body = fn.body[1:] if (isinstance(fn.body[0], ast.Expr) and
                                   isinstance(fn.body[0].value, ast.Constant)) else fn.body
            head = []
            for stmt in body:
                if not isinstance(stmt, (ast.Import, ast.ImportFrom)):
                    break
                head.append(stmt)
            if node not in head:
                found.append(f"{_where(module, node)} (not in the import block at the top of "
                             f"{fn.name})")
    assert found == [], "\n".join(found)


def test_no_except_importerror_around_the_package():
    found = []
    for module, (path, is_pkg) in MODULES.items():
        for node in ast.walk(_tree(module)):
            if not isinstance(node, ast.Try):
                continue
            catches = [h for h in node.handlers if h.type is None or any(
                isinstance(n, ast.Name) and n.id in ("ImportError", "ModuleNotFoundError")
                for n in ast.walk(h.type))]
            if not catches:
                continue
            own = [n for stmt in node.body for n in ast.walk(stmt)
                   if isinstance(n, (ast.Import, ast.ImportFrom)) and _own(n, module, is_pkg)]
            found += [_where(module, n) for n in own]
    assert found == [], ("an 'except ImportError' fallback for the package's own modules "
                         "(they are always installed):\n" + "\n".join(found))


def _graph() -> dict[str, set[str]]:
    """Module -> the package's modules its module-level code imports (with their packages:
    importing a.b.c runs a/__init__ and a/b/__init__ first)."""
    edges: dict[str, set[str]] = {m: set() for m in MODULES}
    for module, (path, is_pkg) in MODULES.items():
        tree = _tree(module)
        stmts = []
        for node in tree.body:     # module level, and inside module-level if/try blocks
            if isinstance(node, (ast.Import, ast.ImportFrom)):
                stmts.append(node)
            elif isinstance(node, (ast.If, ast.Try)):
                if isinstance(node, ast.If) and "TYPE_CHECKING" in ast.unparse(node.test):
                    continue
                stmts += [n for n in ast.walk(node) if isinstance(n, (ast.Import, ast.ImportFrom))]
        for node in stmts:
            for target in _own(node, module, is_pkg):
                if target not in MODULES:
                    continue
                parts = target.split(".")
                for i in range(1, len(parts) + 1):
                    t = ".".join(parts[:i])
                    if t in MODULES and t != module and not module.startswith(t + "."):
                        edges[module].add(t)
    return edges


def _cycles(edges: dict[str, set[str]]) -> list[list[str]]:
    """The strongly connected components with more than one module (Tarjan)."""
    index: dict[str, int] = {}
    low: dict[str, int] = {}
    stack: list[str] = []
    on: set[str] = set()
    out: list[list[str]] = []

    def strong(v):
        index[v] = low[v] = len(index)
        stack.append(v)
        on.add(v)
        for w in sorted(edges[v]):
            if w not in index:
                strong(w)
                low[v] = min(low[v], low[w])
            elif w in on:
                low[v] = min(low[v], index[w])
        if low[v] == index[v]:
            comp = []
            while True:
                w = stack.pop()
                on.discard(w)
                comp.append(w)
                if w == v:
                    break
            if len(comp) > 1:
                out.append(sorted(comp))

    for v in sorted(edges):
        if v not in index:
            strong(v)
    return out


def test_the_module_graph_has_no_cycle():
    edges = _graph()
    cycles = _cycles(edges)
    text = "\n".join(" <-> ".join(c) + "\n  " + "\n  ".join(
        f"{m} imports {', '.join(sorted(edges[m] & set(c)))}" for m in c) for c in cycles)
    assert cycles == [], f"import cycles among the package's modules:\n{text}"


def test_the_cycle_check_finds_a_cycle():
    # the check itself: a two-module cycle through a package __init__ is found
    edges = {"p": {"p.a"}, "p.a": {"p.b"}, "p.b": {"p"}, "q": set()}
    assert _cycles(edges) == [["p", "p.a", "p.b"]]


def _in(module: str, package: str) -> bool:
    return module == f"{PKG}.{package}" or module.startswith(f"{PKG}.{package}.")


def test_only_the_cli_imports_the_study_and_nothing_imports_the_cli():
    # study wires the stages (it imports them all), cli parses: no stage, report or export
    # module imports either (the entry points, __main__ and the console script, import cli) (the graph is read right: the adapters import every stage)
    edges = _graph()
    assert {f"{PKG}.identify", f"{PKG}.uncertainty", f"{PKG}.synthesis", f"{PKG}.analysis",
            f"{PKG}.smc", f"{PKG}.export", f"{PKG}.report"} <= (
        edges[f"{PKG}.study.stages"] | edges[f"{PKG}.study.runner"])
    wrong = sorted(f"{m} imports {t}" for m, ts in edges.items() for t in ts
                   if (_in(t, "study") and not (_in(m, "study") or _in(m, "cli")))
                   or (_in(t, "cli") and not (_in(m, "cli") or
                                              m in (f"{PKG}.__main__", f"{PKG}.console"))))
    assert wrong == []


def test_schema_command_lists_the_schemas():
    # cmd_schema's choices are written out (building the parser must not import the schemas'
    # models): they are the keys of SCHEMAS, read from its source
    from rsea_design.cli.cmd_schema import KINDS

    tree = _tree(f"{PKG}.study.json_schema")
    (schemas,) = [n.value for n in tree.body if isinstance(n, ast.Assign)
                  and [getattr(t, "id", None) for t in n.targets] == ["SCHEMAS"]]
    assert sorted(KINDS) == sorted(ast.literal_eval(k) for k in schemas.keys)


@pytest.mark.slow
def test_every_module_imports_on_its_own():
    # one fresh interpreter; before each module, every rsea_design module is forgotten, so
    # each one is an entry point (a cycle that shows only when entered from one side fails)
    names = sorted(m for m in MODULES if not m.endswith("__main__"))
    code = textwrap.dedent(f"""
        import importlib, sys, traceback
        failed = []
        for name in {names!r}:
            for k in [k for k in sys.modules if k == {PKG!r} or k.startswith({PKG!r} + ".")]:
                del sys.modules[k]
            try:
                importlib.import_module(name)
            except Exception as err:
                failed.append(f"{{name}}: {{type(err).__name__}}: {{err}}")
        print("\\n".join(failed))
    """)
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True,
                         cwd=ROOT.parent, check=True)
    assert out.stdout.strip() == "", out.stdout

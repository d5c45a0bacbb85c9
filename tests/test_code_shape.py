"""The package's shape (issue 24): no function over 120 lines; dB conversions through units.py.

Both read the source (ast, a regular expression), so a failure names each file, line and function.
"""

import ast
import re
from pathlib import Path

PACKAGE = Path(__file__).resolve().parents[1] / "rsea_design"

#: the longest function or method the developers' guide admits [lines, def to last line]
MAX_FUNCTION_LINES = 120

#: an inline conversion to dB: 20*np.log10(..), 10 * math.log10(..), -20.0 * np.log10(..)
INLINE_DB = re.compile(r"\b(?:10|20)(?:\.0*)?\s*\*\s*(?:np|numpy|math)\.log10\s*\(")


def _sources():
    return sorted(PACKAGE.rglob("*.py"))


def test_no_function_over_120_lines():
    long = []
    for path in _sources():
        for node in ast.walk(ast.parse(path.read_text(), str(path))):
            if isinstance(node, (ast.FunctionDef, ast.AsyncFunctionDef)):
                n = node.end_lineno - node.lineno + 1
                if n > MAX_FUNCTION_LINES:
                    long.append(f"{path.relative_to(PACKAGE.parent)}:{node.lineno} {node.name} {n} lines")
    assert not long, f"functions over {MAX_FUNCTION_LINES} lines:\n" + "\n".join(long)


def test_no_inline_db_conversion_outside_units():
    found = []
    for path in _sources():
        if path == PACKAGE / "units.py":
            continue
        for i, line in enumerate(path.read_text().splitlines(), 1):
            if INLINE_DB.search(line.split("#", 1)[0]):
                found.append(f"{path.relative_to(PACKAGE.parent)}:{i}: {line.strip()}")
    assert not found, "dB conversions outside rsea_design.units:\n" + "\n".join(found)


def test_the_pattern_finds_what_it_must():
    # the negative case: the regular expression matches each spelling the package used
    for s in ("20 * np.log10(x)", "-20*np.log10(x)", "10 * np.log10(1 + p)", "20.0 * math.log10(a)"):
        assert INLINE_DB.search(s), s
    for s in ("np.log10(w)", "np.logspace(0, np.log10(500), 60)", "units.db(x)"):
        assert not INLINE_DB.search(s), s

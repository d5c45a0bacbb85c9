"""Start-up (issue 24): what ``rsea-design --help`` and ``rsea-design validate LOG`` load.

Building the parser imports every subcommand module (each registers its own parser), so a
heavy import at the top of any of them is paid by every command; the stages' API is imported
in the handler that uses it. These tests count modules, not seconds (the timings are
``benchmarks/bench_startup.py``'s): each command runs in a fresh interpreter that then lists
which of the heavy libraries it has loaded.
"""

from __future__ import annotations

import json
import subprocess
import sys
from pathlib import Path

import pytest

import rsea_design
import rsea_design.bench as bench

LOG = Path(rsea_design.__file__).resolve().parent.parent / "data" / "logs" / "friction.csv"

#: libraries of the stages (seconds to import together); NumPy alone is about 0.15 s
STAGE_LIBRARIES = ("scipy", "casadi", "control", "cvxpy", "matplotlib", "dask")


def _loaded(argv: list[str]) -> tuple[int, list[str]]:
    """(exit code, the modules loaded, top-level names and the package's) of ``main(argv)`` in
    a fresh interpreter."""
    code = ("import contextlib, io, json, sys\nfrom rsea_design.cli import main\n"
            "with contextlib.redirect_stdout(io.StringIO()):\n"
            "    try:\n        rc = main(%r)\n    except SystemExit as e:\n        rc = e.code\n"
            "print(json.dumps([rc, sorted({m.split('.')[0] for m in sys.modules} | "
            "{m for m in sys.modules if m.startswith('rsea_design.')})]))" % argv)
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, check=True)
    rc, mods = json.loads(out.stdout.splitlines()[-1])
    return rc, mods


def test_help_loads_no_numpy_and_no_stage_library():
    rc, mods = _loaded(["--help"])
    assert rc == 0
    # the parser needs argparse and the package's light modules only (not YAML or pydantic
    # either: those are the inputs' readers)
    assert sorted(set(mods) & {"numpy", "yaml", "pydantic", *STAGE_LIBRARIES}) == []


def test_validate_of_a_log_loads_no_stage_library():
    rc, mods = _loaded(["validate", str(LOG)])
    assert rc == 0 and "numpy" in mods              # it reads the log (and so counts for something)
    assert sorted(set(mods) & set(STAGE_LIBRARIES)) == []
    # nor the weight fit, which a weight JSON needs (rsea_design/validate.py)
    assert [m for m in mods if m.startswith("rsea_design.uncertainty")] == []


def test_the_check_sees_a_heavy_import():
    # the same probe on a command that solves: its handler loads the stages' libraries
    rc, mods = _loaded(["schema", "study"])
    assert rc == 0 and "pydantic" in mods


def test_bench_names_load_on_first_use():
    code = ("import sys, rsea_design.bench as b\nassert b.EXPERIMENTS\n"
            "print(sorted(m for m in sys.modules if m.startswith('rsea_design.bench.')))")
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, check=True)
    assert out.stdout.strip() == "[]"


@pytest.mark.parametrize("name", bench.__all__)
def test_every_public_bench_name_imports_as_before(name):
    # `from rsea_design.bench import X` gives the defining module's object
    from rsea_design.bench import experiments, rig, sim

    value = getattr(bench, name)
    assert any(getattr(m, name, None) is value for m in (experiments, rig, sim)), name
    assert name in dir(bench)


def test_an_unknown_bench_name_is_an_attribute_error():
    # AttributeError (not ImportError): `from rsea_design.bench import <submodule>` relies on it
    with pytest.raises(AttributeError, match="no attribute 'nope'"):
        bench.nope

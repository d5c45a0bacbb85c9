"""CasADi's JIT writes nothing into the user's working directory, and cleans up at exit."""

from __future__ import annotations

import shutil
import subprocess
import sys
from pathlib import Path

import pytest

SCRIPT = """
import casadi as ca, os
from rsea_design import jit
x = ca.SX.sym("x")
f = ca.Function("f", [x], [x ** 3], jit.options(["-O1"]))
assert float(f(2.0)) == 8.0
d = jit.options()["jit_options"]["directory"]
print(d)
assert os.listdir(d), "the compiled files are in the private folder"
"""


@pytest.mark.skipif(shutil.which("gcc") is None, reason="no C compiler for CasADi's JIT")
def test_jit_leaves_no_file_in_the_working_directory(tmp_path):
    proc = subprocess.run([sys.executable, "-c", SCRIPT], cwd=tmp_path, capture_output=True,
                          text=True, timeout=300)
    assert proc.returncode == 0, proc.stderr
    assert list(tmp_path.iterdir()) == []
    assert not Path(proc.stdout.strip()).exists()        # removed at exit
    assert "WARNING" not in proc.stderr                   # and no clean-up warning from CasADi

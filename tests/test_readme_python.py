"""The README's Python example runs as printed, from the checkout (it reads data/logs)."""

from __future__ import annotations

import os
import re
import subprocess
import sys
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]


def test_readme_python_example_runs():
    text = (ROOT / "README.md").read_text(encoding="utf-8")
    (code,) = re.findall(r"```python\n(.*?)```", text, re.S)
    proc = subprocess.run([sys.executable, "-c", code], cwd=ROOT, capture_output=True, text=True,
                          timeout=600, env={**os.environ, "PYTHONWARNINGS": "ignore"})
    assert proc.returncode == 0, proc.stderr[-2000:]
    m = re.search(r"Q\(s\) bandwidth ([0-9.]+) rad/s at a ([0-9.]+) dB margin", proc.stdout)
    assert m, proc.stdout
    # [TMECH12]'s Q has a 50 rad/s bandwidth; a third-order Q at the paper's 15 dB margin is wider
    # on the bench's FRFs (README results), and the margin is the one asked for (IPOPT tol)
    assert float(m.group(1)) > 50.0
    assert abs(float(m.group(2)) - 15.0) < 0.01
    assert "Q(z) sections:" in proc.stdout

"""Start-up cost: ``import rsea_design``, the study stages, and CLI commands that solve nothing.

Run: ``.venv/bin/python benchmarks/bench_startup.py [--repeat N]``. Each row is the median
wall-clock time of N fresh interpreters (default 5) running the command; ``modules`` is how
many modules of the package (and in total) the command leaves in ``sys.modules``, which says
how much of the package a command pulls in independent of the machine's load. The machine's
load average is printed: on a shared machine the times are pessimistic. So is whether Python
writes bytecode: with PYTHONDONTWRITEBYTECODE set and no ``__pycache__`` in the checkout, every
run compiles each module of the package it loads (an installed wheel has its bytecode).

``--baseline DIR`` times another checkout (e.g. ``git archive main | tar -x -C DIR``) in the
same run, each of its runs beside one of this checkout's, and prints both.
"""

from __future__ import annotations

import argparse
import os
import statistics
import subprocess
import sys
import tempfile
import time
from pathlib import Path

import rsea_design

ROOT = Path(__file__).resolve().parent.parent
LOG = str(ROOT / "data" / "logs" / "friction.csv")

# what each row runs in a fresh interpreter; the CLI rows go through rsea_design.cli.main, as the
# console script does, and then count the modules loaded
_COUNT = ("import sys; n = sum(1 for m in sys.modules if m.split('.')[0] == 'rsea_design'); "
          "print(f'@@ {n} {len(sys.modules)}', file=sys.stderr)")
ROWS = {
    "import rsea_design": f"import rsea_design; {_COUNT}",
    "import rsea_design.study.stages": f"import rsea_design.study.stages; {_COUNT}",
    "import rsea_design.cli": f"import rsea_design.cli; {_COUNT}",
    "rsea-design --help": ("import sys, contextlib, io\nfrom rsea_design.cli import main\n"
                           "with contextlib.redirect_stdout(io.StringIO()):\n"
                           "    try:\n        main(['--help'])\n    except SystemExit:\n        pass\n"
                           + _COUNT),
    "rsea-design validate friction.csv": (
        "import sys, contextlib, io\nfrom rsea_design.cli import main\n"
        f"with contextlib.redirect_stdout(io.StringIO()):\n    rc = main(['validate', {LOG!r}])\n"
        "assert rc == 0, rc\n" + _COUNT),
}


def _once(code: str, cwd: str, root: Path) -> tuple[float, str]:
    env = {**os.environ, "PYTHONPATH": str(root)}
    t0 = time.perf_counter()
    p = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, cwd=cwd,
                       env=env)
    dt = time.perf_counter() - t0
    if p.returncode != 0:
        raise SystemExit(f"{code!r} failed:\n{p.stderr}")
    counts = [ln for ln in p.stderr.splitlines() if ln.startswith("@@ ")][-1].split()[1:]
    return dt, f"{counts[0]}/{counts[1]}"


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--repeat", type=int, default=5, help="fresh interpreters per row (median)")
    ap.add_argument("--baseline", type=Path, default=None, metavar="DIR",
                    help="another checkout to time in the same run (its rsea_design/ is used)")
    args = ap.parse_args()
    n, roots = args.repeat, {"": Path(rsea_design.__file__).resolve().parent.parent}
    if args.baseline is not None:
        roots = {"baseline ": args.baseline.resolve(), "this ": roots[""]}
    print(f"load average (1 min): {os.getloadavg()[0]:.1f} on {os.cpu_count()} cores; "
          f"median of {n} runs; bytecode written: {not sys.dont_write_bytecode}; "
          + "; ".join(f"{k}rsea_design from {r / 'rsea_design'}" for k, r in roots.items()))
    print(f"{'command':46s} {'median_s':>8s} {'min_s':>6s} {'modules (pkg/all)':>18s}")
    # an empty working folder: `python -c` puts it first on sys.path, so the package comes from
    # PYTHONPATH (to compare two checkouts), not from the folder run in
    with tempfile.TemporaryDirectory() as cwd:
        rows = {(name, key): [] for name in ROWS for key in roots}
        for name, code in ROWS.items():
            for _ in range(n):                 # the checkouts alternate: the same load for both
                for key, root in roots.items():
                    rows[name, key].append(_once(code, cwd, root))
    for (name, key), runs in rows.items():
        times = [t for t, _ in runs]
        print(f"{key + name:46s} {statistics.median(times):8.3f} {min(times):6.3f} "
              f"{runs[-1][1]:>18s}")


if __name__ == "__main__":
    main()

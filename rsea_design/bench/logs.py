"""Writing and checking the bench's logs (``data/logs/``): names, digits, byte-identity."""

from __future__ import annotations

import tempfile
from pathlib import Path

from ..errors import InputError
from ..io import write_log
from .experiments import EXPERIMENTS, FRF_AMPLITUDES_NM, run_experiment

#: significant digits per experiment (keeps data/logs/ under 5 MB); time needs more
DIGITS = 7


def log_files(names=None) -> list[tuple[str, str, dict]]:
    """(file name, experiment, options) of each log of ``names`` (default: all)."""
    names = list(EXPERIMENTS) if names is None else list(names)
    out = []
    for n in names:
        if n not in EXPERIMENTS:
            raise InputError(f"unknown experiment '{n}'; expected one of {', '.join(EXPERIMENTS)}")
        if n == "closed_loop_frf":
            for a in FRF_AMPLITUDES_NM:
                out.append((f"closed_loop_frf_{a:.1f}Nm.csv", n, {"amplitude_Nm": a}))
        else:
            out.append((f"{n}.csv", n, {}))
    return out


def write_bench_logs(out_dir, names=None, seed: int = 0) -> list[Path]:
    """Run the experiments and write their logs (atomically) into ``out_dir``."""
    out_dir = Path(out_dir)
    paths = []
    for fname, exp, opts in log_files(names):
        log = run_experiment(exp, seed=seed, **opts)
        paths.append(write_log(out_dir / fname, log, digits=DIGITS))
    return paths


def check_logs(out_dir, names=None, seed: int = 0) -> list[str]:
    """Regenerate into a temporary folder; the list of files in ``out_dir`` that differ."""
    out_dir = Path(out_dir)
    problems = []
    with tempfile.TemporaryDirectory() as tmp:
        write_bench_logs(tmp, names, seed=seed)
        for fname, _, _ in log_files(names):
            ref, new = out_dir / fname, Path(tmp) / fname
            if not ref.exists():
                problems.append(f"{ref}: missing (expected the log regenerated with seed {seed})")
            elif ref.read_bytes() != new.read_bytes():
                problems.append(f"{ref}: differs from the log regenerated with seed {seed}")
    return problems

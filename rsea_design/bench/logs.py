"""Writing and checking the bench's logs (``data/logs/``): names, digits, the regeneration check.

On the machine that wrote them, the logs regenerate byte for byte from their seed. Another
machine (another numpy, libm or CPU) may differ in the last bit of a float, so
:func:`check_logs` compares numbers: text metadata exactly, numeric metadata and columns within
one unit in the 7th significant digit that the logs are written with (:func:`tolerance`).
"""

from __future__ import annotations

import dataclasses
import tempfile
from pathlib import Path

import numpy as np

from ..errors import InputError
from ..io import write_log
from ..limits import read_input_text
from ..results import Result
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


#: tolerance of ``check_logs``: a value matches when it differs by at most this many units in the
#: ``DIGITS``-th (7th) significant digit of the larger of the two values -- the precision the logs
#: are written with, so a last-bit difference of another numpy or libm build passes
TOLERANCE_UNITS = 1.0
#: ... or by at most this fraction of the largest magnitude in its column (or metadata list):
#: rounding noise of a value that should be zero (0 against 1e-18) is no difference
TOLERANCE_FLOOR = 1e-12


@dataclasses.dataclass(frozen=True)
class FileCheck(Result):
    """The comparison of one shipped log with the log regenerated from its seed."""

    kind = "bench_file_check"
    path: str
    identical_bytes: bool
    problems: list[str]
    max_abs_difference: float = 0.0
    #: the worst cell's difference divided by its tolerance (> 1: a mismatch)
    max_tolerance_ratio: float = 0.0
    worst_column: str = ""
    worst_row: int = 0           # 1-based data row (0: none), or value in a metadata list
    worst_line: int = 0          # 1-based line of the file
    worst_found: float = 0.0
    worst_expected: float = 0.0

    @property
    def ok(self) -> bool:
        return not self.problems

    def summary(self) -> str:
        """One line: ok or not, and the largest difference and where it is."""
        state = "ok" if self.ok else f"FAILED ({len(self.problems)} problem(s))"
        if self.identical_bytes:
            return f"{self.path}: {state}, byte-identical"
        if not self.worst_column:
            return f"{self.path}: {state}" + ("" if self.problems else ", numerically equal")
        if self.max_abs_difference == 0.0:
            return f"{self.path}: {state}, numerically equal (largest difference 0)"
        return (f"{self.path}: {state}, largest difference {self.max_abs_difference:.3g} "
                f"({self.max_tolerance_ratio:.3g} x the tolerance) in {self.worst_column}, "
                f"{_cell(self.worst_column)} {self.worst_row} (line {self.worst_line}): "
                f"found {self.worst_found!r}, "
                f"regenerated {self.worst_expected!r}")


def _cell(where: str) -> str:
    return "value" if where.startswith("metadata") else "row"


def tolerance(a: np.ndarray, b: np.ndarray, scale: float) -> np.ndarray:
    """Per cell: one unit in the 7th significant digit of max(|a|, |b|), at least
    ``TOLERANCE_FLOOR * scale``.

    >>> print(f"{tolerance(np.array([1.234567]), np.array([1.234568]), 1.0)[0]:.6g}")
    1e-06
    """
    m = np.maximum(np.abs(a), np.abs(b))
    with np.errstate(divide="ignore"):
        unit = np.where(m > 0, 10.0 ** (np.floor(np.log10(np.where(m > 0, m, 1.0))) - (DIGITS - 1)),
                        0.0)
    # (1 + 1e-9): the decimal strings 1.234567 and 1.234568 are 1e-6 apart up to binary rounding
    return np.maximum(TOLERANCE_UNITS * unit * (1 + 1e-9), TOLERANCE_FLOOR * scale)


@dataclasses.dataclass(frozen=True)
class _Parsed:
    metadata: list[tuple[int, str, str]]      # (line, key, value)
    names: list[str]
    header_line: int
    data: np.ndarray


def _parse(path: Path) -> _Parsed:
    """The metadata, header and numeric rows of a bench log (InputError naming what is wrong)."""
    text = read_input_text(path, "a text log of the bench")
    lines = text.splitlines()
    meta, i = [], 0
    while i < len(lines) and lines[i].startswith("#"):
        key, sep, value = lines[i][1:].partition(":")
        if not sep:
            raise InputError(f"{path}: line {i + 1}: found {lines[i][:60]!r}, expected "
                             "'# key: value' metadata")
        meta.append((i + 1, key.strip(), value.strip()))
        i += 1
    if i >= len(lines):
        raise InputError(f"{path}: no header row of column names")
    names, header_line = lines[i].split(","), i + 1
    rows = [ln.split(",") for ln in lines[i + 1:]]
    for k, r in enumerate(rows):
        if len(r) != len(names):
            raise InputError(f"{path}: line {header_line + 1 + k}: found {len(r)} cells, expected "
                             f"{len(names)} ({', '.join(names)})")
    try:
        data = np.array(rows, dtype=float).reshape(len(rows), len(names))
    except ValueError:
        for k, r in enumerate(rows):
            for name, cell in zip(names, r):
                try:
                    float(cell)
                except ValueError:
                    raise InputError(f"{path}: column '{name}', line {header_line + 1 + k}: found "
                                     f"{cell[:30]!r}, expected a number") from None
        raise
    return _Parsed(meta, names, header_line, data)


def _numbers(value: str) -> np.ndarray | None:
    """The space-separated numbers of a metadata value (None: text)."""
    parts = value.split()
    if not parts:
        return None
    try:
        x = np.array([float(p) for p in parts])
    except ValueError:
        return None
    return x if np.all(np.isfinite(x)) else None


def compare_logs(shipped: str | Path, regenerated: str | Path) -> FileCheck:
    """Compare a shipped log with its regeneration: text metadata exactly, numeric metadata and
    columns within :func:`tolerance`; the largest difference and where it is."""
    shipped, regenerated = Path(shipped), Path(regenerated)
    if shipped.read_bytes() == regenerated.read_bytes():
        return FileCheck(str(shipped), True, [])
    try:
        ref = _parse(shipped)
    except InputError as err:
        return FileCheck(str(shipped), False, [str(err).removeprefix(f"{shipped}: ")])
    new = _parse(regenerated)
    problems: list[str] = []
    worst = {"ratio": -1.0}

    def consider(where: str, found, expected, scale, rows, lines):
        found, expected = np.asarray(found, float), np.asarray(expected, float)
        diff = np.abs(found - expected)
        nan = np.isnan(found) != np.isnan(expected)
        diff = np.where(np.isnan(found) & np.isnan(expected), 0.0, np.where(nan, np.inf, diff))
        tol = tolerance(found, expected, scale)
        ratio = np.where(diff == 0, 0.0, diff / np.where(tol > 0, tol, np.inf))
        ratio = np.where((diff > 0) & (tol == 0), np.inf, ratio)
        k = int(np.argmax(ratio))
        if ratio[k] > worst["ratio"]:
            worst.update(ratio=float(ratio[k]), diff=float(diff[k]), where=where, row=int(rows[k]),
                         line=int(lines[k]), found=float(found[k]), expected=float(expected[k]))
        bad = np.flatnonzero(ratio > 1.0)
        if bad.size:
            j = bad[int(np.argmax(ratio[bad]))]
            problems.append(
                f"{where}, {_cell(where)} {int(rows[j])} (line {int(lines[j])}): found {float(found[j])!r}, "
                f"regenerated {float(expected[j])!r}: differs by {float(diff[j]):.3g}, more than "
                f"the tolerance {float(tol[j]):.3g} (one unit in the {DIGITS}th significant digit)"
                + (f"; {bad.size} cell(s) of {found.size} beyond it" if bad.size > 1 else ""))

    ref_md = {k: (ln, v) for ln, k, v in ref.metadata}
    new_md = {k: (ln, v) for ln, k, v in new.metadata}
    for k in ref_md.keys() - new_md.keys():
        problems.append(f"metadata '{k}' (line {ref_md[k][0]}): not in the regenerated log")
    for k in new_md.keys() - ref_md.keys():
        problems.append(f"metadata '{k}': missing (the regenerated log has {new_md[k][1][:60]!r})")
    for k, (ln, v) in ref_md.items():
        if k not in new_md:
            continue
        w = new_md[k][1]
        a, b = _numbers(v), _numbers(w)
        if a is not None and b is not None and a.size == b.size:
            scale = float(np.max(np.abs(b))) if b.size else 0.0
            consider(f"metadata '{k}'", a, b, scale, np.arange(1, a.size + 1), np.full(a.size, ln))
        elif v != w:
            problems.append(f"metadata '{k}' (line {ln}): found {v[:80]!r}, regenerated "
                            f"{w[:80]!r} (text metadata must match exactly)")
    if ref.names != new.names:
        problems.append(f"columns: found {', '.join(ref.names)}, regenerated {', '.join(new.names)}")
    elif ref.data.shape != new.data.shape:
        problems.append(f"rows: found {ref.data.shape[0]}, regenerated {new.data.shape[0]}")
    else:
        rows = np.arange(1, ref.data.shape[0] + 1)
        for j, name in enumerate(ref.names):
            col_new = new.data[:, j]
            scale = float(np.nanmax(np.abs(col_new))) if col_new.size else 0.0
            consider(f"column '{name}'", ref.data[:, j], col_new, scale, rows,
                     ref.header_line + rows)
    if worst["ratio"] <= 0:
        return FileCheck(str(shipped), False, problems)
    return FileCheck(str(shipped), False, problems, worst["diff"], worst["ratio"], worst["where"],
                     worst["row"], worst["line"], worst["found"], worst["expected"])


def check_logs(out_dir, names=None, seed: int = 0) -> list[FileCheck]:
    """Regenerate into a temporary folder and compare with each log in ``out_dir``
    (:func:`compare_logs`); one :class:`FileCheck` per file, problems listed in it."""
    out_dir = Path(out_dir)
    checks = []
    with tempfile.TemporaryDirectory() as tmp:
        write_bench_logs(tmp, names, seed=seed)
        for fname, _, _ in log_files(names):
            ref, new = out_dir / fname, Path(tmp) / fname
            if not ref.exists():
                checks.append(FileCheck(str(ref), False, [
                    f"missing (expected the log regenerated with seed {seed})"]))
                continue
            checks.append(compare_logs(ref, new))
    return checks

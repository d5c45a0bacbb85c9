"""Check logs and FRF files against the project's formats, listing every problem.

:func:`log_problems` and :func:`frf_problems` check columns already read (the
readers :func:`~rsea_design.io.read_log` and :func:`~rsea_design.io.read_frf`
raise the first one); :func:`validate_table` reads a file without stopping at the
first problem and returns a :class:`FileReport` with all of them, one line each,
every line naming the file, the line or column, what was found and what was
expected.

>>> import numpy as np
>>> from rsea_design.io import Log
>>> t = np.arange(200) * 1e-3
>>> log_problems(Log({"t": t, "tau_m": np.zeros(200)}, source="ok.csv"))
[]
>>> (msg,) = log_problems(Log({"t": t, "tau_mm": np.zeros(200)}, source="x.csv"))
>>> msg[:60]
"x.csv: column 'tau_mm': unknown column (did you mean 'tau_m'"
"""

from __future__ import annotations

import dataclasses
import difflib
import re
from pathlib import Path
from typing import Sequence

import numpy as np

from ..errors import InputError, close_matches, did_you_mean
from ..limits import check_input_file
from ..results import Result
from .importers import detect_kind
from .logs import FRF_COLUMNS, LOG_COLUMNS, Log, _read_mat, _scan_csv, duplicates

#: fewest samples a time-series log may have
MIN_SAMPLES = 100
#: allowed relative deviation of a time step from the median step
SAMPLING_TOLERANCE = 0.01
#: metadata key listing extra (non-standard) column names a writer declares on purpose
EXTRA_COLUMNS_KEY = "extra_columns"

# unit suffixes people append to column names (the formats are SI without suffixes)
_UNIT_SUFFIXES = {
    "s", "ms", "us", "min", "rad", "deg", "rev", "rad_s", "rads", "rpm", "deg_s", "hz",
    "nm", "mnm", "n_m", "nmm", "a", "ma", "n", "kn", "kg", "pct", "percent", "db", "v",
}
_TIME_ALIASES = {"time", "time_s", "t_s", "time_ms", "t_ms", "times", "timestamp", "t [s]"}
_MAX_LOCATIONS = 10  # per column and kind of problem; the rest are counted
#: largest magnitude of a value in a log or FRF (SI units): beyond it arithmetic overflows
MAX_ABS_VALUE = 1e100
#: the frequencies an FRF file may hold [rad/s]: 1 microrad/s to 1 Grad/s
W_RANGE_RAD_S = (1e-6, 1e9)


def _num(x) -> str:
    """A number as Python writes it (``nan``, ``inf``, ``0.017``), not ``np.float64(..)``."""
    return repr(complex(x) if np.iscomplexobj(x) else float(x))


def _where(lines: np.ndarray | None, idx: int) -> str:
    """``line N`` for a CSV row, ``sample N`` (1-based) for a .mat vector."""
    if lines is not None and 0 <= idx < len(lines):
        return f"line {int(lines[idx])}"
    return f"sample {idx + 1}"


def _extra_declared(log: Log) -> set[str]:
    return {c for c in re.split(r"[\s,]+", log.metadata.get(EXTRA_COLUMNS_KEY, "")) if c}


def _name_problems(src: str, names: Sequence[str], known: dict, declared: set[str],
                   kind: str) -> list[str]:
    """Misspelt columns, unit suffixes, wrong case; columns far from any known name pass."""
    out = []
    expected = ", ".join(known)
    for name in names:
        if name in known or name in declared or not name:
            continue
        lower = name.lower()
        case = [k for k in known if k.lower() == lower]
        if case:
            out.append(f"{src}: column '{name}': unknown column (did you mean '{case[0]}'? "
                       "names are case-sensitive)")
            continue
        base = [k for k in known if lower.startswith(k.lower() + "_")
                and lower[len(k) + 1:] in _UNIT_SUFFIXES]
        if base:
            k = max(base, key=len)
            unit = known[k][0]
            out.append(f"{src}: column '{name}': unknown unit suffix '{name[len(k) + 1:]}' "
                       f"(did you mean '{k}'?); {kind} columns carry no suffix and are SI: "
                       f"'{k}' is in [{unit}]")
            continue
        if close_matches(name, known, n=1) and _close(name, known):
            out.append(f"{src}: column '{name}': unknown column{did_you_mean(name, known)}; "
                       f"expected one of {expected} (or declare it in '# {EXTRA_COLUMNS_KEY}:')")
    return out


def _close(name: str, known) -> bool:
    """A stricter closeness than difflib's 0.6 so unrelated extra columns (``iq_ref``) pass."""
    return any(difflib.SequenceMatcher(None, name, k).ratio() >= 0.8 for k in known)


def _finite_problems(src: str, log: Log, lines, skip: dict[str, np.ndarray] | None) -> list[str]:
    out = []
    for name, col in log.columns.items():
        col = np.asarray(col)
        if col.dtype.kind not in "fiuc":
            out.append(f"{src}: column '{name}': found values of type {col.dtype}, "
                       "expected numbers")
            continue
        if col.dtype.kind == "c":       # a .mat variable: every column of both formats is real
            k = int(np.argmax(col.imag != 0)) if np.any(col.imag != 0) else 0
            out.append(f"{src}: {_where(lines, k)}, column '{name}': found complex values "
                       f"({_num(col[k])}), expected real numbers")
            continue
        bad = ~np.isfinite(col)
        if skip is not None and name in skip:
            bad &= ~skip[name]
        where = np.flatnonzero(bad)
        for i in where[:_MAX_LOCATIONS]:
            out.append(f"{src}: {_where(lines, i)}, column '{name}': found {_num(col[i])}, "
                       "expected a finite number")
        if len(where) > _MAX_LOCATIONS:
            out.append(f"{src}: column '{name}': {len(where) - _MAX_LOCATIONS} more NaN/inf "
                       "values (expected finite numbers)")
        huge = np.flatnonzero(np.isfinite(col) & (np.abs(col) > MAX_ABS_VALUE))
        if len(huge):
            out.append(f"{src}: {_where(lines, huge[0])}, column '{name}': found "
                       f"{_num(col[huge[0]])} ({len(huge)} such value{'s' if len(huge) > 1 else ''}"
                       f"), expected a magnitude of at most {MAX_ABS_VALUE:g} (SI units)")
    return out


def _length_problems(src: str, log: Log) -> list[str]:
    lengths = {n: len(np.atleast_1d(c)) for n, c in log.columns.items()}
    if len(set(lengths.values())) > 1:
        desc = ", ".join(f"{n}: {k}" for n, k in lengths.items())
        return [f"{src}: columns have different lengths ({desc}); expected equal lengths"]
    return []


def _time_problems(src: str, t: np.ndarray, lines) -> list[str]:
    out = []
    ok = np.isfinite(t)
    if ok.sum() < 2:
        return out
    idx = np.flatnonzero(ok)
    tv = t[idx]
    dt = np.diff(tv)
    dup = np.flatnonzero(dt == 0)
    back = np.flatnonzero(dt < 0)
    for kind, where in (("repeats", dup), ("goes back from", back)):
        for k in where[:_MAX_LOCATIONS]:
            i, j = idx[k], idx[k + 1]
            out.append(f"{src}: {_where(lines, j)}, column 't': t = {_num(tv[k + 1])} {kind} "
                       f"{_num(tv[k])} at {_where(lines, i)}; expected strictly increasing time")
        if len(where) > _MAX_LOCATIONS:
            out.append(f"{src}: column 't': {len(where) - _MAX_LOCATIONS} more steps that "
                       f"{'repeat' if kind == 'repeats' else 'go back'} (expected strictly "
                       "increasing time)")
    pos = dt[dt > 0]
    if len(pos):
        h = float(np.median(pos))
        dev = np.abs(dt - h) / h
        bad = np.flatnonzero((dt > 0) & (dev > SAMPLING_TOLERANCE))
        if len(bad):
            k = bad[int(np.argmax(dev[bad]))]
            first = bad[0]
            out.append(
                f"{src}: column 't': non-uniform sampling: {len(bad)} of {len(dt)} time steps "
                f"differ from the median step {h:.6g} s by more than "
                f"{100 * SAMPLING_TOLERANCE:g} %; first at {_where(lines, idx[first + 1])} "
                f"(step {dt[first]:.6g} s, {100 * dev[first]:.3g} %), largest at "
                f"{_where(lines, idx[k + 1])} (step {dt[k]:.6g} s, {100 * dev[k]:.3g} %); "
                "expected uniform within 1 %")
    return out


def log_problems(log: Log, lines: np.ndarray | None = None,
                 skip: dict[str, np.ndarray] | None = None) -> list[str]:
    """Every problem of a time-series log, one message each (empty: valid).

    Parameters
    ----------
    log : Log
        The columns as read; ``log.source`` names the file in the messages.
    lines : array of int, optional
        The file line of each row (CSV), so messages say ``line N``; without it they
        say ``sample N``.
    skip : dict of column -> bool array, optional
        Cells not to report as NaN (non-numeric cells the CSV scan reported already).

    Returns
    -------
    list of str
        Problems in the order: columns, lengths, values, time axis, sample count.
    """
    src = log.source or "log"
    out = []
    if not log.columns:
        return [f"{src}: no columns; expected at least 't' [s]"]
    out += _name_problems(src, list(log.columns), LOG_COLUMNS, _extra_declared(log), "log")
    if "t" not in log.columns:
        alias = [c for c in log.columns if c.lower() in _TIME_ALIASES]
        hint = f" (rename '{alias[0]}' to 't', in seconds)" if alias else ""
        out.append(f"{src}: missing required column 't' [s] (time){hint}; found "
                   f"{', '.join(log.columns)}")
    out += _length_problems(src, log)
    out += _finite_problems(src, log, lines, skip)
    if "t" in log.columns and np.asarray(log.columns["t"]).dtype.kind in "fiu":
        out += _time_problems(src, np.asarray(log.columns["t"], dtype=float), lines)
    if "contact" in log.columns:
        c = np.asarray(log.columns["contact"])
        bad = np.flatnonzero(np.isfinite(c) & (c != 0) & (c != 1))
        if len(bad):
            out.append(f"{src}: {_where(lines, bad[0])}, column 'contact': found {_num(c[bad[0]])} "
                       f"({len(bad)} such value{'s' if len(bad) > 1 else ''}), expected 0 or 1")
    n = log.n_samples
    if n < MIN_SAMPLES:
        out.append(f"{src}: {n} samples, expected at least {MIN_SAMPLES}")
    return out


def frf_problems(log: Log, lines: np.ndarray | None = None,
                 skip: dict[str, np.ndarray] | None = None) -> list[str]:
    """Every problem of a frequency-response file read as columns (empty: valid).

    Parameters
    ----------
    log : Log
        The FRF file's columns (``w``, ``re``/``im`` or ``mag_db``/``phase_deg``,
        optional ``coherence``) as a :class:`Log`.
    lines : array of int, optional
        The file line of each row, for ``line N`` in the messages.
    skip : dict of column -> bool array, optional
        As for :func:`log_problems`.

    Returns
    -------
    list of str

    Examples
    --------
    >>> import numpy as np
    >>> frf_problems(Log({"w": np.array([1.0, 2.0]), "re": np.ones(2)}, source="f.csv"))
    ["f.csv: column 're' without 'im'; expected both re,im (or mag_db,phase_deg)"]
    """
    src = log.source or "frf"
    cols = log.columns
    out = []
    if not cols:
        return [f"{src}: no columns; expected w and re,im or mag_db,phase_deg"]
    out += _name_problems(src, list(cols), FRF_COLUMNS, _extra_declared(log), "FRF")
    if "w" not in cols:
        out.append(f"{src}: missing required column 'w' [rad/s]; found {', '.join(cols)}")
    pairs = (("re", "im"), ("mag_db", "phase_deg"))
    have_pair = any(a in cols and b in cols for a, b in pairs)
    for a, b in pairs:
        if (a in cols) != (b in cols):
            got, miss = (a, b) if a in cols else (b, a)
            out.append(f"{src}: column '{got}' without '{miss}'; expected both {a},{b}"
                       f"{' (or mag_db,phase_deg)' if a == 're' else ' (or re,im)'}")
    if not have_pair and not any(a in cols or b in cols for a, b in pairs):
        out.append(f"{src}: no response columns; expected re,im or mag_db,phase_deg; found "
                   f"{', '.join(cols)}")
    out += _length_problems(src, log)
    out += _finite_problems(src, log, lines, skip)
    if "w" in cols and np.asarray(cols["w"]).dtype.kind in "fiu":
        w = np.asarray(cols["w"], dtype=float)
        nonpos = np.flatnonzero(np.isfinite(w) & (w <= 0))
        if len(nonpos):
            out.append(f"{src}: {_where(lines, nonpos[0])}, column 'w': found "
                       f"{_num(w[nonpos[0]])} ({len(nonpos)} such "
                       f"value{'s' if len(nonpos) > 1 else ''}), expected positive "
                       "frequencies [rad/s]")
        lo, hi = W_RANGE_RAD_S
        far = np.flatnonzero(np.isfinite(w) & (w > 0) & ((w < lo) | (w > hi)))
        if len(far):
            out.append(f"{src}: {_where(lines, far[0])}, column 'w': found {_num(w[far[0]])} "
                       f"({len(far)} such value{'s' if len(far) > 1 else ''}), expected "
                       f"frequencies from {lo:g} to {hi:g} rad/s")
        ok = np.flatnonzero(np.isfinite(w))
        d = np.diff(w[ok])
        for k in np.flatnonzero(d <= 0)[:_MAX_LOCATIONS]:
            out.append(f"{src}: {_where(lines, ok[k + 1])}, column 'w': found {_num(w[ok[k + 1]])} "
                       f"after {_num(w[ok[k]])}, expected strictly increasing frequencies")
        if np.count_nonzero(d <= 0) > _MAX_LOCATIONS:
            out.append(f"{src}: column 'w': {np.count_nonzero(d <= 0) - _MAX_LOCATIONS} more "
                       "non-increasing steps (expected strictly increasing)")
    if "coherence" in cols:
        c = np.asarray(np.real(cols["coherence"]), dtype=float)   # complex: reported above
        bad = np.flatnonzero(np.isfinite(c) & ((c < 0) | (c > 1)))
        if len(bad):
            out.append(f"{src}: {_where(lines, bad[0])}, column 'coherence': found "
                       f"{_num(c[bad[0]])} ({len(bad)} such value{'s' if len(bad) > 1 else ''}), "
                       "expected a value in [0, 1]")
    if log.n_samples == 0:
        out.append(f"{src}: no data rows; expected at least one frequency")
    return out


@dataclasses.dataclass(frozen=True)
class FileReport(Result):
    """What :func:`validate_file` found in one file.

    ``kind`` is ``"log"`` or ``"frf"`` (``"unknown"`` when the file could not be
    read at all); ``rate_hz`` and ``duration_s`` are those of the time axis (logs)
    and ``None`` for FRFs; ``w_min_rad_s``/``w_max_rad_s`` the frequency range (FRFs).
    """

    path: str = ""
    kind: str = "log"  # a field here: it shadows the class-level tag Result.kind
    columns: tuple[str, ...] = ()
    samples: int = 0
    rate_hz: float | None = None
    duration_s: float | None = None
    problems: tuple[str, ...] = ()
    w_min_rad_s: float | None = None
    w_max_rad_s: float | None = None
    #: for a JSON file: what it is, e.g. "uncertainty weight W(s) of order 2, 58 frequencies"
    description: str = ""

    @property
    def ok(self) -> bool:
        """True when the file has no problem."""
        return not self.problems

    def summary(self) -> str:
        """One line: path, kind, columns, samples, rate and duration (or frequency range)."""
        cols = ",".join(self.columns)
        if self.kind in JSON_KINDS:
            return f"{self.path}: {self.kind}: {self.description}"
        if self.kind == "frf":
            rng = (f", w {self.w_min_rad_s:.4g}..{self.w_max_rad_s:.4g} rad/s"
                   if self.w_min_rad_s is not None else "")
            return f"{self.path}: frf, columns {cols}, {self.samples} frequencies{rng}"
        rate = f"{self.rate_hz:.6g} Hz" if self.rate_hz is not None else "rate unknown"
        dur = f"{self.duration_s:.6g} s" if self.duration_s is not None else "duration unknown"
        return f"{self.path}: {self.kind}, columns {cols}, {self.samples} samples, {rate}, {dur}"


#: the JSON formats :func:`rsea_design.validate.validate_file` recognises -> what writes them
JSON_KINDS = {
    "weight": "an uncertainty weight W(s) ('rsea-design uncertainty --json' or --out)",
    "friction_map": "a steady-state speed/torque map ('rsea-design import epos --steady-state')",
    "torque_controller": "a torque controller ('rsea-design synthesize --out', or --json)",
}


def _mat_columns(path: Path) -> tuple[dict, dict, list[str]]:
    """Read a .mat file; problems for variables that are not vectors or strings."""
    import scipy.io

    metadata, cols = _read_mat(path)  # raises InputError when unreadable
    problems = []
    try:
        raw = scipy.io.loadmat(str(path), squeeze_me=True)
    except Exception:  # already read once above; be safe
        raw = {}
    for k, v in raw.items():
        if k.startswith("__") or k in cols or k in metadata:
            continue
        arr = np.asarray(v)
        if arr.ndim == 0 and arr.dtype.kind in "fiub":
            continue  # a numeric scalar (e.g. a sample time): not a column, not a problem
        shape = "x".join(str(s) for s in np.shape(v)) or "scalar"
        problems.append(f"{path}: variable '{k}': found a {shape} {np.asarray(v).dtype} value, "
                        "expected a numeric vector (one column) or a string (metadata)")
    return metadata, cols, problems


def validate_table(path: str | Path) -> FileReport:
    """Read a log or FRF file (CSV or .mat) and list every problem.

    The kind is detected from the columns: a ``w`` column makes it an FRF file,
    otherwise a time-series log. (:func:`rsea_design.validate.validate_file` checks the
    JSON files the stages write too.)

    Parameters
    ----------
    path : str or Path

    Returns
    -------
    FileReport
        ``problems`` empty when the file is valid.
    """
    path = Path(path)
    src = str(path)
    problems: list[str] = []

    def report(kind="unknown", cols=None, **kw):
        return FileReport(path=src, kind=kind, columns=tuple(cols or ()), samples=kw.get("n", 0),
                          rate_hz=kw.get("rate"), duration_s=kw.get("dur"),
                          problems=tuple(problems), w_min_rad_s=kw.get("wmin"),
                          w_max_rad_s=kw.get("wmax"))

    try:
        check_input_file(path, "a CSV or .mat file")
    except InputError as err:
        problems.append(str(err))
        return report()
    suffix = path.suffix.lower()
    lines = skip = None
    if suffix == ".mat":
        try:
            metadata, cols, mat_problems = _mat_columns(path)
        except InputError as err:
            problems.append(str(err))
            return report()
        problems += mat_problems
        if not cols:
            problems.append(f"{src}: no numeric vector variables; expected variables named "
                            "like the log columns (t, tau_m, ...) or FRF columns (w, re, im)")
            return report()
    else:
        kind = detect_kind(path)
        if kind:
            problems.append(foreign_format_message(path, kind))
            return report()
        if suffix not in (".csv", ".mat"):
            problems.append(f"{src}: extension '{path.suffix or '(none)'}' is not a known "
                            "format; expected a .csv or .mat file")
        scan = _scan_csv(path)
        wrong_sep = _wrong_delimiter(path, scan)
        if wrong_sep:
            problems.append(wrong_sep)
            return report()
        problems += scan.problems
        if not scan.names:
            return report()
        dup = [n for n in duplicates(scan.names) if n]
        if dup:
            problems.append(f"{src}: line {scan.header_line}: duplicated column(s) "
                            f"{', '.join(dup)}; expected each column once")
        metadata = scan.metadata
        cols = {}
        skip = {}
        for i, n in enumerate(scan.names):
            if n and n not in cols:
                cols[n] = scan.data[:, i]
                skip[n] = scan.bad_cells[:, i]
        lines = scan.row_lines
    log = Log(columns=cols, metadata=metadata, source=src)
    is_frf = "w" in cols or ("t" not in cols and any(c in cols for c in FRF_COLUMNS))
    if is_frf:
        # non-numeric cells (NaN here) were reported by the scan: skip them
        problems += frf_problems(log, lines, skip)
    else:
        problems += log_problems(log, lines, skip)
    n = log.n_samples
    if is_frf:
        w = np.asarray(np.real(cols.get("w", [])), dtype=float)   # complex: a problem above
        w = w[np.isfinite(w)]
        return report("frf", cols, n=n, wmin=float(w.min()) if len(w) else None,
                      wmax=float(w.max()) if len(w) else None)
    rate = dur = None
    if "t" in cols:
        t = np.asarray(np.real(cols["t"]), dtype=float)     # complex: a problem above
        t = t[np.isfinite(t)]
        if len(t) >= 2:
            dur = float(t[-1] - t[0])
            d = np.diff(t)
            d = d[d > 0]
            if len(d):
                rate = float(1.0 / np.median(d))
    return report("log", cols, n=n, rate=rate, dur=dur)


def foreign_format_message(path: str | Path, kind: str) -> str:
    """The message for a file in a format that ``rsea-design import`` converts.

    >>> foreign_format_message("run.csv", "epos").split("; ")
    ["run.csv: looks like an 'epos' file (a foreign format), not a log", 'convert it with: rsea-design import epos run.csv --out LOG.csv']
    """
    article = "an" if kind[:1] in "aeiou" else "a"
    return (f"{path}: looks like {article} '{kind}' file (a foreign format), not a log; "
            f"convert it with: rsea-design import {kind} {path} --out LOG.csv")


def _wrong_delimiter(path: Path, scan) -> str | None:
    """One message for a header separated by ';' or tabs instead of commas."""
    if len(scan.names) == 1:
        for sep, name in ((";", "';'"), ("\t", "tabs")):
            if sep in scan.names[0]:
                return (f"{path}: line {scan.header_line}: header cells separated by {name}, "
                        "expected ',' (comma-separated values)")
    return None

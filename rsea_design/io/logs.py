"""Time-series logs and frequency-response files: the project's formats.

Time-series log (CSV): optional leading metadata lines ``# key: value``, one
header row of column names, then numeric rows, SI units. Known columns are in
:data:`LOG_COLUMNS`. Frequency-response file (CSV): ``w`` [rad/s] and either
``re``, ``im`` or ``mag_db``, ``phase_deg``; optional ``coherence``.
MATLAB ``.mat`` files with the same variable names are read too.

This module holds the formats and writes them; :mod:`rsea_design.io.validate` lists every
problem of a file, and :mod:`rsea_design.io.read` reads one (raising
:class:`~rsea_design.errors.InputError` that names the file on its first problem).
"""

from __future__ import annotations

import dataclasses
import html
import io as _io
import re
import struct
import zlib
from collections import Counter
from pathlib import Path
from typing import Mapping

import numpy as np

from .. import limits as _limits
from ..atomic import atomic_write
from ..errors import InputError
from ..limits import read_input_bytes
from ..units import db

#: column name -> (unit, description)
LOG_COLUMNS: dict[str, tuple[str, str]] = {
    "t": ("s", "time, strictly increasing, uniformly sampled within 1 %"),
    "tau_m": ("N m", "motor torque command"),
    "theta_m": ("rad", "motor angle"),
    "theta_h": ("rad", "human joint (knee) angle"),
    "tau_d": ("N m", "desired output torque"),
    "tau_o": ("N m", "measured output (spring) torque"),
    "omega_m": ("rad/s", "motor speed"),
    "i_m": ("A", "motor current"),
    "grf": ("N", "summed ground contact force"),
    "contact": ("1", "foot on the ground (0 or 1)"),
    "theta_hip": ("rad", "hip angle"),
}

#: FRF column name -> (unit, description)
FRF_COLUMNS: dict[str, tuple[str, str]] = {
    "w": ("rad/s", "frequency, positive and increasing"),
    "re": ("1", "real part of the response"),
    "im": ("1", "imaginary part of the response"),
    "mag_db": ("dB", "magnitude"),
    "phase_deg": ("deg", "phase"),
    "coherence": ("1", "coherence, 0 to 1"),
}


@dataclasses.dataclass(frozen=True)
class Log:
    """A time-series log: named SI columns of equal length, and metadata."""

    columns: Mapping[str, np.ndarray]
    metadata: Mapping[str, str] = dataclasses.field(default_factory=dict)
    source: str = ""

    def __repr__(self) -> str:
        """One line: source, samples, rate, columns (never the data).

        >>> Log({"t": np.arange(3) * 1e-3, "tau_m": np.zeros(3)}, source="f.csv")
        Log('f.csv': 3 samples at 1000 Hz, columns t, tau_m)
        """
        rate = ""
        if "t" in self.columns and self.n_samples > 1 and self.sample_time_s > 0:
            rate = f" at {1.0 / self.sample_time_s:.6g} Hz"
        meta = f", {len(self.metadata)} metadata keys" if self.metadata else ""
        return (f"Log({self.source or 'unnamed'!r}: {self.n_samples} samples{rate}, columns "
                f"{', '.join(self.columns) or 'none'}{meta})")

    def __getitem__(self, name: str) -> np.ndarray:
        try:
            return self.columns[name]
        except KeyError:
            raise InputError(
                f"{self.source or 'log'}: no column '{name}' (columns: {', '.join(self.columns)})"
            ) from None

    def __contains__(self, name: str) -> bool:
        return name in self.columns

    @property
    def n_samples(self) -> int:
        return len(next(iter(self.columns.values()))) if self.columns else 0

    @property
    def sample_time_s(self) -> float:
        t = self.columns["t"]
        return float((t[-1] - t[0]) / (len(t) - 1))

    def require(self, *names: str, purpose: str = "") -> None:
        """Raise InputError naming every missing column (and what needs it)."""
        missing = [n for n in names if n not in self.columns]
        if missing:
            why = f" for {purpose}" if purpose else ""
            raise InputError(
                f"{self.source or 'log'}: missing column(s) {', '.join(missing)}{why}; "
                f"found {', '.join(self.columns) or 'none'}"
            )


@dataclasses.dataclass(frozen=True)
class Frf:
    """A measured frequency response: w [rad/s] and complex response, optional coherence."""

    w_rad_s: np.ndarray
    response: np.ndarray
    coherence: np.ndarray | None = None
    metadata: Mapping[str, str] = dataclasses.field(default_factory=dict)
    source: str = ""

    def __repr__(self) -> str:
        w = np.asarray(self.w_rad_s, dtype=float)
        span = f", {w.min():.4g} to {w.max():.4g} rad/s" if w.size else ""
        coh = ", with coherence" if self.coherence is not None else ""
        return f"Frf({self.source or 'unnamed'!r}: {w.size} points{span}{coh})"

    def _repr_html_(self) -> str:
        """How Jupyter shows an FRF: a table of its points (frequency, |G| and phase, coherence),
        the first and last few when there are many."""
        w = np.asarray(self.w_rad_s, dtype=float)
        g = np.asarray(self.response, dtype=complex)
        coh = None if self.coherence is None else np.asarray(self.coherence, dtype=float)
        keep = list(range(len(w))) if len(w) <= 12 else [*range(5), -1, *range(len(w) - 5, len(w))]
        head = "<th>w [rad/s]</th><th>|G| [dB]</th><th>phase [deg]</th>" + (
            "<th>coherence [1]</th>" if coh is not None else "")
        body = []
        for i in keep:
            if i < 0:
                body.append(f"<tr><td colspan='4'>... {len(w) - 10} more points</td></tr>")
                continue
            cells = [f"{w[i]:.4g}", f"{db(g[i]):.3f}" if g[i] != 0 else "-inf",
                     f"{np.degrees(np.angle(g[i])):.2f}"] + ([f"{coh[i]:.3f}"] if coh is not None
                                                           else [])
            body.append("<tr>" + "".join(f"<td>{c}</td>" for c in cells) + "</tr>")
        return (f"<table><caption style='text-align:left'>{html.escape(repr(self))}</caption>"
                f"<tr>{head}</tr>{''.join(body)}</table>")

    def to_frd(self):
        """The response as a ``control.FRD`` (python-control), at ``w_rad_s``.

        >>> f = Frf(np.array([1.0, 10.0]), np.array([1.0 + 0j, 0.5j]), source="g")
        >>> d = f.to_frd()
        >>> d.omega.tolist()
        [1.0, 10.0]
        >>> Frf.from_frd(d, source="g")
        Frf('g': 2 points, 1 to 10 rad/s)
        >>> np.allclose(Frf.from_frd(d).response, f.response)
        True
        """
        import control   # python-control: only when an FRD is asked for (io stays light)

        return control.frd(np.asarray(self.response, dtype=complex),
                           np.asarray(self.w_rad_s, dtype=float))

    @classmethod
    def from_frd(cls, frd, source: str = "", metadata: Mapping[str, str] | None = None) -> "Frf":
        """An :class:`Frf` from a SISO ``control.FRD`` (its ``omega`` [rad/s] and response).

        Raises
        ------
        InputError
            Not an FRD, not SISO, or a response that is not finite.
        """
        return as_frf(frd, source=source, metadata=metadata)


def as_frf(obj, source: str = "", metadata: Mapping[str, str] | None = None) -> Frf:
    """``obj`` as an :class:`Frf`: an Frf unchanged, a SISO ``control.FRD`` converted.

    Every stage that takes measured FRFs (``fit_weight``, ``uncertainty_envelope``,
    ``synthesize_q``, ``verify_q``, ``design_torque_controller``) accepts either.
    """
    if isinstance(obj, Frf):
        return obj
    omega, frdata = getattr(obj, "omega", None), getattr(obj, "frdata", None)
    if omega is None or frdata is None:
        raise InputError(f"FRF: found {type(obj).__name__}, expected an Frf or a control.FRD")
    frdata = np.asarray(frdata)
    if frdata.ndim != 3 or frdata.shape[:2] != (1, 1):
        raise InputError(f"FRF {source or getattr(obj, 'name', '')}: a {frdata.shape[0]}x"
                         f"{frdata.shape[1] if frdata.ndim > 1 else 1} FRD; expected SISO (1x1)")
    w = np.asarray(omega, dtype=float).ravel()
    h = frdata[0, 0, :].astype(complex)
    if not (np.all(np.isfinite(w)) and np.all(np.isfinite(h))):
        raise InputError(f"FRF {source or getattr(obj, 'name', '')}: omega or response contains NaN/inf")
    return Frf(w, h, None, dict(metadata or {}), source or str(getattr(obj, "name", "") or ""))


def as_frfs(frfs) -> list[Frf] | None:
    """A list of :class:`Frf` from an Frf, a ``control.FRD`` or a sequence of them (None: None)."""
    if frfs is None:
        return None
    if isinstance(frfs, Frf) or hasattr(frfs, "frdata"):
        return [as_frf(frfs)]
    return [as_frf(f) for f in frfs]


def _format_metadata(metadata: Mapping[str, str]) -> str:
    lines = []
    for k, v in metadata.items():
        # every line break str.splitlines knows (\r, U+2028, ...) would split the line
        v = " ".join(str(v).splitlines())
        if ":" in k or len(str(k).splitlines()) > 1:
            raise InputError(f"metadata key {k!r} may not contain ':' or a line break")
        if "\x00" in k or "\x00" in v:
            raise InputError(f"metadata {k!r}: NUL characters cannot be written to a text file")
        lines.append(f"# {k}: {v}\n")
    return "".join(lines)


def _check_names(names: list[str]) -> None:
    """Column names must survive the CSV header: no ',', line break, '#' start, padding."""
    for n in names:
        if (not n or "," in n or len(n.splitlines()) != 1 or n != n.strip()
                or n.startswith("#")):
            raise InputError(f"column name {n!r} cannot be written to a CSV header; expected a "
                             "non-empty name without ',', line breaks, a leading '#' or "
                             "surrounding spaces")


def _format_table(names: list[str], cols: list[np.ndarray], digits: int | None = None) -> str:
    fmt = repr if digits is None else (lambda x: f"{x:.{digits}g}")
    buf = _io.StringIO()
    buf.write(",".join(names) + "\n")
    mat = np.column_stack([np.asarray(c, dtype=float) for c in cols])
    for row in mat:
        buf.write(",".join(fmt(float(x)) for x in row) + "\n")
    return buf.getvalue()


def write_log(path: str | Path, log: Log, digits: int | None = None) -> Path:
    """Write a log as CSV atomically, byte-identical for equal data.

    ``digits``: significant digits per value (``None``: full precision, lossless).
    """
    names = list(log.columns)
    _check_names(names)
    if "t" in names:
        names.remove("t")
        names.insert(0, "t")
    return atomic_write(path, _format_metadata(log.metadata) +
                        _format_table(names, [log.columns[n] for n in names], digits))


def write_frf(path: str | Path, frf: Frf, digits: int | None = None) -> Path:
    """Write an FRF file (``w``, ``re``, ``im`` and ``coherence`` when known) atomically."""
    names = ["w", "re", "im"]
    cols = [frf.w_rad_s, np.real(frf.response), np.imag(frf.response)]
    if frf.coherence is not None:
        names.append("coherence")
        cols.append(frf.coherence)
    return atomic_write(path, _format_metadata(frf.metadata) + _format_table(names, cols, digits))


@dataclasses.dataclass(frozen=True)
class _CsvScan:
    """A CSV read without stopping: what could be parsed and every problem met."""

    metadata: dict[str, str]
    names: list[str]
    data: np.ndarray          # rows x columns, NaN where a cell was not a number
    header_line: int          # 1-based line of the header row (0: none)
    row_lines: np.ndarray     # 1-based file line of each data row
    bad_cells: np.ndarray     # bool mask, True where a cell was not a number
    problems: list[str]


_MAX_CELL_PROBLEMS = 10  # per column; the rest are counted in one line
# line breaks str.splitlines knows besides \n and \r\n: their presence sends a file to the
# careful (line by line) parser, so both parsers agree on what a line is
_OTHER_BREAKS = (b"\r", b"\x0b", b"\x0c", b"\x1c", b"\x1d", b"\x1e")


def _scan_csv(path: Path) -> _CsvScan:
    """Parse a CSV log or FRF file, collecting every problem instead of raising.

    Linear in the file's size: a valid ASCII file is parsed by ``numpy.loadtxt`` (C);
    anything it refuses is parsed again line by line to name every bad cell. Only
    regular files are read, at most :data:`~rsea_design.limits.MAX_INPUT_BYTES`,
    with at most :data:`MAX_COLUMNS` columns and :data:`MAX_ROWS` rows.
    """
    empty = _CsvScan({}, [], np.zeros((0, 0)), 0, np.zeros(0, dtype=int),
                     np.zeros((0, 0), dtype=bool), [])
    try:
        raw = read_input_bytes(path, "a CSV log or FRF file")
    except InputError as err:
        return dataclasses.replace(empty, problems=[str(err)])
    if not raw or raw.isspace():
        return dataclasses.replace(empty, problems=[
            f"{path}: empty file; expected a CSV header of column names and data rows"])
    if b"\x00" in raw[:4096]:
        return dataclasses.replace(empty, problems=[
            f"{path}: binary content (NUL bytes), not a CSV text file; expected CSV or .mat"])
    if raw.isascii() and raw.count(b"\r") == raw.count(b"\r\n") and not any(
            c in raw for c in _OTHER_BREAKS[1:]):
        fast = _scan_fast(path, raw, empty)
        if fast is not None:
            return fast
    try:
        text = raw.decode("utf-8")
    except UnicodeDecodeError as err:
        return dataclasses.replace(empty, problems=[
            f"{path}: not a text CSV file (byte {err.start} is not UTF-8); expected CSV or .mat"])
    del raw
    if text.startswith("\ufeff"):
        text = text[1:]
    lines = text.splitlines()
    del text
    head = _head(path, lines, empty)
    if isinstance(head, _CsvScan):
        return head
    metadata, names, header_line, problems = head
    i = header_line  # index of the first line after the header
    n_cols = len(names)
    if len(lines) - i > _limits.MAX_ROWS:
        return _too_many_rows(path, empty, metadata, names, header_line, len(lines) - i)
    data = np.full((len(lines) - i, n_cols), np.nan)
    bad = np.zeros((len(lines) - i, n_cols), dtype=bool)
    row_lines: list[int] = []
    bad_text: dict[tuple[int, int], str] = {}
    shown = np.zeros(n_cols, dtype=int)
    r = 0
    for j, line in enumerate(lines[i:], start=header_line + 1):
        if not line.strip():
            continue
        cells = line.split(",")
        if len(cells) != n_cols:
            problems.append(f"{path}: line {j}: {len(cells)} cells, expected {n_cols} "
                            "(one per column)")
            cells = (cells + [""] * n_cols)[:n_cols]
        try:
            data[r] = [float(c) for c in cells]
        except ValueError:
            for c, cell in enumerate(cells):
                try:
                    data[r, c] = float(cell)
                except ValueError:
                    bad[r, c] = True
                    shown[c] += 1
                    if shown[c] <= _MAX_CELL_PROBLEMS:
                        bad_text[(r, c)] = cell.strip()
        row_lines.append(j)
        r += 1
    data, bad = data[:r], bad[:r]
    for (rr, c), cell in sorted(bad_text.items()):  # in file order (row-major)
        problems.append(f"{path}: line {row_lines[rr]}, column '{names[c]}': found "
                        f"{cell!r}, expected a number")
    for c, name in enumerate(names):
        if shown[c] > _MAX_CELL_PROBLEMS:
            problems.append(f"{path}: column '{name}': {shown[c] - _MAX_CELL_PROBLEMS} "
                            "more non-numeric cells (expected numbers)")
    return _CsvScan(metadata, names, data, header_line, np.array(row_lines, dtype=int), bad,
                    problems)


def _head(path: Path, lines, empty):
    """Metadata, header names, the header's 1-based line and header problems (or a scan)."""
    metadata: dict[str, str] = {}
    i = 0
    while i < len(lines) and (lines[i].startswith("#") or not lines[i].strip()):
        body = lines[i][1:].strip()
        if ":" in body:
            k, v = body.split(":", 1)
            metadata[k.strip()] = v.strip()
        i += 1
    if i >= len(lines):
        return dataclasses.replace(empty, metadata=metadata, problems=[
            f"{path}: empty file (metadata only, no header row); "
            "expected a CSV header of column names and data rows"])
    problems: list[str] = []
    header = lines[i]
    n_cols = header.count(",") + 1
    if n_cols > _limits.MAX_COLUMNS:
        return dataclasses.replace(empty, metadata=metadata, header_line=i + 1, problems=[
            f"{path}: line {i + 1}: {n_cols} columns in the header, more than the "
            f"{_limits.MAX_COLUMNS} accepted; expected a log or FRF file of at most "
            f"{_limits.MAX_COLUMNS} columns"])
    # names as written, or quoted as spreadsheet programs write them ("t","tau_m")
    names = [_unquote(c.strip()) for c in header.split(",")]
    for k, n in enumerate(names):
        if not n:
            problems.append(f"{path}: line {i + 1}: column {k + 1} of the header has no "
                            "name; expected a column name")
    return metadata, names, i + 1, problems


def _too_many_rows(path, empty, metadata, names, header_line, n) -> _CsvScan:
    # no names: nothing downstream looks at the (unread) columns
    return dataclasses.replace(empty, metadata=metadata, header_line=header_line,
                               problems=[f"{path}: about {n} data rows, more than the "
                                         f"{_limits.MAX_ROWS} accepted; expected a log of at most "
                                         f"{_limits.MAX_ROWS} rows (split it)"])


class _Lines:
    """The first lines of an ASCII byte string, read lazily (for the header only)."""

    def __init__(self, raw: bytes):
        self.raw, self.starts, self.pos = raw, [], 0

    def _more(self, k: int) -> None:
        while len(self.starts) <= k and self.pos < len(self.raw):
            self.starts.append(self.pos)
            end = self.raw.find(b"\n", self.pos)
            self.pos = len(self.raw) if end < 0 else end + 1

    def __getitem__(self, k: int) -> str:
        self._more(k)
        if k >= len(self.starts):
            raise IndexError(k)
        a = self.starts[k]
        b = self.raw.find(b"\n", a)
        return self.raw[a:len(self.raw) if b < 0 else b].rstrip(b"\r").decode("ascii")

    def has(self, k: int) -> bool:
        self._more(k)
        return k < len(self.starts)


#: a byte that is not white space (a data row after the header)
_NON_BLANK = re.compile(rb"\S")


def _scan_fast(path: Path, raw: bytes, empty) -> _CsvScan | None:
    """The scan of a well-formed ASCII CSV by ``numpy.loadtxt``; None to parse it line by line."""
    lines = _Lines(raw)
    metadata: dict[str, str] = {}
    i = 0
    while lines.has(i) and (lines[i].startswith("#") or not lines[i].strip()):
        i += 1
    if not lines.has(i) or i > 10_000:
        return None  # metadata only, or an absurd preamble: the careful parser says why
    # the header and everything before it, through the shared code (same messages)
    head = _head(path, [lines[k] for k in range(i + 1)], empty)
    if isinstance(head, _CsvScan):
        return head
    metadata, names, header_line, problems = head
    if problems:
        return None
    end = raw.find(b"\n", lines.starts[i])
    body_start = len(raw) if end < 0 else end + 1
    n_lines = raw.count(b"\n", body_start) + (0 if raw.endswith(b"\n") else 1)
    if n_lines > _limits.MAX_ROWS:
        return _too_many_rows(path, empty, metadata, names, header_line, n_lines)
    if _NON_BLANK.search(raw, min(body_start, len(raw))) is None:
        # no data row: loadtxt would warn ("input contained no data"), the careful parser
        # says why (a check, not a warnings filter: those are process-wide, shared by threads)
        return None
    fh = _io.BytesIO(raw)  # shares the bytes, no copy
    fh.seek(min(body_start, len(raw)))
    try:
        data = np.loadtxt(fh, delimiter=",", dtype=float, ndmin=2, comments=None,
                          encoding="ascii")
    except ValueError:
        return None
    n_rows, n_cols = data.shape[0], len(names)
    if data.shape[1] != n_cols or n_rows != n_lines or n_rows == 0:
        return None  # blank lines between rows, or a column count the careful parser reports
    row_lines = np.arange(header_line + 1, header_line + 1 + n_rows)
    return _CsvScan(metadata, names, data, header_line, row_lines,
                    np.zeros(data.shape, dtype=bool), [])


def duplicates(names) -> list[str]:
    """The names that occur more than once, sorted; linear in the number of names.

    >>> duplicates(["t", "a", "t", "b", "a"])
    ['a', 't']
    """
    return sorted(n for n, k in Counter(names).items() if k > 1)


def _unquote(name: str) -> str:
    if len(name) >= 2 and name[0] == name[-1] and name[0] in "\"'":
        return name[1:-1].strip()
    return name


def _check_mat_size(path: Path) -> None:
    """Refuse a .mat file whose variables decompress to more than :data:`MAX_MAT_DECODED_BYTES`.

    A MAT v5 file stores each variable as a data element, compressed (zlib) or not: the
    elements are walked and every compressed one is inflated in 1 MiB steps that are
    counted and discarded, so a small file that inflates to gigabytes (a zip bomb) is
    refused after at most the bound's worth of work, before ``scipy.io.loadmat`` would
    hold it all in memory. Other layouts (v4, v7.3/HDF5) are left to scipy.
    """
    raw = read_input_bytes(path, "a MATLAB .mat file")
    if len(raw) < 128 or raw[126:128] not in (b"IM", b"MI"):
        return
    end = "<" if raw[126:128] == b"IM" else ">"
    total = 0
    pos = 128
    while pos + 8 <= len(raw):
        typ, nbytes = struct.unpack(end + "II", raw[pos:pos + 8])
        if typ >> 16:  # small data element: its data sits in the tag
            pos += 8
            continue
        if typ == 15:  # miCOMPRESSED
            d = zlib.decompressobj()
            data = raw[pos + 8:pos + 8 + nbytes]
            try:
                while data and total <= _limits.MAX_MAT_DECODED_BYTES:
                    total += len(d.decompress(data, 1 << 20))
                    data = d.unconsumed_tail
            except zlib.error:
                return  # corrupt: scipy reports it
            pos += 8 + nbytes
        else:
            total += nbytes
            pos += 8 + nbytes + (-nbytes) % 8
        if total > _limits.MAX_MAT_DECODED_BYTES:
            raise InputError(f"{path}: its variables decompress to more than "
                             f"{_limits._mib(_limits.MAX_MAT_DECODED_BYTES)}; expected a .mat log or "
                             "FRF file of at most that size")


def _read_mat(path: Path) -> tuple[dict[str, str], dict[str, np.ndarray]]:
    import scipy.io

    _check_mat_size(path)
    try:
        raw = scipy.io.loadmat(str(path), squeeze_me=True)
    except Exception as err:  # scipy raises several types for non-MAT input
        raise InputError(f"{path}: not a readable MATLAB .mat file ({err})") from None
    cols = {}
    metadata = {}
    for k, v in raw.items():
        if k.startswith("__"):
            continue
        if isinstance(v, str):
            metadata[k] = v
            continue
        arr = np.asarray(v)
        if arr.dtype.kind in "fiub" and arr.ndim == 1:
            cols[k] = arr.astype(float)
        elif arr.dtype.kind == "c" and arr.ndim == 1:
            cols[k] = arr
    return metadata, cols

"""Read a time-series log or an FRF file (CSV or .mat), checked against its format.

:func:`read_log` and :func:`read_frf` raise :class:`~rsea_design.errors.InputError` on the
first problem :mod:`rsea_design.io.validate` finds (naming the file, the line or column);
a file in a foreign format that ``rsea-design import`` converts is named as such.
"""

from __future__ import annotations

from pathlib import Path

import numpy as np

from ..errors import InputError
from ..limits import check_input_file
from ..units import from_db
from .importers import detect_kind
from .logs import Frf, Log, _read_mat, _scan_csv, duplicates
from .validate import foreign_format_message, frf_problems, log_problems

__all__ = ["read_frf", "read_log"]


def _foreign_hint(path: Path) -> str | None:
    """A "convert it with rsea-design import KIND" message when the file is a foreign format."""
    kind = detect_kind(path)
    return foreign_format_message(path, kind) if kind else None


def _load(path: str | Path):
    """Metadata, columns, path and the file line of each row (``None`` for .mat)."""
    path = check_input_file(path, "a CSV or .mat log or FRF file")
    if path.suffix.lower() == ".mat":
        metadata, cols = _read_mat(path)
        return metadata, cols, path, None
    scan = _scan_csv(path)
    if scan.problems:
        raise InputError(_foreign_hint(path) or scan.problems[0])
    names = scan.names
    if len(set(names)) != len(names):
        dup = duplicates(names)
        raise InputError(f"{path}: duplicated column(s) {', '.join(dup)}")
    cols = {n: scan.data[:, i].copy() for i, n in enumerate(names)}
    return scan.metadata, cols, path, scan.row_lines


def read_log(path: str | Path, validate: bool = True) -> Log:
    """Read a time-series log (CSV or .mat). With ``validate``, raise on the first problem."""
    metadata, cols, path, lines = _load(path)
    log = Log(columns=cols, metadata=metadata, source=str(path))
    if validate:
        problems = log_problems(log, lines=lines)
        if problems:
            raise InputError(_foreign_hint(path) or problems[0])
    return log


def read_frf(path: str | Path, validate: bool = True) -> Frf:
    """Read an FRF file (CSV or .mat) into an :class:`Frf`."""
    metadata, cols, path, lines = _load(path)
    if validate:
        problems = frf_problems(Log(columns=cols, metadata=metadata, source=str(path)),
                                lines=lines)
        if problems:
            raise InputError(_foreign_hint(path) or problems[0])
    if "w" not in cols:
        raise InputError(f"{path}: missing column 'w' [rad/s]")
    if "re" in cols and "im" in cols:
        resp = cols["re"] + 1j * cols["im"]
    elif "mag_db" in cols and "phase_deg" in cols:
        resp = from_db(cols["mag_db"]) * np.exp(1j * np.deg2rad(cols["phase_deg"]))
    else:
        raise InputError(f"{path}: expected columns re,im or mag_db,phase_deg; found {', '.join(cols)}")
    return Frf(w_rad_s=cols["w"], response=resp, coherence=cols.get("coherence"),
               metadata=metadata, source=str(path))

"""Shared pieces of the importers: reading delimited text, provenance, option checks."""

from __future__ import annotations

import re
from pathlib import Path
from typing import Mapping

import numpy as np

from ...errors import InputError, did_you_mean


def read_text(path: Path, what: str) -> str:
    """The file's text (UTF-8, else Latin-1), with clear errors for missing/binary files."""
    path = Path(path)
    if not path.exists():
        raise InputError(f"{path}: no such file")
    if path.is_dir():
        raise InputError(f"{path}: is a directory, expected {what}")
    raw = path.read_bytes()
    if not raw.strip():
        raise InputError(f"{path}: empty file, expected {what}")
    if b"\x00" in raw[:4096]:
        raise InputError(f"{path}: binary content (NUL bytes), expected {what}")
    try:
        text = raw.decode("utf-8")
    except UnicodeDecodeError:
        text = raw.decode("latin-1")
    return text[1:] if text.startswith("\ufeff") else text


def parse_table(path: Path, lines: list[str], first_line: int, names: list[str],
                delimiter: str | None) -> dict[str, np.ndarray]:
    """Numeric rows -> columns by name; raise naming the line and column of a bad cell.

    ``lines`` are the data lines (blank ones skipped), ``first_line`` the 1-based file
    line of ``lines[0]``; ``delimiter`` None splits on whitespace.
    """
    rows = []
    numbers = []
    for j, line in enumerate(lines, start=first_line):
        if not line.strip():
            continue
        cells = line.split(delimiter) if delimiter else line.split()
        if delimiter and line.endswith(delimiter):  # tolerate a trailing delimiter
            cells = cells[:-1] if cells and not cells[-1].strip() else cells
        if len(cells) != len(names):
            raise InputError(f"{path}: line {j}: {len(cells)} cells, expected {len(names)} "
                             f"({delimiter or 'whitespace'}-separated: {', '.join(names)})")
        rows.append(cells)
        numbers.append(j)
    if not rows:
        raise InputError(f"{path}: no data rows after the header; expected numeric rows")
    try:
        data = np.array(rows, dtype=float)
    except ValueError:
        for cells, j in zip(rows, numbers):
            for name, cell in zip(names, cells):
                try:
                    float(cell)
                except ValueError:
                    raise InputError(f"{path}: line {j}, column '{name}': found "
                                     f"{cell.strip()!r}, expected a number") from None
        raise
    return {n: data[:, i] for i, n in enumerate(names)}


def require_columns(path: Path, cols: Mapping[str, np.ndarray], names, fmt: str) -> None:
    """Raise naming the file, the missing columns and the format expected."""
    missing = [n for n in names if n not in cols]
    if missing:
        hints = "".join(did_you_mean(m, cols) for m in missing)
        raise InputError(f"{path}: missing column(s) {', '.join(missing)}{hints} for a {fmt}; "
                         f"found {', '.join(list(cols)[:12])}{' ...' if len(cols) > 12 else ''}")


def provenance(path: Path) -> dict[str, str]:
    """Metadata from a ``SOURCE.md`` next to the file (or up to 3 folders above).

    Picks the first ``- Data:`` bullet as the citation and the ``License:`` sentence;
    records the SOURCE.md path. Empty when there is none (a user's own file).
    """
    here = Path(path).resolve().parent
    for folder in [here, *list(here.parents)[:3]]:
        src = folder / "SOURCE.md"
        if src.is_file():
            text = src.read_text(encoding="utf-8", errors="replace")
            out = {"source_notes": str(src)}
            title = next((ln.lstrip("# ").strip() for ln in text.splitlines()
                          if ln.startswith("# ")), "")
            if title:
                out["dataset"] = title
            bullets = _bullets(text)
            data = next((b for b in bullets if b.startswith("Data:")), "")
            if data:
                out["citation"] = data[len("Data:"):].strip()
            lic = re.search(r"License:?\s*([^.]*(?:\.\d[^.]*)*\.?)", text)
            if lic:
                out["license"] = " ".join(lic.group(1).split())
            else:
                m = re.search(r"\b(CC BY(?:-SA)? \d\.\d|MIT|GPL \(>= ?\d\))", text)
                if m:
                    out["license"] = m.group(1)
            return out
    return {}


def _bullets(text: str) -> list[str]:
    """Markdown ``- `` bullets, continuation lines joined."""
    out: list[str] = []
    for ln in text.splitlines():
        if ln.startswith("- "):
            out.append(ln[2:].strip())
        elif out and ln.startswith("  ") and ln.strip():
            out[-1] += " " + ln.strip()
        elif not ln.strip():
            out.append("") if out and out[-1] else None
    return [b for b in out if b]


def check_choice(path, option: str, value: str, choices: Mapping[str, str]) -> str:
    """Resolve an option value through an alias table; raise with the accepted values."""
    key = str(value).lower()
    if key not in choices:
        raise InputError(f"{path}: option {option}={value!r} is not known; expected one of "
                         f"{', '.join(sorted(set(choices)))}{did_you_mean(key, choices)}")
    return choices[key]


SIDES = {"rt": "rt", "right": "rt", "r": "rt", "lt": "lt", "left": "lt", "l": "lt"}

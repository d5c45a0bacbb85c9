"""Shared pieces of the importers: reading delimited text, provenance, option checks."""

from __future__ import annotations

import re
from pathlib import Path
from typing import Mapping

import numpy as np

from ...errors import InputError, did_you_mean
from ...limits import MAX_JSON_BYTES, read_input_bytes


def read_text(path: Path, what: str) -> str:
    """The file's text (UTF-8, else Latin-1), with clear errors for missing/binary files."""
    path = Path(path)
    raw = read_input_bytes(path, what)
    if not raw or raw.isspace():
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


def header_table(path: Path, fmt: str, what: str, first: str, need, sep: str = ",",
                 min_names: int = 1) -> dict[str, np.ndarray]:
    """The columns of a table with one header row, after the format's checks (size, decoding, the
    header's first name and length, the ``need``-ed columns, each cell)."""
    lines = read_text(path, fmt).splitlines()
    names = [c.strip() for c in lines[0].split(sep)]
    if names[0] != first or len(names) < min_names:
        raise InputError(f"{path}: not a {what} (header starts {lines[0][:50]!r}); expected {fmt}")
    require_columns(path, dict.fromkeys(names), need, what)
    return parse_table(path, lines[1:], 2, names, sep)


def require_columns(path: Path, cols: Mapping[str, np.ndarray], names, fmt: str) -> None:
    """Raise naming the file, the missing columns and the format expected."""
    missing = [n for n in names if n not in cols]
    if missing:
        hints = "".join(did_you_mean(m, cols) for m in missing)
        raise InputError(f"{path}: missing column(s) {', '.join(missing)}{hints} for a {fmt}; "
                         f"found {', '.join(list(cols)[:12])}{' ...' if len(cols) > 12 else ''}")


#: how many folders above the file's own folder are searched for a SOURCE.md
SOURCE_LEVELS = 3


def nearest_source_md(path: Path) -> Path | None:
    """The ``SOURCE.md`` nearest to a data file: beside it, else up to 3 folders above."""
    here = Path(path).resolve().parent
    for folder in [here, *list(here.parents)[:SOURCE_LEVELS]]:
        src = folder / "SOURCE.md"
        if src.is_file():
            return src
    return None


def provenance(path: Path) -> dict[str, str]:
    """Metadata from the nearest ``SOURCE.md`` (beside the file, else up to 3 folders up).

    Everything comes from that one file, never from a farther one: the title as
    ``dataset``, the first ``- Data:`` bullet as ``citation``, the first licence
    statement (``License:``/``Licence:``, or ``licensed``/``redistributed under ...``)
    as ``license``, and the SOURCE.md's path as ``source_notes``. Empty when there is
    none (a user's own file); no ``license`` key when that SOURCE.md states none.
    """
    src = nearest_source_md(path)
    if src is None:
        return {}
    try:
        text = read_input_bytes(src, "a SOURCE.md", MAX_JSON_BYTES).decode("utf-8", "replace")
    except InputError:
        return {"source_notes": str(src)}
    out = {"source_notes": str(src)}
    title = next((ln.lstrip("# ").strip() for ln in text.splitlines()
                  if ln.startswith("# ")), "")
    if title:
        out["dataset"] = title
    bullets = _bullets(text)
    data = next((b for b in bullets if b.startswith("Data:")), "")
    if data:
        out["citation"] = data[len("Data:"):].strip()
    lic = license_statement(text)
    if lic:
        out["license"] = lic
    return out


# "License: X." / "Licence: X." ; X ends at a full stop followed by a space or the block end
_LICENSE_LABEL = re.compile(r"\blicen[cs]e\s*:\s*(.+?)(?:\.(?=\s|$)|$)", re.I)
# "licensed under X", "which redistributes them under X", "released under the X"
_LICENSE_UNDER = re.compile(r"\b(?:licen[cs]ed|redistribut\w*|released|distributed|published)"
                            r"\b[^.;]{0,40}?\bunder\s+(?:the\s+)?(.+?)(?=[.;](?:\s|$)|\s\((?![<>=\d])|;|$)",
                            re.I)


def _blocks(text: str) -> list[str]:
    """Paragraphs and bullets of a Markdown text, each on one line."""
    blocks: list[list[str]] = [[]]
    for ln in text.splitlines():
        s = ln.strip()
        if not s or ln.startswith(("- ", "* ", "#")):
            blocks.append([])
        if s:
            blocks[-1].append(s.lstrip("-* ").strip() if ln.startswith(("- ", "* ")) else s)
    return [" ".join(b) for b in blocks if b]


def license_statement(text: str) -> str | None:
    """The first licence statement of a SOURCE.md text, whitespace collapsed.

    >>> license_statement("# X\\n- Licence: MIT, copyright 2016 A.\\n- Also CC BY 4.0 data.")
    'MIT, copyright 2016 A.'
    >>> license_statement("- Copied from y, which redistributes them under CC BY 4.0 (note).")
    'CC BY 4.0'
    >>> license_statement("no statement here") is None
    True
    """
    for block in _blocks(text):
        m = _LICENSE_LABEL.search(block)
        if m and m.group(1).strip():
            lic = m.group(1).strip()
            return lic + "." if m.group(0).rstrip().endswith(".") else lic
        m = _LICENSE_UNDER.search(block)
        if m and m.group(1).strip():
            return m.group(1).strip().rstrip(".")
    return None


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

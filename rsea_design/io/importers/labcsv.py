"""Any lab logger's delimited text, described by a mapping file (``import csv --mapping MAP.yaml``).

The mapping (YAML, format ``rsea-design-import-mapping/1``) says which of the file's columns
become which log column, in what unit, with what scale, sign and offset, and which experiment
the log is::

    format: rsea-design-import-mapping/1
    experiment: friction          # friction, inertia, spring, closed_loop_frf, walking or other
    delimiter: ","                # optional: ",", ";", "tab" or "whitespace" (default: from the header)
    skip_lines: 0                 # optional: lines before the header row (a logger's preamble)
    time: {column: time_ms, unit: ms}         # or {rate_hz: 1000}: t = sample index / rate
    columns:
      tau_m:   {column: motor_cmd_mNm, unit: mN m}
      theta_m: {column: enc_motor, unit: counts, counts_per_rev: 4096, sign: -1}
    metadata:                     # optional: plain key: value pairs written into the log
      pid_kp: 0.5

Each column converts as ``SI = sign * scale * unit_factor * (raw - offset)`` (``offset`` in
the file's unit, ``scale`` default 1, ``sign`` +1 or -1; units in
:data:`rsea_design.units.IMPORT_UNITS`, and ``counts`` with ``counts_per_rev``). Time starts
where the file starts (``t - t[0]``). Every log column an experiment needs
(:data:`EXPERIMENT_COLUMNS`) must be mapped. Errors name the mapping key or the file's line
and column.
"""

from __future__ import annotations

import math
from pathlib import Path

import numpy as np

from ...errors import InputError, did_you_mean
from ...limits import read_yaml
from ...units import IMPORT_UNITS, counts_to_rad, unit_quantity
from ..logs import LOG_COLUMNS, Log
from ._common import parse_table, read_text

FORMAT = "a delimited text file with one header row of column names, described by a mapping file"
OPTIONS = ("mapping",)
MAPPING_FORMAT = "rsea-design-import-mapping/1"

#: the log columns each experiment is identified from (what the study's identify sections read)
EXPERIMENT_COLUMNS: dict[str, tuple[str, ...]] = {
    "friction": ("tau_m", "theta_m"),
    "inertia": ("tau_m", "theta_m"),
    "spring": ("tau_m", "theta_m", "theta_h", "tau_o"),
    "closed_loop_frf": ("tau_d", "tau_o"),
    "walking": ("theta_h", "tau_d", "tau_o"),
    "other": (),
}

#: the quantity each log column measures (the units it accepts)
_QUANTITY = {"t": "time", "tau_m": "torque", "tau_d": "torque", "tau_o": "torque",
             "theta_m": "angle", "theta_h": "angle", "theta_hip": "angle",
             "omega_m": "angular velocity", "i_m": "current", "grf": "force", "contact": "1"}
_DELIMITERS = {",": ",", ";": ";", "tab": "\t", "\t": "\t", "whitespace": None}
_COLUMN_KEYS = ("column", "unit", "scale", "sign", "offset", "counts_per_rev")


def sniff(lines: list[str]) -> bool:
    """Never detected from the file: a lab CSV is imported only with its mapping."""
    return False


def _err(where: str, key: str, found, expected: str) -> InputError:
    return InputError(f"{where}: {key}: found {found!r}, expected {expected}")


def _number(where: str, key: str, v, positive: bool = False) -> float:
    if isinstance(v, bool) or not isinstance(v, (int, float)) or not math.isfinite(float(v)):
        raise _err(where, key, v, "a finite number")
    if positive and v <= 0:
        raise _err(where, key, v, "a number > 0")
    return float(v)


def _column_spec(where: str, name: str, spec) -> dict:
    """One ``columns.<name>`` (or ``time``) entry, checked: column, unit, factor, sign, offset."""
    key = "time" if name == "t" else f"columns.{name}"
    if not isinstance(spec, dict):
        raise _err(where, key, spec, "a mapping with column and unit")
    unknown = [k for k in spec if k not in _COLUMN_KEYS]
    if unknown:
        raise InputError(f"{where}: {key}.{unknown[0]}: unknown key"
                         f"{did_you_mean(str(unknown[0]), _COLUMN_KEYS)}; expected "
                         f"{', '.join(_COLUMN_KEYS)}")
    col = spec.get("column")
    if not isinstance(col, str) or not col.strip():
        raise _err(where, f"{key}.column", col, "the name of a column of the file")
    unit = spec.get("unit", "1" if _QUANTITY[name] == "1" else None)
    if not isinstance(unit, str):
        raise _err(where, f"{key}.unit", unit, f"a unit of {_QUANTITY[name]}")
    quantity = unit_quantity(unit)
    if quantity != _QUANTITY[name]:
        units = sorted(u for u, (q, _) in IMPORT_UNITS.items() if q == _QUANTITY[name])
        raise _err(where, f"{key}.unit", unit, f"a unit of {_QUANTITY[name]} ({', '.join(units)})")
    if unit == "counts":
        cpr = _number(where, f"{key}.counts_per_rev", spec.get("counts_per_rev"), positive=True)
        factor = counts_to_rad(1.0, cpr)
    else:
        if "counts_per_rev" in spec:
            raise _err(where, f"{key}.counts_per_rev", spec["counts_per_rev"],
                       "no counts_per_rev unless unit is counts")
        factor = IMPORT_UNITS[unit][1]
    sign = spec.get("sign", 1)
    if isinstance(sign, bool) or sign not in (1, -1):
        raise _err(where, f"{key}.sign", sign, "1 or -1")
    return {"column": col.strip(), "unit": unit, "factor": factor,
            "scale": _number(where, f"{key}.scale", spec.get("scale", 1.0)),
            "sign": float(sign), "offset": _number(where, f"{key}.offset", spec.get("offset", 0.0))}


def load_mapping(path: str | Path) -> dict:
    """A mapping file, checked whole (InputError naming the file and key otherwise)."""
    where = str(path)
    raw = read_yaml(path, "import mapping")
    allowed = ("format", "experiment", "delimiter", "skip_lines", "time", "columns", "metadata")
    unknown = [k for k in raw if k not in allowed]
    if unknown:
        raise InputError(f"{where}: {unknown[0]}: unknown key{did_you_mean(str(unknown[0]), allowed)}; "
                         f"expected {', '.join(allowed)}")
    if raw.get("format") != MAPPING_FORMAT:
        raise _err(where, "format", raw.get("format"), repr(MAPPING_FORMAT))
    exp = raw.get("experiment")
    if exp not in EXPERIMENT_COLUMNS:
        raise _err(where, "experiment", exp, f"one of {', '.join(EXPERIMENT_COLUMNS)}")
    delim = raw.get("delimiter")
    if delim is not None and delim not in _DELIMITERS:
        raise _err(where, "delimiter", delim, '",", ";", "tab" or "whitespace"')
    skip = raw.get("skip_lines", 0)
    if isinstance(skip, bool) or not isinstance(skip, int) or skip < 0:
        raise _err(where, "skip_lines", skip, "an integer >= 0")
    cols = raw.get("columns")
    if not isinstance(cols, dict) or not cols:
        raise _err(where, "columns", cols, "a mapping of log columns (tau_m: {column: ..., unit: ...})")
    for name in cols:
        if name not in _QUANTITY or name == "t":
            raise InputError(f"{where}: columns.{name}: not a log column"
                             f"{did_you_mean(str(name), LOG_COLUMNS)}; expected one of "
                             f"{', '.join(c for c in LOG_COLUMNS if c != 't')} (time goes in `time`)")
    missing = [c for c in EXPERIMENT_COLUMNS[exp] if c not in cols]
    if missing:
        raise InputError(f"{where}: columns: missing {', '.join(missing)} for a {exp} log; "
                         f"a {exp} log needs {', '.join(EXPERIMENT_COLUMNS[exp])}")
    time = raw.get("time")
    if not isinstance(time, dict):
        raise _err(where, "time", time, "{column: ..., unit: ...} or {rate_hz: ...}")
    if "rate_hz" in time:
        if len(time) != 1:
            raise _err(where, "time", time, "either {rate_hz: ...} alone or {column:, unit:}")
        t_spec = {"rate_hz": _number(where, "time.rate_hz", time["rate_hz"], positive=True)}
    else:
        t_spec = _column_spec(where, "t", time)
    meta = raw.get("metadata") or {}
    if not isinstance(meta, dict) or any(isinstance(v, (dict, list)) for v in meta.values()):
        raise _err(where, "metadata", meta, "a mapping of plain key: value pairs")
    return {"experiment": exp, "delimiter": delim, "skip_lines": skip, "time": t_spec,
            "columns": {n: _column_spec(where, n, s) for n, s in cols.items()},
            "metadata": {str(k): str(v) for k, v in meta.items()}}


def _delimiter(header: str, given: str | None) -> str | None:
    if given is not None:
        return _DELIMITERS[given]
    for d in (",", ";", "\t"):
        if d in header:
            return d
    return None


def read(path: str | Path, mapping: str | Path | None = None) -> Log:
    """Read a lab CSV with its mapping file into a :class:`~rsea_design.io.Log` (SI units)."""
    path = Path(path)
    if mapping is None:
        raise InputError(f"import csv {path}: needs --mapping MAP.yaml (which column is which, "
                         "in which unit); `rsea-design init` writes a template")
    m = load_mapping(mapping)
    lines = read_text(path, FORMAT).splitlines()[m["skip_lines"]:]
    while lines and not lines[0].strip():
        lines.pop(0)
    if not lines:
        raise InputError(f"{path}: no header row after {m['skip_lines']} skipped lines")
    delim = _delimiter(lines[0], m["delimiter"])
    names = [c.strip().strip('"') for c in (lines[0].split(delim) if delim else lines[0].split())]
    specs = dict(m["columns"])
    if "column" in m["time"]:
        specs = {"t": m["time"], **specs}
    for log_name, s in specs.items():
        if s["column"] not in names:
            key = "time.column" if log_name == "t" else f"columns.{log_name}.column"
            raise InputError(f"{path}: no column {s['column']!r} (mapping {mapping}: {key}); "
                             f"the header has {', '.join(names[:20])}"
                             f"{did_you_mean(s['column'], names)}")
    table = parse_table(path, lines[1:], m["skip_lines"] + 2, names, delim)
    cols = {n: s["sign"] * s["scale"] * s["factor"] * (table[s["column"]] - s["offset"])
            for n, s in specs.items()}
    n = len(next(iter(table.values())))
    if "t" not in cols:
        cols = {"t": np.arange(n) / m["time"]["rate_hz"], **cols}
    cols["t"] = cols["t"] - cols["t"][0]
    conv = "; ".join(f"{k} = {s['sign']:+g} * {s['scale']:g} * ({s['column']} - {s['offset']:g}) "
                     f"[{s['unit']}{' @ %g counts/rev' % (2 * math.pi / s['factor']) if s['unit'] == 'counts' else ''}]"
                     for k, s in specs.items())
    if "column" not in m["time"]:
        conv = f"t = sample index / {m['time']['rate_hz']:g} Hz; " + conv
    meta = {**m["metadata"], "importer": "csv", "source_file": str(path),
            "mapping_file": str(mapping), "experiment": m["experiment"], "conversions": conv}
    return Log(columns=cols, metadata=meta, source=str(path))

"""Maxon EPOS Studio data-recorder exports (``;``-separated text).

Layout (as in the TRO 2021 friction data, ``data/real/friction/tro2021/``): about
13 metadata lines ``Key:;value`` (``Sampling period:;51.200`` in ms), a header line
``;Velocity actual value averaged;Torque actual value averaged``, a units line
``ms;rpm;%``, then rows ``time_ms;velocity_rpm;torque_percent``. Rows may carry
trailing ``,,`` or a note after a comma (``0.000;0;-1200,,was -8.9``): everything
from the first comma is dropped (the note is kept in the metadata).

Conversions, as the data's authors do them: speed [rad/s] = sign * rpm * pi / 30,
torque [N m] = sign * percent / 100 * nominal torque, with sign = -1 and nominal
torque 9.84e-3 N m by default (options ``sign`` and ``nominal_torque_Nm``). Other
channels (position, current) are refused with a message naming them.
"""

from __future__ import annotations

import dataclasses
from pathlib import Path
from typing import Sequence

import numpy as np

from ... import units
from ...errors import InputError
from ...results import Result
from ..logs import Log
from ._common import provenance, read_text

FORMAT = ("a Maxon EPOS Studio recorder export: metadata lines 'Key:;value', a header "
          "';Velocity actual value averaged;Torque actual value averaged', a units line "
          "'ms;rpm;%', then ';'-separated rows")
#: the motor's nominal torque used by the TRO 2021 authors to convert percent to N m
NOMINAL_TORQUE_NM = 9.84e-3
OPTIONS = ("sign", "nominal_torque_Nm")


def sniff(lines: list[str]) -> bool:
    """True when the first lines look like an EPOS Studio export."""
    return any(ln.startswith("EPOS Studio Version:") or ln.startswith(";Velocity actual")
               or ln.startswith(";Torque actual") for ln in lines[:40])


def _channel(name: str, unit: str, path: Path) -> tuple[str, str]:
    """(log column, conversion) for an EPOS channel name and unit."""
    low = name.lower()
    u = unit.strip().lower()
    if "velocity" in low and u == "rpm":
        return "omega_m", "rpm"
    if "torque" in low and u == "%":
        return "tau_m", "percent"
    raise InputError(f"{path}: channel '{name}' in [{unit}] is not supported; expected "
                     "'Velocity ...' in [rpm] or 'Torque ...' in [%]")


def _split(line: str) -> tuple[list[str], str]:
    """Cells of a ``;`` row and the note after the first comma (if any)."""
    body, _, note = line.partition(",")
    return [c.strip() for c in body.split(";")], note.strip(", ").strip()


def read(path: str | Path, sign: float = -1.0, nominal_torque_Nm: float = NOMINAL_TORQUE_NM) -> Log:
    """Read one EPOS Studio export into a log with ``t``, ``omega_m``, ``tau_m`` (SI).

    Parameters
    ----------
    path : str or Path
    sign : float
        Multiplies speed and torque (-1: the TRO 2021 authors' convention).
    nominal_torque_Nm : float
        The motor's nominal torque, to which the torque channel's percent refer.

    Returns
    -------
    Log
        Metadata: source file, dataset, citation and license (from a ``SOURCE.md``
        beside it), the recorder's own metadata (``epos_*``), notes found in rows and
        the conversions applied.
    """
    path = Path(path)
    if sign not in (1, -1, 1.0, -1.0):
        raise InputError(f"{path}: option sign={sign!r}; expected +1 or -1")
    if not (np.isfinite(nominal_torque_Nm) and nominal_torque_Nm > 0):
        raise InputError(f"{path}: option nominal_torque_Nm={nominal_torque_Nm!r}; expected a "
                         "positive torque in N m")
    lines = read_text(path, FORMAT).splitlines()
    # the channel header: a line starting with ';' followed by the units line 'ms;...'
    head = next((i for i, ln in enumerate(lines[:60]) if ln.startswith(";")
                 and i + 1 < len(lines) and lines[i + 1].lower().startswith("ms;")), None)
    if head is None or head + 1 >= len(lines):
        first = lines[0][:60] if lines else ""
        raise InputError(f"{path}: not an EPOS Studio export (no channel header line like "
                         f"';Velocity actual value averaged;Torque actual value averaged' in "
                         f"the first 60 lines; first line {first!r}); expected {FORMAT}")
    rec: dict[str, str] = {}
    for ln in lines[:head]:
        cells, _ = _split(ln.strip('"').replace('""', '"'))
        if cells and cells[0].endswith(":"):
            key = cells[0][:-1].strip().lower()
            key = key.replace(". ", "_").replace(" ", "_").replace(".", "")
            rec[key] = ";".join(cells[1:])
    names, _ = _split(lines[head])
    unit_cells, _ = _split(lines[head + 1])
    if len(unit_cells) != len(names) or unit_cells[0].lower() != "ms":
        raise InputError(f"{path}: line {head + 2}: found units {';'.join(unit_cells)!r}, "
                         f"expected one unit per channel starting with 'ms' (e.g. 'ms;rpm;%')")
    chans = [_channel(n, u, path) for n, u in zip(names[1:], unit_cells[1:])]
    rows, notes = [], []
    for j, ln in enumerate(lines[head + 2:], start=head + 3):
        if not ln.strip(" ,;"):
            continue
        cells, note = _split(ln)
        if len(cells) != len(names):
            raise InputError(f"{path}: line {j}: {len(cells)} ';'-separated cells, expected "
                             f"{len(names)} ({';'.join(unit_cells)})")
        try:
            rows.append([float(c) for c in cells])
        except ValueError:
            bad = next(c for c in cells if not _isnum(c))
            col = names[cells.index(bad)] or "time"
            raise InputError(f"{path}: line {j}, column '{col}': found {bad!r}, expected a "
                             "number") from None
        if note:
            notes.append(f"line {j}: {note}")
    if not rows:
        raise InputError(f"{path}: no data rows after the units line {head + 2}")
    data = np.array(rows)
    cols: dict[str, np.ndarray] = {"t": units.ms_to_s(data[:, 0])}
    conv = ["t [s] = time [ms] / 1000"]
    for k, (col, kind) in enumerate(chans, start=1):
        x = data[:, k]
        if kind == "rpm":
            cols[col] = sign * units.rpm_to_rad_s(x)
            conv.append(f"{col} [rad/s] = {sign:+g} * rpm * pi / 30")
        elif kind == "percent":
            cols[col] = sign * units.percent_to_fraction(x) * nominal_torque_Nm
            conv.append(f"{col} [N m] = {sign:+g} * percent / 100 * {nominal_torque_Nm:g} N m "
                        "(nominal torque)")
    meta = {"importer": "epos", "source_file": str(path), **provenance(path)}
    for k in ("date", "sampling_period", "recorded_samples", "epos_studio_version"):
        if k in rec:
            key = k if k.startswith("epos") else f"epos_{k}"
            meta[key + ("_ms" if k == "sampling_period" else "")] = rec[k]
    meta["conversions"] = "; ".join(conv)
    meta["torque_note"] = "controller's current-based torque estimate, not a torque sensor"
    if notes:
        meta["row_notes"] = " | ".join(notes)
    warnings = []
    n_rec = rec.get("recorded_samples", "")
    if n_rec.isdigit() and int(n_rec) != len(data):
        warnings.append(f"{len(data)} rows, the recorder says {n_rec} samples")
    period = rec.get("sampling_period")
    if period and _isnum(period) and len(data) > 1:
        dt_ms = float(np.median(np.diff(data[:, 0])))
        if abs(dt_ms - float(period)) > 0.01 * float(period):
            warnings.append(f"time column step {dt_ms:g} ms differs from the recorder's "
                            f"sampling period {period} ms")
    if warnings:
        meta["warning"] = "; ".join(warnings)
    return Log(columns=cols, metadata=meta, source=str(path))


def _isnum(s: str) -> bool:
    try:
        float(s)
    except ValueError:
        return False
    return True


@dataclasses.dataclass(frozen=True)
class SteadyStateMap(Result):
    """Mean motor speed and torque of constant-speed runs, sorted by speed.

    One entry per run (file): ``speed_rad_s`` and ``torque_Nm`` are means over the
    samples kept, ``torque_std_Nm`` their standard deviation, ``n_samples`` how
    many were kept and ``n_dropped`` how many were rejected as outliers
    (median/MAD rule on torque, threshold ``outlier`` robust standard deviations).
    Unpacks as ``speed, torque = steady_state_map(paths)`` (numpy arrays).
    """

    speed_rad_s: tuple[float, ...]
    torque_Nm: tuple[float, ...]
    torque_std_Nm: tuple[float, ...]
    n_samples: tuple[int, ...]
    n_dropped: tuple[int, ...]
    source_files: tuple[str, ...]
    outlier: float
    metadata: dict[str, str]

    def __iter__(self):
        return iter((np.array(self.speed_rad_s), np.array(self.torque_Nm)))

def _robust_keep(x: np.ndarray, k: float) -> np.ndarray:
    """True for samples within k robust standard deviations (1.4826 MAD) of the median.

    The scale has a floor of the data's resolution (smallest step between distinct
    values), so quantized signals with MAD = 0 are not thinned out.
    """
    med = np.median(x)
    mad = 1.4826 * np.median(np.abs(x - med))
    u = np.unique(x)
    res = float(np.min(np.diff(u))) if len(u) > 1 else 0.0
    scale = max(mad, res)
    if scale == 0:
        return np.ones(len(x), dtype=bool)
    return np.abs(x - med) <= k * scale


def steady_state_map(paths: Sequence[str | Path], outlier: float = 8.0, sign: float = -1.0,
                     nominal_torque_Nm: float = NOMINAL_TORQUE_NM) -> SteadyStateMap:
    """Mean speed and torque of each constant-speed EPOS run (one file per speed).

    Parameters
    ----------
    paths : sequence of str or Path
        One EPOS export per constant speed set-point.
    outlier : float
        Samples whose torque lies more than ``outlier`` robust standard deviations
        (1.4826 MAD) from the run's median are dropped, e.g. the hand-overwritten
        first samples (-400, -800, -1200 %) of drive 3's ``1.csv``, ``2.csv``,
        ``n1.csv``. Speed is not screened: at a few rpm its spikes are real stick-slip.
    sign, nominal_torque_Nm : float
        As :func:`read`.

    Returns
    -------
    SteadyStateMap
    """
    if isinstance(paths, (str, Path)):
        paths = [paths]
    if not paths:
        raise InputError("steady_state_map: no files given; expected one EPOS export per speed")
    if not (np.isfinite(outlier) and outlier > 0):
        raise InputError(f"steady_state_map: outlier={outlier!r}; expected a positive number "
                         "of robust standard deviations")
    runs = []
    prov: dict[str, str] = {}
    for p in paths:
        log = read(p, sign=sign, nominal_torque_Nm=nominal_torque_Nm)
        log.require("omega_m", "tau_m", purpose="a steady-state speed/torque map")
        w, tau = log["omega_m"], log["tau_m"]
        keep = _robust_keep(tau, outlier)
        if keep.sum() < 2:
            raise InputError(f"{p}: fewer than 2 samples left after outlier rejection")
        runs.append((float(np.mean(w[keep])), float(np.mean(tau[keep])),
                     float(np.std(tau[keep], ddof=1)), int(keep.sum()),
                     int((~keep).sum()), str(p)))
        for k in ("dataset", "citation", "license", "conversions", "source_notes"):
            if k in log.metadata:
                prov.setdefault(k, log.metadata[k])
    runs.sort(key=lambda r: r[0])
    speed, torque, std, n, drop, files = (tuple(c) for c in zip(*runs))
    dropped = {Path(f).name: d for f, d in zip(files, drop) if d}
    prov["outliers_dropped"] = (", ".join(f"{k}: {v}" for k, v in dropped.items())
                                if dropped else "none")
    prov["outlier_rule"] = (f"|tau - median| > {outlier:g} * max(1.4826 MAD, resolution), "
                            "per run (speed not screened)")
    return SteadyStateMap(speed_rad_s=speed, torque_Nm=torque, torque_std_Nm=std, n_samples=n,
                          n_dropped=drop, source_files=files, outlier=float(outlier),
                          metadata=prov)

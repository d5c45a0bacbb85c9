"""Check any file a user gives the toolkit against its format, listing every problem.

Logs and FRF files (CSV or .mat) are checked by :func:`rsea_design.io.validate.validate_table`;
the JSON files the stages write are recognised by their keys and checked by their own
loaders: an uncertainty weight W(s) (:func:`rsea_design.uncertainty.load_weight`), a torque
controller (:class:`rsea_design.synthesis.qfilter.TorqueController`, looked up in the
registry of result kinds, or the ``synthesize --json`` summary) and a steady-state friction map
(:class:`rsea_design.io.importers.epos.SteadyStateMap`). This module sits above those
stages (``rsea-design validate`` uses it); :mod:`rsea_design.io` below them.
"""

from __future__ import annotations

from pathlib import Path
from typing import Sequence

import numpy as np

from .errors import InputError, RseaError
from .io.importers.epos import SteadyStateMap
from .io.validate import JSON_KINDS, FileReport, validate_table
from .limits import check_input_file, load_json_file
from .results import result_class

__all__ = ["validate_file", "validate_files"]

#: the torque controller's result type, decoded through the registry of result kinds
#: (:func:`rsea_design.results.result_class`), as a stage record is: importing the synthesis
#: package (python-control, CasADi, cvxpy: seconds) is left to a file that is a controller,
#: so that ``rsea-design validate LOG.csv`` starts in well under a second
_TORQUE_CONTROLLER = "rsea_design.synthesis.qfilter:TorqueController"


def validate_file(path: str | Path) -> FileReport:
    """Read a log, FRF or JSON file and list every problem.

    A ``.json`` file is one of the JSON formats of :data:`rsea_design.io.validate.JSON_KINDS`
    (recognised by its keys); any other file a log or FRF file (CSV or .mat, see
    :func:`rsea_design.io.validate.validate_table`).

    Parameters
    ----------
    path : str or Path

    Returns
    -------
    FileReport
        ``problems`` empty when the file is valid.
    """
    path = Path(path)
    if path.suffix.lower() != ".json":
        return validate_table(path)
    try:
        check_input_file(path, "a CSV or .mat file")
    except InputError as err:
        return FileReport(path=str(path), kind="unknown", problems=(str(err),))
    kind, description, keys, n, problems = _json_report(path)
    return FileReport(path=str(path), kind=kind, columns=tuple(keys), samples=n,
                      problems=tuple(problems), description=description)


def validate_files(paths: Sequence[str | Path]) -> list[FileReport]:
    """:func:`validate_file` for each path, in order."""
    return [validate_file(p) for p in paths]


def _json_kind(data) -> str | None:
    """Which documented JSON format a parsed document has the keys of, else None."""
    if not isinstance(data, dict):
        return None
    keys = set(data)
    if {"speed_rad_s", "torque_Nm"} <= keys:
        return "friction_map"
    if {"q_num", "q_den", "pid", "discrete"} <= keys or {"Q", "pid", "discrete"} <= keys:
        return "torque_controller"
    if {"num", "den"} <= keys:
        return "weight"
    return None


def _json_report(path: Path) -> tuple[str, str, list[str], int, list[str]]:
    """(kind, description, keys, count, problems) of a JSON file."""
    expected = "; ".join(JSON_KINDS.values())
    try:
        data = load_json_file(path, "a JSON file of a documented format")
    except InputError as err:
        return "unknown", "", [], 0, [str(err)]
    kind = _json_kind(data)
    if kind is None:
        found = (", ".join(sorted(map(str, data))[:12]) if isinstance(data, dict)
                 else f"a JSON {type(data).__name__}")
        return "unknown", "", [], 0, [f"{path}: a JSON file of no known format (found {found or 'no keys'}); "
                                      f"expected {expected}"]
    keys = list(data)
    try:
        if kind == "weight":
            from .uncertainty.weight import load_weight   # not loaded for a log (start-up)
            w = load_weight(path)
            fit = (f", max violation {w.max_violation_db:.3g} dB, mean excess "
                   f"{w.mean_excess_db:.3g} dB" if w.w else ", no fit statistics (num, den only)")
            return kind, (f"uncertainty weight W(s) of order {w.order}, {len(w.w)} frequencies"
                          f"{fit}"), keys, len(w.w), []
        if kind == "friction_map":
            return kind, *_friction_map(path, data), []
        return kind, *_controller(path, data), []
    except RseaError as err:
        return kind, "", keys, 0, [" ".join(str(err).split())]


def _finite_list(path, key, v, min_len=1) -> list[float]:
    if not isinstance(v, list) or len(v) < min_len or not all(
            isinstance(x, (int, float)) and not isinstance(x, bool) for x in v):
        raise InputError(f"{path}: key '{key}': found {_short(v)}, expected a list of at least "
                         f"{min_len} number(s)")
    arr = np.asarray(v, dtype=float)
    if not np.all(np.isfinite(arr)):
        raise InputError(f"{path}: key '{key}': found a non-finite value, expected finite numbers")
    return list(arr)


def _short(v) -> str:
    text = repr(v)
    return text if len(text) <= 60 else text[:57] + "..."


def _friction_map(path: Path, data: dict) -> tuple[str, list[str], int]:
    try:
        smap = SteadyStateMap.from_dict(data)
    except (TypeError, ValueError, KeyError, AttributeError) as err:
        raise InputError(f"{path}: not a valid steady-state map ({err})") from None
    speed = _finite_list(path, "speed_rad_s", list(smap.speed_rad_s))
    torque = _finite_list(path, "torque_Nm", list(smap.torque_Nm))
    lengths = {k: len(getattr(smap, k)) for k in ("speed_rad_s", "torque_Nm", "torque_std_Nm",
                                                  "n_samples", "n_dropped", "source_files")}
    if len(set(lengths.values())) > 1:
        desc = ", ".join(f"{k}: {n}" for k, n in lengths.items())
        raise InputError(f"{path}: lists of different lengths ({desc}); expected one entry per run")
    pos = sum(1 for x in speed if x > 0)
    neg = sum(1 for x in speed if x < 0)
    return (f"steady-state speed/torque map of {len(speed)} runs ({pos} at positive, {neg} at "
            f"negative speed), speed {min(speed):.4g}..{max(speed):.4g} rad/s, torque "
            f"{min(torque):.4g}..{max(torque):.4g} N m"), list(data), len(speed)


def _controller(path: Path, data: dict) -> tuple[str, list[str], int]:
    if "Q" in data:  # the synthesize --json summary
        q = data.get("Q")
        if not isinstance(q, dict):
            raise InputError(f"{path}: key 'Q': found {_short(q)}, expected {{num, den}}")
        num = _finite_list(path, "Q.num", q.get("num"))
        den = _finite_list(path, "Q.den", q.get("den"), 2)
        pid = data.get("pid")
        if not isinstance(pid, dict):
            raise InputError(f"{path}: key 'pid': found {_short(pid)}, expected {{KP, KI, KD}}")
        gains = [_finite_list(path, f"pid.{k}", [pid.get(k)])[0] for k in ("KP", "KI", "KD")]
        what = "synthesize --json summary"
    else:
        try:
            ctl = result_class(_TORQUE_CONTROLLER).from_dict(data)
        except (TypeError, ValueError, KeyError, AttributeError, IndexError) as err:
            raise InputError(f"{path}: not a valid TorqueController ({' '.join(str(err).split())})"
                             ) from None
        num = _finite_list(path, "q_num", list(ctl.q_num))
        den = _finite_list(path, "q_den", list(ctl.q_den), 2)
        gains = [ctl.pid.KP, ctl.pid.KI, ctl.pid.KD]
        what = "TorqueController"
    return (f"{what}: Q(s) of order {len(den) - 1} (num {len(num)} coefficients), PID K_P = "
            f"{gains[0]:.6g}, K_I = {gains[1]:.6g}, K_D = {gains[2]:.6g}; margins are "
            "not re-verified here"), list(data), len(den) - 1

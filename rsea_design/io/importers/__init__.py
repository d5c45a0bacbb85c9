"""Importers: measured data in other groups' formats -> the project's :class:`~rsea_design.io.Log`.

One module per format, each converting units (through :mod:`rsea_design.units`),
applying the signs its source documents, and writing metadata lines that say where
the data came from (``source_file``, ``dataset``, ``citation``, ``license`` from a
``SOURCE.md`` beside the file, and the ``conversions`` applied):

========== ================================================ ==============================
kind       format                                           columns
========== ================================================ ==============================
epos       Maxon EPOS Studio recorder export (``;`` text)   t, omega_m, tau_m
gaitprint  NONAN GaitPrint CSV (IMU angles, contact 0/1000) t, theta_h, theta_hip, contact
fukuchi    Fukuchi 2018 treadmill force plates (tab text)   t, grf
motorbench Motor-bench multisine CSV (FdiTools example)     t, i_m, theta_m
csv        any lab CSV, with a mapping file (:mod:`.labcsv`) the columns the mapping names
========== ================================================ ==============================

Several EPOS constant-speed runs combine into a speed/torque map with
:func:`steady_state_map` (a :class:`SteadyStateMap`), not into one log.

>>> sorted(KINDS)
['csv', 'epos', 'fukuchi', 'gaitprint', 'motorbench']
"""

from __future__ import annotations

from pathlib import Path
from typing import Sequence

from ...errors import InputError, did_you_mean
from ...limits import check_input_file
from ..logs import Log
from . import epos, fukuchi, gaitprint, labcsv, motorbench
from .epos import SteadyStateMap, steady_state_map

#: kind -> module with ``read(path, **options)``, ``FORMAT``, ``OPTIONS``
KINDS = {"epos": epos, "gaitprint": gaitprint, "fukuchi": fukuchi, "motorbench": motorbench,
         "csv": labcsv}

__all__ = ["KINDS", "SteadyStateMap", "detect_kind", "import_file", "steady_state_map"]


def detect_kind(path: str | Path) -> str | None:
    """The import kind whose format the file looks like (its first lines), else ``None``.

    >>> detect_kind("no/such/file.csv") is None
    True
    """
    try:
        check_input_file(path)
        with open(path, encoding="utf-8", errors="replace") as fh:
            lines = [fh.readline().rstrip("\r\n") for _ in range(40)]
    except (OSError, InputError):
        return None
    for name, mod in KINDS.items():
        if mod.sniff(lines):
            return name
    return None


def import_file(kind: str, paths: str | Path | Sequence[str | Path], **options) -> Log:
    """Convert a file in a foreign format to a :class:`~rsea_design.io.Log`.

    Parameters
    ----------
    kind : {"epos", "gaitprint", "fukuchi", "motorbench", "csv"}
    paths : path or sequence of one path
        Every kind reads one file per log (use :func:`steady_state_map` for several
        EPOS constant-speed runs).
    **options
        Per kind: ``epos``: ``sign`` (-1), ``nominal_torque_Nm`` (9.84e-3);
        ``gaitprint``: ``side`` ("rt"/"lt"); ``fukuchi``: ``side``, ``belts``
        ("side"/"sum"), ``rate_hz`` (300); ``motorbench``: ``output`` ("motor"/"load");
        ``csv``: ``mapping`` (the mapping file, required).

    Returns
    -------
    Log

    Raises
    ------
    InputError
        Unknown kind or option, several files, or a file not in the kind's format
        (the message names the file and the header expected).
    """
    mod = KINDS.get(str(kind).lower())
    if mod is None:
        raise InputError(f"unknown import kind {kind!r}{did_you_mean(str(kind), KINDS)}; "
                         f"expected one of {', '.join(KINDS)}")
    if isinstance(paths, (str, Path)):
        paths = [paths]
    paths = list(paths)
    if len(paths) != 1:
        more = (" (for several constant-speed runs use steady_state_map, or "
                "'rsea-design import epos --steady-state')" if mod is epos else "")
        raise InputError(f"import {kind}: {len(paths)} files given, expected one file per log"
                         f"{more}")
    unknown = [k for k in options if k not in mod.OPTIONS]
    if unknown:
        k = unknown[0]
        raise InputError(f"import {kind}: unknown option {k!r}{did_you_mean(k, mod.OPTIONS)}; "
                         f"options of {kind}: {', '.join(mod.OPTIONS) or 'none'}")
    return mod.read(paths[0], **options)

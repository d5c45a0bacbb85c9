"""NONAN GaitPrint CSV (IMU gait database): knee and hip angles in degrees, 0/1000 contact.

Columns used (``side`` = ``rt`` or ``lt``): ``time`` [s], ``knee_flexion_<side>_deg``
(+ = flexion, about 0 at full extension), ``hip_flexion_<side>_deg``, ``contact_<side>``
(0 = foot in the air, 1000 = ground contact). Output: ``t`` [s], ``theta_h`` [rad]
(knee flexion, same sign), ``theta_hip`` [rad] (hip flexion), ``contact`` (0/1).
"""

from __future__ import annotations

from pathlib import Path

import numpy as np

from ... import units
from ..logs import Log
from ._common import SIDES, check_choice, header_table, provenance

FORMAT = ("a NONAN GaitPrint CSV: header 'time,...,contact_rt,...,hip_flexion_rt_deg,"
          "knee_flexion_rt_deg,...' (angles in degrees, contact 0/1000)")
OPTIONS = ("side",)
#: raw contact values: 0 (swing) and this (stance)
CONTACT_ON = 1000.0


def sniff(lines: list[str]) -> bool:
    """True when the header looks like a GaitPrint CSV."""
    return bool(lines) and lines[0].startswith("time,") and "knee_flexion_" in lines[0]


def read_columns(path: str | Path, need: list[str]) -> dict[str, np.ndarray]:
    """Every column of a GaitPrint CSV by its header name, raw (degrees, contact 0/1000), after
    the format's checks (size, decoding, the header, the ``need``-ed columns, each cell)."""
    return header_table(Path(path), FORMAT, "GaitPrint CSV", "time", need, min_names=2)


def read(path: str | Path, side: str = "rt") -> Log:
    """Read one GaitPrint CSV for one leg.

    Parameters
    ----------
    path : str or Path
    side : {"rt", "lt"}
        The leg (``right``/``left`` accepted too).

    Returns
    -------
    Log
        ``t``, ``theta_h``, ``theta_hip``, ``contact``; metadata with the source,
        citation, license and conversions.
    """
    path = Path(path)
    side = check_choice(path, "side", side, SIDES)
    cols = read_columns(path, ["time", f"knee_flexion_{side}_deg", f"hip_flexion_{side}_deg",
                               f"contact_{side}"])
    raw = cols[f"contact_{side}"]
    odd = int(np.count_nonzero((raw != 0) & (raw != CONTACT_ON)))
    contact = (raw >= CONTACT_ON / 2).astype(float)
    meta = {"importer": "gaitprint", "source_file": str(path), **provenance(path),
            "side": side,
            "conversions": (f"t [s] = time; theta_h [rad] = knee_flexion_{side}_deg * pi/180 "
                            f"(+ = flexion); theta_hip [rad] = hip_flexion_{side}_deg * pi/180; "
                            f"contact = contact_{side} >= 500 (raw 0/1000)"),
            "note": "IMU-derived angles (not markers); no force: stance from the contact flag"}
    if odd:
        meta["contact_values_not_0_or_1000"] = str(odd)
    return Log(columns={"t": cols["time"],
                        "theta_h": units.deg_to_rad(cols[f"knee_flexion_{side}_deg"]),
                        "theta_hip": units.deg_to_rad(cols[f"hip_flexion_{side}_deg"]),
                        "contact": contact},
               metadata=meta, source=str(path))

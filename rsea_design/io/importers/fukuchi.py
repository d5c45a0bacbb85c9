"""Raw treadmill force-plate text of Fukuchi et al. 2018 (two belts, 300 Hz).

Tab-separated, one header row ``Time Fx1 Fy1 Fz1 COPx1 COPy1 COPz1 Ty1 Fx2 ...``;
``Time`` is the frame number from 1 (t = (Time - 1) / rate, rate 300 Hz), belt 1 is
the left foot and belt 2 the right, ``Fy`` is vertical (upward) in N. Output ``t`` [s]
and ``grf`` [N]: the vertical force of the chosen side's belt (``belts="side"``) or
the sum of both belts (``belts="sum"``). The raw signals are kept as they are: the
swing-phase offset (about -20 to -35 N in the shipped files) is measured and written
to the metadata, not removed.
"""

from __future__ import annotations

from pathlib import Path

import numpy as np

from ...errors import InputError
from ..logs import Log
from ._common import SIDES, check_choice, header_table, provenance

FORMAT = ("a Fukuchi 2018 treadmill force file: tab-separated header "
          "'Time\\tFx1\\tFy1\\tFz1\\tCOPx1\\t...\\tFy2\\t...' (Time = frame number, forces in N)")
OPTIONS = ("side", "belts", "rate_hz")
BELT = {"lt": "1", "rt": "2"}
#: the header of a Fukuchi force file: every column is required (a file without one is not
#: the documented format, even when the force of the chosen belt is there)
COLUMNS = ("Time", *(f"{q}{b}" for b in "12" for q in ("Fx", "Fy", "Fz", "COPx", "COPy", "COPz", "Ty")))
BELTS = {"side": "side", "sum": "sum", "both": "sum"}


def sniff(lines: list[str]) -> bool:
    """True when the header looks like a Fukuchi force file."""
    return bool(lines) and lines[0].startswith("Time\t") and "Fy1" in lines[0]


def _swing_offset(f: np.ndarray) -> str:
    """The negative offset while the belt is unloaded, as text for the metadata.

    Unloaded: below 10 % of the 99th percentile. In the shipped files most unloaded
    samples are exactly 0 and a part sits at a negative offset; both are reported.
    """
    hi = float(np.percentile(f, 99))
    low = f[f < 0.1 * hi]
    neg = low[low < -1.0]
    if not len(low):
        return "no unloaded samples"
    med = f"{float(np.median(neg)):.1f} N median" if len(neg) else "none"
    return (f"{med} over {100 * len(neg) / len(f):.1f} % of samples below -1 N; "
            f"{100 * np.mean(f == 0):.1f} % exactly 0")


def read(path: str | Path, side: str = "rt", belts: str = "side", rate_hz: float = 300.0) -> Log:
    """Read one force file into ``t`` and ``grf``.

    Parameters
    ----------
    path : str or Path
    side : {"rt", "lt"}
        The leg: right = belt 2, left = belt 1 (ignored with ``belts="sum"``).
    belts : {"side", "sum"}
        The chosen side's vertical force, or both belts summed.
    rate_hz : float
        Frame rate (300 Hz in the dataset).

    Returns
    -------
    Log
    """
    path = Path(path)
    side = check_choice(path, "side", side, SIDES)
    belts = check_choice(path, "belts", belts, BELTS)
    if not (np.isfinite(rate_hz) and rate_hz > 0):
        raise InputError(f"{path}: option rate_hz={rate_hz!r}; expected a positive rate in Hz")
    cols = header_table(path, FORMAT, "Fukuchi force file", "Time", COLUMNS, sep="\t", min_names=3)
    t = (cols["Time"] - 1.0) / rate_hz
    off = {s: _swing_offset(cols[f"Fy{b}"]) for s, b in BELT.items()}
    if belts == "sum":
        grf = cols["Fy1"] + cols["Fy2"]
        what = "grf [N] = Fy1 + Fy2 (both belts, vertical)"
    else:
        grf = cols[f"Fy{BELT[side]}"]
        what = f"grf [N] = Fy{BELT[side]} (belt {BELT[side]} = {side} foot, vertical)"
    meta = {"importer": "fukuchi", "source_file": str(path), **provenance(path),
            "side": side if belts == "side" else "both", "belts": belts,
            "conversions": (f"t [s] = (Time - 1) / {rate_hz:g}; {what}; "
                            "no filtering, no offset removal"),
            "swing_offset_lt": off["lt"], "swing_offset_rt": off["rt"],
            "note": ("raw force-plate signals: unfiltered; swing-phase offsets (median force "
                     "below 10 % of the peak, per belt) are not removed; some crosstalk "
                     "between belts")}
    return Log(columns={"t": t, "grf": grf}, metadata=meta, source=str(path))

"""Unit conversions, in one place.

All internal quantities are SI (rad, rad/s, N m, kg m^2, s). Conversions from
the units that foreign formats use (degrees, rpm, percent of nominal torque,
milliseconds, frame numbers) happen here and nowhere else.
"""

from __future__ import annotations

import math

import numpy as np

DEG_PER_RAD = 180.0 / math.pi
RAD_S_PER_RPM = math.pi / 30.0
STANDARD_GRAVITY_M_S2 = 9.80665


def _scale(x):
    """A float for a scalar, a float array otherwise."""
    return float(x) if np.isscalar(x) else np.asarray(x, dtype=float)


def deg_to_rad(x):
    """Degrees to radians (scalars or arrays)."""
    return _scale(x) / DEG_PER_RAD


def rpm_to_rad_s(x):
    """Revolutions per minute to rad/s."""
    return _scale(x) * RAD_S_PER_RPM


def ms_to_s(x):
    """Milliseconds to seconds."""
    return _scale(x) * 1e-3


def percent_to_fraction(x):
    """Percent to a fraction (e.g. torque in % of nominal)."""
    return _scale(x) / 100.0


def db(x, floor: float = 0.0):
    """Magnitude to decibels, 20 log10 |x| (|x| raised to ``floor`` first when one is given).

    >>> float(db(-10.0)), float(db(0.0, floor=1e-300))
    (20.0, -6000.0)
    """
    a = np.abs(x)
    return 20.0 * np.log10(np.maximum(a, floor) if floor else a)


def power_db(x):
    """A power ratio to decibels, 10 log10 x (e.g. 1 + (w tau)^2 of a first-order lag).

    >>> float(power_db(100.0))
    20.0
    """
    return 10.0 * np.log10(x)


def from_db(x_db):
    """Decibels to magnitude, 10^(x/20)."""
    return 10.0 ** (np.asarray(x_db, dtype=float) / 20.0)


#: the units ``import csv`` mappings accept: name -> (quantity, factor to SI); angles in
#: ``counts`` convert with the column's counts per revolution (:func:`counts_to_rad`)
IMPORT_UNITS: dict[str, tuple[str, float]] = {
    "s": ("time", 1.0), "ms": ("time", 1e-3), "us": ("time", 1e-6),
    "N m": ("torque", 1.0), "mN m": ("torque", 1e-3), "N mm": ("torque", 1e-3),
    "rad": ("angle", 1.0), "deg": ("angle", 1.0 / DEG_PER_RAD), "rev": ("angle", 2.0 * math.pi),
    "counts": ("angle", math.nan),
    "rad/s": ("angular velocity", 1.0), "deg/s": ("angular velocity", 1.0 / DEG_PER_RAD),
    "rpm": ("angular velocity", RAD_S_PER_RPM),
    "A": ("current", 1.0), "mA": ("current", 1e-3),
    "N": ("force", 1.0), "kgf": ("force", STANDARD_GRAVITY_M_S2),
    "1": ("1", 1.0),
}


def unit_quantity(unit: str) -> str | None:
    """The quantity an :data:`IMPORT_UNITS` unit measures (None: not a known unit).

    >>> unit_quantity("mN m"), unit_quantity("counts"), unit_quantity("furlong")
    ('torque', 'angle', None)
    """
    entry = IMPORT_UNITS.get(unit)
    return entry[0] if entry else None


def counts_to_rad(x, counts_per_rev: float):
    """Encoder counts to radians at ``counts_per_rev`` counts per revolution.

    >>> counts_to_rad(1024, 4096)
    1.5707963267948966
    """
    return _scale(x) * (2.0 * math.pi / float(counts_per_rev))


#: the unit a field name states by its suffix (the naming rule of docs/developers.md: units in
#: field names), longest suffix first; :func:`field_unit` reads it
FIELD_UNIT_SUFFIXES: tuple[tuple[str, str], ...] = (
    ("_Nm_s_per_rad", "N m s/rad"), ("_Nm_per_rad", "N m/rad"), ("_Nm_per_A", "N m/A"),
    ("_rad_per_s2", "rad/s^2"), ("_rad_s2", "rad/s^2"), ("_kg_m2", "kg m^2"),
    ("_counts_per_rev", "counts/rev"), ("_per_input_unit", "per unit of input"),
    ("_rad_s", "rad/s"), ("_per_s", "1/s"), ("_Nm", "N m"), ("_rad", "rad"), ("_deg", "deg"),
    ("_db", "dB"), ("_hz", "Hz"), ("_Hz", "Hz"), ("_samples", "samples"), ("_percent", "%"),
    ("_bytes", "bytes"), ("_s", "s"), ("_N", "N"),
)
#: fields whose unit their name does not spell: the PID gains of [TMECH12] (K_P [1], K_I [1/s],
#: K_D [s])
FIELD_UNITS = {"KP": "1", "KI": "1/s", "KD": "s"}


def field_unit(name: str) -> str:
    """The unit a result field's name states (``""``: none stated).

    >>> field_unit("a3_Nm_s_per_rad"), field_unit("q_bandwidth_rad_s"), field_unit("IE_kg_m2")
    ('N m s/rad', 'rad/s', 'kg m^2')
    >>> field_unit("pid.KI"), field_unit("order")
    ('1/s', '')
    """
    last = str(name).rpartition(".")[2]
    if last in FIELD_UNITS:
        return FIELD_UNITS[last]
    for suffix, unit in FIELD_UNIT_SUFFIXES:
        if last.endswith(suffix) and len(last) > len(suffix):
            return unit
    return ""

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
RAD_S_PER_HZ = 2.0 * math.pi
STANDARD_GRAVITY_M_S2 = 9.80665


def _scale(x):
    """A float for a scalar, a float array otherwise."""
    return float(x) if np.isscalar(x) else np.asarray(x, dtype=float)


def deg_to_rad(x):
    """Degrees to radians (scalars or arrays)."""
    return _scale(x) / DEG_PER_RAD


def rad_to_deg(x):
    """Radians to degrees (scalars or arrays)."""
    return _scale(x) * DEG_PER_RAD


def rpm_to_rad_s(x):
    """Revolutions per minute to rad/s."""
    return _scale(x) * RAD_S_PER_RPM


def hz_to_rad_s(x):
    """Hz to rad/s."""
    return _scale(x) * RAD_S_PER_HZ


def rad_s_to_hz(x):
    """rad/s to Hz."""
    return _scale(x) / RAD_S_PER_HZ


def ms_to_s(x):
    """Milliseconds to seconds."""
    return _scale(x) * 1e-3


def percent_to_fraction(x):
    """Percent to a fraction (e.g. torque in % of nominal)."""
    return _scale(x) / 100.0


def db(x):
    """Magnitude to decibels, 20 log10 |x|."""
    return 20.0 * np.log10(np.abs(x))


def from_db(x_db):
    """Decibels to magnitude, 10^(x/20)."""
    return 10.0 ** (np.asarray(x_db, dtype=float) / 20.0)

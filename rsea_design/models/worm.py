"""Worm gear torque amplification A(phi, mu) of [TMECH12] eq. (1).

    A(phi, mu) = (r_ww/r_wg) (sin phi + mu cos phi) / (cos phi + mu sin phi)

With mu = 0, A = (r_ww/r_wg) tan(phi) = N_W. For phi > 45 deg, A falls as the
friction coefficient mu grows (their Fig. 6), which makes A the main model
uncertainty of the compact RSEA.
"""

from __future__ import annotations

import casadi as ca
import numpy as np

from .friction import _is_symbolic


def worm_amplification(phi, mu, radius_ratio):
    """A(phi, mu) for worm angle phi [rad], friction coefficient mu and r_ww/r_wg.

    >>> import math
    >>> round(float(worm_amplification(math.radians(84), 0.0, 10 / math.tan(math.radians(84)))), 12)
    10.0
    """
    sym = _is_symbolic(phi, mu, radius_ratio)
    sin, cos = (ca.sin, ca.cos) if sym else (np.sin, np.cos)
    return radius_ratio * (sin(phi) + mu * cos(phi)) / (cos(phi) + mu * sin(phi))


def radius_ratio_for(n_worm: float, phi: float) -> float:
    """The r_ww/r_wg that makes A(phi, 0) = n_worm."""
    return float(n_worm / np.tan(phi))


def worm_friction_for(amplification, phi, radius_ratio):
    """The friction coefficient mu at which A(phi, mu) equals ``amplification`` (inverse of A).

    mu = (sin phi - a cos phi) / (a sin phi - cos phi), with a = A / (r_ww/r_wg).

    >>> import math
    >>> phi = math.radians(84); r = radius_ratio_for(10.0, phi)
    >>> round(float(worm_friction_for(worm_amplification(phi, 0.2, r), phi, r)), 12)
    0.2
    """
    sym = _is_symbolic(amplification, phi, radius_ratio)
    sin, cos = (ca.sin, ca.cos) if sym else (np.sin, np.cos)
    a = amplification / radius_ratio
    return (sin(phi) - a * cos(phi)) / (a * sin(phi) - cos(phi))

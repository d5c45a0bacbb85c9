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


# --------------------------------------------------------------------------- the two directions
#
# [TMECH12] sec. I: the worm gear "is self-locked when rotated from the load side". A(phi, mu)
# above is the forward amplification (the motor drives the load). Driven from the load side the
# friction acts the other way: the torque that reaches the worm is the wheel's through
# A(phi, -mu) (the same expression with the friction reversed; with lead angle lambda = pi/2 - phi
# and mu = tan(rho): forward efficiency A(phi, mu)/N_W ~ tan(lambda)/tan(lambda + rho), backward
# N_W/A(phi, -mu) ~ tan(lambda - rho)/tan(lambda)). For mu >= tan(lambda) = 1/tan(phi) the
# backward amplification is negative or infinite: no load torque turns the worm (self-locking).


def lock_friction(phi) -> float:
    """The friction coefficient above which the worm self-locks from the load side: 1/tan(phi)
    (= tan of the lead angle pi/2 - phi).

    >>> import math
    >>> round(lock_friction(math.radians(84)), 4)      # a 6 deg lead: tan(6 deg)
    0.1051
    """
    return float(1.0 / np.tan(phi))


def backward_efficiency(phi, mu):
    """Load -> motor efficiency A(phi, 0) / A(phi, -mu); <= 0 when self-locking
    (mu >= :func:`lock_friction`).

    >>> import math
    >>> phi = math.radians(84)
    >>> round(float(backward_efficiency(phi, 0.05)), 3), float(backward_efficiency(phi, 0.2)) < 0
    (0.527, True)
    """
    sym = _is_symbolic(phi, mu)
    sin, cos = (ca.sin, ca.cos) if sym else (np.sin, np.cos)
    # A(phi, 0)/A(phi, -mu) written without the division by A(phi, -mu) (which passes 0 and inf)
    return (sin(phi) / cos(phi)) * (cos(phi) - mu * sin(phi)) / (sin(phi) - mu * cos(phi))


def worm_load_terms(load_torque, phi, mu, radius_ratio, directional):
    """(bias, coulomb) of the load torque the worm passes to the motor [N m at the motor].

    ``load_torque`` is the torque on the worm wheel (the spring's, k (theta_W - theta_S)).
    Moving against it (the motor drives) the motor feels load_torque / A(phi, mu); moving with
    it (the load drives) load_torque / A(phi, -mu) (:func:`backward_efficiency`). As a torque
    opposing the motion: ``bias + coulomb sgn(omega)`` with
    bias = load (1/A_f + 1/A_b)/2 and coulomb = |load| (1/A_f - 1/A_b)/2 >= 0, a Coulomb friction
    proportional to the load that the bench's stick-slip step integrates; the shaft stays at
    rest while |tau_M - bias| <= coulomb, which for mu >= :func:`lock_friction` holds for any
    load with tau_M = 0 (self-locking). ``directional`` = 0: [TMECH12]'s model, A(phi, mu) both
    ways (coulomb = 0); 1: the two directions (a number or a CasADi symbol in [0, 1]).

    >>> import math
    >>> phi = math.radians(84); r = radius_ratio_for(10.0, phi)
    >>> b, c = worm_load_terms(1.0, phi, 0.0, r, 1.0)
    >>> round(float(b), 12), round(float(c), 12)        # the ideal worm: 1/N_W, no friction
    (0.1, 0.0)
    >>> b, c = worm_load_terms(1.0, phi, 0.2, r, 1.0)   # self-locking: coulomb >= |bias|
    >>> bool(c >= abs(b))
    True
    """
    sym = _is_symbolic(load_torque, phi, mu, radius_ratio, directional)
    fabs = ca.fabs if sym else np.abs
    inv_f = 1.0 / worm_amplification(phi, mu, radius_ratio)
    inv_paper_b = inv_f                                     # [TMECH12]: one A both ways
    inv_b = backward_efficiency(phi, mu) / worm_amplification(phi, 0.0, radius_ratio)
    inv_b = directional * inv_b + (1 - directional) * inv_paper_b
    return load_torque * (inv_f + inv_b) / 2, fabs(load_torque) * (inv_f - inv_b) / 2

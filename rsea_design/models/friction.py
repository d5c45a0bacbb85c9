"""Friction laws of the actuators, as CasADi expressions usable from numpy.

Resistive torque of [JMD11] eq. (2), bias + Coulomb + viscous::

    tau_res = a1 + a2 sgn(w) + a3 w

and its Stribeck extension (steady-state friction maps)::

    tau_res = a1 + (a2 + (a_s - a2) exp(-(w/w_s)^2)) sgn(w) + a3 w

Every function takes numbers, numpy arrays or CasADi symbols. With ``eps > 0``
the sign is smoothed as ``tanh(w/eps)`` (for gradient-based fitting); with
``eps = 0`` it is the true sign. :func:`stick_slip_velocity_step` is the
Karnopp-style update the bench integrates: a stuck shaft stays stuck while the
driving torque net of the bias is within the Coulomb level ``|tau - a1| <= a2``.
"""

from __future__ import annotations

import casadi as ca
import numpy as np


def _is_symbolic(*xs) -> bool:
    return any(isinstance(x, (ca.SX, ca.MX, ca.DM)) for x in xs)


def smooth_sign(w, eps: float = 0.0):
    """sgn(w) for ``eps == 0``, else tanh(w/eps)."""
    if _is_symbolic(w):
        return ca.sign(w) if eps == 0 else ca.tanh(w / eps)
    w = np.asarray(w, dtype=float)
    return np.sign(w) if eps == 0 else np.tanh(w / eps)


def resistive_torque(w, a1, a2, a3, eps: float = 0.0):
    """tau_res = a1 + a2 sgn(w) + a3 w [N m] ([JMD11] eq. 2); sgn smoothed when eps > 0.

    >>> round(float(resistive_torque(2.0, 1.509, 0.9572, 0.1414)), 6)
    2.749
    """
    return a1 + a2 * smooth_sign(w, eps) + a3 * w


def stribeck_torque(w, a1, a2, a3, a_s, w_s, eps: float = 0.0):
    """Bias + Stribeck-Coulomb + viscous torque [N m]; a_s is the breakaway level, w_s [rad/s]."""
    sym = _is_symbolic(w, a_s, w_s)
    exp = ca.exp if sym else np.exp
    return a1 + (a2 + (a_s - a2) * exp(-((w / w_s) ** 2))) * smooth_sign(w, eps) + a3 * w


def zero_input_speed(a1: float, a2: float, a3: float) -> float:
    """Speed [rad/s] at which an unloaded motor with zero input settles when a1 > a2.

    Solves a1 + a2 sgn(w) + a3 w = 0 on the branch w < 0 ([JMD11]: the motor turns by itself).
    Returns 0.0 when |a1| <= a2 (static friction holds the shaft).
    """
    if abs(a1) <= a2:
        return 0.0
    return -(a1 - a2) / a3 if a1 > 0 else -(a1 + a2) / a3


def stick_slip_velocity_step(w, tau_drive, inertia, a1, a2, a3, h):
    """One step of length h [s] of I dw/dt = tau_drive - tau_res with true stick-slip.

    ``tau_drive`` is every torque but friction. Semi-implicit in the viscous term,
    so any step size is stable. When the shaft is at rest and |tau_drive - a1| <= a2
    it stays at rest; when a step would carry the speed through zero it stops at
    zero (and the next step decides whether it sticks). Returns the new speed.
    Works on numbers, numpy arrays (element-wise) and CasADi expressions.
    """
    if _is_symbolic(w, tau_drive, inertia, a1, a2, a3):
        fabs, sign, if_else, logic_and = ca.fabs, ca.sign, ca.if_else, ca.logic_and
    else:
        fabs, sign = np.abs, np.sign
        if_else = np.where
        logic_and = np.logical_and
    net = tau_drive - a1
    at_rest = w == 0
    stuck = logic_and(at_rest, fabs(net) <= a2)
    direction = if_else(at_rest, sign(net), sign(w))
    w_free = (w + h * (net - a2 * direction) / inertia) / (1 + h * a3 / inertia)
    crossed = w_free * direction < 0
    return if_else(stuck, 0 * w, if_else(crossed, 0 * w, w_free))

"""RSEA of [JMD11] as CasADi expressions (output-side quantities).

    I_M ddtheta_M = tau_M + k (theta_H - theta_M) - tau_res(dtheta_M)
    tau_res = a1 + a2 sgn(dtheta_M) + a3 dtheta_M
    spring torque tau_o = k (theta_M - theta_H)

State x = (theta_M [rad], dtheta_M [rad/s]), input u = tau_M [N m], exogenous
theta_H [rad]. The parameter vector, in this order, is :data:`PARAM_NAMES`
so that identification can treat it as a decision variable.
"""

from __future__ import annotations

import casadi as ca
import numpy as np

from ..params import RseaParams
from .friction import resistive_torque, stick_slip_velocity_step

#: order of the parameter vector p of the functions below
PARAM_NAMES = ("a1_Nm", "a2_Nm", "a3_Nm_s_per_rad", "inertia_kg_m2", "k_Nm_per_rad")


def param_vector(p: RseaParams) -> np.ndarray:
    """The parameter vector (a1, a2, a3, I_M, k) of a parameter set."""
    return np.array([p.friction_a1_Nm, p.friction_a2_Nm, p.friction_a3_Nm_s_per_rad,
                     p.inertia_kg_m2, p.spring_k_Nm_per_rad])


def rhs(x, u, theta_h, p, eps: float = 0.0):
    """dx/dt of the RSEA; ``eps > 0`` smooths the Coulomb sign as tanh(w/eps)."""
    a1, a2, a3, inertia, k = (p[i] for i in range(5))
    w = x[1]
    acc = (u + k * (theta_h - x[0]) - resistive_torque(w, a1, a2, a3, eps)) / inertia
    return ca.vertcat(w, acc)


def stick_slip_step(x, u, theta_h, p, h):
    """One integration step of length h [s] with true stick-slip (symplectic Euler)."""
    a1, a2, a3, inertia, k = (p[i] for i in range(5))
    tau_drive = u + k * (theta_h - x[0])
    w_next = stick_slip_velocity_step(x[1], tau_drive, inertia, a1, a2, a3, h)
    return ca.vertcat(x[0] + h * w_next, w_next)


def backlash_step(x, u, theta_h, p, h, backlash_rad, output_inertia_kg_m2,
                  gear_stiffness_Nm_per_rad, gear_damping_Nm_s_per_rad):
    """One step of length h [s] of the RSEA with gearhead backlash (symplectic Euler).

    The gearhead's play sits between the motor side (inertia I_M, friction, motor encoder;
    angle theta_M) and the output shaft (inertia J_O; angle theta_O) that holds the spring::

        d = theta_M - theta_O,  gap = backlash / 2
        tau_c = k_c (d - gap sgn d) + c_c (dtheta_M - dtheta_O)   when |d| > gap, else 0
        I_M ddtheta_M = tau_M - tau_c - tau_res(dtheta_M)          (true stick-slip)
        J_O ddtheta_O = tau_c - k (theta_O - theta_H)
        spring torque tau_o = k (theta_O - theta_H)

    State x = (theta_M, dtheta_M, theta_O, dtheta_O). Within the gap the output shaft rides
    on the spring alone (natural frequency sqrt(k / J_O)). In contact the output shaft on the
    mesh (a = sqrt(k_c / J_O) h, damping ratio zeta) is stable for a^2 + 4 zeta a < 4 under
    this symplectic Euler step; :func:`backlash_step_problem` asks for half of that.
    Works on CasADi expressions and on numbers.

    >>> x = backlash_step([0.0, 0.0, 0.0, 0.0], 0.0, 0.0, [0.0, 1.0, 0.1, 0.02, 5.0], 1e-4,
    ...                   0.01, 5e-4, 2000.0, 0.2)
    >>> [float(v) for v in x]     # at rest, in the gap, no torque: nothing moves
    [0.0, 0.0, 0.0, 0.0]
    """
    a1, a2, a3, inertia, k = (p[i] for i in range(5))
    sym = any(isinstance(v, (ca.SX, ca.MX)) for v in (x, u, theta_h))
    if_else = ca.if_else if sym else (lambda c, a, b: a if c else b)
    fabs, sign = (ca.fabs, ca.sign) if sym else (abs, np.sign)
    th_m, om_m, th_o, om_o = (x[i] for i in range(4))
    gap = 0.5 * backlash_rad
    d = th_m - th_o
    contact = fabs(d) > gap
    tau_c = if_else(contact, gear_stiffness_Nm_per_rad * (d - gap * sign(d))
                    + gear_damping_Nm_s_per_rad * (om_m - om_o), 0 * d)
    w_next = stick_slip_velocity_step(om_m, u - tau_c, inertia, a1, a2, a3, h)
    om_o_next = om_o + h * (tau_c - k * (th_o - theta_h)) / output_inertia_kg_m2
    out = (th_m + h * w_next, w_next, th_o + h * om_o_next, om_o_next)
    return ca.vertcat(*out) if sym else np.array([float(v) for v in out])


def backlash_step_problem(backlash_rad: float, output_inertia_kg_m2: float,
                          gear_stiffness_Nm_per_rad: float, gear_damping_ratio: float, h: float,
                          static_friction_ratio: float = 1.0) -> str | None:
    """Why a walking plant with this backlash and step h [s] is unfit, or None.

    No play (``backlash_rad == 0``) is always fit. With play: the backlash plant breaks away at
    the Coulomb level (``static_friction_ratio`` must be 1), and the output shaft on the mesh,
    ``a = sqrt(k_c / J_O) h``, must have ``a^2 + 4 zeta a < 2`` (half the stability limit of
    :func:`backlash_step`).

    >>> backlash_step_problem(0.0087, 5e-4, 2000.0, 0.1, 1e-4) is None
    True
    >>> backlash_step_problem(0.0087, 2e-4, 2000.0, 5.0, 1e-4)[:9]
    'gear mesh'
    """
    if backlash_rad < 0:
        return f"backlash_rad: found {backlash_rad}, expected >= 0"
    if backlash_rad == 0:
        return None
    if static_friction_ratio != 1.0:
        return (f"static_friction_ratio: found {static_friction_ratio} with backlash_rad = "
                f"{backlash_rad}; expected 1 (the backlash plant breaks away at the Coulomb level)")
    if output_inertia_kg_m2 <= 0 or gear_stiffness_Nm_per_rad <= 0 or gear_damping_ratio < 0:
        return ("output_inertia_kg_m2 and gear_stiffness_Nm_per_rad: expected > 0, "
                f"gear_damping_ratio >= 0; found {output_inertia_kg_m2}, "
                f"{gear_stiffness_Nm_per_rad}, {gear_damping_ratio}")
    w = float(np.sqrt(gear_stiffness_Nm_per_rad / output_inertia_kg_m2))
    a = w * h
    if a * a + 4 * gear_damping_ratio * a >= 2.0:
        return (f"gear mesh sqrt(k_c / J_O) = {w:.0f} rad/s with damping ratio {gear_damping_ratio:g} "
                f"is too stiff for the plant step {h:g} s (a = {a:.2f}, a^2 + 4 zeta a = "
                f"{a * a + 4 * gear_damping_ratio * a:.2f}, expected < 2): raise plant_substeps, or "
                "lower gear_stiffness_Nm_per_rad or gear_damping_ratio")
    return None


def ode_function(eps: float = 0.0) -> ca.Function:
    """CasADi Function ``f(x[2], u, theta_h, p[5]) -> dx[2]``."""
    x, p = ca.SX.sym("x", 2), ca.SX.sym("p", 5)
    u, th = ca.SX.sym("u"), ca.SX.sym("theta_h")
    return ca.Function("rsea_ode", [x, u, th, p], [rhs(x, u, th, p, eps)],
                       ["x", "u", "theta_h", "p"], ["dx"])


def step_function(h: float) -> ca.Function:
    """CasADi Function ``F(x[2], u, theta_h, p[5]) -> x_next[2]`` with stick-slip, step h [s]."""
    x, p = ca.SX.sym("x", 2), ca.SX.sym("p", 5)
    u, th = ca.SX.sym("u"), ca.SX.sym("theta_h")
    return ca.Function("rsea_step", [x, u, th, p], [stick_slip_step(x, u, th, p, h)],
                       ["x", "u", "theta_h", "p"], ["x_next"])

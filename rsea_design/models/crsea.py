"""Compact RSEA of [TMECH12] as CasADi expressions (motor-side coordinates).

Worm gear angle theta_W = theta_M / N_W, spring inside the gear chain between
the worm wheel and the small spur gear (angle theta_S; knee theta_H = theta_S / N_S).
From their eq. (2) with the spur-gear side imposed (knee frame fixed or moved)::

    (I_ww/(N_W A) + I_M) ddtheta_M = tau_M - tau_fm(dtheta_M) - k (theta_W - theta_S) / A
    tau_O = N_S k (theta_W - theta_S)                        (torque output)

A = A(phi, mu) is the worm amplification (:mod:`.worm`), tau_fm an optional
motor-side friction a1 + a2 sgn + a3 w (zero by default). State x = (theta_M,
dtheta_M), input tau_M, exogenous theta_S. Parameters :data:`PARAM_NAMES`.

``worm_directional`` = 1 replaces the one A of [TMECH12]'s equation by the worm's two
directions (:func:`rsea_design.models.worm.worm_load_terms`): the load torque reaches the motor
through A(phi, mu) when the motor drives, through A(phi, -mu) when the load drives, and not at
all (self-locking, a load-proportional Coulomb friction that holds the shaft) for
mu >= tan(lead angle). 0 (the default, every shipped log) is the paper's model, unchanged.
"""

from __future__ import annotations

import casadi as ca
import numpy as np

from ..errors import ConfigError
from ..params import CrseaParams
from .friction import resistive_torque, stick_slip_velocity_step
from .worm import radius_ratio_for, worm_amplification, worm_friction_for, worm_load_terms

#: order of the parameter vector p of the functions below
PARAM_NAMES = ("n_worm", "n_spur", "motor_inertia_kg_m2", "worm_wheel_inertia_kg_m2",
               "k_Nm_per_rad", "worm_angle_rad", "worm_radius_ratio", "mu",
               "fm_a1_Nm", "fm_a2_Nm", "fm_a3_Nm_s_per_rad", "worm_directional")


def param_vector(p: CrseaParams, mu: float | None = None,
                 motor_friction: tuple[float, float, float] = (0.0, 0.0, 0.0),
                 directional: bool = False) -> np.ndarray:
    """Parameter vector of a parameter set; ``mu`` overrides the nominal worm friction;
    ``directional``: the worm's two directions (module docstring)."""
    return np.array([p.n_worm, p.n_spur, p.motor_inertia_kg_m2, p.worm_wheel_inertia_kg_m2,
                     p.spring_k_Nm_per_rad, p.worm_angle_rad, p.worm_radius_ratio,
                     p.worm_friction_mu if mu is None else mu, *motor_friction,
                     1.0 if directional else 0.0])


def amplification(p):
    """A(phi, mu) from a parameter vector."""
    return worm_amplification(p[5], p[7], p[6])


def effective_inertia(p):
    """I_ww/(N_W A) + I_M [kg m^2]; equals I_E = I_ww/N_W^2 + I_M when A = N_W."""
    return p[3] / (p[0] * amplification(p)) + p[2]


def worm_friction_from_inertia(effective_inertia_kg_m2: float, p: CrseaParams) -> float:
    """The worm friction mu that makes I_ww/(N_W A(phi, mu)) + I_M equal a measured inertia.

    The open-loop FRF of [TMECH12] Fig. 8 measures the effective inertia; with the
    parameter set's I_ww, I_M and worm geometry this gives A and hence mu (the rig's
    actual worm friction, which the nominal model A = N_W leaves out).
    Raises ConfigError when the inertia is below the frictionless I_E (it would need
    A above N_W, which no mu >= 0 gives).

    >>> from rsea_design.params import load_params
    >>> p = load_params("kong2012_crsea")
    >>> round(worm_friction_from_inertia(4.255e-4, p), 6)
    0.0
    """
    excess = effective_inertia_kg_m2 - p.motor_inertia_kg_m2
    if not excess > 0:
        raise ConfigError(f"effective inertia {effective_inertia_kg_m2:.4g} kg m^2 is not above the "
                          f"motor's {p.motor_inertia_kg_m2:.4g} kg m^2: no worm amplification explains it")
    amp = p.worm_wheel_inertia_kg_m2 / (p.n_worm * excess)
    mu = float(worm_friction_for(amp, p.worm_angle_rad, p.worm_radius_ratio))
    if mu < -1e-9:
        a0 = float(worm_amplification(p.worm_angle_rad, 0.0, p.worm_radius_ratio))
        ideal = p.worm_wheel_inertia_kg_m2 / (p.n_worm * a0) + p.motor_inertia_kg_m2
        raise ConfigError(f"effective inertia {effective_inertia_kg_m2:.4g} kg m^2 is below the "
                          f"frictionless worm's {ideal:.4g} kg m^2 (it would need A = {amp:.5g}, "
                          f"above the largest A(phi, 0) = {a0:.5g} of the worm geometry); expected "
                          "an inertia at or above the frictionless worm's")
    return max(mu, 0.0)


def output_torque(theta_m, theta_s, p):
    """tau_O = N_S k (theta_M/N_W - theta_S) [N m]."""
    return p[1] * p[4] * (theta_m / p[0] - theta_s)


def _drive_torque(x, u, theta_s, p):
    return u - p[4] * (x[0] / p[0] - theta_s) / amplification(p)


def _worm_terms(x, theta_s, p):
    """(bias, coulomb) of the spring torque through the worm, both directions (module docstring)."""
    return worm_load_terms(p[4] * (x[0] / p[0] - theta_s), p[5], p[7], p[6], 1.0)


def rhs(x, u, theta_s, p, eps: float = 0.0):
    """dx/dt with a smooth (eps > 0) or true (eps = 0) sign in the motor friction."""
    fric = resistive_torque(x[1], p[8], p[9], p[10], eps)
    return ca.vertcat(x[1], (_drive_torque(x, u, theta_s, p) - fric) / effective_inertia(p))


def stick_slip_step(x, u, theta_s, p, h):
    """One step of length h [s] with true stick-slip of the motor friction (symplectic Euler)."""
    w_paper = stick_slip_velocity_step(x[1], _drive_torque(x, u, theta_s, p), effective_inertia(p),
                                       p[8], p[9], p[10], h)
    bias, coulomb = _worm_terms(x, theta_s, p)
    w_dir = stick_slip_velocity_step(x[1], u - bias, effective_inertia(p), p[8], p[9] + coulomb,
                                     p[10], h)
    w_next = ca.if_else(p[11] > 0.5, w_dir, w_paper)
    return ca.vertcat(x[0] + h * w_next, w_next)


def step_function(h: float) -> ca.Function:
    """CasADi Function ``F(x[2], u, theta_s, p[12]) -> x_next[2]``, step h [s]."""
    x, p = ca.SX.sym("x", 2), ca.SX.sym("p", len(PARAM_NAMES))
    u, ths = ca.SX.sym("u"), ca.SX.sym("theta_s")
    return ca.Function("crsea_step", [x, u, ths, p], [stick_slip_step(x, u, ths, p, h)],
                       ["x", "u", "theta_s", "p"], ["x_next"])


def ode_function(eps: float = 0.0) -> ca.Function:
    """CasADi Function ``f(x[2], u, theta_s, p[12]) -> dx[2]`` (the paper's one-A model)."""
    x, p = ca.SX.sym("x", 2), ca.SX.sym("p", len(PARAM_NAMES))
    u, ths = ca.SX.sym("u"), ca.SX.sym("theta_s")
    return ca.Function("crsea_ode", [x, u, ths, p], [rhs(x, u, ths, p, eps)],
                       ["x", "u", "theta_s", "p"], ["dx"])


def derive_dependent_values(values: dict[str, float], given: set[str]) -> dict[str, str]:
    """Make a cRSEA set's dependent values agree with its independent ones, in place.

    Two rules hold in every cRSEA set ([TMECH12]: the frictionless worm amplifies by its
    ratio, and I_E is the inertia seen at the motor with it):

    - ``worm_radius_ratio = n_worm / tan(worm_angle_rad)`` (A(phi, 0) = N_W);
    - ``extended_inertia_kg_m2 = worm_wheel_inertia_kg_m2 / n_worm^2 + motor_inertia_kg_m2``:
      one inertia not in ``given`` follows from the others: I_ww unless it is given, else I_E,
      else I_M.

    ``given`` names the values the user stated; a dependent value the user stated too must
    already agree (1e-6 relative), else ConfigError naming both. Returns, per derived key,
    how it was derived.

    >>> v = {"n_worm": 30.0, "worm_angle_rad": 1.4660765717, "worm_radius_ratio": 1.05,
    ...      "extended_inertia_kg_m2": 6.2e-5, "motor_inertia_kg_m2": 1.42e-5,
    ...      "worm_wheel_inertia_kg_m2": 0.04113}
    >>> sorted(derive_dependent_values(v, {"n_worm", "extended_inertia_kg_m2"}))
    ['worm_radius_ratio', 'worm_wheel_inertia_kg_m2']
    >>> round(v["worm_radius_ratio"], 6), round(v["worm_wheel_inertia_kg_m2"], 6)
    (3.153127, 0.04302)
    """
    how: dict[str, str] = {}
    ratio = radius_ratio_for(values["n_worm"], values["worm_angle_rad"])
    if "worm_radius_ratio" in given and abs(values["worm_radius_ratio"] - ratio) > 1e-6 * ratio:
        raise ConfigError(f"worm_radius_ratio: found {values['worm_radius_ratio']:g}, but n_worm "
                          f"{values['n_worm']:g} and worm_angle_rad {values['worm_angle_rad']:g} "
                          f"need n_worm / tan(worm_angle_rad) = {ratio:.6g}; expected that value "
                          "(or leave it out: it is derived)")
    values["worm_radius_ratio"] = ratio
    how["worm_radius_ratio"] = "n_worm / tan(worm_angle_rad), so that A(phi, 0) = N_W"
    n2 = values["n_worm"] ** 2
    ie, im, iww = "extended_inertia_kg_m2", "motor_inertia_kg_m2", "worm_wheel_inertia_kg_m2"
    if all(k in given for k in (iww, ie, im)):
        want = values[iww] / n2 + values[im]
        if abs(values[ie] - want) > 1e-6 * want:
            raise ConfigError(f"{ie}: found {values[ie]:g} kg m^2, but {iww} / n_worm^2 + {im} = "
                              f"{want:.6g} kg m^2; expected them equal (state two of the three "
                              "inertias: the third is derived)")
        return how
    target = iww if iww not in given else (ie if ie not in given else im)
    if target == iww:
        values[iww] = (values[ie] - values[im]) * n2
        how[iww] = "(extended_inertia_kg_m2 - motor_inertia_kg_m2) n_worm^2, so that I_E = I_ww/N_W^2 + I_M"
    elif target == ie:
        values[ie] = values[iww] / n2 + values[im]
        how[ie] = "worm_wheel_inertia_kg_m2 / n_worm^2 + motor_inertia_kg_m2"
    else:
        values[im] = values[ie] - values[iww] / n2
        how[im] = "extended_inertia_kg_m2 - worm_wheel_inertia_kg_m2 / n_worm^2"
    for k in (iww, ie, im):
        if not values[k] > 0:
            raise ConfigError(f"{k}: derived {values[k]:g} kg m^2 from the other inertias; expected "
                              f"> 0 (I_E = I_ww/N_W^2 + I_M needs {ie} above {im})")
    return how

"""Torque controllers of the RSEA [JMD11] as CasADi expressions, in discrete time.

All laws act on the motor angle: the desired output torque tau_d is turned into the
motor angle that makes that spring deflection, ``theta_Md = tau_d/k + theta_H``, and
the motor torque u [N m] is computed once per controller sample from the measured
(quantized, noisy) angles and their filtered differences.

* feedback linearization ([JMD11] eq. 7)::

      u = I (v + (k/I) x1 + tau_res/I - (k/I) theta_H)
      v = -c0 (y - y_d) - c1 (dy - dy_d) + ddy_d

* sliding mode ([JMD11] eqs. 13-25), ``e = theta_M - theta_Md``, ``S = de + lambda e``::

      dS = f(x) + b u,  b = 1/I
      f = (k/I)(theta_H - theta_M) - tau_res(dtheta_M)/I - ddtheta_Md + lambda de
      u = (1/b_hat)(-f_hat - K sgn(S))          (eq. 21, chatters)
      u = (1/b_hat)(-f_hat - K sat(S/Phi))      (eq. 25, boundary layer Phi [rad/s])

* gait-phase layer ([JMD11] Fig. 5): Phi moves from Phi_SW to Phi_ST (and back) over
  a transition time after each detected phase change, with a smooth shape
  (:data:`SHAPES`).

K comes from the standard bound of Slotine & Li, *Applied Nonlinear Control*
(Prentice Hall 1991), ch. 7.1.3: with ``|f - f_hat| <= F`` and ``b`` in
``[b_min, b_max]``, ``beta = sqrt(b_max/b_min)``, ``b_hat = sqrt(b_min b_max)``::

      K >= beta (F + eta) + (beta - 1) |u_hat|,   u_hat = -f_hat

which makes ``S dS <= -eta |S|`` outside the layer (:func:`gain_bound`).
"""

from __future__ import annotations

import itertools

import casadi as ca
import numpy as np

#: transition shapes of the layer schedule: s(0) = 0, s(1) = 1
SHAPES = ("smoothstep", "cosine", "linear")


def transition_shape(r, shape: str = "smoothstep"):
    """Monotone shape s(r) on r in [0, 1] (clipped outside), s(0) = 0, s(1) = 1.

    ``smoothstep`` is 3r^2 - 2r^3 (zero slope at both ends), ``cosine`` is
    (1 - cos(pi r))/2, ``linear`` is r.

    >>> float(transition_shape(0.5)), float(transition_shape(2.0, "cosine"))
    (0.5, 1.0)
    """
    sym = isinstance(r, (ca.SX, ca.MX))
    fmin, fmax = (ca.fmin, ca.fmax) if sym else (np.minimum, np.maximum)
    r = fmin(fmax(r, 0.0), 1.0)
    if shape == "smoothstep":
        return r * r * (3.0 - 2.0 * r)
    if shape == "cosine":
        return 0.5 * (1.0 - (ca.cos(np.pi * r) if sym else np.cos(np.pi * r)))
    if shape == "linear":
        return r
    raise ValueError(f"unknown transition shape {shape!r}; expected one of {', '.join(SHAPES)}")


def layer_schedule(stance, t_since_s, phi_swing, phi_stance, transition_s, shape="smoothstep"):
    """Boundary-layer thickness Phi(t) [rad/s] of the gait-phase layer ([JMD11] Fig. 5).

    ``stance`` is the detected phase (1 stance, 0 swing), ``t_since_s`` the time since the
    last phase change. After a change Phi moves from the old phase's value to the new one's
    over ``transition_s`` with the given shape.

    >>> round(float(layer_schedule(1, 0.05, 0.5, 2.0, 0.1, "linear")), 6)
    1.25
    >>> float(layer_schedule(0, 1.0, 0.5, 2.0, 0.1))
    0.5
    """
    s = transition_shape(t_since_s / transition_s, shape)
    w_stance = stance * s + (1 - stance) * (1 - s)
    return phi_swing + (phi_stance - phi_swing) * w_stance


def sat(x):
    """sat(x) = x for |x| <= 1, sgn(x) otherwise."""
    if isinstance(x, (ca.SX, ca.MX)):
        return ca.fmin(ca.fmax(x, -1.0), 1.0)
    return np.clip(x, -1.0, 1.0)


def f_hat(theta_m, omega_m, theta_h, dd_theta_md, de, lam, model, sign_width_rad_s=0.0):
    """Nominal drift f_hat(x) [rad/s^2] of dS = f + b u ([JMD11] eq. 14).

    ``model`` is (a1, a2, a3, I, k) of the controller's model; ``sign_width_rad_s > 0``
    smooths the Coulomb sign as tanh(w/width).
    """
    a1, a2, a3, inertia, k = model
    sgn = ca.sign(omega_m) if sign_width_rad_s == 0 else ca.tanh(omega_m / sign_width_rad_s)
    tau_res = a1 + a2 * sgn + a3 * omega_m
    return (k * (theta_h - theta_m) - tau_res) / inertia - dd_theta_md + lam * de


def smc_torque(s, fh, gain, inertia_hat, phi=None):
    """Sliding-mode motor torque u = I_hat (-f_hat - K sw(S)) [N m].

    ``phi=None`` gives the plain sign law (eq. 21); otherwise sat(S/Phi) (eq. 25).
    """
    sw = ca.sign(s) if phi is None else sat(s / phi)
    return inertia_hat * (-fh - gain * sw)


def feedback_linearization_torque(theta_m, omega_m, theta_h, y_d, dy_d, ddy_d, c0, c1, model,
                                  sign_width_rad_s=0.0):
    """Feedback-linearizing motor torque of [JMD11] eq. 7 [N m]."""
    a1, a2, a3, inertia, k = model
    sgn = ca.sign(omega_m) if sign_width_rad_s == 0 else ca.tanh(omega_m / sign_width_rad_s)
    tau_res = a1 + a2 * sgn + a3 * omega_m
    v = -c0 * (theta_m - y_d) - c1 * (omega_m - dy_d) + ddy_d
    return inertia * (v + (k / inertia) * theta_m + tau_res / inertia - (k / inertia) * theta_h)


def parameter_box(model, rel_uncertainty):
    """Lower and upper parameter vectors for relative ranges ``+-rel`` per parameter."""
    m = np.asarray(model, dtype=float)
    r = np.asarray(rel_uncertainty, dtype=float)
    return m * (1 - r), m * (1 + r)


def gain_bound(theta_m, omega_m, theta_h, dd_theta_md, de, lam, eta, model, lower, upper):
    """Slotine-Li sliding gain K [rad/s^2] at each sample of a trajectory (numpy arrays).

    F is the worst case of ``|f(p) - f_hat|`` over the corners of the parameter box
    ``[lower, upper]`` (f is monotone in each parameter for fixed state, so the corners
    bound it); ``b = 1/I`` ranges over ``[1/I_max, 1/I_min]``. Returns
    ``K = beta (F + eta) + (beta - 1) |f_hat|`` element-wise.

    >>> K = gain_bound(np.zeros(1), np.ones(1), np.zeros(1), np.zeros(1), np.zeros(1), 50.0,
    ...                10.0, (1.0, 1.0, 0.1, 0.02, 5.0), (1.0, 1.0, 0.1, 0.02, 5.0),
    ...                (1.0, 1.0, 0.1, 0.02, 5.0))
    >>> round(float(K[0]), 9)   # no uncertainty: K = eta
    10.0
    """
    th_m, w, th_h = (np.asarray(v, dtype=float) for v in (theta_m, omega_m, theta_h))
    dd, de_ = np.asarray(dd_theta_md, dtype=float), np.asarray(de, dtype=float)

    def f_of(p):
        a1, a2, a3, inertia, k = p
        return (k * (th_h - th_m) - (a1 + a2 * np.sign(w) + a3 * w)) / inertia - dd + lam * de_

    fh = f_of(model)
    F = np.zeros_like(fh)
    for corner in itertools.product(*zip(lower, upper)):
        F = np.maximum(F, np.abs(f_of(corner) - fh))
    b_min, b_max = 1.0 / upper[3], 1.0 / lower[3]
    beta = np.sqrt(b_max / b_min)
    return beta * (F + eta) + (beta - 1.0) * np.abs(fh)

"""The sliding-mode design of the RSEA [JMD11]: the laws, the parameter box and the gain bound.

The laws themselves are written once, as the firmware's CasADi Function
(:func:`rsea_design.controller.smc_law.law_function`); this module states them and computes
what their parameters need. All laws act on the motor angle: the desired output torque
tau_d is turned into the motor angle that makes that spring deflection, ``theta_Md = tau_d/k + theta_H``, and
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
  (:data:`rsea_design.controller.smc_law.SHAPES`).

K comes from the standard bound of Slotine & Li, *Applied Nonlinear Control*
(Prentice Hall 1991), ch. 7.1.3: with ``|f - f_hat| <= F`` and ``b`` in
``[b_min, b_max]``, ``beta = sqrt(b_max/b_min)``, ``b_hat = sqrt(b_min b_max)``::

      K >= beta (F + eta) + (beta - 1) |u_hat|,   u_hat = -f_hat

which makes ``S dS <= -eta |S|`` outside the layer (:func:`gain_bound`).
"""

from __future__ import annotations

import itertools

import numpy as np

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

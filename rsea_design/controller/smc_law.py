"""The gait-phase sliding-mode law of the RSEA [JMD11], written once, as a CasADi Function.

:func:`law_function` is the firmware's controller step: controller state and one sample
of measurements in, next state and motor torque command out::

    F(x[9], m[7], p[22]) -> (x_next[9], u, s, phi)

It is the only definition of the law. The SMC stage's compiled walking simulation
(:mod:`rsea_design.smc.simulate`) calls it inside its ``mapaccum`` between the sensor and
plant blocks, so the layers are optimized on this controller; the export's Python
reference (:func:`rsea_design.controller.step.smc_step`) evaluates it sample by sample; the
firmware C is its CasADi code generation (:mod:`rsea_design.export.lawgen`), behind a thin
template that maps the firmware structs onto the arrays below.

What one sample does (``T`` the sample time)::

    stance  = contact > 0 when contact >= 0, else ground_force > grf_threshold
    (first sample: every past value := the current one, ramp := 1)
    ramp    := 0 when stance changed;  r = ramp;  ramp := min(ramp + T/transition, 1)
    (T/transition, 1/T, 1/k, 1/I, 1 - a, (1 - a)/T, (1 - a_acc)/T and Phi_ST - Phi_SW
    are parameters, computed once by :func:`parameters`: the step multiplies by them and
    divides only by Phi and in tanh_r)
    s       = r^2 (3 - r) - r^2 r (smoothstep) or r (linear);  w = s (stance), 1 - s (swing)
    Phi     = Phi_SW + (Phi_ST - Phi_SW) w                                  ([JMD11] Fig. 5)
    w_M     = a w_M + (1 - a) (theta_M - theta_M[k-1]) / T   (knee speed likewise, knee
              acceleration with a_acc, desired-torque rate through the speeds' filter)
    theta_Md = tau_D/k + theta_H (and its filtered rate and acceleration)
    e = theta_M - theta_Md,  S = de + lambda e
    f_hat = (k (theta_H - theta_M) - tau_res(w_M)) / I - ddtheta_Md + lambda de
    tau_res(w) = a1 + a2 sg(w) + a3 w,  sg = tanh_r(w / width) (width > 0) or sgn(w)
    u = I_hat (-f_hat - K sat(S / Phi))         (eq. 25; ``sgn``: sgn(S), eq. 21)
    u = clamp(u, -limit, limit)

``tanh_r`` is Lambert's continued fraction of tanh (7th order) clamped to +-1 beyond
:data:`TANH_CLAMP` (:func:`tanh_rational`; error below 1e-4): the firmware has no libm, so the
simulation runs the same rational function. Every branch is a select (``if_else``), so the
generated C calls no library function. The ``fl`` variant (feedback linearization, [JMD11]
eq. 7, a comparison law of the simulation, never exported) shares everything up to the last
line.
"""

from __future__ import annotations

import functools

import casadi as ca
import numpy as np

#: controller state, in order (the firmware's ``rsea_controller_state_t``)
STATE_NAMES = ("started", "th_m1", "thh1", "om", "omh", "alh", "dtd", "stance", "ramp")
#: what :func:`rsea_design.export` writes as each state's comment
STATE_UNITS = {"started": "[1] 0 until the first step", "th_m1": "[rad] theta_M[k-1]",
               "thh1": "[rad] theta_H[k-1]", "om": "[rad/s] motor speed estimate",
               "omh": "[rad/s] knee speed estimate", "alh": "[rad/s^2] knee acceleration estimate",
               "dtd": "[N m/s] filtered desired-torque rate",
               "stance": "[1] detected phase: 1 stance, 0 swing",
               "ramp": "[1] time since the phase change / transition, <= 1"}
#: the state before the first sample (``rsea_controller_init``)
INITIAL_STATE = (0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 1.0)
#: one sample of measurements, in order (the fields of ``rsea_measurement_t`` the law reads)
MEASUREMENT_NAMES = ("motor_angle_rad", "knee_angle_rad", "desired_torque_Nm",
                     "desired_torque_rate_Nm_s", "desired_torque_accel_Nm_s2", "ground_force_N",
                     "contact")
#: the law's parameters, in order
PARAM_NAMES = ("sample_time_s", "phi_swing_rad_s", "phi_stance_rad_s", "phi_transition_s",
               "smoothstep", "lambda_per_s", "gain_rad_s2", "a1_Nm", "a2_Nm", "a3_Nm_s_per_rad",
               "inertia_kg_m2", "spring_k_Nm_per_rad", "inertia_hat_kg_m2", "speed_filter_a",
               "accel_filter_a", "inv_sign_width_s_per_rad", "grf_threshold_N",
               "torque_limit_Nm", "inv_sample_time_per_s", "ramp_step",
               "inv_spring_k_rad_per_Nm", "inv_inertia_per_kg_m2", "speed_filter_b",
               "speed_gain_per_s", "accel_gain_per_s", "phi_span_rad_s")
#: the ``fl`` variant's extra parameters (appended)
FL_PARAM_NAMES = ("fl_c0_per_s2", "fl_c1_per_s")
#: the outputs after the next state
OUTPUT_NAMES = ("u", "s", "phi")
#: the layer transition shapes the law implements (``smc.layers.shape``)
SHAPES = ("smoothstep", "linear")
#: the switching term: ``sat`` (boundary layer, eq. 25, exported), ``sgn`` (eq. 21) and the
#: feedback-linearizing comparison law ``fl`` (eq. 7)
SWITCHING = ("sat", "sgn", "fl")
#: beyond this |x| the rational tanh is +-1 (exact in float and double; error there < 1e-4)
TANH_CLAMP = 4.96875


def _sym(*xs) -> bool:
    return any(isinstance(x, (ca.SX, ca.MX)) for x in xs)


def _select(c, a, b):
    """``a`` where ``c`` else ``b`` (a select in the generated C, no branch on data types)."""
    if _sym(c, a, b):
        return ca.if_else(c, a, b)
    return np.where(c, a, b) if isinstance(c, np.ndarray) else (a if c else b)


def _clamp(x, lo, hi):
    return _select(x > hi, hi, _select(x < lo, lo, x))


def _smoothstep(r):
    """3 r^2 - 2 r^3, written r^2 (3 - r) - r^2 r: no constant 2 (CasADi would generate the
    product 2 r as the double literal ``2.*r``, a double operation in float C)."""
    r2 = r * r
    return r2 * (3.0 - r) - r2 * r


def transition_shape(r, shape: str = "smoothstep"):
    """The layer transition s(r) on r in [0, 1] (clipped outside), s(0) = 0, s(1) = 1.

    ``smoothstep`` is r^2 (3 - 2 r) (zero slope at both ends), ``linear`` is r. Works on
    floats, numpy arrays and CasADi symbols.

    >>> float(transition_shape(0.5)), float(transition_shape(2.0, "linear"))
    (0.5, 1.0)
    """
    if shape not in SHAPES:
        raise ValueError(f"unknown transition shape {shape!r}; expected one of {', '.join(SHAPES)}")
    r = _clamp(r, 0.0, 1.0)
    return _smoothstep(r) if shape == "smoothstep" else r


def tanh_rational(x):
    """tanh(x) by Lambert's continued fraction (7th order), +-1 beyond :data:`TANH_CLAMP`.

    Error below 1e-4 everywhere and below 1e-7 for |x| < 3; no exp (the firmware has no libm).
    Works on floats and CasADi symbols.

    >>> import math
    >>> max(abs(tanh_rational(i / 100) - math.tanh(i / 100)) for i in range(-800, 801)) < 1e-4
    True
    """
    x2 = x * x
    r = (x * (135135.0 + x2 * (17325.0 + x2 * (378.0 + x2)))
         / (135135.0 + x2 * (62370.0 + x2 * (3150.0 + x2 * 28.0))))
    return _select(x > TANH_CLAMP, 1.0, _select(x < -TANH_CLAMP, -1.0, r))


@functools.lru_cache(maxsize=None)
def law_function(switching: str = "sat") -> ca.Function:
    """The law as a CasADi Function ``(x, m, p) -> (x_next, u, s, phi)`` (module docstring).

    ``x`` in the order of :data:`STATE_NAMES`, ``m`` of :data:`MEASUREMENT_NAMES`, ``p`` of
    :data:`PARAM_NAMES` (plus :data:`FL_PARAM_NAMES` for ``fl``).

    >>> f = law_function()
    >>> f.name(), f.size1_in(0), f.size1_in(1), f.size1_in(2)
    ('rsea_smc_law', 9, 7, 26)
    """
    if switching not in SWITCHING:
        raise ValueError(f"unknown control law {switching!r}; expected one of "
                         f"{', '.join(SWITCHING)}")
    x = ca.SX.sym("x", len(STATE_NAMES))
    m = ca.SX.sym("m", len(MEASUREMENT_NAMES))
    n_p = len(PARAM_NAMES) + (len(FL_PARAM_NAMES) if switching == "fl" else 0)
    p = ca.SX.sym("p", n_p)
    (_, phi_sw, phi_st, _, smooth, lam, gain, a1, a2, a3, inertia, k, inertia_hat,
     a_w, a_acc, inv_width, grf_threshold, limit, _, ramp_step, inv_k,
     inv_i, b_w, g_w, g_acc, phi_span) = (p[i] for i in range(len(PARAM_NAMES)))
    started, th_m1, thh1, om0, omh0, alh0, dtd0, stance0, ramp0 = (x[i] for i in range(9))
    th, thh, tau_d, dtau_d, ddtau_d, grf, contact = (m[i] for i in range(7))

    stance = _select(contact >= 0, _select(contact > 0, 1.0, 0.0),
                     _select(grf > grf_threshold, 1.0, 0.0))
    first = started < 0.5
    th_m1 = _select(first, th, th_m1)
    thh1 = _select(first, thh, thh1)
    stance0 = _select(first, stance, stance0)
    ramp = _select(first, 1.0, ramp0)
    ramp = _select(stance != stance0, 0.0, ramp)
    # boundary-layer schedule (Fig. 5): s = shape(time since the phase change / transition)
    r = ramp
    s = _select(smooth > 0.5, _smoothstep(r), r)
    # stance is exactly 1 or 0: the select is stance s + (1 - stance) (1 - s) without its
    # two products and sum (the same value but for the sign of a zero)
    w_stance = _select(stance > 0.5, s, 1.0 - s)
    phi = phi_sw + phi_span * w_stance
    ramp_next = ramp + ramp_step
    ramp_next = _select(ramp_next > 1.0, 1.0, ramp_next)
    # filtered backward differences; the desired-torque rate through the speeds' filter, so
    # that de is the filtered rate of the error
    # (g_w = (1 - a_w)/T, g_acc = (1 - a_acc)/T and b_w = 1 - a_w are parameters)
    om = a_w * om0 + g_w * (th - th_m1)
    omh = a_w * omh0 + g_w * (thh - thh1)
    alh = a_acc * alh0 + g_acc * (omh - omh0)
    dtd = a_w * dtd0 + b_w * dtau_d
    thmd = tau_d * inv_k + thh
    dthmd = dtd * inv_k + omh
    ddthmd = ddtau_d * inv_k + alh
    e = th - thmd
    de = om - dthmd
    sl = de + lam * e
    sgn_w = _select(inv_width > 0, tanh_rational(om * inv_width), ca.sign(om))
    tau_res = a1 + a2 * sgn_w + a3 * om
    if switching == "fl":
        c0, c1 = p[len(PARAM_NAMES)], p[len(PARAM_NAMES) + 1]
        v = -c0 * (th - thmd) - c1 * (om - dthmd) + ddthmd
        u = inertia * (v + k * inv_i * th + tau_res * inv_i - k * inv_i * thh)
    else:
        fh = (k * (thh - th) - tau_res) * inv_i - ddthmd + lam * de
        sw = ca.sign(sl) if switching == "sgn" else _clamp(sl / phi, -1.0, 1.0)
        u = inertia_hat * (-fh - gain * sw)
    u = _clamp(u, -limit, limit)
    x_next = ca.vertcat(1.0, th, thh, om, omh, alh, dtd, stance, ramp_next)
    name = "rsea_smc_law" if switching == "sat" else f"rsea_smc_law_{switching}"
    return ca.Function(name, [x, m, p], [x_next, u, sl, phi], ["x", "m", "p"],
                       ["x_next", *OUTPUT_NAMES])


def parameters(*, sample_time_s, phi_swing_rad_s, phi_stance_rad_s, phi_transition_s, shape,
               lambda_per_s, gain_rad_s2, model, inertia_hat_kg_m2, speed_filter_a,
               accel_filter_a, sign_width_rad_s, grf_threshold_N, torque_limit_Nm) -> list:
    """The parameter vector in the order of :data:`PARAM_NAMES` (entries may be symbols).

    ``model`` is the controller's (a1, a2, a3, I, k); ``shape`` one of :data:`SHAPES`;
    ``sign_width_rad_s`` 0 for the plain sgn in f_hat.
    """
    if shape not in SHAPES:
        raise ValueError(f"phi_shape: found {shape!r}, expected one of {', '.join(SHAPES)} "
                         "(the transitions the controller implements)")
    a1, a2, a3, inertia, k = model
    width = float(sign_width_rad_s)
    # the divisions by design constants, done once here (the law multiplies by them)
    if _sym(phi_transition_s, sample_time_s):
        ramp_step = _select(phi_transition_s > 0, sample_time_s / phi_transition_s, 1.0)
    else:
        ramp_step = sample_time_s / phi_transition_s if phi_transition_s > 0 else 1.0
    return [sample_time_s, phi_swing_rad_s, phi_stance_rad_s, phi_transition_s,
            1.0 if shape == "smoothstep" else 0.0, lambda_per_s, gain_rad_s2, a1, a2, a3,
            inertia, k, inertia_hat_kg_m2, speed_filter_a, accel_filter_a,
            1.0 / width if width > 0.0 else 0.0, grf_threshold_N, torque_limit_Nm,
            1.0 / sample_time_s, ramp_step, 1.0 / k, 1.0 / inertia, 1.0 - speed_filter_a,
            (1.0 - speed_filter_a) * (1.0 / sample_time_s),
            (1.0 - accel_filter_a) * (1.0 / sample_time_s), phi_stance_rad_s - phi_swing_rad_s]


def design_parameters(d) -> dict[str, float]:
    """The parameters of a :class:`~rsea_design.controller.ControllerDesign`, by name."""
    values = parameters(
        sample_time_s=d.sample_time_s, phi_swing_rad_s=d.phi_swing_rad_s,
        phi_stance_rad_s=d.phi_stance_rad_s, phi_transition_s=d.phi_transition_s,
        shape=d.phi_shape, lambda_per_s=d.smc_lambda_per_s, gain_rad_s2=d.smc_k_rad_per_s2,
        model=(d.friction_a1_Nm, d.friction_a2_Nm, d.friction_a3_Nm_s_per_rad,
               d.smc_model_inertia_kg_m2, d.spring_k_Nm_per_rad),
        inertia_hat_kg_m2=d.smc_inertia_hat_kg_m2, speed_filter_a=d.smc_speed_filter_a,
        accel_filter_a=d.smc_accel_filter_a, sign_width_rad_s=d.smc_sign_width_rad_s,
        grf_threshold_N=d.stance_grf_fraction * d.body_weight_N,
        torque_limit_Nm=d.torque_limit_Nm)
    return dict(zip(PARAM_NAMES, (float(v) for v in values)))

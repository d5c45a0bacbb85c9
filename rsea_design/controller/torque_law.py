"""The cRSEA torque loop of [TMECH12] (PID + Q(z), eq. 11 and 15), written once, as CasADi.

:func:`law_function` is the firmware's controller step: controller state and one sample of
measurements in, next state and motor torque command out::

    F(x[9 + 2 n], m[3], p[16 + 5 n]) -> (x_next, u, tau_o, r)      (n: sections of Q(z))

It is the only definition of the law. The bench's compiled simulation
(:func:`rsea_design.bench.sim.simulate_torque_loop`) calls it inside its ``mapaccum`` between
the sensor block (encoder quantizers, noise) and the plant and delay blocks, so the bench runs
the exported controller; the export's Python reference
(:func:`rsea_design.controller.step.torque_loop_step`) evaluates it sample by sample; the
firmware C is CasADi's code generation of :func:`unit_function` in double, of
:func:`pid_function` in float (:mod:`rsea_design.export.lawgen`), the unit built from two pieces:

- :func:`pid_function` ``(x[8], m[3], q[1], p[11], a[5]) -> (x_next[8], u, tau_o, r)``:
  everything but Q, in ``rsea_real_t`` (the export precision);
- :func:`q_function` ``(xq[1 + 2 n], v[1], c[5 n]) -> xq_next``: the Q cascade on its input
  (:func:`_q_input`). With Q(1) = 1 the loop's mode 1/(1 - z^-1 Q) sits at z = 1 and
  integrates rounding: a float cascade drifted 2e-2 of the command's range on the full-speed
  walk, so a float export runs this loop in int64 fixed point instead
  (:mod:`rsea_design.export.qfixed`, with its error bound against this cascade in double).

The products a design makes trivial are left out of the unit (:func:`exact_terms`): Q
coefficients exactly 0 or 1, PID gains exactly 0, ``b2 x`` where b2 = b0; the same values but
for the sign of a zero. :func:`law_function` is :func:`unit_function` with one parameter
vector (their expressions, inlined), so the simulation, the reference and the C run the same
operations in the same order (in double the C is bit-identical to the Python evaluation;
tested).

What one sample does (the firmware's semantics; ``T`` the sample time)::

    tau_O = N_S k delta                 delta = theta_M/N_W - theta_S, the spring deflection
                                        from the two encoders (the firmware forms it in integer
                                        counts, so that a float controller keeps its precision)
    r     = clamp(tau_D - q, -R, R)     eq. 15, q = Q(z) (tau_O - r) of the previous sample;
                                        R the output torque range (anti-windup, below)
    e     = r - tau_O
    (first sample: e[k-1] := e, theta_M[k-1] := theta_M[k-2] := theta_M: no start-up kick)
    i'    = i + b_I0 e + b_I1 e[k-1]                      integrator (N m)
    d     = a_D d + b_D (e - e[k-1])                      filtered derivative (N m)
    c_I I_E a = (c_I I_E / T^2) F(z) ((theta_M - theta_M[k-1]) - (theta_M[k-1] - theta_M[k-2]))
                                        (the gain in F's numerator: accel_law_sos)
    u_lin = r/(N_S N_W) + K_P e + d + c_I I_E a           eq. 11
    i     = i' unless (u_lin + i' > limit and e > 0) or (u_lin + i' < -limit and e < 0)
    u     = clamp(u_lin + i, -limit, limit)               (conditional integration; the sum
                                                           u_lin + i' not formed twice)
    q     = Q(z) ((tau_O - tau_D) + q)  if |tau_D - q| <= R     = Q (tau_O - r), used at the
            Q(z) (tau_O - r)            otherwise (r = +-R)       next sample

The clamp is the Q loop's anti-windup: with Q(1) = 1 the loop 1/(1 - z^-1 Q) has its mode at
z = 1 (integral action), so while the motor sits at its limit q integrated without bound (the
recorded walk at full speed on kong2012_crsea's design: r reached thousands of N m, and with the
knee then held the command stayed at its limit; tests/export/test_q_antiwindup.py); feeding Q
with the clamped r opens the loop once |r| = R, and q stays bounded because Q itself is stable
(|q| <= ||Q||_1 max |tau_O - r|). Inside the range the operations are those of the
unclamped law (the selects return their operand unchanged), so nothing changes where |r| < R;
R = inf (the field's default: the bench's firmware) is no clamp.

F(z) is one Direct Form II transposed biquad, Q(z) a cascade of them
(``y = b0 x + s1; s1 = b1 x - a1 y + s2; s2 = b2 x - a2 y``). No Q loop (the bench's PID
alone) is one section of zeros: q stays exactly 0 and r = tau_D. Every branch is a select
(``if_else``), so the generated C calls no library function.
"""

from __future__ import annotations

import functools

import casadi as ca

#: controller state of the PID piece, in order (``rsea_controller_state_t``)
PID_STATE_NAMES = ("started", "integ", "deriv", "err_prev", "th_m1", "th_m2", "acc_s1",
                   "acc_s2")
#: what the export writes as each state's comment
STATE_UNITS = {"started": "[1] 0 until the first step", "integ": "[N m] integrator of the PID",
               "deriv": "[N m] filtered derivative of the PID", "err_prev": "[N m] e[k-1]",
               "th_m1": "[rad] theta_M[k-1]", "th_m2": "[rad] theta_M[k-2]",
               "acc_s1": "[N m] DF2T state 1 of the acceleration filter (times c_I I_E)",
               "acc_s2": "[N m] DF2T state 2 of the acceleration filter (times c_I I_E)",
               "q_out": "[N m] Q output, used at the next sample"}
#: one sample of measurements, in order (the fields of ``rsea_measurement_t`` the law reads)
MEASUREMENT_NAMES = ("motor_angle_rad", "spring_deflection_rad", "desired_torque_Nm")
#: the law's scalar parameters, in order; the acceleration biquad (5) and the Q sections
#: (5 per section, section by section) follow in :func:`law_function`'s ``p``
PARAM_NAMES = ("tau_o_gain_Nm_per_rad", "feedforward_gain", "kp", "i_b0", "i_b1", "d_a", "d_b",
               "inertia_comp_kg_m2", "inv_ts2_per_s2", "torque_limit_Nm", "output_torque_range_Nm")
#: the outputs after the next state
OUTPUT_NAMES = ("u", "tau_o", "r")
#: a section that makes Q(z) = 0 (no Q loop: q stays 0, r = tau_D exactly)
NO_Q = ((0.0, 0.0, 0.0, 0.0, 0.0),)


def state_names(n_sections: int) -> tuple[str, ...]:
    """The whole law's state: the PID piece's, then Q's output and its DF2T states."""
    return PID_STATE_NAMES + q_state_names(n_sections)


def q_state_names(n_sections: int) -> tuple[str, ...]:
    """The Q piece's state: ``q_out``, then two DF2T states per section."""
    return ("q_out",) + tuple(f"q_s{i}_{j}" for i in range(n_sections) for j in (1, 2))


def initial_state(n_sections: int) -> list[float]:
    """The state before the first sample (``rsea_controller_init``): all zero."""
    return [0.0] * len(state_names(n_sections))


def _select(c, a, b):
    return ca.if_else(c, a, b)


def _clamp(x, bound):
    """``x`` limited to ``[-bound, bound]``, two selects (``x`` itself when inside)."""
    return _select(x > bound, bound, _select(x < -bound, -bound, x))


def _add(a, b):
    return b if a is None else (a if b is None else a + b)


def _sub(a, b):
    return a if b is None else (-b if a is None else a - b)


def _biquad(c, s1, s2, x, zero=(), one=(), twin=False):
    """One DF2T biquad ``c = (b0, b1, b2, a1, a2)``: output and next states.

    The coefficients whose index (0-4) is in ``zero`` are exactly zero: their products are
    left out (``0 x`` is an exact zero, so the sums keep their values; only the sign of a
    zero result can differ); a state with no term left is the constant 0. Those in ``one``
    are exactly 1: the product is its operand (``1 x = x`` exactly). With ``twin`` b2 equals
    b0 exactly and ``b2 x`` is the product ``b0 x`` (the same value).
    """
    def mul(j, v):
        if twin and j == 2:
            j = 0
        return None if j in zero else (v if j in one else c[j] * v)

    y = _add(mul(0, x), s1)
    s1n = _add(_sub(mul(1, x), mul(3, y)), s2)
    s2n = _sub(mul(2, x), mul(4, y))
    return y, s1n, (0.0 if s2n is None else s2n)


#: the PID's gains whose products the law leaves out when they are exactly zero
#: (:func:`zero_gains`; i_b1 is 0 in the backward-Euler integrator)
GAIN_NAMES = ("feedforward_gain", "kp", "i_b0", "i_b1", "d_a", "d_b")


@functools.lru_cache(maxsize=None)
def pid_function(zero: tuple[str, ...] = (), twin: bool = False) -> ca.Function:
    """Everything but Q: ``(x[8], m[3], q[1], p[11], a[5]) -> (x_next[8], u, tau_o, r)``.

    ``zero``: names of :data:`GAIN_NAMES` that are exactly zero (:func:`zero_gains`): their
    products are left out (the same values but for the sign of a zero, as in :func:`_biquad`);
    ``twin``: the acceleration filter's b2 equals its b0 (:func:`twin_biquads`).

    >>> f = pid_function()
    >>> f.name(), [f.size1_in(i) for i in range(5)]
    ('rsea_torque_law', [8, 3, 1, 11, 5])
    """
    x = ca.SX.sym("x", len(PID_STATE_NAMES))
    m = ca.SX.sym("m", len(MEASUREMENT_NAMES))
    q = ca.SX.sym("q", 1)
    p = ca.SX.sym("p", len(PARAM_NAMES))
    a = ca.SX.sym("a", 5)
    started, integ, deriv, err_prev, th_m1, th_m2, f1, f2 = (x[i] for i in range(8))
    th, defl, tau_d = m[0], m[1], m[2]
    tau_o_gain, _, _, _, _, _, _, _, _, lim, r_max = (p[i] for i in range(11))

    def g(name, v):
        return None if name in zero else p[PARAM_NAMES.index(name)] * v

    tau_o = tau_o_gain * defl
    r = _clamp(tau_d - q[0], r_max)
    e = r - tau_o
    first = started < 0.5
    err_prev = _select(first, e, err_prev)
    th_m1 = _select(first, th, th_m1)
    th_m2 = _select(first, th, th_m2)
    integ_new = _add(_add(integ, g("i_b0", e)), g("i_b1", err_prev))
    deriv = _add(g("d_a", deriv), g("d_b", e - err_prev))
    deriv = 0.0 if deriv is None else deriv
    # the acceleration filter with c_I I_E / T^2 in its numerator (accel_law_sos): c_I I_E a
    acc, f1, f2 = _biquad(a, f1, f2, (th - th_m1) - (th_m1 - th_m2), twin=twin)
    u_lin = _add(_add(_add(g("feedforward_gain", r), g("kp", e)), deriv), acc)
    u_new = u_lin + integ_new
    windup = ca.logic_or(ca.logic_and(u_new > lim, e > 0), ca.logic_and(u_new < -lim, e < 0))
    integ = _select(windup, integ, integ_new)
    u = _select(windup, u_lin + integ, u_new)           # u_lin + integ, the sum not redone
    u = _select(u > lim, lim, _select(u < -lim, -lim, u))
    x_next = ca.vertcat(1.0, integ, deriv, e, th, th_m1, f1, f2)
    return ca.Function("rsea_torque_law", [x, m, q, p, a], [x_next, u, tau_o, r],
                       ["x", "m", "q", "p", "a"], ["x_next", *OUTPUT_NAMES])


@functools.lru_cache(maxsize=None)
def q_function(n_sections: int, zeros: tuple[int, ...] = (), ones: tuple[int, ...] = (),
               twins: tuple[str, ...] = ()) -> ca.Function:
    """The Q cascade: ``(xq[1 + 2 n], v[1], c[5 n]) -> xq_next``.

    ``zeros`` / ``ones``: indices into ``c`` of coefficients that are exactly zero / one
    (:func:`zero_coefficients`, :func:`one_coefficients`), whose products the cascade leaves
    out / takes as the operand itself; ``twins`` as in :func:`twin_biquads` (``"q<i>"``).

    ``xq = (q_out, s1, s2 of section 0, ...)``; the input ``v`` of Q is tau_O - r with r the
    clamped reference of :func:`pid_function`, formed by :func:`_q_input`. Its output is the
    next ``q_out``.

    >>> f = q_function(1)
    >>> f.name(), [f.size1_in(i) for i in range(3)]
    ('rsea_torque_q', [3, 1, 5])
    """
    n = _sections(n_sections)
    xq = ca.SX.sym("xq", 1 + 2 * n)
    v = ca.SX.sym("v", 1)
    c = ca.SX.sym("c", 5 * n)
    y = v[0]
    nxt = []
    for i in range(n):
        zero = tuple(j - 5 * i for j in zeros if 5 * i <= j < 5 * i + 5)
        one = tuple(j - 5 * i for j in ones if 5 * i <= j < 5 * i + 5)
        y, s1, s2 = _biquad(c[5 * i:5 * i + 5], xq[1 + 2 * i], xq[2 + 2 * i], y, zero, one,
                            f"q{i}" in twins)
        nxt += [s1, s2]
    return ca.Function("rsea_torque_q", [xq, v, c], [ca.vertcat(y, *nxt)],
                       ["xq", "v", "c"], ["xq_next"])


def _q_input(tau_o, tau_d, q, bound):
    """Q's input tau_O - r: ``(tau_o - tau_d) + q`` while ``|tau_d - q| <= bound``, else
    ``tau_o -+ bound``. Inside the range, q enters by one addition to tau_O - tau_D (the
    form ``tau_o - r`` rounds it twice: on the [TMECH12] Q at 1 kHz over the imported walk
    its float command drifted 1.3e-3 of its range from the double one, this form 9.2e-4)."""
    r_raw = tau_d - q
    return _select(r_raw > bound, tau_o - bound,
                   _select(r_raw < -bound, tau_o + bound, (tau_o - tau_d) + q))


def _sections(n_sections) -> int:
    if isinstance(n_sections, bool) or not isinstance(n_sections, int) or n_sections < 1:
        raise ValueError(f"Q sections: found {n_sections!r}, expected an integer >= 1 "
                         f"(no Q loop: one section of zeros, {NO_Q[0]})")
    return n_sections


@functools.lru_cache(maxsize=None)
def unit_function(n_sections: int, zeros: tuple[int, ...] = (), ones: tuple[int, ...] = (),
                  gains: tuple[str, ...] = (), twins: tuple[str, ...] = ()) -> ca.Function:
    """The firmware's one generated unit: :func:`pid_function` and :func:`q_function` inlined
    into one Function, ``rsea_torque_law(x, m, p[11], a[5], c[5 n]) -> (x_next, u, tau_o, r)``
    (the parameter vector of :func:`law_function` in its three arrays: the scalars, the
    acceleration biquad, the Q sections); ``zeros`` / ``ones`` as in :func:`q_function`,
    ``gains`` the zero gains of :func:`pid_function`, ``twins`` :func:`twin_biquads`. One
    unit computes ``tau_D - q`` and its two
    comparisons once for the PID's r and Q's input.

    >>> f = unit_function(2)
    >>> f.name(), [f.size1_in(i) for i in range(5)]
    ('rsea_torque_law', [13, 3, 11, 5, 10])
    """
    n = _sections(n_sections)
    n_pid, n_p = len(PID_STATE_NAMES), len(PARAM_NAMES)
    x = ca.SX.sym("x", n_pid + 1 + 2 * n)
    m = ca.SX.sym("m", len(MEASUREMENT_NAMES))
    p = ca.SX.sym("p", n_p)
    a = ca.SX.sym("a", 5)
    c = ca.SX.sym("c", 5 * n)
    xq = x[n_pid:]
    x_pid, u, tau_o, r = pid_function(tuple(gains), "accel" in twins)(x[:n_pid], m, xq[0], p, a)
    xq_next = q_function(n, tuple(zeros), tuple(ones), tuple(twins))(xq, _q_input(tau_o, m[2], xq[0], p[n_p - 1]),
                                                      c)
    return ca.Function("rsea_torque_law", [x, m, p, a, c],
                       [ca.vertcat(x_pid, xq_next), u, tau_o, r],
                       ["x", "m", "p", "a", "c"], ["x_next", *OUTPUT_NAMES])


@functools.lru_cache(maxsize=None)
def law_function(n_sections: int, zeros: tuple[int, ...] = (), ones: tuple[int, ...] = (),
                 gains: tuple[str, ...] = (), twins: tuple[str, ...] = ()) -> ca.Function:
    """The whole law, ``(x, m, p) -> (x_next, u, tau_o, r)`` (module docstring): the
    generated unit :func:`unit_function` with its three parameter arrays as one ``p``.

    ``zeros`` / ``ones``: the Q coefficients that are exactly zero / one
    (:func:`zero_coefficients`, :func:`one_coefficients`), ``gains`` the PID's zero gains
    (:func:`zero_gains`), ``twins`` the biquads whose b2 is b0 (:func:`twin_biquads`; the
    defaults, none, multiply every one: the same values but for the sign of a zero).

    ``x`` in the order of :func:`state_names`, ``m`` of :data:`MEASUREMENT_NAMES`, ``p`` the
    :data:`PARAM_NAMES`, then the acceleration biquad, then the Q sections.

    >>> f = law_function(1)
    >>> f.name(), f.size1_in(0), f.size1_in(1), f.size1_in(2)
    ('rsea_torque_loop', 11, 3, 21)
    """
    n = _sections(n_sections)
    n_p = len(PARAM_NAMES)
    unit = unit_function(n, tuple(zeros), tuple(ones), tuple(gains), tuple(twins))
    x = ca.SX.sym("x", unit.size1_in(0))
    m = ca.SX.sym("m", len(MEASUREMENT_NAMES))
    p = ca.SX.sym("p", n_p + 5 + 5 * n)
    out = unit(x, m, p[:n_p], p[n_p:n_p + 5], p[n_p + 5:])
    return ca.Function("rsea_torque_loop", [x, m, p], list(out), ["x", "m", "p"],
                       ["x_next", *OUTPUT_NAMES])


def scalar_parameters(d) -> dict[str, float]:
    """The scalar parameters of a :class:`~rsea_design.controller.ControllerDesign`, by name
    (:data:`PARAM_NAMES`; the export writes each as the gains header's macro)."""
    ts = d.sample_time_s
    values = (d.n_spur * d.spring_k_Nm_per_rad, 1.0 / (d.n_spur * d.n_worm), d.pid_kp,
              d.pid_i_b0, d.pid_i_b1, d.pid_d_a, d.pid_d_b,
              d.inertia_compensation * d.extended_inertia_kg_m2, 1.0 / (ts * ts),
              d.torque_limit_Nm, d.output_torque_range_Nm)
    return dict(zip(PARAM_NAMES, (float(v) for v in values)))


def accel_law_sos(d) -> list[float]:
    """The acceleration biquad as the law runs it: ``accel_sos`` with c_I I_E / T^2 in its
    numerator, ``(g b0, g b1, g b2, a1, a2)``, ``g = (c_I I_E) (1/T^2)`` (the export writes
    these numbers as the step's ``rsea_accel_law``), so the filter's output is the inertia
    cancellation's torque c_I I_E a and the step multiplies twice less."""
    p = scalar_parameters(d)
    g = p["inertia_comp_kg_m2"] * p["inv_ts2_per_s2"]
    c = [float(v) for v in d.accel_sos]
    return [g * c[0], g * c[1], g * c[2], c[3], c[4]]


def design_parameters(d) -> list[float]:
    """The whole parameter vector ``p`` of :func:`law_function` for a design: the scalars,
    the acceleration biquad (:func:`accel_law_sos`), the sections ``q_sos`` (:data:`NO_Q`
    when empty)."""
    sos = d.q_sos or NO_Q
    if len(d.accel_sos) != 5 or any(len(s) != 5 for s in sos):
        raise ValueError(f"accel_sos / q_sos: found {len(d.accel_sos)} / "
                         f"{[len(s) for s in sos]} numbers, expected 5 per biquad")
    return [*scalar_parameters(d).values(), *accel_law_sos(d),
            *(float(c) for s in sos for c in s)]


def n_sections(d) -> int:
    """Sections of the design's Q cascade as the law runs it (no Q: the one zero section)."""
    return len(d.q_sos) or len(NO_Q)


def zero_coefficients(d, value: float = 0.0) -> tuple[int, ...]:
    """Indices (``5 section + j``, j in b0, b1, b2, a1, a2) of the design's Q coefficients that
    are exactly ``value``: 0 (a first-order section's a2, a numerator's leading zeros), whose
    products the exported law leaves out (:func:`q_function`), or 1 (:func:`one_coefficients`).

    >>> from types import SimpleNamespace
    >>> d = SimpleNamespace(q_sos=((0.1, 0.2, 0.1, -0.9, 0.0), (0.0, 1.0, 0.0, -1.9, 0.9)))
    >>> zero_coefficients(d), one_coefficients(d)
    ((4, 5, 7), (6,))
    """
    sos = d.q_sos or NO_Q
    return tuple(5 * i + j for i, sec in enumerate(sos) for j, c in enumerate(sec)
                 if float(c) == value)


def one_coefficients(d) -> tuple[int, ...]:
    """The Q coefficients exactly 1 (a numerator ``z^-1``; :func:`zero_coefficients`): the
    exported law takes the operand for the product."""
    return zero_coefficients(d, 1.0)


def zero_gains(d) -> tuple[str, ...]:
    """The names of :data:`GAIN_NAMES` whose value in the design is exactly zero (the
    backward-Euler integrator's ``i_b1``): the exported law leaves their products out."""
    p = scalar_parameters(d)
    return tuple(k for k in GAIN_NAMES if p[k] == 0.0)


def twin_biquads(d) -> tuple[str, ...]:
    """The biquads whose b2 equals b0 exactly (a symmetric numerator: the bilinear low-pass),
    ``"accel"`` (:func:`accel_law_sos`) and ``"q<i>"`` (section i of Q with nonzero b0): the
    law forms ``b0 x`` once for both.

    >>> from types import SimpleNamespace
    >>> twin_biquads(SimpleNamespace(accel_sos=(0.2, 0.4, 0.2, -0.5, 0.1), q_sos=((0.0, 1.0, 0.0, -1.9, 0.9),),
    ...     sample_time_s=1e-3, n_spur=1, spring_k_Nm_per_rad=1, n_worm=1, pid_kp=1, pid_i_b0=0,
    ...     pid_i_b1=0, pid_d_a=0, pid_d_b=0, inertia_compensation=1, extended_inertia_kg_m2=1,
    ...     torque_limit_Nm=1, output_torque_range_Nm=1))
    ('accel',)
    """
    acc = accel_law_sos(d)
    return ((("accel",) if acc[2] == acc[0] else ())
            + tuple(f"q{i}" for i, sec in enumerate(d.q_sos or NO_Q)
                    if float(sec[2]) == float(sec[0]) != 0.0))


def exact_terms(d) -> tuple:
    """``(zeros, ones, gains, twins)`` of the design (:func:`zero_coefficients`,
    :func:`one_coefficients`, :func:`zero_gains`, :func:`twin_biquads`): what
    :func:`law_function` and the generated unit take so that they leave the same products
    out."""
    return zero_coefficients(d), one_coefficients(d), zero_gains(d), twin_biquads(d)

"""The Q loop of a float export in int64 fixed point, and its error bound (issue 29).

With Q(1) = 1 the loop ``q = Q z^-1 ((tau_O - tau_D) + q)`` has its mode at z = 1 and
integrates every rounding made inside it: a float cascade drifted 2e-2 of the command's range
from the double law on the full-speed walk (tests/export/test_q_antiwindup.py), a double one
costs a soft-float Cortex-M3 about 1,500 instructions a step. A float export runs the loop in
``int64_t`` instead, every value ``X 2^-F`` N m with :data:`FRAC_BITS` ``F = 40``:

- the input is exact to 2^-F: ``tau_D`` is taken from its float bits, ``tau_O = N_S k delta``
  is the gain to 31 bits (the reference's, not the float PID's 24) times the deflection's 24
  (a 55-bit integer product); ``tau_D - q``, the clamp to ``[-R, R]`` and ``tau_O - r`` are
  integer operations;
- each coefficient of the float export's sections (:func:`~.render.as_exported`) is
  ``M 2^-S`` exactly (``|M| < 2^31``: every float is); the section runs
  ``y = b0 x + s1;  s1 = b1 x + y + a2 y - d y + s2;  s2 = b2 x - a2 y`` with
  ``d = 1 + a1 + a2`` (exact: a sum of floats, 31 bits), the DF2T biquad of the law
  (``-a1 y = y + a2 y - d y``), so that its DC gain depends on the small ``d`` held to its
  last bit and ``a2 y`` is formed once for both states;
- each product ``X M 2^-S`` is rounded to the nearest (two 32 x 32 -> 64-bit multiplies);
  rounded down, the errors of one sign added up in the loop and then in the PID's
  integrator (kong2012_crsea's sine: the command 1.4e-3 of its range off the reference).

The exact linear system with those coefficients is the Python reference's (which runs the same
float coefficients in double), so the C's q differs from an exact q only by the products'
roundings, each at most ``2^-(F+1)`` (and tau_O's gain, 2^-32 relative). While ``|tau_D - q| <= R`` (the loop closed) a rounding
``e`` made in the state of section i at sample j reaches q at sample k through the loop's
impulse response ``h_i(k - j)``, so after n samples (:func:`rounding_bound`)::

    |q_C - q_exact| <= 2^-(F+1)  sum_i  n_i  sum_{k < n} |h_i(k)|

with ``n_i`` the roundings that enter section i's first state (``d y``, ``b1 x``, ``b0 x``
of the next sections ...; ``a2 y`` enters both states with opposite signs and counts in both).
Over the 10 s walk (40,000 samples at 4 kHz) that is 6.9e-5 N m on kong2012_crsea's design
(its first section's state reaches q amplified by the second's DC gain, 568) and 1.0e-5 N m
on [TMECH12]'s Q at 4 kHz, against the float tolerance of 1e-3 of the command's range (1e-2
N m for R = 10 N m; tests/export/test_q_fixed.py); the reference's own double rounding is
2^-53 relative, smaller still. Values are saturated at
+-2^21 N m (:data:`LIMIT_NM`; an R above it, or R = inf, clamps there).
"""

from __future__ import annotations

import math

import numpy as np
from scipy import signal

from ..controller import torque_law
from ..errors import ExportError
from .ctext import CCode

#: fractional bits of the loop's words (int64: |value| < 2^(63 - F) N m)
FRAC_BITS = 40
#: the loop's saturation [N m] (2^61 in the word; hi = X >> 31 stays an int32)
LIMIT_NM = 2.0 ** 21


def mantissa(c: float, what: str, exact: bool = True) -> tuple[int, int]:
    """``(M, S)`` with ``c = M 2^-S`` and ``2^30 <= |M| <= 2^31 - 1`` (0: ``(0, 0)``): exactly,
    or (``exact=False``) rounded to the nearest, a relative error of at most 2^-31.

    >>> mantissa(0.75, "c"), mantissa(-1.0, "c"), mantissa(1 / 3, "c", exact=False)
    ((1610612736, 31), (-1073741824, 30), (1431655765, 32))
    """
    if c == 0.0:
        return 0, 0
    m, e = math.frexp(c)
    big, s = int(m * 2.0 ** 31) if exact else round(m * 2.0 ** 31), 31 - e
    if abs(big) == 2 ** 31:
        big, s = big // 2, s - 1
    if (exact and big * 2.0 ** -s != c) or not 1 <= s < 94:
        raise ExportError(f"internal: {what} = {c!r} is not a 31-bit fixed-point mantissa")
    return big, s


def section_terms(sec) -> dict:
    """A float section's fixed-point terms: ``(M, S)`` of b0, b1, b2, a2, d (``None``: the
    product is left out, the coefficient exactly 0; ``1``: it is the operand itself)."""
    b0, b1, b2, a1, a2 = (float(c) for c in sec)
    d = 1.0 + a1 + a2

    def term(c, name):
        return None if c == 0.0 else (1 if c == 1.0 else mantissa(c, name))
    return {"b0": term(b0, "b0"), "b1": term(b1, "b1"), "b2": term(b2, "b2"),
            "a2": term(a2, "a2"), "d": term(d, "1 + a1 + a2")}


def _product(name: str, t, operand: str, lines: list[str], made: dict) -> str | None:
    """The term ``c operand``: left out, the operand, a product already formed (an equal
    coefficient on the same operand: b2 = b0 or b2 = b1) or a new one."""
    if t is None:
        return None
    if t == 1:
        return operand
    if (t, operand) not in made:
        lines.append(f"        {name} = rsea_q_mul({operand}, {t[0]}, {t[1]});")
        made[(t, operand)] = name
    return made[(t, operand)]


def _sum(*terms) -> str:
    out = ""
    for sign, t in terms:
        if t is None:
            continue
        out += (("-" if sign < 0 else "") + t) if not out else f" {'-' if sign < 0 else '+'} {t}"
    return out or "0"


def cascade_code(sos) -> CCode:
    """The C block of the cascade on ``y`` (the loop's input, then each section's output),
    on the states ``state->q_state[i][0..1]``: its own declarations (the products it forms),
    then each section's statements."""
    lines: list[str] = []
    for i, sec in enumerate(sos):
        t = section_terms(sec)
        s1, s2 = f"state->q_state[{i}][0]", f"state->q_state[{i}][1]"
        lines.append(f"        v = y;                                  /* section {i} */")
        made: dict = {}
        b0 = _product("p0", t["b0"], "v", lines, made)
        b1 = _product("p1", t["b1"], "v", lines, made)
        b2 = _product("p2", t["b2"], "v", lines, made)
        lines.append(f"        y = {_sum((1, b0), (1, s1))};")
        a2 = _product("p3", t["a2"], "y", lines, made)
        d = _product("p4", t["d"], "y", lines, made)
        lines.append(f"        {s1} = {_sum((1, b1), (1, 'y'), (1, a2), (-1, d), (1, s2))};")
        lines.append(f"        {s2} = {_sum((1, b2), (-1, a2))};")
    used = sorted({w for ln in lines for w in ("p0", "p1", "p2", "p3", "p4") if f" {w} = " in ln})
    head = "        rsea_acc_t " + ", ".join(["v", *used]) + ";"
    return CCode("\n".join([head, *lines]))


def context(d) -> dict:
    """What the float template needs: the cascade's statements, ``tau_O``'s gain as a float's
    mantissa and exponent, R in the word (saturated at :data:`LIMIT_NM`)."""
    # N_S k as the Python reference holds it, to 31 bits (the float PID's: 24)
    g_m, g_s = mantissa(torque_law.scalar_parameters(d)["tau_o_gain_Nm_per_rad"], "N_S k",
                        exact=False)
    r = min(float(d.output_torque_range_Nm), LIMIT_NM)
    return {"q_fixed_code": cascade_code(d.q_sos), "q_gain_m": g_m, "q_gain_e": -g_s,
            "q_range_fx": int(r * 2.0 ** FRAC_BITS), "q_frac_bits": FRAC_BITS,
            "q_limit_fx": int(LIMIT_NM * 2.0 ** FRAC_BITS)}


def _impulse(sos, section: int, n: int) -> np.ndarray:
    """The closed loop's response of q to a unit added at sample 0 to section ``section``'s
    first state (``-1``: to the loop's input): with ``Q = prod B_j / prod A_j``, the unit enters
    as ``prod_{j>i} B_j / prod_{j>=i} A_j`` (the input: ``Q``) and the loop divides by
    ``1 - z^-1 Q``, so ``h_i = prod_{j>i} B_j prod_{j<i} A_j / (prod A - z^-1 prod B)``."""
    b = [np.array([float(c) for c in s[:3]]) for s in sos]
    a = [np.array([1.0, *(float(c) for c in s[3:])]) for s in sos]
    num = np.array([1.0])
    for j in range(len(sos)):
        if section < 0 or j > section:
            num = np.convolve(num, b[j])
        elif j < section:
            num = np.convolve(num, a[j])
    pa, pb = np.array([1.0]), np.array([1.0])
    for j in range(len(sos)):
        pa, pb = np.convolve(pa, a[j]), np.convolve(pb, b[j])
    den = np.r_[pa, 0.0] - np.r_[0.0, pb]
    x = np.zeros(n)
    x[0] = 1.0
    return signal.lfilter(num, den, x)


def rounding_bound(d, n_samples: int) -> float:
    """The bound [N m] of the module docstring on ``|q_C - q_exact|`` over ``n_samples``
    with the loop closed: ``2^-(F+1) (2 sum|h_in| + sum_i n_i sum_{k<=n} |h_i(k)|)``.

    Every rounding of section i is a unit of at most 2^-(F+1) into its first state at some
    sample: ``b0 x`` (in y, i.e. in the state it reads), ``b1 x`` and ``d y``, ``b2 x`` (via
    the second state, one sample later) and ``a2 y`` twice (+ now, - a sample later); the
    two input conversions (tau_D; tau_O rounded to 2^-F) enter at the loop's input."""
    n = int(n_samples) + 1
    total = 2.0 * float(np.sum(np.abs(_impulse(d.q_sos, -1, n))))
    for i, sec in enumerate(d.q_sos):
        t = section_terms(sec)
        n_i = sum(isinstance(t[k], tuple) for k in ("b0", "b1", "b2", "d")) \
            + 2 * isinstance(t["a2"], tuple)
        if n_i:
            total += n_i * float(np.sum(np.abs(_impulse(d.q_sos, i, n))))
    return total * 2.0 ** -(FRAC_BITS + 1)

"""How Q(s) is parameterized (the "method" of the Q problem): stable by construction, a cascade
of sections ``s^2 + 2 zeta w s + w^2`` (and ``s + w`` for odd orders), ``w = w_ref exp(.)``,
``zeta = exp(.)``; unit DC gain, strictly proper: ``Q = a(0) (1 + c_1 s/w_ref + ...) / a(s)``.
The decision vector: (log w/w_ref, log zeta) per section, then the c_k (0 unless zeros are free).
"""

from __future__ import annotations

import math

import casadi as ca
import numpy as np


#: box of the sections: pole frequencies w/w_ref, damping ratios; the numerator's |c_k|
POLE_RATIO_RANGE = (1e-3, 1e3)
DAMPING_RANGE = (0.05, 5.0)
NUMERATOR_LIMIT = 1e3
#: the new real pole of an order-(n-1) Q embedded in order n: this many times the largest
#: pole magnitude (even -> odd order), or, merged with the real pole w1 into one section
#: (odd -> even), at this many times w1 (damping (1 + r)/(2 sqrt r) = 4.79 < 5, the bound)
FAR_POLE_RATIO = 90.0


def sections(order: int) -> list[int]:
    """Kinds of the denominator sections: 1 (s + w) or 2 (s^2 + 2 zeta w s + w^2)."""
    return ([1] if order % 2 else []) + [2] * (order // 2)


def box_bounds(order: int, zeros: bool) -> tuple[list[float], list[float]]:
    """(lbx, ubx) of the sections and the numerator coefficients (fixed at 0 without zeros)."""
    lbx, ubx = [], []
    for kind in sections(order):
        lbx += [math.log(POLE_RATIO_RANGE[0])] + ([math.log(DAMPING_RANGE[0])] if kind == 2 else [])
        ubx += [math.log(POLE_RATIO_RANGE[1])] + ([math.log(DAMPING_RANGE[1])] if kind == 2 else [])
    lim = NUMERATOR_LIMIT if zeros else 0.0
    return lbx + [-lim] * (order - 1), ubx + [lim] * (order - 1)


def bound_names(order: int) -> list[str]:
    """What each entry of the decision vector is, with its bounds (for the diagnostics)."""
    names = []
    for k, kind in enumerate(sections(order)):
        names.append(f"pole frequency of section {k + 1} (bounds 1e-3 to 1e3 x w_ref)")
        if kind == 2:
            names.append(f"damping ratio of section {k + 1} (bounds {DAMPING_RANGE[0]:g} to "
                         f"{DAMPING_RANGE[1]:g})")
    return names + [f"numerator coefficient c{k} (bounds +-1e3)" for k in range(1, order)]


def q_from_x(x: np.ndarray, order: int, w_ref: float) -> tuple[list[float], list[float]]:
    """Coefficients (descending powers of s, physical units) from the decision vector."""
    den = np.array([1.0])
    i = 0
    for kind in sections(order):
        if kind == 1:
            w = np.exp(x[i]) * w_ref
            den = np.polymul(den, [1.0, w])
            i += 1
        else:
            w, z = np.exp(x[i]) * w_ref, np.exp(x[i + 1])
            den = np.polymul(den, [1.0, 2 * z * w, w * w])
            i += 2
    c = np.where(np.abs(x[i:]) < 1e-7, 0.0, x[i:])   # solver round-off: no zeros at |s| ~ 1e7 w_ref
    a0 = den[-1]
    # b(s) = a0 (1 + sum c_k (s/w_ref)^k)
    num = np.trim_zeros(np.array([a0 * c[k - 1] / w_ref**k for k in range(order - 1, 0, -1)] + [a0]), "f")
    return [float(v) for v in num], [float(v) for v in den]


def q_eval(x, order, nu):
    """Real/imag parts of a(j nu), b(j nu) and log|a|^2 (CasADi; nu numeric or symbolic)."""
    one = nu * 0 + 1
    are, aim = one, nu * 0
    loga2 = 0
    a0 = 1
    i = 0
    for kind in sections(order):
        if kind == 1:
            w = ca.exp(x[i])
            sr, si = w * one, nu
            a0 = a0 * w
            i += 1
        else:
            w, z = ca.exp(x[i]), ca.exp(x[i + 1])
            sr, si = w**2 - nu**2, 2 * z * w * nu
            a0 = a0 * w**2
            i += 2
        loga2 = loga2 + ca.log(sr**2 + si**2)
        are, aim = are * sr - aim * si, are * si + aim * sr
    c = x[i:]
    bre, bim = one, nu * 0
    for k in range(1, order):
        p = nu**k
        r = k % 4          # (j nu)^k = j^k nu^k
        if r == 1:
            bim = bim + c[k - 1] * p
        elif r == 2:
            bre = bre - c[k - 1] * p
        elif r == 3:
            bim = bim - c[k - 1] * p
        else:
            bre = bre + c[k - 1] * p
    return are, aim, loga2, a0 * bre, a0 * bim


def log_q2(x, order, nu):
    """log |Q(j nu w_ref)|^2 (CasADi) of the decision vector ``x``."""
    _, _, loga2, bre, bim = q_eval(x, order, nu)
    return ca.log(bre**2 + bim**2 + 1e-300) - loga2


def x_from_den(den, order: int, w_ref: float) -> list[float]:
    """Section parameters (log w/w_ref, log zeta) of an all-pole denominator; c = 0."""
    roots = np.roots(np.asarray(den, dtype=float))
    cplx = sorted([r for r in roots if r.imag > 1e-9], key=abs)
    real = sorted([-r.real for r in roots if abs(r.imag) <= 1e-9])
    x = []
    for kind in sections(order):
        if kind == 1:
            x.append(math.log(real.pop(0) / w_ref))
        else:
            if cplx:
                r = cplx.pop(0)
                wn, z = abs(r), -r.real / abs(r)
            else:
                r1, r2 = real.pop(0), real.pop(0)
                wn, z = math.sqrt(r1 * r2), (r1 + r2) / (2 * math.sqrt(r1 * r2))
            x += [math.log(wn / w_ref), math.log(min(max(z, 0.0501), 4.99))]
    return x + [0.0] * (order - 1)


def _quadratics(roots, tol: float) -> list[tuple[float, float]]:
    """(w_n, zeta) of the complex pairs, then of the real roots taken two by two."""
    quads = [(abs(r), -r.real / abs(r)) for r in roots if r.imag > tol * abs(r)]
    real = sorted(float(-r.real) for r in roots if abs(r.imag) <= tol * abs(r))
    while len(real) >= 2:
        r1, r2 = real.pop(0), real.pop(0)
        quads.append((math.sqrt(r1 * r2), (r1 + r2) / (2 * math.sqrt(r1 * r2))))
    return quads


def embed_lower(lower, order: int, w_ref: float) -> tuple[list[float], list[float], list[float]] | None:
    """An order-``order`` Q equal to the order-(n-1) ``lower`` (its ``num``, ``den``) times a
    far real pole.

    Returns ``(x, num, den)``: the decision vector (section parameters and numerator
    coefficients c, without the bandwidth variable) and the embedded Q's coefficients,
    or None when the lower Q does not fit the section bounds.
    """
    den_l = np.asarray(lower.den, float)
    num_l = np.asarray(lower.num, float)
    a0 = den_l[-1]
    b = num_l[::-1] / a0                          # ascending: 1 + b1 s + ...
    c = [float(b[k] * w_ref**k) if k < b.size else 0.0 for k in range(1, order)]
    roots = np.roots(den_l)
    x: list[float] = []
    if order % 2:                                  # even lower order: its quadratics, plus s + p
        p = min(FAR_POLE_RATIO * float(np.max(np.abs(roots))), 0.99e3 * w_ref)
        quads = _quadratics(roots, 1e-12)
        x.append(math.log(p / w_ref))
    else:                                          # odd lower order: merge its real pole with p
        best = None
        for i in (i for i, r in enumerate(roots) if abs(r.imag) <= 1e-9 * max(abs(r), 1.0)):
            w1 = float(-roots[i].real)
            quads_i = _quadratics(np.roots(np.real(np.poly(np.delete(roots, i)))), 1e-12)
            ok = all(DAMPING_RANGE[0] <= z <= DAMPING_RANGE[1] for _, z in quads_i)
            if ok and (best is None or w1 > best[0]):
                best = (w1, quads_i)
        if best is None:
            return None
        w1, quads = best
        p = FAR_POLE_RATIO * w1
        quads.append((math.sqrt(w1 * p), (w1 + p) / (2 * math.sqrt(w1 * p))))
    for wn, z in quads:
        if not (POLE_RATIO_RANGE[0] <= wn / w_ref <= POLE_RATIO_RANGE[1]
                and DAMPING_RANGE[0] <= z <= DAMPING_RANGE[1]):
            return None
        x += [math.log(wn / w_ref), math.log(z)]
    extra = [1.0, p]
    den = np.polymul(den_l, extra)
    num = num_l * extra[1]
    return x + c, [float(v) for v in num], [float(v) for v in den]

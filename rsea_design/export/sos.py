"""Second-order sections of a discrete filter that keep its delays (for DF2T firmware).

A filter in descending powers of z, ``H(z) = (b_0 z^m + ... + b_m) / (z^n + a_1 z^(n-1) + ...)``
with ``n > m``, has ``n - m`` samples of delay: in ``z^-1`` form its numerator
starts with ``n - m`` zeros. :func:`tf_to_sos` factors it into biquads
``(b0, b1, b2, a1, a2)``, ``a0 = 1``, each ``(b0 + b1 z^-1 + b2 z^-2) / (1 + a1 z^-1 + a2 z^-2)``,
whose product is ``H`` exactly (checked on the unit circle). Note that
``scipy.signal.tf2sos`` and ``zpk2sos`` drop such leading zeros and return ``z^(n-m) H``,
a filter that runs ``n - m`` samples early; this is why the export does not use them.

>>> sos = tf_to_sos([0.5, 0.5], [1.0, -0.2, 0.0])     # 0.5 (z + 1) / (z (z - 0.2))
>>> [[round(c, 12) for c in s] for s in sos]
[[0.0, 0.5, 0.5, -0.2, 0.0]]
"""

from __future__ import annotations

import numpy as np

from ..errors import ExportError


def _trim(c, what: str) -> np.ndarray:
    c = np.atleast_1d(np.asarray(c, dtype=float))
    nz = np.flatnonzero(c)
    if len(nz) == 0:
        raise ExportError(f"Q(z) {what}: the coefficients are all zero")
    return c[nz[0]:]


def _groups(roots: np.ndarray, tol: float) -> list[list[complex]]:
    """Conjugate pairs first, then real roots (largest modulus first), as groups of 1 or 2."""
    roots = list(np.asarray(roots, dtype=complex))
    pairs, reals = [], []
    while roots:
        r = roots.pop(0)
        if abs(r.imag) <= tol * (1 + abs(r)):
            reals.append(complex(r.real, 0.0))
            continue
        j = int(np.argmin([abs(x - np.conj(r)) for x in roots])) if roots else -1
        if j < 0 or abs(roots[j] - np.conj(r)) > 1e-6 * (1 + abs(r)):
            raise ExportError(f"Q(z): root {r} has no complex-conjugate partner (real coefficients "
                              "expected)")
        pairs.append([r, roots.pop(j)])
    reals.sort(key=lambda x: -abs(x))
    return pairs + [[r] for r in reals]


def _poly_zinv(factors: list[list[complex]]) -> np.ndarray:
    """Product of factors given in z^-1 form (each [c0, c1]) as a length-3 real vector."""
    p = np.array([1.0 + 0j])
    for f in factors:
        p = np.convolve(p, np.asarray(f, dtype=complex))
    p = np.concatenate([p, np.zeros(3 - len(p))])
    return np.real_if_close(p, tol=1e6).real


def tf_to_sos(num_z, den_z, tol: float = 1e-9) -> tuple[tuple[float, ...], ...]:
    """Biquads ``(b0, b1, b2, a1, a2)`` whose cascade is ``num_z / den_z`` (descending z).

    Raises :class:`~rsea_design.errors.ExportError` when the filter is improper or the
    factored cascade does not reproduce it to ``1e-9`` (relative) on the unit circle.
    """
    b, a = _trim(num_z, "numerator"), _trim(den_z, "denominator")
    m, n = len(b) - 1, len(a) - 1
    if m > n:
        raise ExportError(f"Q(z): improper (numerator degree {m} > denominator degree {n}); "
                          "a firmware filter must be causal")
    gain = b[0] / a[0]
    if n == 0:
        return ((float(gain), 0.0, 0.0, 0.0, 0.0),)
    zeros = np.roots(b) if m else np.zeros(0)
    best, best_err = None, np.inf
    # multiple zeros at z = -1 (pole-zero matching puts them there) are ill-conditioned
    # roots: try them snapped to -1 as well, and keep the cascade closest to H
    snapped = np.where(np.abs(zeros + 1.0) < 1e-4, -1.0 + 0j, zeros)
    for zs in (snapped, zeros):          # prefer exact -1 unless clearly worse
        sos = _cascade(gain, np.roots(a), zs, m, n, tol)
        err = check_sos(sos, b, a, rtol=np.inf)
        if err < 0.1 * best_err:
            best, best_err = sos, err
    check_sos(best, b, a)
    return best


def _cascade(gain, poles, zeros, m, n, tol):
    pole_groups = _groups(poles, tol)
    zero_items = [[[1.0, -z] for z in g] for g in _groups(zeros, tol)] if m else []
    zero_items += [[[0.0, 1.0]] for _ in range(n - m)]            # delays
    n_sec = (n + 1) // 2
    # poles: fill sections two by two (pairs stay together; reals combined pairwise)
    sec_poles: list[list[complex]] = [[] for _ in range(n_sec)]
    i = 0
    for g in pole_groups:
        while len(sec_poles[i]) + len(g) > 2:
            i += 1
        sec_poles[i].extend(g)
    sec_zeros: list[list[list[complex]]] = [[] for _ in range(n_sec)]
    for item in sorted(zero_items, key=len, reverse=True):
        j = next(k for k in range(n_sec) if len(sec_zeros[k]) + len(item) <= 2)
        sec_zeros[j].extend(item)
    sos = []
    for k in range(n_sec):
        bk = _poly_zinv(sec_zeros[k]) * (gain if k == 0 else 1.0)
        ak = _poly_zinv([[1.0, -p] for p in sec_poles[k]])
        sos.append((float(bk[0]), float(bk[1]), float(bk[2]), float(ak[1]), float(ak[2])))
    return tuple(sos)


def sos_response(sos, w_rad_per_sample) -> np.ndarray:
    """Frequency response of a biquad cascade at ``w`` [rad/sample]."""
    zi = np.exp(-1j * np.asarray(w_rad_per_sample, dtype=float))
    h = np.ones_like(zi)
    for b0, b1, b2, a1, a2 in sos:
        h = h * (b0 + b1 * zi + b2 * zi**2) / (1.0 + a1 * zi + a2 * zi**2)
    return h


def check_sos(sos, num_z, den_z, rtol: float = 1e-9) -> float:
    """Largest difference of the cascade from ``num_z/den_z`` on the unit circle, relative to
    the peak of ``|num_z/den_z|``.

    Raises :class:`~rsea_design.errors.ExportError` above ``rtol``.
    """
    w = np.linspace(1e-3, np.pi - 1e-3, 64)
    z = np.exp(1j * w)
    h = np.polyval(num_z, z) / np.polyval(den_z, z)
    err = float(np.max(np.abs(sos_response(sos, w) - h)) / max(float(np.max(np.abs(h))), 1e-300))
    if not err <= rtol:
        raise ExportError(f"Q(z): the second-order sections do not multiply to Q(z) (difference"
                          f" {err:.3g} on the unit circle, expected <= {rtol:g}); a "
                          "section set that drops a delay runs the filter early")
    return err

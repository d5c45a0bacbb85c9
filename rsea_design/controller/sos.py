"""The firmware's filter form: second-order sections in Direct Form II transposed.

:func:`to_sos` is the one factorization of a discrete filter into the biquads the firmware runs
(the Q(z) cascade of :mod:`.torque_law`); ``scipy.signal.sosfilt`` runs them (:func:`scipy_sos`).
A leaf module: the bench, the synthesis and the export use it, none imports another for it.
"""

from __future__ import annotations

import math

import numpy as np

from ..errors import ConfigError, SynthesisError


def _trim(c, what: str, error) -> np.ndarray:
    c = np.atleast_1d(np.asarray(c, dtype=float))
    nz = np.flatnonzero(c)
    if len(nz) == 0:
        raise error(f"Q(z) {what}: the coefficients are all zero")
    return c[nz[0]:]


def _check_conjugates(roots: np.ndarray, tol: float, error) -> np.ndarray:
    """The roots with those within ``tol`` (relative) of the real axis made real; an error
    when a complex root has no complex-conjugate partner."""
    roots = np.asarray(roots, dtype=complex).copy()
    real = np.abs(roots.imag) <= tol * (1 + np.abs(roots))
    roots[real] = roots[real].real
    for r in roots[~real]:
        if np.min(np.abs(roots[~real] - np.conj(r))) > 1e-6 * (1 + abs(r)):
            raise error(f"Q(z): root {r} has no complex-conjugate partner (real coefficients "
                        "expected)")
    return roots


def to_sos(num_z, den_z, tol: float = 1e-9, rtol: float = math.inf,
           error: type[Exception] = SynthesisError) -> tuple[tuple[float, float, float, float, float], ...]:
    """Second-order sections ``(b0, b1, b2, a1, a2)``, a0 = 1, whose cascade is ``num_z/den_z``
    (descending powers of z), each run as ``y = b0 x + s1; s1 = b1 x - a1 y + s2; s2 = b2 x - a2 y``.

    H with n poles and m < n zeros has n - m samples of delay, which the sections keep
    (``scipy.signal.zpk2sos`` alone returns ``z^(n-m) H``, a filter that runs early); roots
    within ``tol`` of the real axis are real; paired as zpk2sos pairs them (the poles nearest
    the unit circle last); zeros near z = -1 (pole-zero matching puts several there) are also
    tried snapped to -1, and the cascade closer to H kept. ``error`` (default SynthesisError)
    when H is improper or the cascade differs from it by more than ``rtol`` (relative, on the
    unit circle; the export asks 1e-9, a repeated pole pair at 4 kHz factors to about 5e-8).

    >>> sos = to_sos([0.5, 0.5], [1.0, -0.2])
    >>> [round(c, 6) for c in sos[0]]
    [0.5, 0.5, 0.0, -0.2, 0.0]
    >>> [round(c, 6) for c in to_sos([0.4], [1.0, -0.6])[0]]    # 0.4 z^-1 / (1 - 0.6 z^-1)
    [0.0, 0.4, 0.0, -0.6, 0.0]
    >>> [[round(c, 12) for c in s] for s in to_sos([0.5, 0.5], [1.0, -0.2, 0.0])]   # one delay
    [[0.0, 0.5, 0.5, -0.2, 0.0]]
    """
    b, a = _trim(num_z, "numerator", error), _trim(den_z, "denominator", error)
    m, n = len(b) - 1, len(a) - 1
    if m > n:
        raise error(f"Q(z): improper (numerator degree {m} > denominator degree {n}); "
                    "a firmware filter must be causal")
    gain = b[0] / a[0]
    if n == 0:
        return ((float(gain), 0.0, 0.0, 0.0, 0.0),)
    poles = _check_conjugates(np.roots(a), tol, error)
    zeros = _check_conjugates(np.roots(b), tol, error) if m else np.zeros(0, dtype=complex)
    best, best_err = None, np.inf
    snapped = np.where(np.abs(zeros + 1.0) < 1e-4, -1.0 + 0j, zeros)
    for zs in (snapped, zeros):          # prefer exact -1 unless clearly worse
        sos = _sections(zs, poles, gain, n - m, error)
        err = check_sos(sos, b, a, rtol=np.inf)
        if err < 0.1 * best_err:
            best, best_err = sos, err
    check_sos(best, b, a, rtol, error)
    return best


def _sections(zeros, poles, gain, delay: int, error) -> tuple[tuple[float, ...], ...]:
    """zpk2sos's sections with the ``delay`` zeros it pads at z = 0 turned into delays."""
    import scipy.signal          # here: the command line starts without scipy.signal

    sos = scipy.signal.zpk2sos(zeros, poles, gain)
    out = []
    for sec in reversed(sos.tolist()):
        b0, b1, b2 = sec[0], sec[1], sec[2]
        while delay > 0 and b2 == 0.0 and (b0 != 0.0 or b1 != 0.0):
            b0, b1, b2 = 0.0, b0, b1
            delay -= 1
        out.append((float(b0), float(b1), float(b2), float(sec[4]), float(sec[5])))
    if delay:
        raise error("Q(z): could not place the filter's delay in the sections")
    return tuple(out[::-1])


def sos_response(sos, w_rad_per_sample) -> np.ndarray:
    """Frequency response of a biquad cascade ``(b0, b1, b2, a1, a2)`` at ``w`` [rad/sample]."""
    zi = np.exp(-1j * np.asarray(w_rad_per_sample, dtype=float))
    h = np.ones_like(zi)
    for b0, b1, b2, a1, a2 in sos:
        h = h * (b0 + b1 * zi + b2 * zi**2) / (1.0 + a1 * zi + a2 * zi**2)
    return h


def check_sos(sos, num_z, den_z, rtol: float = 1e-9, error: type[Exception] = SynthesisError) -> float:
    """Largest difference of the cascade from ``num_z/den_z`` on the unit circle, relative to
    the peak of ``|num_z/den_z|``; ``error`` above ``rtol``."""
    w = np.linspace(1e-3, np.pi - 1e-3, 64)
    z = np.exp(1j * w)
    h = np.polyval(num_z, z) / np.polyval(den_z, z)
    err = float(np.max(np.abs(sos_response(sos, w) - h)) / max(float(np.max(np.abs(h))), 1e-300))
    if not err <= rtol:
        raise error(f"Q(z): the second-order sections do not multiply to Q(z) (difference"
                    f" {err:.3g} on the unit circle, expected <= {rtol:g}); a "
                    "section set that drops a delay runs the filter early")
    return err


def scipy_sos(sections) -> tuple[tuple[float, ...], ...]:
    """Biquads in SciPy's layout ``(b0, b1, b2, 1, a1, a2)`` (``scipy.signal.sosfilt`` runs them).

    Sections already in that layout pass unchanged; the firmware's ``(b0, b1, b2, a1, a2)``
    (a0 = 1) gain their ``a0``.

    >>> scipy_sos([(0.5, 0.5, 0.0, -0.2, 0.0)])
    ((0.5, 0.5, 0.0, 1.0, -0.2, 0.0),)
    """
    out = []
    for sec in sections:
        c = tuple(float(v) for v in sec)
        if len(c) not in (5, 6):
            raise ValueError(f"a second-order section: found {len(c)} numbers, expected 6 "
                             "(b0, b1, b2, 1, a1, a2) or 5 (b0, b1, b2, a1, a2)")
        out.append(c if len(c) == 6 else (*c[:3], 1.0, *c[3:]))
    return tuple(out)


def firmware_sos(sections) -> tuple[tuple[float, ...], ...]:
    """SciPy's sections ``(b0, b1, b2, a0, a1, a2)`` as the firmware's ``(b0, b1, b2, a1, a2)``
    (normalized by ``a0``; 5-number sections pass unchanged).

    >>> firmware_sos([(1.0, 1.0, 0.0, 2.0, -0.4, 0.0)])
    ((0.5, 0.5, 0.0, -0.2, 0.0),)
    """
    out = []
    for sec in scipy_sos(sections):
        a0 = sec[3]
        out.append(sec[:3] + sec[4:] if a0 == 1.0 else tuple(c / a0 for c in sec[:3] + sec[4:]))
    return tuple(out)


def accel_biquad(cutoff_rad_s: float, damping: float, ts: float) -> tuple[float, ...]:
    """Tustin of w^2 / (s^2 + 2 zeta w s + w^2) as (b0, b1, b2, a1, a2), no prewarping: the
    acceleration low-pass of the firmware (the bench's and the exported design's ``accel_sos``);
    ``(1, 0, 0, 0, 0)`` for a cut-off of 0 (no filter).

    >>> b = accel_biquad(300.0, 0.7, 1e-3)
    >>> round((b[0] + b[1] + b[2]) / (1 + b[3] + b[4]), 12)     # unit DC gain
    1.0
    """
    if not (np.isfinite(cutoff_rad_s) and 0.0 <= cutoff_rad_s < math.pi / ts):
        raise ConfigError(f"acceleration filter cut-off: found {cutoff_rad_s:g} rad/s, expected 0 "
                          f"(no filter) up to the Nyquist frequency pi/T = {math.pi / ts:.0f} rad/s")
    if cutoff_rad_s == 0.0:
        return (1.0, 0.0, 0.0, 0.0, 0.0)
    if not (np.isfinite(damping) and 0.0 < damping <= 10.0):
        raise ConfigError(f"acceleration filter damping: found {damping:g}, expected (0, 10]")
    wa, k = float(cutoff_rad_s), 2.0 / ts
    a = (k * k + 2 * damping * wa * k + wa * wa, 2 * wa * wa - 2 * k * k,
         k * k - 2 * damping * wa * k + wa * wa)
    b = wa * wa
    return (b / a[0], 2 * b / a[0], b / a[0], a[1] / a[0], a[2] / a[0])

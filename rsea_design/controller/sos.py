"""The firmware's filter form: second-order sections in Direct Form II transposed.

:func:`to_sos` factors a discrete transfer function into the biquads the firmware runs (the
Q(z) cascade of :mod:`.torque_law`, the bench's filters); :func:`sos_filter` runs them over
samples. A leaf module: the bench (which runs the firmware) and the synthesis (which designs
it) both use it, and neither imports the other for it.
"""

from __future__ import annotations

import numpy as np
import scipy.signal

from ..errors import SynthesisError


def to_sos(num_z, den_z) -> list[tuple[float, float, float, float, float]]:
    """Second-order sections (b0, b1, b2, a1, a2), a0 = 1, of a discrete filter.

    The filter is given in descending powers of z (numerator degree <= denominator);
    the sections multiply to it; each runs in Direct Form II transposed::

        y = b0 x + s1;  s1 = b1 x - a1 y + s2;  s2 = b2 x - a2 y

    >>> sos = to_sos([0.5, 0.5], [1.0, -0.2])
    >>> [round(c, 6) for c in sos[0]]
    [0.5, 0.5, 0.0, -0.2, 0.0]
    >>> [round(c, 6) for c in to_sos([0.4], [1.0, -0.6])[0]]    # 0.4 z^-1 / (1 - 0.6 z^-1)
    [0.0, 0.4, 0.0, -0.6, 0.0]
    """
    b = np.atleast_1d(np.asarray(num_z, dtype=float))
    a = np.atleast_1d(np.asarray(den_z, dtype=float))
    if len(b) > len(a):
        raise SynthesisError(f"to_sos: improper filter (numerator length {len(b)} > denominator {len(a)})")
    b = np.trim_zeros(b, "f")
    if len(b) == 0:
        raise SynthesisError("to_sos: the numerator is all zeros")
    k = b[0] / a[0]
    if len(a) == 1:
        return [(float(k), 0.0, 0.0, 0.0, 0.0)]
    # zpk2sos pairs poles and zeros and pads the missing zeros at z = 0, which makes the
    # sections H(z) z^(n-m); undo that by turning n - m of those padded zeros into delays
    sos = scipy.signal.zpk2sos(np.roots(b), np.roots(a), k)
    delay = (len(a) - 1) - (len(b) - 1)
    out = []
    for sec in reversed(sos.tolist()):
        b0, b1, b2 = sec[0], sec[1], sec[2]
        while delay > 0 and b2 == 0.0 and (b0 != 0.0 or b1 != 0.0):
            b0, b1, b2 = 0.0, b0, b1
            delay -= 1
        out.append((float(b0), float(b1), float(b2), float(sec[4]), float(sec[5])))
    if delay:
        raise SynthesisError("to_sos: could not place the filter's delay in the sections")
    return out[::-1]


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


def sos_filter(sos, x) -> np.ndarray:
    """Run biquads (b0, b1, b2, a1, a2) in Direct Form II transposed over the samples ``x``
    (SciPy's six-number sections are taken too)."""
    y = np.asarray(x, dtype=float).copy()
    for b0, b1, b2, a1, a2 in firmware_sos(sos):
        s1 = s2 = 0.0
        out = np.empty_like(y)
        for i, xi in enumerate(y):
            yi = b0 * xi + s1
            s1 = b1 * xi - a1 * yi + s2
            s2 = b2 * xi - a2 * yi
            out[i] = yi
        y = out
    return y

"""The firmware's biquads as the export checks them: :func:`rsea_design.controller.sos.to_sos`
(the one factorization; it keeps the filter's delays, which ``scipy.signal.tf2sos`` drops, and
checks the cascade on the unit circle) with its errors as :class:`~rsea_design.errors.ExportError`.

>>> sos = tf_to_sos([0.5, 0.5], [1.0, -0.2, 0.0])     # 0.5 (z + 1) / (z (z - 0.2))
>>> [[round(c, 12) for c in s] for s in sos]
[[0.0, 0.5, 0.5, -0.2, 0.0]]
"""

from __future__ import annotations

from ..controller import sos
from ..errors import ExportError


def tf_to_sos(num_z, den_z, tol: float = 1e-9) -> tuple[tuple[float, ...], ...]:
    """Biquads ``(b0, b1, b2, a1, a2)`` whose cascade is ``num_z / den_z`` (descending z) to
    1e-9 (relative, on the unit circle): :func:`~rsea_design.controller.sos.to_sos`, raising
    ExportError."""
    return sos.to_sos(num_z, den_z, tol, rtol=1e-9, error=ExportError)


def check_sos(sections, num_z, den_z, rtol: float = 1e-9) -> float:
    """:func:`~rsea_design.controller.sos.check_sos`, raising ExportError above ``rtol``."""
    return sos.check_sos(sections, num_z, den_z, rtol, error=ExportError)

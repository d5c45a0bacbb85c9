"""The firmware's biquads as the export checks them: :func:`rsea_design.controller.sos.to_sos` and
:func:`~rsea_design.controller.sos.check_sos` to 1e-9 (relative, on the unit circle), raising
:class:`~rsea_design.errors.ExportError`.

>>> [[round(c, 12) for c in s] for s in tf_to_sos([0.5, 0.5], [1.0, -0.2, 0.0])]   # one delay
[[0.0, 0.5, 0.5, -0.2, 0.0]]
"""

from ..controller import sos
from ..errors import ExportError


def tf_to_sos(num_z, den_z, tol: float = 1e-9) -> tuple[tuple[float, ...], ...]:
    """Biquads ``(b0, b1, b2, a1, a2)`` whose cascade is ``num_z / den_z`` (descending z)."""
    return sos.to_sos(num_z, den_z, tol, rtol=1e-9, error=ExportError)


def check_sos(sections, num_z, den_z, rtol: float = 1e-9) -> float:
    """Largest relative difference of the cascade from ``num_z / den_z`` on the unit circle."""
    return sos.check_sos(sections, num_z, den_z, rtol, error=ExportError)

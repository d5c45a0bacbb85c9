"""Closed-loop algebra of the compact RSEA torque loop [TMECH12].

Inner loop (PID with the inertia cancelled, feedforward r/(N_S N_W))::

    G_RO(s) = (K_D s^2 + (K_P + 1/(N_S N_W)) s + K_I) / (K_D s^2 + (K_P + 1/(N_S A)) s + K_I)
    G_HO(s) = (s/(N_S A)) / (K_D s^2 + (K_P + 1/(N_S A)) s + K_I)

Outer Q loop ``r = tau_D - Q (tau_O - r)``::

    G*_DO = G_RO / (1 - Q + G_RO Q)
    G*_HO = (1 - Q) G_HO / ((1 - Q + G_RO Q) A N_S)

Every function accepts python-control ``TransferFunction`` objects or, for the
measured loop, ``FRD`` objects (:func:`frd_from_frf` turns an
:class:`~rsea_design.io.Frf` into one); the result is of the same kind.

The equivalent plant of a measured loop (used by the joint design) follows from
``G = P (1/(N_S N_W) + C) / (1 + P C)``: ``P = G / (1/(N_S N_W) + C - G C)``.

>>> g = g_ro(PidGains(KP=5.0, KI=25.08, KD=0.2508), n_spur=6, n_worm=10)
>>> round(float(abs(g(1j * 10.0))), 12)   # A = N_W: G_RO = 1 exactly
1.0
"""

from __future__ import annotations

import dataclasses

import numpy as np

from .. import LazyModule
from ..errors import InputError, SynthesisError
from ..io import as_frf
from ..results import Result

control = LazyModule("control")   # python-control loads on first use


@dataclasses.dataclass(frozen=True)
class PidGains(Result):
    """PID gains of the cRSEA torque loop: K_P [1], K_I [1/s], K_D [s]."""

    kind = "pid_gains"
    KP: float
    KI: float
    KD: float

    def tf(self) -> control.TransferFunction:
        """C(s) = K_P + K_I/s + K_D s as a python-control system named ``PID`` (input ``e``, the
        torque error; output ``u``, the motor command).

        >>> PidGains(5.0, 25.1, 0.251).tf().name
        'PID'
        """
        return control.tf([self.KD, self.KP, self.KI], [1.0, 0.0], inputs="e", outputs="u",
                          name="PID")


def _check_pid(pid: PidGains) -> None:
    for name in ("KP", "KI", "KD"):
        v = getattr(pid, name)
        if not np.isfinite(v):
            raise SynthesisError(f"PID gain {name}: found {v}, expected a finite number")
    if pid.KD <= 0:
        raise SynthesisError(f"PID gain KD: found {pid.KD}, expected > 0 (the loop is second order)")


def _amp(n_worm: float, amplification: float | None) -> float:
    a = float(n_worm if amplification is None else amplification)
    if not (np.isfinite(a) and a > 0):
        raise SynthesisError(f"worm amplification A: found {a}, expected a positive number")
    return a


def g_ro(pid: PidGains, n_spur: float, n_worm: float,
         amplification: float | None = None) -> control.TransferFunction:
    """G_RO(s): reference r to output torque tau_O of the PID loop [TMECH12].

    ``amplification`` is the true worm amplification A(phi, mu) (default N_W,
    for which G_RO = 1).
    """
    _check_pid(pid)
    a = _amp(n_worm, amplification)
    num = [pid.KD, pid.KP + 1.0 / (n_spur * n_worm), pid.KI]
    den = [pid.KD, pid.KP + 1.0 / (n_spur * a), pid.KI]
    return control.tf(num, den)


def g_ho(pid: PidGains, n_spur: float, n_worm: float,
         amplification: float | None = None) -> control.TransferFunction:
    """G_HO(s): human torque tau_H to output torque (mechanical impedance part) [TMECH12]."""
    _check_pid(pid)
    a = _amp(n_worm, amplification)
    return control.tf([1.0 / (n_spur * a), 0.0], [pid.KD, pid.KP + 1.0 / (n_spur * a), pid.KI])


def paper_q() -> control.TransferFunction:
    """The Q filter of [TMECH12]: Q(s) = 2500 / (s^2 + 70.5 s + 2500)."""
    return control.tf([2500.0], [1.0, 70.5, 2500.0])


def frd_from_frf(frf) -> control.FRD:
    """An :class:`~rsea_design.io.Frf` (w [rad/s], complex response) as ``control.FRD``.

    A ``control.FRD`` is checked the same way and returned as an FRD of its points."""
    frf = as_frf(frf)
    w = np.asarray(frf.w_rad_s, dtype=float)
    h = np.asarray(frf.response, dtype=complex)
    if w.ndim != 1 or w.shape != h.shape or len(w) < 2:
        raise InputError(f"{frf.source or 'FRF'}: w and response must be 1-D of equal length >= 2")
    if not (np.all(np.isfinite(w)) and np.all(np.isfinite(h))):
        raise InputError(f"{frf.source or 'FRF'}: w or response contains NaN/inf")
    if np.any(np.diff(w) <= 0) or w[0] <= 0:
        raise InputError(f"{frf.source or 'FRF'}: column 'w' must be positive and increasing")
    return control.frd(h, w)


def _as_like(q, g):
    """Q as the same kind of system as g (FRD at g's frequencies when g is an FRD)."""
    if isinstance(g, control.FRD) and not isinstance(q, control.FRD):
        return control.frd(q, g.omega)
    return q


def g_do_star(groo, q):
    """G*_DO = G_RO / (1 - Q + G_RO Q): desired torque to output torque with the Q loop."""
    q = _as_like(q, groo)
    out = groo / (1 - q + groo * q)
    return out.minreal(tol=1e-9) if isinstance(out, control.TransferFunction) else out


def g_ho_star(groo, gho, q, amplification: float, n_spur: float):
    """G*_HO = (1 - Q) G_HO / ((1 - Q + G_RO Q) A N_S) [TMECH12]."""
    q = _as_like(q, groo)
    gho = _as_like(gho, groo)
    out = (1 - q) * gho / ((1 - q + groo * q) * (float(amplification) * float(n_spur)))
    return out.minreal(tol=1e-9) if isinstance(out, control.TransferFunction) else out


def response(sys, w_rad_s) -> np.ndarray:
    """Complex frequency response of a TF or FRD at ``w_rad_s`` (FRD: its own points if equal)."""
    w = np.asarray(w_rad_s, dtype=float)
    if isinstance(sys, control.FRD):
        if len(sys.omega) == len(w) and np.allclose(sys.omega, w):
            return np.asarray(sys.frdata[0, 0, :], dtype=complex)
        return np.asarray(sys.eval(w), dtype=complex).reshape(-1)
    return np.asarray(sys(1j * w), dtype=complex).reshape(-1)


def equivalent_plant(g: np.ndarray, c0: np.ndarray, n_spur: float, n_worm: float) -> np.ndarray:
    """P = G / (1/(N_S N_W) + C0 - G C0) from a measured loop G and the PID C0 (both complex arrays)."""
    g = np.asarray(g, dtype=complex)
    c0 = np.asarray(c0, dtype=complex)
    den = 1.0 / (n_spur * n_worm) + c0 - g * c0
    if np.any(np.abs(den) < 1e-12 * np.maximum(1.0, np.abs(c0))):
        raise SynthesisError("equivalent plant: 1/(N_S N_W) + C0 - G C0 vanishes at some frequency "
                             "(G = 1 + 1/(N_S N_W C0) there); the measured loop cannot be inverted")
    return g / den


def loop_from_plant(p: np.ndarray, c: np.ndarray, n_spur: float, n_worm: float) -> np.ndarray:
    """G = P (1/(N_S N_W) + C) / (1 + P C) for candidate gains C (complex arrays)."""
    p = np.asarray(p, dtype=complex)
    c = np.asarray(c, dtype=complex)
    return p * (1.0 / (n_spur * n_worm) + c) / (1.0 + p * c)


def pid_response(pid: PidGains, w_rad_s) -> np.ndarray:
    """C(jw) = K_P + K_I/(jw) + K_D jw."""
    s = 1j * np.asarray(w_rad_s, dtype=float)
    return pid.KP + pid.KI / s + pid.KD * s

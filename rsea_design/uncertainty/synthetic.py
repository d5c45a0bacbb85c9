"""Synthetic closed-loop FRFs of the cRSEA PID loop G_RO [TMECH12], for tests and benchmarks.

Closed form [TMECH12, Sec. III]::

    G_RO(s) = (K_D s^2 + (K_P + 1/(N_S N_W)) s + K_I) / (K_D s^2 + (K_P + 1/(N_S A)) s + K_I)

with the worm-gear amplification A < N_W (friction), times a sampling delay
``exp(-s T)`` and a current-loop lag ``1/(tau s + 1)``. A different A per
excitation amplitude stands in for the amplitude dependence the paper reports
(their Fig. 10a); above ``scatter_from_rad_s`` a seeded, growing random scatter
stands in for the motor saturation they saw above 180 rad/s. These are *not*
measurements: use the bench's closed-loop FRF logs when they are available.
"""

from __future__ import annotations

from typing import Sequence

import numpy as np

from ..io import Frf


def g_ro(w_rad_s, a: float, kp: float = 5.0, kd: float = 0.251, ki: float = 25.1,
         n_spur: float = 6.0, n_worm: float = 10.0) -> np.ndarray:
    """G_RO(jw) of [TMECH12] (gains K_P = 5, K_D = 0.251, K_I = 25.1, N_S = 6, N_W = 10).

    >>> complex(g_ro([1e-9], a=8.0)[0]).real.__round__(9)
    1.0
    """
    s = 1j * np.asarray(w_rad_s, dtype=float)
    num = kd * s ** 2 + (kp + 1 / (n_spur * n_worm)) * s + ki
    den = kd * s ** 2 + (kp + 1 / (n_spur * a)) * s + ki
    return num / den


def tmech12_closed_loop_frfs(w_rad_s=None, amplitudes_Nm: Sequence[float] = (0.2, 0.4, 0.6, 0.8, 1.0),
                             delay_s: float = 1e-3, lag_s: float = 1.0 / (2 * np.pi * 150),
                             scatter_from_rad_s: float = 180.0, scatter: float = 0.15,
                             seed: int = 0) -> list[Frf]:
    """Synthetic G_RO FRFs at several excitation amplitudes (see the module docstring).

    A = N_W (0.6 + 0.3 amplitude/N m): 6.6 at 0.2 N m to 9 at 1 N m, all below N_W = 10.
    Default grid: 60 points from 1 to 500 rad/s.

    >>> frfs = tmech12_closed_loop_frfs()
    >>> len(frfs), frfs[0].w_rad_s.size, bool(abs(frfs[0].response[0] - 1) < 0.01)
    (5, 60, True)
    """
    w = np.logspace(0, np.log10(500), 60) if w_rad_s is None else np.asarray(w_rad_s, dtype=float)
    rng = np.random.default_rng(seed)
    out = []
    for amp in amplitudes_Nm:
        a = 10.0 * (0.6 + 0.3 * float(amp))
        g = g_ro(w, a) * np.exp(-1j * w * delay_s) / (1j * w * lag_s + 1)
        grow = np.clip((w - scatter_from_rad_s) / scatter_from_rad_s, 0, None)
        g = g * (1 + scatter * grow * (rng.standard_normal(w.size) + 1j * rng.standard_normal(w.size)))
        out.append(Frf(w_rad_s=w.copy(), response=g, metadata={"amplitude_Nm": f"{amp:g}",
                                                                "synthetic": "tmech12 G_RO"},
                       source=f"synthetic G_RO {amp:g} N m"))
    return out

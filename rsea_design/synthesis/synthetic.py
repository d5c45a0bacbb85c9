"""Synthetic closed-loop FRFs of the PID loop: G_RO with A < N_W, a delay and a lag.

Stand-in for measured sine-dwell FRFs when no bench log is at hand, and a
closed-form check for the synthesis code. Each member of the family is::

    G_i(jw) = G_RO(jw; A(phi, mu_i)) * exp(-jw T_i) / (1 + jw tau_i)

(the delay T_i and lag tau_i of the torque sensing and current loop).

>>> from rsea_design.synthesis.closed_loop import PidGains
>>> frfs = synthetic_frfs(PidGains(5.0, 25.08, 0.2508), [0.0], [0.0], [0.0], [1.0, 10.0])
>>> [round(float(abs(h)), 9) for h in frfs[0].response]
[1.0, 1.0]
"""

from __future__ import annotations

import itertools

import numpy as np

from ..io import Frf
from ..models.worm import worm_amplification
from ..params import load_params
from .closed_loop import PidGains, g_ro, response


def synthetic_frfs(pid: PidGains, mus, delays_s, lags_s, w_rad_s, params=None) -> list[Frf]:
    """One Frf per combination of worm friction mu, delay [s] and lag [s].

    Parameters
    ----------
    pid : PidGains
        The PID in the loop.
    mus, delays_s, lags_s : sequences of float
        Values combined as a full grid.
    w_rad_s : array_like
        Frequencies [rad/s].
    params : CrseaParams, optional
        Parameter set (default ``kong2012_crsea``).
    """
    p = params if params is not None else load_params("kong2012_crsea")
    w = np.asarray(w_rad_s, dtype=float)
    out = []
    for mu, td, tl in itertools.product(mus, delays_s, lags_s):
        a = float(worm_amplification(p.worm_angle_rad, mu, p.worm_radius_ratio))
        h = response(g_ro(pid, p.n_spur, p.n_worm, a), w) * np.exp(-1j * w * td) / (1 + 1j * w * tl)
        out.append(Frf(w, h, None, {"input": "tau_d", "output": "tau_o", "mu": repr(float(mu)),
                                    "delay_s": repr(float(td)), "lag_s": repr(float(tl)),
                                    "synthetic": "G_RO(A(mu)) exp(-sT)/(tau s + 1)"},
                       source=f"synthetic(mu={mu}, T={td}, tau={tl})"))
    return out

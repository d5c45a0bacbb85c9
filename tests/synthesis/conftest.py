"""Shared fixtures: the bench's closed-loop FRFs (data/logs) and synthetic FRFs."""

from __future__ import annotations

import glob
from pathlib import Path

import numpy as np
import pytest

ROOT = Path(__file__).resolve().parents[2]


@pytest.fixture(scope="session")
def bench_frfs():
    """The five shipped sine-dwell logs of the PID loop, as FRFs (identify helper's estimator)."""
    from rsea_design.identify.frf import sine_dwell_frf
    from rsea_design.io import read_log

    paths = sorted(glob.glob(str(ROOT / "data" / "logs" / "closed_loop_frf_*.csv")))
    if len(paths) < 2:
        pytest.skip("bench FRF logs not in data/logs")
    return [sine_dwell_frf(read_log(p)) for p in paths]


@pytest.fixture(scope="session")
def synth_frfs():
    """Synthetic FRFs: G_RO(A(mu)) exp(-sT)/(tau s + 1), mu 0..0.2, T 2.5-3 ms, tau 0.5-1 ms."""
    from rsea_design.synthesis.pid import pid_from_poles
    from rsea_design.synthesis.synthetic import synthetic_frfs

    w = np.logspace(-1, np.log10(300.0), 60)
    return synthetic_frfs(pid_from_poles(10, 10, kp=5.0), [0.0, 0.1, 0.2], [2.5e-3, 3e-3],
                          [0.5e-3, 1e-3], w)


@pytest.fixture(scope="session")
def synth_weight(synth_frfs):
    """W(s) = k s/(s/600 + 1) with k the smallest that overbounds the synthetic envelope."""
    from rsea_design.uncertainty import uncertainty_envelope

    e = uncertainty_envelope(synth_frfs, warn=False)
    w, env = np.asarray(e.w_rad_s), np.asarray(e.envelope)
    shape = np.abs(1j * w / (1j * w / 600 + 1))
    k = float(np.max(env / shape))
    return ([k, 0.0], [1 / 600, 1.0])

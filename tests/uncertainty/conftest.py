"""Shared data for the uncertainty tests: bench FRFs, motor-bench periods, dkpy statistics."""

from __future__ import annotations

import functools
import warnings
from pathlib import Path

import numpy as np

from rsea_design.io import Frf, Log

ROOT = Path(__file__).resolve().parents[2]
MOTORBENCH = ROOT / "data/real/frf/motorbench_flexible_coupling/MultisineTypeA_timeseries.csv"
AMPLITUDES_NM = (0.2, 0.4, 0.6, 0.8, 1.0)


@functools.lru_cache(maxsize=None)
def bench_frfs() -> tuple[Frf, ...]:
    """Closed-loop G_RO FRFs of the virtual bench (sine dwell) at five amplitudes [TMECH12 Fig. 10a]."""
    from rsea_design.bench import run_experiment
    from rsea_design.identify.frf import sine_dwell_frf

    return tuple(sine_dwell_frf(run_experiment("closed_loop_frf", amplitude_Nm=a))
                 for a in AMPLITUDES_NM)


@functools.lru_cache(maxsize=None)
def motorbench_period_frfs(skip_periods: int = 1) -> tuple[Frf, ...]:
    """Per-period FRFs iq_meas_A -> theta_motor_rad of the motor-bench multisine (SOURCE.md):
    2500-sample periods at 2500 Hz, lines 11..250 Hz, 20 periods, the last dropped; by
    default the first skipped too (a start-up transient: see test_real_motorbench)."""
    from rsea_design.identify.frf import periodic_frf

    d = np.genfromtxt(MOTORBENCH, delimiter=",", names=True)
    log = Log({"t": d["time_s"], "iq_meas_A": d["iq_meas_A"], "theta_motor_rad": d["theta_motor_rad"]},
              {}, str(MOTORBENCH))
    return tuple(periodic_frf(log, "iq_meas_A", "theta_motor_rad", 2500, lines=range(11, 251),
                              drop_last=True, skip_periods=skip_periods))


def excess_db(num, den, w, env) -> np.ndarray:
    """20 log10(|W(jw)| / envelope), W evaluated by python-control (independent of our code)."""
    import control

    W = control.TransferFunction(list(num), list(den))
    mag = np.abs(np.asarray(W(1j * np.asarray(w)))).ravel()
    return 20 * np.log10(mag / np.asarray(env))


def dkpy_excess_db(w, env, order: int) -> np.ndarray:
    """The same statistic for dkpy 0.1.9's fit_uncertainty_weight on the same envelope."""
    import dkpy

    w = np.asarray(w, dtype=float)
    env = np.asarray(env, dtype=float)
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        ss = dkpy.fit_uncertainty_weight(env.reshape(-1, 1, 1).astype(complex), w, order)
    mag = np.abs(np.asarray(ss(1j * w))).ravel()
    return 20 * np.log10(mag / env)

"""Inputs and measures of the stranger's closed-loop runs (plain numpy; no rsea_design code).

Runs (each a desired torque and a knee angle per sample):

- ``sine``: tau_D = 1 N m sin(5 t), knee fixed, for ``sine_s`` (the issue's test), then
  ``quiet_s`` of tau_D = 0 (the input stops: what remains is the loop's own motion);
- ``step``: 0.5 N m from 0.1 s, held ``hold_s``, then 0 for ``quiet_s``;
- ``walk``: the desired torque and knee angle of the shipped bench walking log
  (``rsea_design/data/logs/walking.csv``, read as text here), resampled to the sample time.

Measures:

- RMS tracking error tau_D - tau_O over the run after ``skip_s`` (the start-up);
- step overshoot (max tau_O over the hold - step) / step;
- fraction of samples with the command at the torque limit (|u| >= (1 - 1e-9) limit);
- a limit-cycle detector on the quiet tail: with no input the output should come to rest at
  quantization level; the loop *oscillates* when the peak-to-peak of tau_O over the last half of
  the tail exceeds ``OSCILLATION_PP_NM`` and the tail's spectrum has its peak at a frequency
  the input never had (above 2 Hz). The threshold 0.05 N m is about ten output-encoder counts
  of torque for either actuator of the tests (N_S k 2 pi / 2^17 = 0.0035 / 0.0048 N m).
"""

from __future__ import annotations

import dataclasses
from pathlib import Path

import numpy as np

ROOT = Path(__file__).resolve().parents[2]
WALK_LOG = ROOT / "rsea_design" / "data" / "logs" / "walking.csv"
#: peak-to-peak of tau_O in the quiet tail above which the loop oscillates [N m]
OSCILLATION_PP_NM = 0.05
#: the frequency above which a spectral peak in the quiet tail is the loop's own [Hz]
OWN_FREQUENCY_HZ = 2.0


def sine_input(ts: float, sine_s: float = 4.0, quiet_s: float = 1.0, w: float = 5.0,
               amp: float = 1.0):
    n1, n2 = int(round(sine_s / ts)), int(round(quiet_s / ts))
    t = np.arange(n1 + n2) * ts
    tau = np.where(np.arange(t.size) < n1, amp * np.sin(w * t), 0.0)
    return t, tau, np.zeros_like(t), n1


def step_input(ts: float, amp: float = 0.5, t0: float = 0.1, hold_s: float = 1.0,
               quiet_s: float = 1.0):
    t = np.arange(int(round((t0 + hold_s + quiet_s) / ts))) * ts
    tau = np.where((t >= t0) & (t < t0 + hold_s), amp, 0.0)
    return t, tau, np.zeros_like(t), int(round((t0 + hold_s) / ts))


def walk_input(ts: float, duration_s: float = 10.0, quiet_s: float = 1.0):
    """The bench walking log's tau_d and theta_h from its start, resampled; then the knee held
    at its last angle and tau_D = 0 for ``quiet_s``."""
    lines = [ln for ln in WALK_LOG.read_text(encoding="utf-8").splitlines()
             if ln and not ln.startswith("#")]
    cols = lines[0].split(",")
    data = np.array([[float(v) for v in ln.split(",")] for ln in lines[1:]])
    raw = {c: data[:, i] for i, c in enumerate(cols)}
    n1, n2 = int(round(duration_s / ts)), int(round(quiet_s / ts))
    t = np.arange(n1 + n2) * ts
    tw = np.minimum(t, t[n1 - 1])
    tau = np.interp(tw, raw["t"], raw["tau_d"])
    tau[n1:] = 0.0
    return t, tau, np.interp(tw, raw["t"], raw["theta_h"]), n1


@dataclasses.dataclass(frozen=True)
class Measures:
    rms_error_Nm: float
    saturated_fraction: float
    tail_pp_Nm: float
    tail_peak_hz: float
    oscillates: bool
    overshoot: float = float("nan")


def measure(run, limit_Nm: float, n_input: int, skip_s: float = 0.5,
            step_amp: float | None = None, t0: float = 0.1) -> Measures:
    t = np.asarray(run.t_s)
    ts = t[1] - t[0]
    tau_d, tau_o, u = (np.asarray(v) for v in (run.tau_d_Nm, run.tau_o_Nm, run.u_Nm))
    k0 = int(round(skip_s / ts))
    e = (tau_d - tau_o)[k0:n_input]
    sat = float(np.mean(np.abs(u[:n_input]) >= (1.0 - 1e-9) * limit_Nm))
    tail = tau_o[n_input + (tau_o.size - n_input) // 2:]
    pp = float(np.ptp(tail)) if tail.size else 0.0
    peak = 0.0
    if tail.size > 8:
        spec = np.abs(np.fft.rfft(tail - tail.mean()))
        f = np.fft.rfftfreq(tail.size, ts)
        peak = float(f[int(np.argmax(spec))])
    osc = bool(pp > OSCILLATION_PP_NM and peak > OWN_FREQUENCY_HZ)
    over = float("nan")
    if step_amp is not None:
        sel = (t >= t0) & (np.arange(t.size) < n_input)
        over = float((tau_o[sel].max() - step_amp) / step_amp)
    return Measures(float(np.sqrt(np.mean(e * e))), sat, pp, peak, osc, over)

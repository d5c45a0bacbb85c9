"""Per-phase metrics of a walking trial.

Definitions (both per gait phase, over the samples of that phase after a settling time):

* **RMS torque error** [N m]: ``sqrt(mean((tau_o - tau_d)^2))`` with ``tau_o = k (theta_M -
  theta_H)`` the true spring torque applied to the knee, as in [JMD11] Table 2.
* **Chattering index** [N m]: the RMS of the output torque's deviation from the desired
  torque, ``tau_o - tau_d``, after a zero-phase high-pass filter (4th-order Butterworth, run
  forward and backward with ``scipy.signal.sosfiltfilt``; cutoff 20 Hz by default, above
  human motion), i.e. the torque ripple the wearer feels beyond the assistance asked for.
  When the desired torque has nothing above the cutoff this is the high-passed output torque
  itself; a per-stride profile of a few N m does have some (its sin^2 windows start and end
  within 0.1-0.3 s: about 0.004 N m RMS above 20 Hz at 3 N m, as large as the chattering
  limit), and that commanded content is not chattering, so it is taken out.
  The **input chattering** is the same index of the motor torque command u [N m] (what one
  hears from the motor).
"""

from __future__ import annotations

import numpy as np
from scipy import signal


def highpass(x: np.ndarray, cutoff_hz: float, sample_time_s: float, axis: int = -1) -> np.ndarray:
    """Zero-phase 4th-order Butterworth high-pass of ``x`` along ``axis``.

    >>> t = np.arange(0, 2, 1e-3)
    >>> x = np.sin(2 * np.pi * 1 * t) + 0.1 * np.sin(2 * np.pi * 100 * t)
    >>> y = highpass(x, 20.0, 1e-3)
    >>> round(float(np.sqrt(np.mean(y[500:-500] ** 2))), 3)   # 0.1/sqrt(2)
    0.071
    """
    sos = signal.butter(4, cutoff_hz, "highpass", fs=1.0 / sample_time_s, output="sos")
    return signal.sosfiltfilt(sos, x, axis=axis)


def phase_rms(x: np.ndarray, stance: np.ndarray, valid: np.ndarray) -> dict[str, np.ndarray]:
    """RMS of ``x`` (..., N) over swing and stance samples where ``valid``."""
    st = (np.asarray(stance) > 0.5) & valid
    sw = (np.asarray(stance) <= 0.5) & valid
    return {"swing": np.sqrt(np.mean(x[..., sw] ** 2, axis=-1)),
            "stance": np.sqrt(np.mean(x[..., st] ** 2, axis=-1))}


def trial_metrics(tau_o: np.ndarray, u: np.ndarray | None, tau_d: np.ndarray, stance: np.ndarray,
                  valid: np.ndarray, sample_time_s: float, cutoff_hz: float = 20.0) -> dict:
    """RMS error, output and input chattering per phase for trials ``tau_o`` (n, N).

    ``u`` None: no input chattering (``input_chatter_Nm`` left out; a layer search that does
    not rank by it skips its high-pass, a third of the metrics' time). Each trial's metrics
    are its row's alone, the same bits in any batch of two or more (not one: numpy sums it in
    another order).
    """
    tau_o = np.atleast_2d(tau_o)
    err = tau_o - tau_d[None, :]
    ripple = highpass(err, cutoff_hz, sample_time_s)
    out = {"rms_error_Nm": phase_rms(err, stance, valid),
           "chatter_Nm": phase_rms(ripple, stance, valid),
           "rms_error_total_Nm": np.sqrt(np.mean(err[:, valid] ** 2, axis=-1)),
           "chatter_total_Nm": np.sqrt(np.mean(ripple[:, valid] ** 2, axis=-1))}
    if u is not None:
        out["input_chatter_Nm"] = phase_rms(highpass(np.atleast_2d(u), cutoff_hz, sample_time_s),
                                            stance, valid)
    return out

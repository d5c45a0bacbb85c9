"""Motor-bench multisine CSV (flexible coupling, FdiTools example, 2500 Hz).

Columns ``time_s``, ``iq_ref_A`` (the multisine reference), ``iq_meas_A`` (measured
q-axis current: the FRF input), ``theta_motor_rad``, ``theta_load_rad`` (raw sign:
minus it is the load output). Output ``t`` [s], ``i_m`` [A] (measured current) and
``theta_m`` [rad]: the motor angle (``output="motor"``) or minus the load angle
(``output="load"``). The load angle is not a knee angle, so it is never ``theta_h``.
Metadata carries the excitation, measured on ``iq_ref_A`` of the file itself (never
copied from another file or from ``SOURCE.md``): ``period_samples`` (the shortest
period the reference repeats with), ``excited_lines_hz`` (the lines of one period's
spectrum above 10^-3 of the largest, ``first..last`` when evenly spaced, with
``excited_line_spacing_hz``; else a list), ``drop_last_period`` (``true`` when the
last period differs from the one before, as the shipped record whose last sample
is 0) and ``excitation`` (number of lines, crest factor, number of periods).
For the shipped record: 2500 samples, 11..250 Hz at 1 Hz spacing, 20 periods.
"""

from __future__ import annotations

from pathlib import Path

import numpy as np

from ..logs import Log
from ._common import check_choice, header_table, provenance

FORMAT = ("a motor-bench multisine CSV: header 'time_s,iq_ref_A,iq_meas_A,theta_motor_rad,"
          "theta_load_rad'")
OPTIONS = ("output",)
OUTPUTS = {"motor": "motor", "load": "load"}
#: a spectral line is excited when its magnitude exceeds this fraction of the largest
LINE_THRESHOLD = 1e-3
#: two periods are equal when they differ by at most this fraction of the signal's peak
PERIOD_TOLERANCE = 1e-6


def sniff(lines: list[str]) -> bool:
    """True when the header looks like the motor-bench multisine CSV."""
    return bool(lines) and lines[0].startswith("time_s,") and "iq_meas_A" in lines[0]


def read(path: str | Path, output: str = "motor") -> Log:
    """Read the bench CSV into ``t``, ``i_m``, ``theta_m``.

    Parameters
    ----------
    path : str or Path
    output : {"motor", "load"}
        Which angle becomes ``theta_m``: the motor encoder, or minus the load encoder.

    Returns
    -------
    Log
    """
    path = Path(path)
    output = check_choice(path, "output", output, OUTPUTS)
    need = ["time_s", "iq_ref_A", "iq_meas_A", "theta_motor_rad", "theta_load_rad"]
    cols = header_table(path, FORMAT, "motor-bench multisine CSV", "time_s", need)
    theta = cols["theta_motor_rad"] if output == "motor" else -cols["theta_load_rad"]
    meta = {"importer": "motorbench", "source_file": str(path), **provenance(path),
            "input": "i_m", "output": "theta_m", "output_angle": output,
            "conversions": ("t [s] = time_s; i_m [A] = iq_meas_A (measured q-axis current); "
                            + ("theta_m [rad] = theta_motor_rad (motor encoder)"
                               if output == "motor" else "theta_m [rad] = -theta_load_rad (load encoder, sign flipped "
                                    "as the source documents)")),
}
    meta.update(excitation_metadata(cols["time_s"], cols["iq_ref_A"]))
    return Log(columns={"t": cols["time_s"], "i_m": cols["iq_meas_A"], "theta_m": theta},
               metadata=meta, source=str(path))


def _period(x: np.ndarray, tol: float) -> int | None:
    """The shortest lag P (at least 4 samples, at least 2 periods) with x[P:] == x[:-P] to
    ``tol``, ignoring the last sample (which records often zero); None when none is."""
    n = len(x) - 1
    if n < 8:
        return None
    body = x[:n]
    scale = float(np.max(np.abs(body))) or 1.0
    # candidates: lags at autocorrelation peaks (FFT, linear in n log n), smallest first
    xc = body - body.mean()
    f = np.fft.rfft(xc, 2 * n)
    ac = np.fft.irfft(f * np.conj(f))[:n // 2 + 1]
    if ac[0] <= 0:
        return None
    peaks = np.flatnonzero((ac[1:-1] > ac[:-2]) & (ac[1:-1] >= ac[2:]) & (ac[1:-1] > 0.5 * ac[0])) + 1
    for p in peaks:
        if p >= 4 and np.max(np.abs(body[p:] - body[:-p])) <= tol * scale:
            return int(p)
    return None


def _lines_text(hz: np.ndarray) -> tuple[str, str | None]:
    """``("11..250", "1")`` for evenly spaced lines, else a comma list and None."""
    def g(v: float) -> str:
        return f"{v:.6g}"

    if len(hz) >= 3:
        d = np.diff(hz)
        if np.allclose(d, d[0], rtol=1e-6, atol=1e-9):
            return f"{g(hz[0])}..{g(hz[-1])}", g(d[0])
    return ", ".join(g(v) for v in hz), None


def excitation_metadata(t: np.ndarray, ref: np.ndarray) -> dict[str, str]:
    """The excitation of a periodic reference, measured from the samples themselves.

    Returns the metadata keys ``period_samples``, ``excited_lines_hz``,
    ``excited_line_spacing_hz`` (evenly spaced lines only), ``drop_last_period`` and
    ``excitation``; without a period, only ``excitation`` saying so.
    """
    t = np.asarray(t, dtype=float)
    ref = np.asarray(ref, dtype=float)
    if len(t) < 8 or not (np.all(np.isfinite(ref)) and np.all(np.isfinite(t))):
        return {"excitation": "unknown (too few or non-finite samples of iq_ref_A)"}
    dt = float(np.median(np.diff(t)))
    p = _period(ref, PERIOD_TOLERANCE)
    if p is None or dt <= 0:
        return {"excitation": "iq_ref_A is not periodic within the record (no period found)"}
    fs = 1.0 / dt
    spec = np.abs(np.fft.rfft(ref[:p]))
    spec[0] = 0.0  # the mean is not an excited line
    k = np.flatnonzero(spec > LINE_THRESHOLD * spec.max()) if spec.max() > 0 else np.zeros(0, int)
    hz = k * fs / p
    lines, spacing = _lines_text(hz)
    n_per = len(ref) // p
    last = ref[(n_per - 1) * p:n_per * p]
    prev = ref[(n_per - 2) * p:(n_per - 1) * p]
    scale = float(np.max(np.abs(ref))) or 1.0
    drop = bool(len(ref) % p == 0 and np.max(np.abs(last - prev)) > PERIOD_TOLERANCE * scale)
    one = ref[:p] - ref[:p].mean()
    rms = float(np.sqrt(np.mean(one ** 2)))
    crest = float(np.max(np.abs(one)) / rms) if rms > 0 else float("nan")
    out = {"period_samples": str(p), "excited_lines_hz": lines}
    if spacing is not None:
        out["excited_line_spacing_hz"] = spacing
    out["drop_last_period"] = "true" if drop else "false"
    out["excitation"] = (f"periodic multisine on iq_ref_A (measured from the file): {len(k)} "
                         f"lines, crest factor {crest:.3g}, {n_per} periods of {p * dt:.6g} s"
                         f"{' (the last period differs: drop it)' if drop else ''}")
    return out

"""FRF estimators against exact responses of known LTI systems (closed forms)."""

import numpy as np
import pytest
from scipy import signal

from rsea_design.errors import IdentificationError, InputError
from rsea_design.identify import frf as F
from rsea_design.io import Log, read_frf, write_frf

# a lightly damped second-order system, G(s) = wn^2 / (s^2 + 2 zeta wn s + wn^2)
WN, ZETA = 40.0, 0.2
NUM, DEN = [WN**2], [1.0, 2 * ZETA * WN, WN**2]


def g_exact(w):
    return np.polyval(NUM, 1j * w) / np.polyval(DEN, 1j * w)


def _dwell_log(ws, h=2e-4, settle=2.5, periods=5, amp=0.4, noise=0.0, seed=0):
    rng = np.random.default_rng(seed)
    t_all, u_all, starts, ends = [], [], [], []
    t0 = 0.0
    for w in ws:
        dur = settle + periods * 2 * np.pi / w
        t = t0 + np.arange(0, dur, h)
        t_all.append(t)
        u_all.append(amp * np.sin(w * (t - t0)))
        starts.append(t0 + settle)
        ends.append(t0 + settle + periods * 2 * np.pi / w)
        t0 = t[-1] + h
    t = np.concatenate(t_all)
    u = np.concatenate(u_all)
    _, y, _ = signal.lsim((NUM, DEN), u, t)
    y = y + noise * rng.standard_normal(y.size)
    meta = {"input": "tau_d", "output": "tau_o", "amplitude_Nm": str(amp),
            "dwell_w_rad_s": " ".join(repr(float(w)) for w in ws),
            "dwell_start_s": " ".join(repr(float(s)) for s in starts),
            "dwell_end_s": " ".join(repr(float(e)) for e in ends)}
    return Log({"t": t, "tau_d": u, "tau_o": y}, meta, "dwell.csv")


def test_sine_dwell_matches_exact_response():
    ws = np.array([5.0, 20.0, 40.0, 80.0])
    frf = F.sine_dwell_frf(_dwell_log(ws))
    # lsim interpolates the input linearly between samples of 0.2 ms: error ~ (w h)^2 << 1e-3
    np.testing.assert_allclose(frf.response, g_exact(ws), rtol=1e-3)
    np.testing.assert_allclose(frf.coherence, 1.0, atol=1e-6)  # noise-free sinusoids
    assert frf.metadata["amplitude_Nm"] == "0.4"
    np.testing.assert_allclose(frf.w_rad_s, ws)


def test_sine_dwell_quality_drops_with_noise():
    ws = np.array([10.0, 120.0])
    frf = F.sine_dwell_frf(_dwell_log(ws, noise=0.05))
    # |G(120j)| ~ 0.12: output amplitude 0.05 against noise 0.05 -> quality well below 1
    assert frf.coherence[0] > 0.95 and frf.coherence[1] < 0.7
    np.testing.assert_allclose(frf.response[0], g_exact(10.0), rtol=0.02)


def test_sine_dwell_errors_name_the_metadata():
    log = _dwell_log([10.0])
    bad = Log(log.columns, {k: v for k, v in log.metadata.items() if k != "dwell_end_s"}, "x.csv")
    with pytest.raises(InputError, match="x.csv: metadata 'dwell_end_s' missing"):
        F.sine_dwell_frf(bad)
    meta = dict(log.metadata, dwell_start_s="1 2")
    with pytest.raises(InputError, match="have 1, 2, 1 entries"):
        F.sine_dwell_frf(Log(log.columns, meta, "x.csv"))
    meta = dict(log.metadata, dwell_w_rad_s="abc")
    with pytest.raises(InputError, match="dwell_w_rad_s': found 'abc'"):
        F.sine_dwell_frf(Log(log.columns, meta, "x.csv"))
    meta = dict(log.metadata, output="tau_x")
    with pytest.raises(InputError, match="missing column.*tau_x"):
        F.sine_dwell_frf(Log(log.columns, meta, "x.csv"))


def _discrete_system(h):
    return signal.cont2discrete((NUM, DEN), h, method="zoh")


def test_periodic_frf_exact_in_periodic_steady_state():
    h, n = 1e-3, 1000
    numd, dend, _ = _discrete_system(h)
    numd = np.ravel(numd)
    lines = np.arange(2, 200, 3)
    rng = np.random.default_rng(1)
    k = np.arange(n)
    u1 = sum(np.cos(2 * np.pi * l * k / n + rng.uniform(0, 2 * np.pi)) for l in lines)
    u = np.tile(u1, 6)
    y = signal.lfilter(numd, dend, u)
    log = Log({"t": np.arange(u.size) * h, "u": u, "y": y})
    frfs = F.periodic_frf(log, "u", "y", n, skip_periods=3)
    assert len(frfs) == 3
    z = np.exp(1j * 2 * np.pi * lines / n)
    exact = np.polyval(numd, z) / np.polyval(dend, z)  # discrete TF at the lines (closed form)
    np.testing.assert_allclose(frfs[0].w_rad_s, 2 * np.pi * lines / (n * h))
    for f in frfs:
        # transient of a pole at |z| = exp(-zeta wn h) after 3000 samples: ~ 4e-11
        np.testing.assert_allclose(f.response, exact, rtol=1e-8)
    m = F.mean_periodic_frf(log, "u", "y", n, skip_periods=3, drop_last=True)
    assert m.metadata["periods"] == "2"
    np.testing.assert_allclose(m.response, exact, rtol=1e-8)
    np.testing.assert_allclose(m.coherence, 1.0, atol=1e-9)


def test_periodic_frf_errors():
    log = Log({"t": np.arange(100) * 1e-3, "u": np.ones(100), "y": np.ones(100)}, {}, "p.csv")
    with pytest.raises(IdentificationError, match="hold 0 whole period"):
        F.periodic_frf(log, "u", "y", 200)
    with pytest.raises(IdentificationError, match="excites no FFT line"):
        F.periodic_frf(log, "u", "y", 50)
    with pytest.raises(InputError, match="lines: found 1 to 40, expected FFT lines 1 to 25"):
        F.periodic_frf(log, "u", "y", 50, lines=[1, 40])


def test_h1_matches_discrete_response_and_coherence_closed_form():
    h = 1e-3
    numd, dend, _ = _discrete_system(h)
    numd = np.ravel(numd)
    rng = np.random.default_rng(2)
    u = rng.standard_normal(200_000)
    y0 = signal.lfilter(numd, dend, u)
    sigma = 0.02
    y = y0 + sigma * rng.standard_normal(u.size)
    log = Log({"t": np.arange(u.size) * h, "u": u, "y": y})
    frf = F.h1_frf(log, "u", "y", nperseg=4096, band=(1.0, 150.0), detrend="constant")
    assert frf.w_rad_s.min() >= 1.0 and frf.w_rad_s.max() <= 150.0
    z = np.exp(1j * frf.w_rad_s * h)
    exact = np.polyval(numd, z) / np.polyval(dend, z)
    # ~95 averages: random error of H1 ~ sqrt((1-coh)/(2 n coh)); coherence > 0.5 in the band
    err = np.abs(frf.response / exact - 1)
    assert np.median(err) < 0.02 and err.max() < 0.15
    # closed form coherence with white input (S_uu = 2 h for one-sided density of unit variance)
    coh_exact = np.abs(exact) ** 2 / (np.abs(exact) ** 2 + sigma**2)
    assert np.median(np.abs(frf.coherence - coh_exact)) < 0.02


def test_h1_errors():
    t = np.array([0, 1, 2, 4, 5, 6, 7, 8, 9, 10, 11, 12, 13, 14, 15, 16], float) * 1e-3
    log = Log({"t": t, "u": np.ones(16), "y": np.ones(16)}, {}, "h.csv")
    with pytest.raises(InputError, match="h.csv: column 't' is not uniformly sampled"):
        F.h1_frf(log, "u", "y")
    log = Log({"t": np.arange(1000) * 1e-3, "u": np.random.default_rng(0).standard_normal(1000),
               "y": np.zeros(1000)}, {}, "h.csv")
    with pytest.raises(InputError, match=r"band: found \[5, 1\] rad/s"):
        F.h1_frf(log, "u", "y", band=(5.0, 1.0))
    with pytest.raises(IdentificationError, match="no frequency line"):
        F.h1_frf(log, "u", "y", band=(1e5, 2e5))


def test_frf_from_file_or_log_dispatch(tmp_path):
    ws = np.array([10.0, 30.0])
    log = _dwell_log(ws)
    frf = F.frf_from_file_or_log(log)
    assert frf.metadata["method"] == "sine_dwell"
    p = write_frf(tmp_path / "g.csv", frf)
    back = F.frf_from_file_or_log(p)
    np.testing.assert_allclose(back.response, frf.response, rtol=1e-14)
    np.testing.assert_allclose(read_frf(p, validate=False).coherence, frf.coherence)
    with pytest.raises(InputError, match="no such file"):
        F.frf_from_file_or_log(tmp_path / "missing.csv")


def test_periodic_frf_detrend_removes_constant_speed_drift():
    # periodic response plus a constant-speed drift (a free shaft): the drift over each period
    # is removed exactly (y[next period start] - y[start]), the lines match the periodic part
    n, h = 500, 1e-3
    k = np.arange(n)
    lines = np.array([3, 7, 20])
    u1 = sum(np.cos(2 * np.pi * line * k / n) for line in lines)
    y1 = sum(0.5 / line * np.cos(2 * np.pi * line * k / n - 0.3) for line in lines)
    u = np.tile(u1, 4)
    y = np.tile(y1, 4) + 0.37 * np.arange(4 * n) * h
    log = Log({"t": np.arange(4 * n) * h, "u": u, "y": y})
    exact = 0.5 / lines * np.exp(-0.3j)
    frf = F.mean_periodic_frf(log, "u", "y", n, lines=lines, detrend=True)
    np.testing.assert_allclose(frf.response, exact, rtol=1e-10)
    raw = F.mean_periodic_frf(log, "u", "y", n, lines=lines)
    assert np.max(np.abs(raw.response / exact - 1)) > 0.1  # without it the ramp leaks into the lines

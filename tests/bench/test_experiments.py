"""Bench experiments: physics of the logs, identifiability, metadata, reproducibility.

The closed-loop FRF checks run on the shipped logs in data/logs/ (what every later
stage reads); `test_shipped_logs_are_current` makes sure they are the bench's output.
"""

import math
from pathlib import Path

import numpy as np
import pytest

from rsea_design.bench import FRF_AMPLITUDES_NM, default_rig, run_experiment, simulate_torque_loop
from rsea_design.errors import ConfigError
from rsea_design.io import read_log, write_log
from rsea_design.params import load_params

LOGS = Path(__file__).resolve().parents[2] / "data" / "logs"


def _frf(log):
    try:
        from rsea_design.identify.frf import sine_dwell_frf
    except ImportError:  # private check: projection on exp(-j w t) over each settled segment
        sine_dwell_frf = None
    if sine_dwell_frf is not None:
        f = sine_dwell_frf(log)
        return f.w_rad_s, f.response
    md = log.metadata
    w = np.array(md["dwell_w_rad_s"].split(), float)
    st = np.array(md["dwell_start_s"].split(), float)
    en = np.array(md["dwell_end_s"].split(), float)
    t, u, y = log["t"], log["tau_d"], log["tau_o"]
    g = []
    for wi, a, b in zip(w, st, en):
        m = (t >= a - 1e-9) & (t < b - 1e-9)
        e = np.exp(-1j * wi * t[m])
        g.append(np.sum(y[m] * e) / np.sum(u[m] * e))
    return w, np.array(g)


@pytest.fixture(scope="module")
def shipped_frfs():
    out = {}
    for a in FRF_AMPLITUDES_NM:
        w, g = _frf(read_log(LOGS / f"closed_loop_frf_{a:.1f}Nm.csv"))
        out[a] = g
    return w, out


def test_frf_metadata_contract():
    log = read_log(LOGS / "closed_loop_frf_0.4Nm.csv")
    md = log.metadata
    assert md["input"] == "tau_d" and md["output"] == "tau_o" and float(md["amplitude_Nm"]) == 0.4
    n = [len(md[k].split()) for k in ("dwell_w_rad_s", "dwell_start_s", "dwell_end_s")]
    assert n[0] == n[1] == n[2] >= 20
    w = np.array(md["dwell_w_rad_s"].split(), float)
    st = np.array(md["dwell_start_s"].split(), float)
    en = np.array(md["dwell_end_s"].split(), float)
    periods = (en - st) * w / (2 * math.pi)
    assert np.allclose(periods, np.round(periods), atol=1e-6)     # whole number of periods
    assert w[0] <= 2.0 and w[-1] >= 400.0
    assert md["experiment"] == "closed_loop_frf" and md["actuator"] == "kong2012_crsea"


def test_closed_loop_frf_is_0dB_at_low_frequency(shipped_frfs):
    # [TMECH12] Fig. 9: near 0 dB at low frequency; the issue: within 0.5 dB
    w, frfs = shipped_frfs
    low = w <= 5.0
    for a, g in frfs.items():
        assert np.all(np.abs(20 * np.log10(np.abs(g[low]))) < 0.5), a


def test_closed_loop_frf_differs_with_amplitude_at_high_frequency(shipped_frfs):
    # saturation (2.29 N m stall torque; [TMECH12]: at 1 N m from about 180 rad/s): up to 200 rad/s
    # the 0.2 and 1 N m FRFs agree within 0.1 dB (the ideal worm's G_RO = 1), from 250 rad/s the
    # 1 N m FRF is >= 2 dB below 0.2 N m's and the gap grows with frequency (measured on the shipped
    # logs: 2.3, 6.4, 10.6 dB at 252, 318, 400 rad/s)
    w, frfs = shipped_frfs
    d = 20 * np.log10(np.abs(frfs[0.2])) - 20 * np.log10(np.abs(frfs[1.0]))
    assert np.all(np.abs(d[w <= 201]) < 0.1)
    high = w > 240
    assert np.all(d[high] > 2.0) and np.all(np.diff(d[high]) > 0)


def _paper_q_pointwise_margin(w, frfs):
    s = 1j * w
    q = 2500 / (s**2 + 70.5 * s + 2500)
    env = np.max([np.abs(g - 1) for g in frfs.values()], axis=0)
    m = -20 * np.log10(np.abs(q) * env)
    return float(m.min()), float(w[np.argmin(m)])


def test_paper_q_pointwise_margin_is_set_by_saturation(shipped_frfs):
    # Q(s) = 2500/(s^2 + 70.5 s + 2500) [TMECH12]: pointwise robust-stability margin
    # min_w -20 log10(|Q| max_i |G_i - 1|). On the ideal worm G_i stays within 0.1 dB of 1 up to
    # the saturation onset, so the binding point is at or above it (>= 200 rad/s), where |Q| is
    # below 0.04: the margin is far above the paper's 15-18 dB (measured 31.5 dB at 252 rad/s)
    w, frfs = shipped_frfs
    margin, at = _paper_q_pointwise_margin(w, frfs)
    assert at >= 200.0
    assert 25.0 <= margin <= 35.0


@pytest.mark.xfail(strict=True, reason="[TMECH12] Fig. 10b's 15-18 dB is not reproduced on the "
                   "nominal bench: 31.5 dB (data/logs/README.md, benchmarks/search_crsea_rig.py)")
def test_paper_q_pointwise_margin_is_15_to_18_dB(shipped_frfs):
    w, frfs = shipped_frfs
    assert 15.0 <= _paper_q_pointwise_margin(w, frfs)[0] <= 18.0


def test_spring_log_identifies_k_to_1_percent():
    # least squares of tau_o on the encoder deflection theta_m/N_W - N_S theta_h: slope N_S k
    log = read_log(LOGS / "spring.csv")
    p = load_params("kong2012_crsea")
    defl = log["theta_m"] / p.n_worm - p.n_spur * log["theta_h"]
    slope = np.polyfit(defl, log["tau_o"], 1)[0]
    k = slope / p.n_spur
    assert k == pytest.approx(float(log.metadata["truth_spring_k_Nm_per_rad"]), rel=0.01)


def test_inertia_log_identifies_the_effective_inertia():
    # periodic multisine: theta/tau = -1/(J w^2) on the excited lines (independent numpy FFT)
    log = read_log(LOGS / "inertia.csv")
    n = int(log.metadata["period_samples"])
    T = log.sample_time_s
    th = log["theta_m"][n:]
    # the free shaft drifts at a constant speed (initial condition): remove the ramp
    drift = np.mean(th[n:] - th[:-n]) / n
    th = (th - drift * np.arange(th.size)).reshape(-1, n)
    tau = log["tau_m"][n:].reshape(-1, n)
    U, Y = np.fft.rfft(tau, axis=1).mean(0), np.fft.rfft(th, axis=1).mean(0)
    w = 2 * np.pi * np.fft.rfftfreq(n, T)
    lines = np.abs(U) > 0.1 * np.abs(U).max()
    lines &= (w > 30) & (w < 200)
    j = np.median(np.real(-U[lines] / (Y[lines] * w[lines] ** 2)))
    assert j == pytest.approx(float(log.metadata["truth_extended_inertia_kg_m2"]), rel=0.05)


def test_friction_log_recovers_the_friction_law():
    # steady-state speed per torque level: tau = a1 + a2 sgn(w) + a3 w on each branch
    log = read_log(LOGS / "friction.csv")
    md = log.metadata
    dt = log.sample_time_s
    n_level = int(round(float(md["level_duration_s"]) / dt))
    tau = log["tau_m"].reshape(-1, n_level)
    th = log["theta_m"].reshape(-1, n_level)
    tail = n_level // 3
    speed = (th[:, -1] - th[:, -tail]) / ((tail - 1) * dt)
    lev = tau[:, -1]
    fits = {}
    for sgn in (1, -1):
        m = speed * sgn > 1.0
        a3, c = np.polyfit(speed[m], lev[m], 1)
        fits[sgn] = (a3, c)
    a3 = 0.5 * (fits[1][0] + fits[-1][0])
    a1 = 0.5 * (fits[1][1] + fits[-1][1])
    a2 = 0.5 * (fits[1][1] - fits[-1][1])
    assert a1 == pytest.approx(float(md["truth_friction_a1_Nm"]), rel=0.02)
    assert a2 == pytest.approx(float(md["truth_friction_a2_Nm"]), rel=0.03)
    assert a3 == pytest.approx(float(md["truth_friction_a3_Nm_s_per_rad"]), rel=0.02)


def test_logged_angles_are_encoder_multiples():
    # in memory: exact multiples of 2 pi / counts (noise is added before the quantizer)
    log = run_experiment("friction", level_s=0.2)
    step = 2 * math.pi / default_rig("rsea").encoder_counts_per_rev
    c = log["theta_m"] / step
    assert np.max(np.abs(c - np.round(c))) < 1e-9
    assert np.unique(np.round(c)).size > 100          # the shaft did turn
    # the shipped file: multiples up to the 7 significant digits it is written with
    log = read_log(LOGS / "friction.csv")
    th = log["theta_m"]
    q = step * np.round(th / step)
    ulp7 = 10.0 ** (np.floor(np.log10(np.maximum(np.abs(th), 1e-30))) - 6)
    assert np.all(np.abs(th - q) <= 0.5 * ulp7 + 1e-12)


def test_same_seed_same_bytes_other_seed_other_bytes(tmp_path):
    a = write_log(tmp_path / "a.csv", run_experiment("spring", seed=3, cycles=1, period_s=2.0), digits=7)
    b = write_log(tmp_path / "b.csv", run_experiment("spring", seed=3, cycles=1, period_s=2.0), digits=7)
    c = write_log(tmp_path / "c.csv", run_experiment("spring", seed=4, cycles=1, period_s=2.0), digits=7)
    assert a.read_bytes() == b.read_bytes()
    assert a.read_bytes() != c.read_bytes()


def test_walking_log_columns_and_tracking():
    log = read_log(LOGS / "walking.csv")
    for c in ("t", "theta_h", "contact", "grf", "tau_d", "tau_o", "tau_m", "theta_m"):
        assert c in log
    assert set(np.unique(log["contact"])) == {0.0, 1.0}
    assert "synthesized" in log.metadata["grf_note"]
    err = log["tau_o"] - log["tau_d"]
    # a working loop: RMS error well below the RMS desired torque
    assert np.sqrt(np.mean(err**2)) < 0.5 * np.sqrt(np.mean(log["tau_d"] ** 2))


@pytest.mark.parametrize("call, match", [
    (lambda: run_experiment("frictoin"), "did you mean 'friction'"),
    (lambda: run_experiment("spring", amplitude=1.0), "unknown option 'amplitude'"),
    (lambda: run_experiment("friction", params="kong2012_crsea"), "runs the rsea actuator"),
    (lambda: run_experiment("spring", rig=default_rig("rsea")), "needs a crsea rig"),
    (lambda: run_experiment("closed_loop_frf", amplitude_Nm=-1.0), "amplitude_Nm: found -1.0"),
    (lambda: run_experiment("spring", seed=-2), "seed: found -2"),
])
def test_bad_experiment_requests(call, match):
    with pytest.raises(ConfigError, match=match):
        call()


def test_simulate_torque_loop_with_paper_q():
    # the Q loop around the PID: steady-state tracking of a step, and the input checks
    p = load_params("kong2012_crsea")
    rig = default_rig("crsea")
    T = rig.sample_time_s
    # Q(s) = 2500/(s^2 + 70.5 s + 2500) discretized by pole-zero matching (zeros at -1, DC matched)
    poles = np.roots([1, 70.5, 2500])
    den = np.real(np.poly(np.exp(poles * T)))
    num = np.array([1.0, 2.0, 1.0])
    num *= np.polyval(den, 1.0) / np.polyval(num, 1.0)
    log = simulate_torque_loop(p, rig, np.full(2000, 0.5), q=(num, den))
    assert abs(np.mean(log["tau_o"][-500:]) - 0.5) < 0.01
    with pytest.raises(ConfigError, match="poles on or outside the unit circle"):
        simulate_torque_loop(p, rig, np.zeros(10), q=([1.0], [1.0, -1.5]))
    with pytest.raises(ConfigError, match="theta_s has 5 samples, expected 10"):
        simulate_torque_loop(p, rig, np.zeros(10), theta_s=np.zeros(5))
    with pytest.raises(ConfigError, match="expected 'crsea'"):
        simulate_torque_loop(p, default_rig("rsea"), np.zeros(10))


def test_ie_scale_changes_the_loop():
    p = load_params("kong2012_crsea")
    t = np.arange(1000) * 1e-3
    tau_d = 0.5 * np.sin(60 * t)
    a = simulate_torque_loop(p, tau_d=tau_d, ie_scale=1.0)
    b = simulate_torque_loop(p, tau_d=tau_d, ie_scale=0.5)
    assert not np.array_equal(a["tau_m"], b["tau_m"])


def test_paper_pid_needs_the_worm_friction_inertia_at_1kHz():
    # documented in data/logs/README.md: on default_rig("crsea_1khz") with mu = 0 (J = I_E) the
    # sampled loop of the paper's gains is unstable in the linearization (|z| = 1.18); on the
    # nonlinear bench the motor saturation bounds it to a limit cycle, several times the ripple
    # of that rig's mu = 0.2
    p = load_params("kong2012_crsea")
    rig = default_rig("crsea_1khz")
    tau_d = np.full(3000, 0.3)
    ok = simulate_torque_loop(p, rig, tau_d=tau_d)["tau_o"][-1000:]
    bad = simulate_torque_loop(p, rig, tau_d=tau_d, mu=0.0)["tau_o"][-1000:]
    assert abs(ok.mean() - 0.3) < 0.01
    assert bad.std() > 3 * ok.std()


def test_paper_pid_holds_on_the_ideal_worm_at_4kHz():
    # the shipped rig (default_rig("crsea"), 4 kHz, mu = 0): the same 0.3 N m step settles on the
    # ideal worm with a ripple below a third of the 1 kHz rig's at its stabilizing mu = 0.2
    # (measured: 0.0020 against 0.0133 N m RMS)
    p = load_params("kong2012_crsea")
    tau_d = np.full(3000, 0.3)
    new = simulate_torque_loop(p, tau_d=tau_d)["tau_o"][-1000:]
    old = simulate_torque_loop(p, default_rig("crsea_1khz"), tau_d=np.full(750, 0.3))["tau_o"][-250:]
    assert abs(new.mean() - 0.3) < 0.01
    assert new.std() < old.std() / 3

"""Discretization: MATLAB-matched c2d (golden value), Tustin, ZOH, SOS, discrete PID."""

from __future__ import annotations

import math

import control
import numpy as np
import pytest
import scipy.signal

from rsea_design.errors import ConfigError, SynthesisError
from rsea_design.synthesis.closed_loop import PidGains
from rsea_design.controller.sos import scipy_sos, to_sos
from rsea_design.synthesis.discretize import (c2d, c2d_matched, discretize_pid, freq_response_z,
                                              max_mismatch_db)


def test_matched_golden_value_matlab():
    # MATLAB: c2d(tf(11,[1 1 0]), 0.1, 'matched') = 0.052339 (z+1)/((z-1)(z-0.9048)); 5 digits
    num, den = c2d_matched([11.0], [1.0, 1.0, 0.0], 0.1)
    assert num == pytest.approx([0.052339, 0.052339], abs=5e-7)
    zeros, poles = np.roots(num), np.sort(np.roots(den))
    assert zeros == pytest.approx([-1.0], abs=1e-12)
    assert poles == pytest.approx([math.exp(-0.1), 1.0], abs=1e-12)
    assert round(math.exp(-0.1), 4) == 0.9048


def test_python_control_matched_differs_from_golden():
    # documents why we do not rely on python-control's 'matched' (0.10.2 fails on s = 0 poles)
    try:
        sysd = control.sample_system(control.tf(11, [1, 1, 0]), 0.1, method="matched")
        got = np.asarray(sysd.num[0][0], float)
        ok = len(got) == 2 and np.allclose(got / sysd.den[0][0][0], 0.052339, atol=5e-7)
    except Exception:  # noqa: BLE001 - any failure of the third-party routine counts as "differs"
        ok = False
    assert not ok


def test_matched_closed_form_without_integrator():
    # (s+2)/((s+1)(s+2)), T = 0.1: zero/pole at e^-0.2 cancel, no z = -1 zero (n - m - 1 = 0),
    # DC gain 1 -> K = 1 - e^-0.1 (closed form)
    num, den = c2d_matched([1.0, 2.0], [1.0, 3.0, 2.0], 0.1)
    h1 = np.polyval(num, 1.0) / np.polyval(den, 1.0)
    assert h1 == pytest.approx(1.0, rel=1e-9)   # the e^-0.2 pole and zero cancel numerically
    assert num[0] == pytest.approx(1 - math.exp(-0.1), rel=1e-12)
    assert len(num) == 2
    # third order, no zeros: two zeros at z = -1 (strictly proper), DC matched
    num3, den3 = c2d_matched([6.0], [1.0, 6.0, 11.0, 6.0], 0.01)
    assert np.roots(num3) == pytest.approx([-1.0, -1.0], abs=1e-6)
    assert np.polyval(num3, 1.0) / np.polyval(den3, 1.0) == pytest.approx(1.0, rel=1e-9)


def test_tustin_prewarp_and_zoh_against_scipy():
    num, den = [2500.0], [1.0, 70.5, 2500.0]
    # Tustin with prewarp at 50 rad/s: independent: scipy bilinear with fs' = w/(2 tan(wT/2))
    ts, wp = 1e-3, 50.0
    nz, dz = c2d(num, den, ts, "tustin", prewarp_rad_s=wp)
    fs = wp / (2 * math.tan(wp * ts / 2))
    bz, az = scipy.signal.bilinear(num, den, fs=fs)
    np.testing.assert_allclose(nz, bz / az[0], rtol=1e-9, atol=1e-15)
    # prewarped: exact magnitude at 50 rad/s (1e-9)
    hc = abs(2500 / ((50j) ** 2 + 70.5 * 50j + 2500))
    assert abs(freq_response_z(nz, dz, ts, [wp])[0]) == pytest.approx(hc, rel=1e-9)
    # ZOH against scipy cont2discrete
    nz, dz = c2d(num, den, ts, "zoh")
    b, a, _ = scipy.signal.cont2discrete((num, den), ts, method="zoh")
    np.testing.assert_allclose(np.trim_zeros(nz, "f"), np.trim_zeros(b.ravel() / a[0], "f"), rtol=1e-7)


@pytest.mark.parametrize("method", ["matched", "tustin", "zoh"])
@pytest.mark.parametrize("q", [([2500.0], [1.0, 70.5, 2500.0]),
                               ([240499.3], [1.0, 70.74, 7541.97, 240499.3])])
def test_discrete_q_within_half_db_to_tenth_nyquist(method, q):
    # issue: discrete and continuous Q agree within 0.5 dB up to one tenth of Nyquist
    ts = 1e-3
    nz, dz = c2d(*q, ts, method)
    assert max_mismatch_db(*q, nz, dz, ts, 0.1 * math.pi / ts) < 0.5


def test_sos_equals_transfer_function():
    ts = 1e-3
    for q in (([2500.0], [1.0, 70.5, 2500.0]), ([240499.3], [1.0, 70.74, 7541.97, 240499.3]),
              ([1.5e7], [1.0, 66.3, 11707.0, 480285.0, 1.5e7])):
        nz, dz = c2d(*q, ts)
        sos = to_sos(nz, dz)
        assert len(sos) == (len(dz) - 1 + 1) // 2
        x = np.random.default_rng(0).standard_normal(300)
        b = np.r_[np.zeros(len(dz) - len(nz)), nz]
        # the sections run by sosfilt (DF2T, as the firmware) against lfilter on the whole filter
        # (z^-1 form, the independent reference): a dropped delay shifts the output; 1e-12
        np.testing.assert_allclose(scipy.signal.sosfilt(scipy_sos(sos), x),
                                   scipy.signal.lfilter(b, dz, x), atol=1e-12)


def test_discrete_pid_closed_form():
    d = discretize_pid(PidGains(5.0, 25.0, 0.25), 1e-3)
    # backward Euler: q0 = KP + KI T + KD/T, q1 = -KP - 2 KD/T, q2 = KD/T
    assert (d.q0, d.q1, d.q2) == pytest.approx((5 + 0.025 + 250, -5 - 500, 250))
    assert type(d).from_json(d.to_json()) == d


def test_discretize_bad_input():
    with pytest.raises(ConfigError, match="sample time: found -0.1"):
        c2d_matched([1.0], [1.0, 1.0], -0.1)
    with pytest.raises(ConfigError, match="did you mean 'matched'"):
        c2d([1.0], [1.0, 1.0], 0.1, "mached")
    with pytest.raises(SynthesisError, match="improper"):
        c2d_matched([1.0, 0.0, 0.0], [1.0, 1.0], 0.1)
    with pytest.raises(SynthesisError, match="improper"):
        to_sos([1.0, 2.0, 3.0], [1.0, 0.5])


def test_discrete_pid_with_derivative_filter_matches_recursion():
    # the filter form C(z) = (q0 + q1 z^-1 + q2 z^-2)/(1 - (1+a) z^-1 + a z^-2) equals the
    # firmware recursion (bench/sim.py) sample by sample, 1e-9
    pid = PidGains(5.0, 25.1, 0.251)
    T, wd = 1e-3, 300.0
    d = discretize_pid(pid, T, wd)
    a = math.exp(-wd * T)
    e = np.random.default_rng(1).standard_normal(200)
    i = dd = e1 = 0.0
    u = []
    for ek in e:
        dd = a * dd + (1 - a) * (ek - e1) / T
        i = i + T * ek
        e1 = ek
        u.append(pid.KP * ek + pid.KI * i + pid.KD * dd)
    np.testing.assert_allclose(scipy.signal.lfilter(d.num_z, d.den_z, e), u, rtol=1e-9, atol=1e-9)
    with pytest.raises(ConfigError, match="derivative filter cut-off"):
        discretize_pid(pid, T, -1.0)

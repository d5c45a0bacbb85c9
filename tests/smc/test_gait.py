"""Walking input: phase detection on real forces, contact flags, desired torque, bad gait logs."""

from pathlib import Path

import numpy as np
import pytest

from rsea_design.errors import InputError
from rsea_design.io import Log
from rsea_design.smc import gait

ROOT = Path(__file__).resolve().parents[2]
FUKUCHI = ROOT / "data/real/gait/fukuchi2018"
YOUNG = ROOT / "data/real/gait/gaitprint/healthy_young.csv"


@pytest.mark.parametrize("trial,speed", [("T05", 1.30), ("T06", 1.49), ("T07", 1.69)])
def test_force_phase_detection_on_real_treadmill_forces(trial, speed):
    t, one, both = gait.read_fukuchi_grf(FUKUCHI / f"WBDS04walk{trial}grf.txt")
    bw = gait.estimate_body_weight(both, one)
    # the same subject on three trials: body weight estimates agree within 2 % (one person),
    # and lie in the adult range 400..1000 N
    assert 400 < bw < 1000
    _, one_ref, both_ref = gait.read_fukuchi_grf(FUKUCHI / "WBDS04walkT06grf.txt")
    bw_ref = gait.estimate_body_weight(both_ref, one_ref)
    assert abs(bw / bw_ref - 1) < 0.02
    st = gait.stance_from_force(one, bw, 0.05, min_phase_samples=15)
    hs = np.flatnonzero(np.diff(st) == 1)
    strides = np.diff(hs) / 300.0
    # healthy treadmill walking at 1.3-1.7 m/s: stride 0.9-1.2 s, stance 55-65 % of the cycle
    # (Perry & Burnfield, Gait Analysis, 2010: stance about 60 %); 30 s hold 25-35 strides
    assert 25 <= len(hs) <= 36
    assert 0.85 < np.median(strides) < 1.2
    assert 0.53 < st.mean() < 0.66


def test_contact_flag_phase_and_likelihood():
    walk = gait.walk_from_log(gait.read_gait(YOUNG), 1e-3, duration_s=10.0)
    # GaitPrint SOURCE.md: stride about 1.13 s, stance about 60 %
    strides = np.diff(walk.heel_strikes) * 1e-3
    assert np.allclose(np.median(strides), 1.13, atol=0.03)
    assert 0.55 < walk.stance.mean() < 0.68
    l_st = gait.phase_likelihood(walk.t, walk.stance, 0.05)
    assert np.all((l_st >= 0) & (l_st <= 1))
    # smooth: no jump larger than the smoothstep's peak slope 1.5/transition * T
    assert np.max(np.abs(np.diff(l_st))) <= 1.5 / 0.05 * 1e-3 + 1e-9
    # settled away from transitions
    i = walk.heel_strikes[2] + 200
    assert l_st[i] == pytest.approx(1.0)


def test_profile_torque_shape_fig8():
    walk = gait.walk_from_log(gait.read_gait(YOUNG), 1e-3, duration_s=6.0)
    tau = gait.profile_torque(walk, 0.5, 1.0, 0.8)
    hs, to = walk.heel_strikes[1], walk.toe_offs[walk.toe_offs > walk.heel_strikes[1]][0]
    nxt = walk.heel_strikes[2]
    # flexion just after heel strike, flexion then extension in swing; peak = amplitude
    assert tau[hs:to].max() == pytest.approx(0.5, rel=1e-3)
    sw = tau[to:nxt]
    assert sw.max() == pytest.approx(1.0, rel=1e-2)
    assert sw.min() == pytest.approx(-0.8, rel=1e-2)
    assert np.argmax(sw) < np.argmin(sw)


def test_winter_segments_and_fictitious_gain():
    s = gait.winter_segments(70.0, 1.75)
    # Winter (2009) Table 4.1: thigh 0.100 M, leg + foot 0.061 M
    assert s.thigh_mass_kg == pytest.approx(7.0)
    assert s.shank_foot_mass_kg == pytest.approx(0.061 * 70)
    walk = gait.walk_from_log(gait.read_gait(YOUNG), 1e-3, duration_s=6.0)
    tau = gait.fictitious_gain_torque(walk, s, 1.5, 20.0)
    # (K-1)/K has DC gain (a-1)/a = 1/3: a constant tau_knee maps to a third of it
    const = gait.Walk(walk.t, np.full_like(walk.t, 0.3), np.zeros_like(walk.t),
                      np.zeros_like(walk.t), walk.heel_strikes, walk.toe_offs)
    tc = gait.fictitious_gain_torque(const, s, 1.5, 20.0)
    expect = s.shank_foot_mass_kg * 9.81 * s.shank_foot_com_m * np.sin(0.3) / 3
    assert tc[-1] == pytest.approx(expect, rel=1e-6)
    assert np.all(np.isfinite(tau)) and np.ptp(tau) > 0.1


def _log(n=2000, **cols):
    t = np.arange(n) * 5e-3
    base = {"t": t, "theta_h": 0.5 * np.sin(2 * np.pi * t)}
    base.update({k: v(t) for k, v in cols.items()})
    return Log(columns=base, source="walk.csv")


def test_gait_without_grf_or_contact():
    with pytest.raises(InputError, match="walk.csv: needs a column 'grf'.*or 'contact'"):
        gait.walk_from_log(_log(), 1e-3)


def test_body_weight_above_every_sample():
    grf = lambda t: 600 * (np.sin(2 * np.pi * t) > 0)  # noqa: E731
    with pytest.raises(InputError, match=r"column 'grf': no sample exceeds the stance threshold "
                                         r"3500.0 N .*body weight 70000"):
        gait.walk_from_log(_log(grf=grf), 1e-3, body_weight_N=70000.0)


def test_gait_log_shorter_than_two_strides():
    contact = lambda t: (np.sin(2 * np.pi * t) > 0).astype(float)  # noqa: E731
    with pytest.raises(InputError, match=r"walk.csv: 1 whole stride\(s\) found .*expected at least 2"):
        gait.walk_from_log(_log(n=400, contact=contact), 1e-3)

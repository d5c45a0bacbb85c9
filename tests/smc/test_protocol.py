"""[JMD11]'s own protocol on the bench (rsea_design.smc.protocol, issue 25)."""

from __future__ import annotations

import math
from pathlib import Path

import numpy as np
import pytest

from rsea_design.errors import ConfigError, InputError
from rsea_design.params import load_params
from rsea_design.smc import gait
from rsea_design.smc.config import SmcConfig
from rsea_design.study.schema import load_study
from rsea_design.smc.design import prepare
from rsea_design.smc.protocol import run_protocol, time_stretch

ROOT = Path(__file__).resolve().parents[2]
STUDY = ROOT / "studies" / "bae2011_rsea_smc.yaml"
COLS = ("thigh_pitch_rt_deg", "shank_pitch_rt_deg", "contact_rt", "thigh_pitch_lt_deg",
        "shank_pitch_lt_deg", "contact_lt")


def _gaitprint(path, period=1.2, amp_deg=20.0, seconds=6.0):
    """A GaitPrint-like file whose thighs swing +-amp in antiphase, shanks vertical: at each
    heel strike the leading thigh is at +amp and the trailing at -amp, so each step is
    2 l_thigh sin(amp) (closed form)."""
    t = np.arange(0, seconds, 0.005)
    ph = 2 * np.pi * t / period
    rt, lt = amp_deg * np.cos(ph), amp_deg * np.cos(ph + np.pi)
    c_rt = ((t % period) < 0.6 * period) * 1000.0
    c_lt = (((t + period / 2) % period) < 0.6 * period) * 1000.0
    data = np.column_stack([t, rt, 0 * t, c_rt, lt, 0 * t, c_lt])
    np.savetxt(path, data, delimiter=",", header="time," + ",".join(COLS), comments="")
    return path


def test_walk_speed_is_the_stride_of_the_leg_geometry(tmp_path):
    seg = gait.winter_segments(66.3, 1.70)
    v = gait.walk_speed_m_s(_gaitprint(tmp_path / "g.csv"), "rt", seg)
    # two steps of 2 l_T sin(20 deg) per 1.2 s stride; l_T = 0.245 H (Winter Table 4.1)
    expect = 4 * 0.245 * 1.70 * math.sin(math.radians(20.0)) / 1.2
    assert v == pytest.approx(expect, rel=0.01)


def test_walk_speed_needs_the_pitch_columns(tmp_path):
    p = tmp_path / "g.csv"
    p.write_text("time,knee_flexion_rt_deg,contact_rt\n0,1,0\n", encoding="utf-8")
    with pytest.raises(InputError, match="walk_speed_km_h"):
        gait.walk_speed_m_s(p, "rt", gait.winter_segments(66.3, 1.70))


def test_stretch_time_slows_the_walk_and_keeps_the_angles(tmp_path):
    log = gait.read_gait(ROOT / "data/real/gait/gaitprint/healthy_young.csv")
    slow = gait.stretch_time(log, 2.5)
    assert np.allclose(slow["t"], 2.5 * np.asarray(log["t"]))
    assert np.array_equal(slow["theta_h"], log["theta_h"])


def test_a_time_stretch_beyond_the_limit_is_a_config_error():
    cfg = load_study(STUDY).smc
    cfg = cfg.model_copy(update={"protocol": cfg.protocol.model_copy(
        update={"walk_speed_km_h": 4.0, "speed_km_h": 0.1})})
    with pytest.raises(ConfigError, match="smc.protocol.speed_km_h"):
        time_stretch(cfg, "unused.csv")


def test_protocol_section_is_validated():
    base = {"gait": {"file": "x.csv"}}
    with pytest.raises(ValueError, match="phi_fixed_rad_s"):
        SmcConfig.model_validate({**base, "protocol": {"swing_ratio": 0.7}})
    with pytest.raises(ValueError, match="swing_ratio"):
        SmcConfig.model_validate({**base, "protocol": {"phi_fixed_rad_s": 3.5, "swing_ratio": 1.2}})


@pytest.mark.slow
def test_the_papers_protocol_on_a_short_walk():
    cfg = load_study(STUDY).smc
    cfg = cfg.model_copy(update={"gait": cfg.gait.model_copy(update={"duration_s": 5.0})})
    params = load_params("bae2011_rsea")
    prep = prepare(cfg, params)
    r = run_protocol(prep, (0.9, 0.9, 0.1), params)
    # the paper's direction (sec. 4.2): a thinner swing layer cuts the swing error, and the
    # stance layer, unchanged, leaves stance within a few per cent
    for fx, vr in ((r.fixed, r.varying), (r.slowed_fixed, r.slowed_varying)):
        assert vr.rms_error_Nm["swing"] < 0.9 * fx.rms_error_Nm["swing"]
        assert vr.rms_error_Nm["stance"] == pytest.approx(fx.rms_error_Nm["stance"], rel=0.05)
    # Fig. 6: plain sgn chatters more than the layer on the output torque and the motor command
    by = {s.law: s for s in r.sine}
    assert by["sgn"].chatter_Nm > 2 * by["fixed layer"].chatter_Nm
    assert by["sgn"].input_chatter_Nm > 2 * by["fixed layer"].input_chatter_Nm
    # the gap to Table 2: tau error = k x motor-angle error, so a spring twice as stiff about
    # doubles the errors (the angle error is set by the layer, Phi/lambda)
    k0, k1 = r.gap_k_Nm_per_rad[:2]
    assert k1 == 2 * k0
    for ph in ("swing", "stance"):
        ratio = r.gap_trials[1].rms_error_Nm[ph] / r.gap_trials[0].rms_error_Nm[ph]
        assert 1.6 < ratio < 2.4, (ph, ratio)
    assert r.time_stretch == pytest.approx(r.walk_speed_km_h / 1.5)

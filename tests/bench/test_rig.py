"""Rig building blocks and the physics of the plant substeps (closed forms as references)."""

import math

import numpy as np
import pytest

from rsea_design.bench import RigSpec, default_rig, delay_line, lag_step, plant_params, plant_sample, quantizer
from rsea_design.errors import ConfigError
from rsea_design.models.friction import zero_input_speed
from rsea_design.params import load_params


def test_rigspec_json_round_trip():
    for act in ("rsea", "crsea"):
        r = default_rig(act)
        assert RigSpec.from_json(r.to_json()) == r


@pytest.mark.parametrize("field, value, match", [
    ("sample_time_s", 0.0, "sample_time_s: found 0.0, expected > 0"),
    ("plant_substeps", 2.5, "plant_substeps: found 2.5, expected an integer"),
    ("delay_samples", -1, "delay_samples: found -1"),
    ("worm_mu_true", -0.1, "worm_mu_true"),
])
def test_rigspec_rejects_bad_values(field, value, match):
    with pytest.raises(ConfigError, match=match):
        RigSpec(actuator="crsea", **{field: value})


def test_rigspec_rejects_unknown_actuator():
    with pytest.raises(ConfigError, match="expected one of"):
        default_rig("sea")


def test_quantizer_takes_only_multiples_of_the_encoder_step():
    # step 2 pi / 2000; every output is an integer multiple, and the nearest one
    q = quantizer(2000)
    step = 2 * math.pi / 2000
    x = np.random.default_rng(3).uniform(-20, 20, 500)
    y = np.array([float(q(v)) for v in x])
    counts = y / step
    assert np.allclose(counts, np.round(counts), atol=1e-9)
    assert np.all(np.abs(y - x) <= step / 2 + 1e-12)


def test_lag_step_is_exact_first_order():
    # closed form of tau dy/dt = u - y for a unit step: 1 - exp(-t/tau)
    f = lag_step(2e-3, 1e-4)
    y = 0.0
    for _ in range(30):
        y = float(f(y, 1.0))
    assert y == pytest.approx(1 - math.exp(-30 * 1e-4 / 2e-3), rel=1e-12)


def test_delay_line_delays_by_n():
    d = delay_line(3)
    buf = np.zeros(3)
    out = []
    for k in range(1, 8):
        y, buf = d(buf, float(k))
        out.append(float(y))
    assert out == [0, 0, 0, 1, 2, 3, 4]


def _run_plant(rig, params, u, n, free_output=True, x0=(0.0, 0.0), i0=0.0):
    G = plant_sample(rig)
    p = plant_params(params, rig, free_output=free_output)
    if rig.actuator == "crsea" and free_output:
        p[4] = 0.0
    x, i = np.array(x0, float), i0
    xs = []
    for _ in range(n):
        x, i = G(x, i, u, 0.0, p)
        x = np.asarray(x).ravel()
        xs.append(x.copy())
    return np.array(xs)


def test_rsea_turns_under_zero_input_at_the_closed_form_speed():
    # [JMD11]: a1 > a2, so with tau_M = 0 the free motor settles where a1 - a2 + a3 w = 0
    p = load_params("bae2011_rsea")
    rig = default_rig("rsea")
    xs = _run_plant(rig, p, 0.0, 2000)        # 2 s = 14 mechanical time constants I/a3
    w_ref = zero_input_speed(p.friction_a1_Nm, p.friction_a2_Nm, p.friction_a3_Nm_s_per_rad)
    assert w_ref == pytest.approx(-(1.509 - 0.9572) / 0.1414)
    assert xs[-1, 1] == pytest.approx(w_ref, rel=1e-6)   # semi-implicit step: exact fixed point


def test_stuck_rsea_stays_stuck_while_net_torque_within_coulomb_level():
    # stick-slip: at rest and |tau - a1| <= a2 -> exactly at rest; beyond a2 it slips
    p = load_params("bae2011_rsea")
    rig = default_rig("rsea")
    a1, a2 = p.friction_a1_Nm, p.friction_a2_Nm
    for tau in (a1 + 0.95 * a2, a1 - 0.95 * a2, a1):
        # the shaft torque starts at the command (at tau = 0 the RSEA would turn by itself)
        xs = _run_plant(rig, p, tau, 300, i0=tau)
        assert np.all(xs[:, 1] == 0.0) and np.all(xs[:, 0] == 0.0)
    xs = _run_plant(rig, p, a1 + 1.05 * a2, 300, i0=a1)
    assert xs[-1, 1] > 0


def test_stuck_crsea_motor_stays_stuck_while_abs_tau_le_a2():
    # cRSEA motor-side friction has no bias (a1 = 0): stuck while |tau| <= a2
    p = load_params("kong2012_crsea")
    rig = default_rig("crsea")
    a2 = rig.motor_friction_a2_Nm
    for tau in (0.9 * a2, -0.9 * a2):
        assert np.all(_run_plant(rig, p, tau, 200)[:, 1] == 0.0)
    assert _run_plant(rig, p, -1.2 * a2, 200)[-1, 1] < 0


def test_torque_saturation_limits_the_acceleration():
    # a 10 N m command on the free cRSEA accelerates at most tau_max / J_eff
    p = load_params("kong2012_crsea")
    rig = default_rig("crsea")
    xs = _run_plant(rig, p, 10.0, 50)
    from rsea_design.models.worm import worm_amplification
    a = float(worm_amplification(p.worm_angle_rad, rig.worm_mu_true, p.worm_radius_ratio))
    j = p.worm_wheel_inertia_kg_m2 / (p.n_worm * a) + p.motor_inertia_kg_m2
    acc = (xs[-1, 1] - xs[-2, 1]) / rig.sample_time_s
    assert acc == pytest.approx((rig.torque_limit_Nm - rig.motor_friction_a2_Nm) / j, rel=0.02)

"""The person on the bench (rsea_design.bench.person), the worm's two directions
(rsea_design.models.worm) and [TMECH12]'s walking test (rsea_design.analysis.walking)."""

import math
from pathlib import Path

import numpy as np
import pytest

from rsea_design.analysis.walking import WalkingTest, band_ratio, recorded_walk, walking_test
from rsea_design.bench import default_rig
from rsea_design.errors import ConfigError
from rsea_design.limits import read_yaml
from rsea_design.study.schema import validate_study
from rsea_design.study.stages import REGISTRY
from rsea_design.bench.person import load_person, simulate_person_walk, winter_segments
from rsea_design.models import crsea, worm
from rsea_design.params import load_params
from rsea_design.report.figures_analysis import (fig_walking_angle_error, fig_walking_error,
                                                 fig_walking_impedance, fig_walking_sensitivity)
from rsea_design.synthesis.closed_loop import paper_q
from rsea_design.synthesis.discretize import c2d

P = load_params("kong2012_crsea")
PHI = P.worm_angle_rad


def test_lock_friction_is_tan_of_lead_angle():
    # closed form: self-locking for mu >= tan(lambda), lambda = 90 deg - phi = 6 deg
    assert worm.lock_friction(PHI) == pytest.approx(math.tan(math.radians(6)), rel=1e-9)
    assert worm.backward_efficiency(PHI, 0.999 * worm.lock_friction(PHI)) > 0
    assert worm.backward_efficiency(PHI, 1.001 * worm.lock_friction(PHI)) < 0


def test_backward_efficiency_closed_form():
    # tan(lambda - rho)/tan(lambda) up to the paper's A(phi, mu) algebra: the same to first
    # order in mu; at mu = 0.05 within 2 % (the second-order mu tan(lambda) = 0.005 term: 0.527
    # against 0.522)
    lam, mu = math.radians(6), 0.05
    classic = math.tan(lam - math.atan(mu)) / math.tan(lam)
    assert worm.backward_efficiency(PHI, mu) == pytest.approx(classic, rel=0.02)


def test_self_locked_worm_holds_a_wound_spring_and_the_paper_model_does_not():
    # spring wound by 0.05 rad at the worm wheel, motor torque 0: the self-locking worm holds it
    step = crsea.step_function(1e-4).mapaccum(2000)
    x0 = np.array([0.05 * P.n_worm, 0.0])
    for directional, moves in ((True, False), (False, True)):
        p = crsea.param_vector(P, mu=0.15, directional=directional)
        x = np.array(step(x0, 0.0, 0.0, p))
        assert bool(abs(x[0, -1] - x0[0]) > 1e-3) is moves


def test_directional_worm_at_mu_zero_is_the_paper_model():
    step = crsea.step_function(1e-4).mapaccum(500)
    u = np.sin(np.arange(500) * 0.01)
    a = np.array(step(np.zeros(2), u, 0.001, crsea.param_vector(P, mu=0.0, directional=True)))
    b = np.array(step(np.zeros(2), u, 0.001, crsea.param_vector(P, mu=0.0, directional=False)))
    assert np.allclose(a, b, rtol=1e-12, atol=1e-15)


def test_winter_segments_from_the_file():
    # Winter 2009 Table 4.1 by hand for 70 kg, 1.75 m: leg 3.255 kg, foot 1.015 kg
    s = winter_segments(70.0, 1.75)
    assert s.shank_foot_mass_kg == pytest.approx(70 * (0.0465 + 0.0145), rel=1e-12)
    leg = 0.246 * 1.75
    i = 3.255 * ((0.302 * leg) ** 2 + (0.433 * leg) ** 2) + 1.015 * ((0.475 * 0.152 * 1.75) ** 2 + leg ** 2)
    assert s.shank_foot_inertia_kg_m2 == pytest.approx(i, rel=1e-12)


def test_transparent_actuator_reproduces_the_recorded_walk():
    # strap off: the inverse-dynamics torque walks the record (integration error only)
    rig = default_rig("crsea")
    w = recorded_walk(rig.sample_time_s, 10.0)
    log = simulate_person_walk(P, w["t"], w["theta"], w["hip"], w["l_st"], strap=False)
    assert np.max(np.abs(log["theta_l"] - w["theta"])) < 2e-3      # rad; 0.1 deg


def test_band_ratio_of_a_known_filter():
    # y = x through a gain of 0.1: every band with content has |Y/X| = 0.1
    rng = np.random.default_rng(0)
    x = rng.standard_normal(4000)
    w, r = band_ratio(x, 0.1 * x, 1e-3)
    assert np.allclose(r[np.isfinite(r)], 0.1, rtol=1e-12)


@pytest.mark.slow
def test_walking_test_q_lowers_the_error_with_a_self_locking_worm():
    # measured (docs/data.md): 2.36 % PID, 0.87 % with the paper's Q on a 60 s walk; on 20 s the
    # ordering and a factor > 1.5 hold
    pq = paper_q()
    pn, pd = list(pq.num[0][0]), list(pq.den[0][0])
    qz = c2d(np.asarray(pn), np.asarray(pd), 0.00025, "matched")
    r = walking_test(P, {"PID": None, "Q": (qz, (pn, pd))}, duration_s=20.0)
    assert r.run("PID").rms_error_pct > 1.5 * r.run("Q").rms_error_pct
    back = WalkingTest.from_json(r.to_json())
    assert isinstance(back, WalkingTest) and back.run("Q").rms_error_pct == r.run("Q").rms_error_pct


def test_walking_figures_draw():
    r = walking_test(P, {"PID": None}, duration_s=12.0)
    assert r.run("PID").rms_desired_Nm > 0.1            # N m: the fictitious-gain torque is there
    for f in (fig_walking_error, fig_walking_sensitivity, fig_walking_angle_error, fig_walking_impedance):
        assert f(r) is not None


def test_study_key_walking_test_is_a_stage_and_is_checked(tmp_path):
    root = Path(__file__).resolve().parents[2] / "studies" / "kong2012_crsea.yaml"
    raw = read_yaml(root)
    cfg = validate_study(raw, root)
    stage = REGISTRY["analysis.walking_test"]
    assert stage in REGISTRY.active(cfg) and stage.needs == ("actuator", "synthesis")
    raw["analysis"]["walking_test"]["duration_s"] = 5.0          # below the 10 s floor
    with pytest.raises(ConfigError, match="duration_s"):
        validate_study(raw, root)
    with pytest.raises(ConfigError, match="person"):
        load_person("nobody")

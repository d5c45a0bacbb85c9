"""Physics of the actuator models (values from the papers or closed forms)."""

import math

import numpy as np
import pytest

from rsea_design.models import crsea, friction, rsea, worm
from rsea_design.params import load_params

A1, A2, A3 = 1.509, 0.9572, 0.1414  # [JMD11] Table 1


def test_zero_input_speed_closed_form():
    # a1 - a2 + a3 w = 0 on the branch w < 0
    assert friction.zero_input_speed(A1, A2, A3) == pytest.approx(-(A1 - A2) / A3, rel=1e-12)
    assert friction.zero_input_speed(0.5, 0.9, 0.1) == 0.0


def test_rsea_turns_under_zero_input_at_closed_form_speed():
    # output free (k = 0), zero motor torque: the shaft settles where a1 - a2 + a3 w = 0
    p = rsea.param_vector(load_params("bae2011_rsea"))
    p[4] = 0.0
    step = rsea.step_function(1e-4).mapaccum(40000)
    x = np.array(step(np.zeros(2), 0.0, 0.0, p))
    assert x[1, -1] == pytest.approx(-(A1 - A2) / A3, rel=1e-6)


def test_stuck_motor_stays_stuck_while_torque_within_coulomb():
    # |tau - a1| <= a2: static friction holds the shaft at rest
    p = rsea.param_vector(load_params("bae2011_rsea"))
    p[4] = 0.0
    step = rsea.step_function(1e-4).mapaccum(5000)
    for tau in (A1 - A2, A1, A1 + A2, A1 + 0.5 * A2):
        x = np.array(step(np.zeros(2), tau, 0.0, p))
        assert np.all(x == 0.0), tau
    x = np.array(step(np.zeros(2), A1 + 1.05 * A2, 0.0, p))
    assert x[1, -1] > 0


def test_stick_slip_stops_at_zero_crossing_then_sticks():
    w = friction.stick_slip_velocity_step(0.01, A1, 0.02, A1, A2, A3, 1e-3)
    assert w == 0.0


def test_worm_amplification_nominal_and_falls_with_mu():
    p = load_params("kong2012_crsea")
    a0 = worm.worm_amplification(p.worm_angle_rad, 0.0, p.worm_radius_ratio)
    assert a0 == pytest.approx(p.n_worm, rel=1e-5)  # A(phi, 0) = N_W
    mus = np.linspace(0.0, 0.3, 31)
    a = worm.worm_amplification(p.worm_angle_rad, mus, p.worm_radius_ratio)
    assert np.all(np.diff(a) < 0) and np.all(a[1:] < p.n_worm)


def test_crsea_extended_inertia_matches_paper_at_nominal_mu():
    p = load_params("kong2012_crsea")
    pv = crsea.param_vector(p, mu=0.0)
    ie = float(crsea.effective_inertia(pv))
    assert ie == pytest.approx(4.255e-4, rel=1e-3)  # [TMECH12] I_E


def test_crsea_static_balance():
    # steady state, no friction: tau_M = k (theta_W - theta_S) / A, tau_O = N_S A tau_M
    p = load_params("kong2012_crsea")
    pv = crsea.param_vector(p, mu=0.0)
    f = crsea.ode_function()
    th_m = 0.5
    tau_m = p.spring_k_Nm_per_rad * (th_m / p.n_worm) / p.n_worm
    dx = np.array(f([th_m, 0.0], tau_m, 0.0, pv)).ravel()
    assert dx[1] == pytest.approx(0.0, abs=1e-8 * tau_m / 4.255e-4)  # vs tau_m / I_E
    tau_o = float(crsea.output_torque(th_m, 0.0, pv))
    assert tau_o == pytest.approx(p.n_spur * p.n_worm * tau_m, rel=1e-5)


@pytest.mark.parametrize("mu", [0.0, 0.05, 0.2, 0.35])
def test_worm_friction_from_effective_inertia_inverts_the_model(mu):
    # closed form: I_eff = I_ww / (N_W A(phi, mu)) + I_M, inverted for mu
    p = load_params("kong2012_crsea")
    ieff = float(crsea.effective_inertia(crsea.param_vector(p, mu=mu)))
    assert crsea.worm_friction_from_inertia(ieff, p) == pytest.approx(mu, abs=1e-9)


def test_worm_friction_from_too_small_inertia_is_an_error():
    from rsea_design.errors import ConfigError

    p = load_params("kong2012_crsea")
    # issue 26: the comparison the right way round (A needed above the geometry's A(phi, 0))
    with pytest.raises(ConfigError, match=r"below the frictionless worm's 0.0004255 kg m\^2 \(it would "
                                          r"need A = [\d.]+, above the largest A\(phi, 0\) = 10"):
        crsea.worm_friction_from_inertia(3e-4, p)

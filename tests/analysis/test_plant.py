"""The verification plant: worm friction mu from the identified effective inertia, or nominal."""

from __future__ import annotations

import dataclasses
import math

import numpy as np
import pytest

from rsea_design.analysis import WormPlant, discrete_check, discrete_loop, loop_design, worm_plant
from rsea_design.bench import default_rig
from rsea_design.errors import ConfigError
from rsea_design.models.worm import worm_amplification
from rsea_design.params import load_params
from rsea_design.synthesis.discretize import c2d

P = load_params("kong2012_crsea")
RIG = default_rig("crsea")
RIG_1K = default_rig("crsea_1khz")
PID = (5.0, 25.08, 0.2508)
QZ = c2d([2500.0], [1.0, 70.5, 2500.0], RIG.sample_time_s)
QZ_1K = c2d([2500.0], [1.0, 70.5, 2500.0], 1e-3)


@dataclasses.dataclass(frozen=True)
class _Fit:                      # the two fields of identify.inertia's InertiaFit the plant reads
    IE_kg_m2: float
    stderr_IE_kg_m2: float


def _ie(mu: float) -> float:
    # forward model [TMECH12] eq. 3: I_eff = I_ww / (N_W A(phi, mu)) + I_M
    a = float(worm_amplification(P.worm_angle_rad, mu, P.worm_radius_ratio))
    return P.worm_wheel_inertia_kg_m2 / (P.n_worm * a) + P.motor_inertia_kg_m2


def test_identified_mu_inverts_the_forward_model_and_round_trips():
    # closed form: the inertia of mu = 0.2 gives back mu = 0.2 (1e-9: root finding), A = 3.5
    # as data/logs/README.md states for the rig (A(84 deg, 0.2) = 3.5, 2 digits)
    w = worm_plant(P, _Fit(_ie(0.2), 1e-6))
    assert w.identified and w.worm_friction_mu == pytest.approx(0.2, abs=1e-9)
    assert w.worm_amplification == pytest.approx(3.5, abs=0.05)
    assert w.worm_friction_mu_low < 0.2 < w.worm_friction_mu_high     # +-1 standard error
    assert w.mu_range == pytest.approx((0.2, 0.3)) and "identified" in w.source
    assert "I_ww, I_M and worm geometry" in w.source
    assert w.ideal_effective_inertia_kg_m2 == pytest.approx(P.extended_inertia_kg_m2)
    assert WormPlant.from_json(w.to_json()) == w


def test_nominal_plant_without_identification_and_range_override():
    w = worm_plant(P)
    assert not w.identified and w.worm_friction_mu == P.worm_friction_mu == 0.0
    assert w.worm_amplification == pytest.approx(P.n_worm, rel=1e-9)   # A(phi, 0) = N_W (params)
    assert "ideal worm" in w.source and math.isnan(w.worm_friction_mu_low)
    w = worm_plant(P, _Fit(_ie(0.25), 1e-6), mu_range=(0.2, 0.35))
    assert w.mu_range == (0.2, 0.35) and "study" in w.mu_range_source


def test_bad_inertia_and_bad_params_are_errors():
    with pytest.raises(ConfigError, match=r"below the frictionless I_E = I_ww/N_W\^2 \+ I_M = "
                                          r"0\.0004255 kg m\^2 of parameter set 'kong2012_crsea' "
                                          r"by 10\.00 %.*lower values\.worm_wheel_inertia_kg_m2"):
        worm_plant(P, _Fit(P.extended_inertia_kg_m2 * 0.9, 1e-6))
    with pytest.raises(ConfigError, match=r"IE_kg_m2 = nan: expected a positive effective inertia"):
        worm_plant(P, _Fit(math.nan, math.nan))
    with pytest.raises(ConfigError, match=r"'bae2011_rsea': not a compact RSEA"):
        worm_plant(load_params("bae2011_rsea"))
    with pytest.raises(ConfigError, match=r"worm friction range: found \(0\.3, 0\.2\)"):
        worm_plant(P, mu_range=(0.3, 0.2))


def test_discrete_check_at_the_given_nominal_mu():
    # the paper's PID + Q on the 1 kHz rig: unstable with the ideal worm (data/logs/README.md:
    # |z| = 1.19 with that rig's lag and filters), stable at its mu = 0.2
    assert not discrete_check(P, RIG_1K, PID, QZ_1K, mu_range=(0.2, 0.3), n_mu=2,
                              nominal_mu=0.0).nominal_stable
    chk = discrete_check(P, RIG_1K, PID, QZ_1K, mu_range=(0.2, 0.3), n_mu=2, nominal_mu=0.2)
    assert chk.nominal_stable and chk.nominal_mu == 0.2
    # on the shipped 4 kHz rig the ideal worm is a stable nominal plant
    assert discrete_check(P, RIG, PID, QZ, mu_range=(0.0, 0.1), n_mu=2, nominal_mu=0.0).nominal_stable


def test_analysis_loop_and_export_loop_are_one_model():
    # the analysis builds its loop through controller.linear as the export does: with the
    # rig's lag, delay and viscous friction set to zero, discrete_loop and the export's
    # discrete_closed_loop of the same controller (Q as second-order sections) have the same
    # poles (1e-9: only the Q factorization differs)
    from rsea_design.export import discrete_closed_loop, tf_to_sos

    rig0 = dataclasses.replace(RIG, current_lag_s=0.0, delay_samples=0,
                               motor_friction_a3_Nm_s_per_rad=0.0)
    d = dataclasses.replace(loop_design(P, rig0, PID), q_sos=tf_to_sos(*QZ))
    for mu in (0.0, 0.2):
        a = float(worm_amplification(P.worm_angle_rad, mu, P.worm_radius_ratio))
        pa = np.sort_complex(np.linalg.eigvals(discrete_loop(P, rig0, PID, QZ, mu=mu).A))
        pe = np.sort_complex(np.linalg.eigvals(discrete_closed_loop(d, a, _ie(mu)).A))
        assert np.allclose(pa, pe, atol=1e-9)


def test_inertia_at_the_ideal_worm_within_its_error_is_mu_zero_with_a_note():
    # issue 14 failure 1: an identified I_E 0.006 % below I_ww/N_W^2 + I_M with a 1.6 % standard
    # error is the ideal worm (mu = 0), noted; 10 % below with the same error is refused
    from rsea_design.analysis import PlantWarning
    from rsea_design.analysis.plant import check_ideal_inertia

    ideal = check_ideal_inertia(P)
    # closed form: I_ww / N_W^2 + I_M of the parameter set (4 digits as printed, 1e-12 float)
    assert ideal == pytest.approx(P.worm_wheel_inertia_kg_m2 / P.n_worm**2 + P.motor_inertia_kg_m2,
                                  rel=1e-12)
    ie = ideal * (1 - 6e-5)
    with pytest.warns(PlantWarning, match=r"within one standard error.*mu = 0"):
        w = worm_plant(P, _Fit(ie, 0.016 * ie), params_file="/x/my_crsea.yaml",
                       inertia_log="/x/inertia.csv")
    assert w.worm_friction_mu == 0.0 and w.identified
    assert w.worm_amplification == pytest.approx(P.n_worm, rel=1e-9)
    assert any("parameter set /x/my_crsea.yaml" in n and "/x/inertia.csv" in n for n in w.notes)
    assert WormPlant.from_json(w.to_json()) == w
    with pytest.raises(ConfigError, match=r"identify\.inertia \(/x/inertia\.csv\): .* parameter "
                                          r"set /x/my_crsea\.yaml by 10\.00 %"):
        worm_plant(P, _Fit(ideal * 0.9, 0.016 * ideal * 0.9), params_file="/x/my_crsea.yaml",
                   inertia_log="/x/inertia.csv")


def test_inertia_just_above_the_ideal_worm_is_noted_as_the_ideal_worm():
    # issue 16: the shipped rig has the ideal worm; its open-loop test identifies I_eff 0.26 %
    # above I_E. The plant keeps the identified (tiny) mu and says it is the ideal worm within
    # NEAR_IDEAL_RTOL; 2 % above is worm friction, without the note
    from rsea_design.analysis import PlantWarning
    from rsea_design.analysis.plant import NEAR_IDEAL_RTOL, check_ideal_inertia

    ideal = check_ideal_inertia(P)
    with pytest.warns(PlantWarning, match=r"0\.260 % above the frictionless I_E.*2\.2 standard "
                                          r"errors.*the ideal worm within 1 %"):
        w = worm_plant(P, _Fit(ideal * 1.0026, ideal * 1.0026 * 0.0026 / 2.2 / 1.0026))
    assert 0 < w.worm_friction_mu < 0.002 and len(w.notes) == 1
    assert w.worm_friction_mu == pytest.approx(float(_mu_of(ideal * 1.0026)), rel=1e-9)
    assert NEAR_IDEAL_RTOL == 0.01
    w = worm_plant(P, _Fit(ideal * 1.02, 1e-7))
    assert w.notes == () and w.worm_friction_mu > 0.002


def _mu_of(ie):
    from rsea_design.models.crsea import worm_friction_from_inertia

    return worm_friction_from_inertia(ie, P)


def test_parameter_set_whose_ie_disagrees_with_its_inertias_is_refused():
    bad = dataclasses.replace(P, extended_inertia_kg_m2=P.extended_inertia_kg_m2 * 0.9)
    with pytest.raises(ConfigError, match=r"parameter set /p\.yaml: values\.extended_inertia_kg_m2 = "
                                          r".* disagrees with I_ww/N_W\^2 \+ I_M"):
        worm_plant(bad, _Fit(P.extended_inertia_kg_m2, 1e-6), params_file="/p.yaml")

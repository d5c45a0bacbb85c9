"""identify -> model -> verify: the plant stage's worm friction is what the checks use."""

from pathlib import Path

import pytest
import yaml

from rsea_design.errors import ExportError
from rsea_design.study.runner import load_results, run_study

from .conftest import synthetic_frfs

ROOT = Path(__file__).resolve().parents[2]


def _study(tmp_path, inertia: bool, **extra):
    synthetic_frfs(tmp_path)
    data = {"name": "plant", "actuator": {"params": "kong2012_crsea"},
            "uncertainty": {"frfs": ["g0.csv", "g1.csv"], "order": 2},
            # the paper's PID (K_P 5, poles -10, -10 rad/s) and Q; 10 dB: this W allows it
            "synthesis": {"q_filter": {"source": "paper", "margin_db": 10.0},
                          "compare_paper_q": False,
                          # the paper PID's margins on the bench's drive (studies/kong2012_crsea.yaml)
                          "margins": {"delay_margin_samples": 0.1, "gain_margin_db": 2.0,
                                      "phase_margin_deg": 3.0, "peak_sensitivity_db": 25.0}},
            "report": {"formats": ["png"]}, "export": {"precision": "double"}, **extra}
    if inertia:
        data["identify"] = {"inertia": {"log": str(ROOT / "data/logs/inertia.csv")}}
    p = tmp_path / "s.yaml"
    p.write_text(yaml.safe_dump(data), encoding="utf-8")
    return p


def test_identified_worm_friction_is_the_verification_plant(tmp_path):
    run_study(_study(tmp_path, inertia=True), tmp_path / "out", quiet=True)
    doc, res = load_results(tmp_path / "out")
    plant = res["plant"]
    # data/logs/README.md: the bench's true worm friction is 0 (the ideal worm); the open-loop
    # inertia test identifies I_eff within 1 % of I_E (measured +0.26 %), i.e. mu within 0.002,
    # and the plant says it is the ideal worm
    assert plant.identified and plant.worm_friction_mu == pytest.approx(0.0, abs=0.002)
    assert "identify.inertia" in plant.source
    assert any("the ideal worm within 1 %" in n for n in plant.notes)
    assert plant.mu_range == pytest.approx((plant.worm_friction_mu, plant.worm_friction_mu + 0.1))
    chk = res["discrete_check"]
    assert chk.nominal_mu == plant.worm_friction_mu and chk.nominal_stable and chk.all_stable
    exp = res["export"].check
    assert exp.plant_worm_mu == plant.worm_friction_mu
    # export checks the discrete_check stage's own grid, which spans the plant's range
    assert exp.mu_checked == tuple(chk.mu_grid) and exp.max_pole_modulus < 1
    assert (chk.mu_grid[0], chk.mu_grid[-1]) == pytest.approx(tuple(plant.mu_range))
    # at the parameter set's 4 kHz the ideal worm (A = N_W) is stable too: no ideal-worm note
    assert exp.ideal_worm_stable and exp.ideal_worm_max_pole_modulus < 1 and exp.notes == ()
    html = (tmp_path / "out" / "report.html").read_text()
    assert "this design is unstable at" not in html
    assert "discrete_check-pole_modulus" in html
    assert (tmp_path / "out" / "rsea_gains.h").is_file()


def test_without_identification_the_nominal_ideal_worm_is_checked_and_refused(tmp_path):
    # at 1 kHz (the earlier assumption) the paper's PID is unstable on the ideal worm
    mc = {"monte_carlo": {"samples": 2, "sine_s": 0.1, "walking_s": 0.1,
                          "worm_friction_mu": [0.2, 0.3]}}
    p = _study(tmp_path, inertia=False, analysis=mc)
    data = yaml.safe_load(p.read_text(encoding="utf-8"))
    data["synthesis"]["discretization"] = {"sample_time_s": 0.001}
    p.write_text(yaml.safe_dump(data), encoding="utf-8")
    with pytest.raises(ExportError, match=r"unstable at nominal plant \(worm mu = 0: the ideal worm"):
        run_study(p, tmp_path / "out", quiet=True)
    doc, res = load_results(tmp_path / "out")
    assert not res["plant"].identified and res["plant"].worm_friction_mu == 0.0
    assert res["plant"].mu_range == (0.2, 0.3)              # the study's range, as given
    assert res["analysis"].ranges["mu"] == (0.2, 0.3)
    assert not res["discrete_check"].nominal_stable
    assert not list((tmp_path / "out").glob("*.h"))

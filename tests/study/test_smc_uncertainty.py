"""smc.controller.uncertainty.source: identification -- the gain bound's +- ranges from the
standard errors of the study's friction identification ([JMD11] via Slotine & Li's bound)."""

from pathlib import Path

import pytest
import yaml

from rsea_design.cli import main
from rsea_design.errors import ConfigError
from rsea_design.study.runner import run_study

ROOT = Path(__file__).resolve().parents[2]


def _study(d, uncertainty, identify=True):
    data = {
        "name": "smc-unc", "actuator": {"type": "rsea", "params": "bae2011_rsea"},
        "smc": {
            "gait": {"file": str(ROOT / "data/real/gait/gaitprint/healthy_young.csv"),
                     "duration_s": 3.0, "skip_s": 0.5},
            "controller": {"uncertainty": uncertainty},
            "cost": {"form": "constrained", "chatter_limit_Nm": 0.005},
            "optimizer": {"grid_phi": 2, "grid_transition": 1, "max_evaluations": 2,
                          "verify_grid_phi": 2, "verify_grid_transition": 1, "pareto_points": 2}}}
    if identify:
        data["identify"] = {"friction": {"log": str(ROOT / "data/logs/friction.csv")}}
    p = d / "study.yaml"
    p.write_text(yaml.safe_dump(data, sort_keys=False), encoding="utf-8")
    return p


def test_ranges_from_the_identification_set_the_gain(tmp_path):
    unc = {"source": "identification", "coverage": 3.0, "min_fraction": 0.05, "k": 0.1}
    r = run_study(_study(tmp_path, unc), tmp_path / "a", quiet=True)
    fit, d = r.results["identify.friction"], r.results["smc"]
    for key, field in (("a1", "a1_Nm"), ("a2", "a2_Nm"), ("a3", "a3_Nm_s_per_rad"),
                       ("inertia", "IE_kg_m2")):
        # the bench's friction test pins each value to well under 5 % (3 standard errors)
        assert 3 * fit.stderr[field] / getattr(fit, field) < 0.05
        assert d.uncertainty[key] == 0.05
    assert d.uncertainty["k"] == 0.1
    # the same study with the default +-20 % ranges has a larger K (Slotine & Li: K grows
    # with the ranges of f - f_hat and of b)
    r2 = run_study(_study(tmp_path, {}), tmp_path / "b", quiet=True)
    assert r2.results["smc"].uncertainty == {"a1": 0.2, "a2": 0.2, "a3": 0.2, "inertia": 0.2,
                                             "k": 0.1}
    assert d.K_rad_s2 < 0.8 * r2.results["smc"].K_rad_s2


def test_identification_ranges_need_an_identification(tmp_path, capsys):
    p = _study(tmp_path, {"source": "identification"}, identify=False)
    with pytest.raises(ConfigError, match=r"smc\.controller\.uncertainty\.source: 'identification' "
                                          r"needs the study's identify\.friction"):
        run_study(p, tmp_path / "out", quiet=True)
    assert not (tmp_path / "out").exists()       # found at load time: nothing written
    # the smc command is the study's smc stage: the same error, exit 2
    assert main(["smc", str(p)]) == 2
    assert ("smc.controller.uncertainty.source: 'identification' needs the study's "
            "identify.friction") in capsys.readouterr().err


def test_identification_ranges_need_use_in_design(tmp_path):
    p = _study(tmp_path, {"source": "identification"})
    data = yaml.safe_load(p.read_text())
    data["identify"]["friction"]["use_in_design"] = False
    p.write_text(yaml.safe_dump(data))
    with pytest.raises(ConfigError, match=r"use_in_design: true .*found use_in_design: false"):
        run_study(p, tmp_path / "out", quiet=True)
    assert not (tmp_path / "out").exists()


def test_use_in_design_is_part_of_the_smc_key(tmp_path):
    # toggling which friction the SMC's model uses changes its result: the stage re-runs
    p = _study(tmp_path, {})
    first = run_study(p, tmp_path / "out", quiet=True)
    data = yaml.safe_load(p.read_text())
    data["identify"]["friction"]["use_in_design"] = False
    p.write_text(yaml.safe_dump(data))
    second = run_study(p, tmp_path / "out", quiet=True)
    assert "smc" in first.ran and "smc" in second.ran   # (the friction fit itself is unchanged)
    assert second.results["smc"].params == "bae2011_rsea"
    assert first.results["smc"].params != "bae2011_rsea"

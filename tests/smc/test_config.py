"""The smc config: the shipped study validates; bad configs get clear errors."""

from pathlib import Path

import pytest
import yaml

from rsea_design.errors import ConfigError
from rsea_design.smc.config import load_smc_config, parse_smc_sections

ROOT = Path(__file__).resolve().parents[2]
STUDY = ROOT / "studies/bae2011_rsea_smc.yaml"


def _raw():
    return yaml.safe_load(STUDY.read_text())


def test_study_file_loads_and_ignores_other_sections(tmp_path):
    raw = _raw()
    raw["report"] = {"anything": 1}      # sections owned by others are not ours to check
    p = tmp_path / "s.yaml"
    p.write_text(yaml.safe_dump(raw))
    act, cfg = load_smc_config(p)
    assert act.params == "bae2011_rsea"
    assert cfg.cost.form == "constrained" and cfg.gait.grf_fraction == 0.05


@pytest.mark.parametrize("path,value,match", [
    (("layers", "phi_min_rad_s"), 0.0, r"smc.layers: phi_min_rad_s: found 0.0, expected Phi > 0"),
    (("layers", "phi_min_rad_s"), -1.0, r"expected Phi > 0"),
    (("evaluate",), {"phi_swing_rad_s": -0.5, "phi_stance_rad_s": 1.0},
     r"evaluate.phi_swing_rad_s: found -0.5, expected Phi > 0"),
    (("cost", "chater_limit_Nm"), 1.0,
     r"smc.cost.chater_limit_Nm: unknown key \(did you mean 'chatter_limit_Nm'\?\)"),
    (("controller", "lambda_per_s"), -2.0, r"smc.controller.lambda_per_s: Input should be greater than 0"),
    (("controller", "gain"), -5.0, r"gain: found -5.0, expected 'bound' or a number > 0"),
    (("desired", "method"), "magic", r"smc.desired.method: Input should be 'profile' or 'fictitious_gain'"),
])
def test_bad_values(path, value, match):
    raw = _raw()
    node = raw["smc"]
    for key in path[:-1]:
        node = node.setdefault(key, {})
    node[path[-1]] = value
    with pytest.raises(ConfigError, match=match):
        parse_smc_sections(raw, "study.yaml")


def test_swing_thicker_than_stance_when_swing_must_be_thinner():
    raw = _raw()
    raw["smc"]["layers"]["swing_thinner"] = True
    raw["smc"]["evaluate"] = {"phi_swing_rad_s": 3.0, "phi_stance_rad_s": 1.0}
    with pytest.raises(ConfigError, match=r"phi_swing_rad_s = 3.0 > phi_stance_rad_s = 1.0, but "
                                          r"layers.swing_thinner is true"):
        parse_smc_sections(raw, "study.yaml")


def test_missing_section_and_file(tmp_path):
    with pytest.raises(ConfigError, match=r"study.yaml: no 'smc' section \('smcc' is not 'smc': a typo\?\)"):
        parse_smc_sections({"smcc": {}}, "study.yaml")
    with pytest.raises(ConfigError, match="config file not found"):
        load_smc_config(tmp_path / "none.yaml")
    with pytest.raises(ConfigError, match=r"actuator.type: found 'crsea', expected 'rsea'"):
        parse_smc_sections({"actuator": {"type": "crsea"}, "smc": _raw()["smc"]}, "study.yaml")

"""The smc section is the study's (one model, one loader, one error formatter, one path rule);
``rsea-design smc`` is the one-section study of the smc stage."""

import json
import shutil
from pathlib import Path

import pytest
import yaml

from rsea_design.cli import main
from rsea_design.errors import ConfigError
from rsea_design.params import PARAMS_DIR
from rsea_design.smc.config import RigSection
from rsea_design.smc.simulate import LoopSetup
from rsea_design.study import run_study
from rsea_design.study.schema import load_study, validate_study

ROOT = Path(__file__).resolve().parents[2]
STUDY = ROOT / "studies/bae2011_rsea_smc.yaml"
GAIT = ROOT / "data/real/gait/gaitprint"


def _raw():
    return yaml.safe_load(STUDY.read_text())


def test_the_study_file_loads_its_smc_section_typed():
    cfg = load_study(STUDY)
    assert cfg.actuator.params == "bae2011_rsea"
    assert cfg.smc.cost.form == "constrained" and cfg.smc.gait.grf_fraction == 0.05
    assert cfg.smc.gait.file == str((GAIT / "healthy_young.csv").resolve())


@pytest.mark.parametrize("path,value,match", [
    (("layers", "phi_min_rad_s"), 0.0, r"smc\.layers: phi_min_rad_s: found 0\.0, expected Phi > 0"),
    (("evaluate",), {"phi_swing_rad_s": -0.5, "phi_stance_rad_s": 1.0},
     r"smc: evaluate\.phi_swing_rad_s: found -0\.5, expected Phi > 0"),
    (("cost", "chater_limit_Nm"), 1.0,
     r"smc\.cost\.chater_limit_Nm: unknown key \(did you mean 'chatter_limit_Nm'\?\)"),
    (("controller", "lambda_per_s"), -2.0,
     r"smc\.controller\.lambda_per_s: found -2\.0, expected greater than 0"),
    (("controller", "gain"), -5.0, r"gain: found -5\.0, expected 'bound' or a number > 0"),
    (("desired", "method"), "magic",
     r"smc\.desired\.method: found 'magic', expected 'profile' or 'fictitious_gain'"),
    # the parameter set is the study's actuator.params: no second one in smc
    (("params",), "bae2011_rsea", r"smc\.params: unknown key"),
])
def test_bad_values_name_the_study_file_and_the_key(path, value, match):
    raw = _raw()
    node = raw["smc"]
    for key in path[:-1]:
        node = node.setdefault(key, {})
    node[path[-1]] = value
    with pytest.raises(ConfigError, match=rf"^{STUDY}: .*{match}"):
        validate_study(raw, STUDY)


def test_the_rig_is_mapped_once_with_the_studys_defaults():
    # smc.rig left out: default_rig("rsea") of the bench (the drive of bae2011_rsea: one sample
    # of delay, a 1 ms current loop, 4096 counts, 15 N m), and LoopSetup's defaults are those
    rig = RigSection()
    spec = rig.spec()
    assert (spec.delay_samples, spec.current_lag_s, spec.torque_limit_Nm) == (1, 1e-3, 15.0)
    setup = LoopSetup(model=(0,) * 5, plant=(0,) * 5, lam_per_s=1, gain_rad_s2=1, inertia_hat_kg_m2=1)
    assert {k: getattr(setup, k) for k in rig.loop_keys()} == rig.loop_keys()
    over = RigSection(delay_samples=2, plant_substeps=4, backlash_rad=0.001)
    assert over.loop_keys()["delay_samples"] == 2 and over.loop_keys()["substeps"] == 4
    assert over.spec().substep_s == pytest.approx(1e-3 / 4, rel=1e-15)


# ------------------------------------------------------------------- one path rule

def _small_study(folder: Path, **gait) -> Path:
    """A study in ``folder/studies`` naming its walks, its friction log and its parameter set
    relatively (``../walks``, ``../logs``, ``../params``), small grids and a 4 s walk."""
    (folder / "studies").mkdir(parents=True)
    for sub in ("walks", "params", "logs"):
        (folder / sub).mkdir()
    for name in ("healthy_young.csv", "healthy_middle.csv"):
        shutil.copy(GAIT / name, folder / "walks" / name)
    shutil.copy(PARAMS_DIR / "bae2011_rsea.yaml", folder / "params" / "mine.yaml")
    shutil.copy(ROOT / "data/logs/friction.csv", folder / "logs" / "friction.csv")
    raw = _raw()
    for key in ("report", "export"):
        raw.pop(key)
    raw["identify"]["friction"]["log"] = "../logs/friction.csv"
    raw["actuator"]["params"] = "../params/mine.yaml"
    raw["smc"]["gait"].update({"file": "../walks/healthy_young.csv",
                               "held_out_file": "../walks/healthy_middle.csv",
                               "duration_s": 4.0, **gait})
    raw["smc"]["optimizer"].update({"grid_phi": 3, "grid_transition": 1, "max_evaluations": 6,
                                    "verify_grid_phi": 3, "verify_grid_transition": 1})
    raw["smc"].pop("protocol")
    p = folder / "studies" / "s.yaml"
    p.write_text(yaml.safe_dump(raw))
    return p


def test_paths_are_relative_to_the_study_file_from_any_cwd(tmp_path, monkeypatch, capsys):
    study = _small_study(tmp_path / "a")
    designs = []
    for cwd in (tmp_path / "b", tmp_path / "c"):    # neither the study's folder nor its parent
        cwd.mkdir()
        monkeypatch.chdir(cwd)
        cfg = load_study(Path("..") / "a" / "studies" / "s.yaml")
        assert cfg.smc.gait.file == str(tmp_path / "a" / "walks" / "healthy_young.csv")
        assert cfg.smc.gait.held_out_file == str(tmp_path / "a" / "walks" / "healthy_middle.csv")
        assert cfg.actuator.params == str(tmp_path / "a" / "params" / "mine.yaml")
        r = run_study(Path("..") / "a" / "studies" / "s.yaml", cwd / "out", quiet=True)
        designs.append(r.results["smc"])
        # the identified friction in the model of the set named by the study (the CLI too)
        assert r.results["smc"].param_set.origin.startswith("file 'mine.yaml', friction identified")
    assert designs[0] == designs[1]
    # rsea-design smc on the same study, from a third folder: the run's smc stage, bit for bit
    monkeypatch.chdir(tmp_path)
    capsys.readouterr()
    assert main(["smc", str(Path("a") / "studies" / "s.yaml"), "--json"]) == 0
    assert json.loads(capsys.readouterr().out) == {"kind": "smc_design", **json.loads(designs[0].to_json())}


def test_cli_gait_is_relative_to_the_shell(tmp_path, monkeypatch, capsys):
    study = _small_study(tmp_path / "a")
    monkeypatch.chdir(tmp_path / "a" / "walks")
    assert main(["smc", str(study), "--gait", "healthy_middle.csv"]) == 0
    out = capsys.readouterr().out
    assert f"walk: {tmp_path / 'a' / 'walks' / 'healthy_middle.csv'} (" in out
    assert main(["smc", str(study), "--gait", "nope.csv"]) == 2
    err = capsys.readouterr().err
    assert "smc.gait.file: file not found" in err and str(tmp_path / "a" / "walks" / "nope.csv") in err


@pytest.mark.parametrize("key,value,shown", [
    ("file", "walks/healthy_young.csv", "studies/walks/healthy_young.csv"),   # not the parent's
    ("held_out_file", "nope.csv", "studies/nope.csv"),
])
def test_a_bad_gait_path_names_the_study_the_key_found_and_expected(tmp_path, monkeypatch, key,
                                                                    value, shown):
    study = _small_study(tmp_path / "a", **{key: value})
    monkeypatch.chdir(tmp_path / "a")        # the path exists from here: the cwd plays no part
    with pytest.raises(ConfigError) as err:
        load_study(study)
    assert str(err.value).startswith(
        f"{study}: smc.gait.{key}: file not found: {value} (looked for "
        f"{tmp_path / 'a' / shown}; paths are relative to the study file's folder)")


def test_a_bad_params_path_names_the_study_the_key_found_and_expected(tmp_path, monkeypatch):
    study = _small_study(tmp_path / "a")
    raw = yaml.safe_load(study.read_text())
    raw["actuator"]["params"] = "params/mine.yaml"          # exists from the study's parent
    study.write_text(yaml.safe_dump(raw))
    monkeypatch.chdir(tmp_path / "a")
    with pytest.raises(ConfigError, match=rf"^{study}: actuator\.params: file not found: "
                                          rf"params/mine\.yaml \(looked for "
                                          rf"{tmp_path / 'a' / 'studies' / 'params' / 'mine.yaml'}; "
                                          r"paths are relative to the study file's folder\)"):
        load_study(study)


def test_missing_section_and_file(tmp_path, capsys):
    p = tmp_path / "s.yaml"
    p.write_text(yaml.safe_dump({"smcc": {}}))
    assert main(["smc", str(p)]) == 2
    assert "s.yaml: no 'smc' section ('smcc' is not 'smc': a typo?)" in capsys.readouterr().err
    assert main(["smc", str(tmp_path / "none.yaml")]) == 2
    assert "none.yaml: config file not found" in capsys.readouterr().err
    raw = _raw()
    raw["actuator"]["type"] = "crsea"
    with pytest.raises(ConfigError, match=r"actuator: type: found 'crsea', but the parameter set "
                                          r"'bae2011_rsea' is of model 'rsea'"):
        validate_study(raw, STUDY)


def test_a_set_name_stays_a_name_and_a_command_lines_file_is_the_shells(tmp_path, monkeypatch):
    from rsea_design.params import load_params

    monkeypatch.chdir(tmp_path)
    (tmp_path / "bae2011_rsea").mkdir()      # a folder named as a shipped set is not read
    assert load_params("bae2011_rsea").origin == "shipped set 'bae2011_rsea'"
    shutil.copy(PARAMS_DIR / "bae2011_rsea.yaml", tmp_path / "mine.yaml")
    assert load_params("mine.yaml").origin == "file 'mine.yaml'"      # --params FILE: the cwd's

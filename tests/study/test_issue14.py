"""Issue 14's failures as a new user met them, in the study: one regression test each (the
end-to-end ones with new actuators are in tests/test_new_actuators.py)."""

from __future__ import annotations

import argparse
from pathlib import Path

import pytest
import yaml

from rsea_design.errors import ConfigError, ExportError
from rsea_design.study import runner as runner_mod
from rsea_design.study import stages as stages_mod
from rsea_design.study.runner import load_results, run_study
from rsea_design.study.schema import PidSection, load_study, validate_study

from .conftest import synthetic_frfs

ROOT = Path(__file__).resolve().parents[2]


def _write(d: Path, data: dict, name: str = "study.yaml") -> Path:
    p = d / name
    p.write_text(yaml.safe_dump(data), encoding="utf-8")
    return p


def _synthesis_study(d: Path, **changes) -> dict:
    synthetic_frfs(d)
    data = {"name": "frfs", "actuator": {"params": "kong2012_crsea"},
            "uncertainty": {"frfs": ["g0.csv", "g1.csv"], "order": 1},
            "synthesis": {"q_filter": {"order": 2, "starts": 1}, "compare_paper_q": False}}
    data.update(changes)
    return data


def test_uncertainty_frfs_get_the_pointwise_check(tmp_path):
    # failure 5: FRF files given as uncertainty.frfs (the README's key) reach the synthesis:
    # margin_frf_db is a number, not null, and no "no pointwise check" warning
    run = run_study(_write(tmp_path, _synthesis_study(tmp_path)), tmp_path / "out", quiet=True)
    ctl = run.results["synthesis"]
    assert ctl.verification.margin_frf_db is not None and ctl.verification.margin_frf_db < 1e300
    doc, _ = load_results(tmp_path / "out")
    assert not [w for w in doc["warnings"] if "pointwise" in w]


def test_a_weight_file_without_frfs_warns_no_pointwise_check(tmp_path):
    # failure 5 (the other side): W.json without FRFs: the report and stderr say so
    from rsea_design.cli import main

    d = tmp_path
    synthetic_frfs(d)
    assert main(["uncertainty", str(d / "g0.csv"), str(d / "g1.csv"), "--order", "1",
                 "--json", "--out", str(d / "W.json")]) in (0, None)
    data = {"name": "w", "actuator": {"params": "kong2012_crsea"},
            "synthesis": {"uncertainty": "W.json", "q_filter": {"order": 2, "starts": 1},
                          "compare_paper_q": False}}
    run_study(_write(d, data), d / "out", quiet=True)
    doc, _ = load_results(d / "out")
    assert any("synthesis: DesignWarning: synthesis: no measured FRFs" in w for w in doc["warnings"])


def test_pid_optimize_is_a_yaml_key_and_refuses_given_gains(tmp_path):
    # failure 4: the CLI's --pid optimize has its YAML key; gains with it are an error
    assert PidSection(method="optimize").method == "optimize"
    data = _synthesis_study(tmp_path, synthesis={"pid": {"method": "optimize", "kp": 3.0}})
    with pytest.raises(ConfigError, match=r"synthesis\.pid: method 'optimize' chooses the gains "
                                          r"itself; drop kp"):
        validate_study(data, tmp_path / "s.yaml")


def test_cli_and_study_build_the_same_pid_section():
    # one orchestration: synthesize's --pid/--pid-poles/--kp/--kd are synthesis.pid's keys and
    # go through the stage's own function (design_pid_and_ci)
    from rsea_design.cli.cmd_synthesize import pid_options
    from rsea_design.params import load_params

    p = load_params("kong2012_crsea")
    ns = argparse.Namespace(pid="poles", pid_poles=(10.0, 10.0), kp=None, kd=None)
    assert PidSection(**pid_options(ns)) == PidSection()
    ns = argparse.Namespace(pid="poles", pid_poles=(8.0, 12.0), kp=None, kd=0.2)
    sec = PidSection(**pid_options(ns))
    assert sec == PidSection(poles_rad_s=(8.0, 12.0), kd_s=0.2)
    assert stages_mod.design_pid_and_ci(sec, p) == stages_mod.design_pid_and_ci(
        PidSection.model_validate({"poles_rad_s": [8, 12], "kd_s": 0.2}), p)
    # the paper's gains from the defaults ([TMECH12]: K_D = 0.2508, K_I = 25.08 at K_P = 5)
    g, _ = stages_mod.design_pid_and_ci(PidSection(), p)
    assert (g.KP, round(g.KD, 4), round(g.KI, 2)) == (5.0, 0.2508, 25.08)
    ns = argparse.Namespace(pid="optimize", pid_poles=(10.0, 10.0), kp=None, kd=None)
    assert PidSection(**pid_options(ns)) == PidSection(method="optimize")


def test_the_cache_never_replays_a_refused_export(tmp_path, monkeypatch):
    # failure 2 (the cache): a refusal is redone on the next run, not replayed (here the
    # export refuses the paper's PID on kong2012_crsea's ideal worm both times: the
    # export is attempted twice)
    data = _synthesis_study(tmp_path, export={"header": "g.h"})
    data["synthesis"]["discretization"] = {"sample_time_s": 0.001}   # at 1 kHz: unstable, refused
    study = _write(tmp_path, data)
    calls = []
    real = runner_mod.run_export

    def counting(*a, **k):
        calls.append(1)
        return real(*a, **k)

    monkeypatch.setattr(runner_mod, "run_export", counting)   # where the runner calls it
    for _ in range(2):                                 # no --force
        with pytest.raises(ExportError, match="export refused the design"):
            run_study(study, tmp_path / "out", quiet=True)
    assert len(calls) == 2
    doc, _ = load_results(tmp_path / "out")
    assert any(w.startswith("export: refused") for w in doc["warnings"])


def test_run_study_takes_a_config_in_memory(tmp_path):
    # "in memory too": a validated StudyConfig, its paths resolved against base_dir
    data = _synthesis_study(tmp_path)
    cfg = validate_study(data, "<made in code>", base_dir=tmp_path)
    run = run_study(cfg, tmp_path / "out", quiet=True)
    from_file = run_study(_write(tmp_path, data), tmp_path / "out2", quiet=True)
    assert run.results["synthesis"] == from_file.results["synthesis"]
    doc, _ = load_results(tmp_path / "out")
    assert doc["provenance"]["study_file"] is None
    assert doc["config"]["uncertainty"]["frfs"] == ["../g0.csv", "../g1.csv"]


def test_gait_paths_follow_the_one_path_rule(tmp_path):
    # failure 6: a relative gait path is relative to the study file's folder, not its parent's
    # nor the working directory's; the message says where it looked and the rule
    (tmp_path / "studies").mkdir()
    (tmp_path / "data").mkdir()
    walk = ROOT / "rsea_design" / "data" / "gait" / "healthy_young.csv"
    (tmp_path / "data" / "walk.csv").write_bytes(walk.read_bytes())
    base = yaml.safe_load((ROOT / "studies" / "bae2011_rsea_smc.yaml").read_text())
    smc = base["smc"]
    smc["gait"] = {**smc["gait"], "file": "data/walk.csv", "held_out_file": None}
    data = {"name": "g", "actuator": {"params": "bae2011_rsea"}, "smc": smc}
    study = _write(tmp_path / "studies", data)
    with pytest.raises(ConfigError, match=r"smc\.gait\.file: file not found: data/walk\.csv "
                                          r"\(looked for .*studies/data/walk\.csv; paths are "
                                          r"relative to the study file's folder\)"):
        load_study(study)
    smc["gait"]["file"] = "../data/walk.csv"
    smc["gait"]["held_out_file"] = "../data/walk.csv"
    cfg = load_study(_write(tmp_path / "studies", data))
    assert cfg.smc.gait.file == str((tmp_path / "data" / "walk.csv").resolve())
    assert cfg.smc.gait.held_out_file == str((tmp_path / "data" / "walk.csv").resolve())


def test_plant_stage_refusal_names_the_parameter_file_and_the_log(tmp_path):
    # failure 1: the plant stage's refusal names the parameter-set file, the log, the keys
    from rsea_design.analysis import worm_plant
    from rsea_design.params import load_params

    p = load_params("kong2012_crsea")
    fit = argparse.Namespace(IE_kg_m2=3.841e-4, stderr_IE_kg_m2=0.016 * 3.841e-4)
    with pytest.raises(ConfigError, match=r"identify\.inertia \(/lab/inertia\.csv\): effective "
                                          r"inertia 0\.0003841 .* parameter set /lab/p\.yaml by "
                                          r"9\.73 %.*values\.worm_wheel_inertia_kg_m2"):
        worm_plant(p, fit, params_file="/lab/p.yaml", inertia_log="/lab/inertia.csv")

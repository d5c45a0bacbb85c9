"""Two actuators that are not shipped, end to end, as a new user would (issue 14).

Each actuator's parameter set, bench logs and study live in three different folders and the
study is run from a fourth working directory:

- a compact RSEA whose worm is nearly frictionless (bench ``--worm-mu 0``), so that the
  identified effective inertia is near its nominal I_E = I_ww/N_W^2 + I_M and the paper's
  PID (pole placement p1 = p2 = 10 rad/s, K_P = 5) is unstable at 1 kHz
  (``rsea_design.bench.rig.default_rig`` documents |z| = 1.19 at mu = 0);
  ``synthesis.pid.method: optimize`` designs a PID for that plant and the firmware the header
  runs at 1 kHz (acceleration filter at pi/(4T));
- an RSEA whose friction (a1 = 3, a2 = 4 N m, a3 = 1.5 N m s/rad: twice to ten times
  [JMD11]'s) saturates the motor with the shipped SMC gains (lambda = 50 1/s, K from the
  bound), and a walk imported with ``rsea-design import gaitprint`` as the held-out walk.
"""

from __future__ import annotations

import json
import math
import shutil
import subprocess
from pathlib import Path

import pytest
import yaml

from rsea_design.cli import main
from rsea_design.cli.cmd_init import params_template
from rsea_design.errors import ExportError
from rsea_design.study.runner import load_results, run_study
from rsea_design.study.schema import load_study

ROOT = Path(__file__).resolve().parents[1]
GAIT = ROOT / "rsea_design" / "data" / "gait" / "healthy_young.csv"
RAW_WALK = ROOT / "data" / "real" / "gait" / "gaitprint" / "healthy_middle.csv"


def _params(path: Path, actuator: str, name: str, values: dict, drive: dict | None = None) -> Path:
    raw = yaml.safe_load(params_template(actuator, name))
    for k, v in values.items():
        raw["values"][k] = {"value": v, "unit": raw["values"][k]["unit"],
                            "source": "the lab's measurement (test)"}
    if drive:
        units = {"delay_samples": "samples", "current_lag_s": "s"}
        raw["drive"] = {k: {"value": v, "unit": units[k], "measured": "the lab's drive (test)"}
                        for k, v in drive.items()}
    path.parent.mkdir(parents=True, exist_ok=True)
    path.write_text(yaml.safe_dump(raw, sort_keys=False), encoding="utf-8")
    return path


@pytest.fixture(scope="module")
def crsea(tmp_path_factory):
    """params/, logs/, study/ and a working directory elsewhere; logs from `rsea-design bench`."""
    top = tmp_path_factory.mktemp("crsea")
    p = _params(top / "params" / "lab_crsea.yaml", "crsea", "lab_crsea", {
        "motor_inertia_kg_m2": 1.6e-5, "worm_wheel_inertia_kg_m2": 0.04,
        "extended_inertia_kg_m2": 0.04 / 100 + 1.6e-5,
        # the lab's own PID for the FRF test (stable at mu = 0: |z| = 0.99)
        "pid_kp": 2.0, "pid_ki": 10.0, "pid_kd": 0.1,
        # the lab's controller runs at 1 kHz (the template's 4 kHz is the shipped bench's)
        "sample_time_s": 0.001}, drive=BENCH_DRIVE)
    # the logs come from the bench on the set's drive (`bench --params`), the one the studies state
    logs = top / "data" / "logs"
    for exp in ("inertia", "closed_loop_frf"):
        assert main(["bench", exp, "--params", str(p), "--worm-mu", "0", "--out", str(logs)]) == 0
    (top / "work").mkdir()
    return top


#: the drive of the bench that made the lab's logs (`rsea-design bench`: default_rig('crsea'),
#: no transport delay, a 50 us current loop), stated for the study (issue 22: a set that states
#: no drive is checked on one sample of delay and 0.2 ms)
BENCH_DRIVE = {"delay_samples": 0.0, "current_lag_s": 5e-5}


def _crsea_study(top: Path, pid: dict, name: str) -> Path:
    s = {"name": name, "actuator": {"type": "crsea", "params": "../params/lab_crsea.yaml",
                                    "drive": BENCH_DRIVE},
         "identify": {"inertia": {"log": "../data/logs/inertia.csv"},
                      "frf": {"logs": ["../data/logs/closed_loop_frf_0.2Nm.csv",
                                       "../data/logs/closed_loop_frf_1.0Nm.csv"]}},
         "uncertainty": {"nominal": 1, "order": 2},
         "synthesis": {"pid": pid, "q_filter": {"order": 2, "margin_db": 15.0, "starts": 1},
                       "compare_paper_q": False},
         "analysis": {"monte_carlo": {"samples": 4, "sine_s": 0.5, "walking_s": 0.5}},
         "export": {"header": "rsea_gains.h", "source": "rsea_controller.c"}}
    path = top / "studies" / f"{name}.yaml"
    path.parent.mkdir(exist_ok=True)
    path.write_text(yaml.safe_dump(s, sort_keys=False), encoding="utf-8")
    return path


def test_crsea_paper_pid_unstable_on_the_identified_plant_is_warned_and_refused(crsea, monkeypatch,
                                                                                capsys):
    # issue 14 failures 1 and 3: the plant stage accepts the near-ideal worm; the unstable
    # sampled loop and the Monte Carlo below 100 % are stage warnings, in results.json's
    # warnings and on stderr
    monkeypatch.chdir(crsea / "work")
    study = _crsea_study(crsea, {"method": "poles"}, "paper_pid")
    with pytest.raises(ExportError, match="export refused the design"):
        run_study(Path("..") / "studies" / study.name, Path("../out/paper_pid"))
    doc, res = load_results(crsea / "out" / "paper_pid")
    assert res["plant"].identified and res["plant"].worm_friction_mu < 0.01   # near the ideal worm
    assert not res["discrete_check"].nominal_stable
    warns = "\n".join(doc["warnings"])
    assert "discrete_check: DesignWarning: the sampled torque loop is UNSTABLE" in warns
    assert "synthesis.pid.method: optimize" in warns            # the remedy
    assert "analysis: DesignWarning: Monte Carlo:" in warns and "below 100 %" in warns
    assert "export: refused" in warns and "export_refused" in doc
    assert "UNSTABLE" in capsys.readouterr().err


@pytest.mark.slow   # 35 s: the PID optimization's back-off on the sampled loop, the Monte Carlo
def test_crsea_pid_optimize_gives_a_stable_sampled_loop_on_the_identified_plant(crsea, monkeypatch):
    """issue 14 failure 4: `synthesis.pid.method: optimize` in YAML, designed against the plant
    the study identified and the firmware the header runs; its sampled loop is stable there and
    on the whole Monte Carlo.

    The firmware at 1 kHz: the bench firmware's 3000 rad/s derivative filter and an acceleration
    filter at pi/(4T) = 785 rad/s (the stage's default caps the bench's 3000 rad/s, which is
    0.95 pi/T at 1 kHz). Measured on this plant (mu = 0.0003, I_E = 4.16e-4 kg m^2) before the
    cap: with the 3000 rad/s acceleration filter no PID is stable (optimize_pid finds none from
    314 rad/s down to 1 rad/s with K_D floors 0.048 to 2 s; none on a grid of K_D 0.003 to
    0.3 s, w_n 1 to 300 rad/s, damping 0.7 to 3); with 785 rad/s optimize_pid gives K_P 3.51,
    K_I 194, K_D 0.0327 (|z| = 0.983 on the identified plant).
    """
    monkeypatch.chdir(crsea / "work")
    study = _crsea_study(crsea, {"method": "optimize"}, "optimized")
    out = crsea / "out" / "optimized"
    run_study(Path("..") / "studies" / study.name, Path("../out/optimized"), quiet=True)
    doc, res = load_results(out)
    chk = res["discrete_check"]
    assert chk.nominal_stable and chk.nominal_max_pole_abs < 1.0 and chk.all_stable
    assert chk.nominal_mu == pytest.approx(res["plant"].worm_friction_mu)
    # the check ran the design's own firmware (its filters and c_I), at 1 kHz
    fw = res["synthesis"].discrete
    assert fw.ts_s == 0.001 and chk.ts_s == 0.001
    assert fw.accel_filter_cutoff_rad_s == pytest.approx(math.pi / 4 / 0.001, rel=1e-12)
    assert chk.accel_filter_cutoff_rad_s == fw.accel_filter_cutoff_rad_s
    assert chk.derivative_filter_cutoff_rad_s == fw.pid.d_filter_cutoff_rad_s == 3000.0
    assert chk.ie_scale == fw.inertia_compensation == 1.0
    assert res["analysis"].n_stable == res["analysis"].n_samples
    assert not [w for w in doc["warnings"] if "UNSTABLE" in w or "Monte Carlo" in w]
    # one path rule: results.json names the parameter set relative to its own folder
    assert doc["config"]["actuator"]["params"] == "../../params/lab_crsea.yaml"
    assert (out / doc["provenance"]["study_file"]).resolve() == study.resolve()


@pytest.mark.slow
def test_crsea_optimized_header_compiles_and_verifies(crsea, monkeypatch, tmp_path):
    # issue 14 failure 2: the parameter set given by path travels in results.json; export and
    # --verify from another working directory never look for it by its name
    monkeypatch.chdir(crsea / "work")
    study = _crsea_study(crsea, {"method": "optimize"}, "optimized")
    run = run_study(Path("..") / "studies" / study.name, Path("../out/optimized"), quiet=True)
    out = crsea / "out" / "optimized"
    _compile(out / "rsea_gains.h", out / "rsea_controller.c", tmp_path)
    monkeypatch.chdir(tmp_path)
    assert main(["export", str(out), "--header", str(tmp_path / "g.h"), "--verify"]) == 0
    assert run.results["actuator"].name == "lab_crsea"


def _compile(header: Path, source: Path, tmp: Path) -> None:
    gcc = shutil.which("gcc")
    if gcc is None:
        pytest.skip("no gcc")
    main_c = tmp / "main.c"
    main_c.write_text(f'#include "{header.name}"\n#include "{source.with_suffix(".h").name}"\n'
                      "int main(void) { return 0; }\n", encoding="utf-8")
    r = subprocess.run([gcc, "-std=c99", "-Wall", "-Wextra", "-Werror", "-pedantic", "-c",
                        str(source), "-I", str(header.parent), "-o", str(tmp / "step.o")],
                       capture_output=True, text=True)
    assert r.returncode == 0, r.stderr
    r = subprocess.run([gcc, "-std=c99", "-Wall", "-Wextra", "-Werror", "-pedantic", "-c",
                        str(main_c), "-I", str(header.parent), "-o", str(tmp / "main.o")],
                       capture_output=True, text=True)
    assert r.returncode == 0, r.stderr


# ---------------------------------------------------------------------------------------------
# the RSEA


@pytest.fixture(scope="module")
def rsea(tmp_path_factory):
    top = tmp_path_factory.mktemp("rsea")
    _params(top / "params" / "lab_rsea.yaml", "rsea", "lab_rsea",
            {"friction_a1_Nm": 3.0, "friction_a2_Nm": 4.0, "friction_a3_Nm_s_per_rad": 1.5})
    _params(top / "params" / "lab_rsea_light.yaml", "rsea", "lab_rsea_light",
            {"friction_a1_Nm": 1.2, "friction_a2_Nm": 0.8})
    logs = top / "logs"
    assert main(["bench", "friction", "--params", str(top / "params" / "lab_rsea.yaml"),
                 "--out", str(logs)]) == 0
    assert main(["import", "gaitprint", str(RAW_WALK), "--out", str(logs / "walk.csv")]) == 0
    (top / "work").mkdir()
    return top


def _rsea_study(top: Path, params: str, name: str) -> Path:
    s = {"name": name, "actuator": {"type": "rsea", "params": f"../params/{params}.yaml"},
         "identify": {"friction": {"log": "../logs/friction.csv", "method": "regression",
                                   "use_in_design": False}},
         "smc": {"gait": {"file": str(GAIT), "held_out_file": "../logs/walk.csv", "side": "rt",
                          "duration_s": 6.0, "skip_s": 1.0, "body_mass_kg": 66.3,
                          "grf_fraction": 0.05},
                 "desired": {"method": "profile", "profile": {
                     "stance_flexion_Nm": 2.0, "swing_flexion_Nm": 3.0, "swing_extension_Nm": 3.0}},
                 # the shipped study's gains (studies/bae2011_rsea_smc.yaml)
                 "controller": {"lambda_per_s": 50.0, "eta_rad_s2": 20.0, "gain": "bound",
                                "uncertainty": {"a1": 0.2, "a2": 0.2, "a3": 0.2, "inertia": 0.2,
                                                "k": 0.1}},
                 "optimizer": {"grid_phi": 3, "grid_transition": 2, "max_evaluations": 6,
                               "verify_grid_phi": 3, "verify_grid_transition": 2,
                               "refine": "none"}},
         "export": {"header": "rsea_smc_gains.h", "source": "rsea_smc_controller.c",
                    "controller": "smc"}}
    path = top / "studies" / f"{name}.yaml"
    path.parent.mkdir(exist_ok=True)
    path.write_text(yaml.safe_dump(s, sort_keys=False), encoding="utf-8")
    return path


def test_rsea_friction_saturating_the_motor_is_warned_and_export_refuses(rsea, monkeypatch, capsys):
    # issue 14 failures 6 and 8: the held-out walk is evaluated and reported; a motor at its
    # 15 N m limit for more than 5 % of a trial is a warning, and the export refuses it
    monkeypatch.chdir(rsea / "work")
    study = _rsea_study(rsea, "lab_rsea", "heavy")
    with pytest.raises(ExportError, match=r"saturates the motor: at its 15 N m limit for"):
        run_study(Path("../studies/heavy.yaml"), Path("../out/heavy"))
    doc, res = load_results(rsea / "out" / "heavy")
    ev = res["smc.evaluation"]
    roles = {t.role: t for t in ev.trials}
    assert set(roles) == {"design", "held_out"}
    assert Path(roles["held_out"].gait_file) == (rsea / "logs" / "walk.csv").resolve()
    assert all(t.saturated_fraction > 0.05 for t in ev.trials)
    assert any("smc.evaluation: DesignWarning: smc: the motor is at its 15 N m limit" in w
               for w in doc["warnings"])
    assert "more than 5 %" in capsys.readouterr().err
    assert load_study(study).smc.gait.held_out_file == str((rsea / "logs" / "walk.csv").resolve())


def test_rsea_light_friction_exports_a_header_that_compiles_from_another_folder(rsea, monkeypatch,
                                                                                tmp_path):
    # issue 14 failure 2: the parameter set is a file outside the repository; export finds it
    # from results.json's folder whatever the working directory
    monkeypatch.chdir(rsea / "work")
    _rsea_study(rsea, "lab_rsea_light", "light")
    run = run_study(Path("../studies/light.yaml"), Path("../out/light"), quiet=True)
    ev = run.results["smc.evaluation"]
    assert all(t.saturated_fraction <= 0.05 for t in ev.trials)
    header = run.out_dir / "rsea_smc_gains.h"
    assert header.is_file()
    _compile(header, run.out_dir / "rsea_smc_controller.c", tmp_path)
    monkeypatch.chdir(tmp_path)
    assert main(["export", str(rsea / "out" / "light"), "--controller", "smc",
                 "--header", str(tmp_path / "g.h"), "--source", str(tmp_path / "c.c"),
                 "--verify"]) == 0
    doc = json.loads((rsea / "out" / "light" / "results.json").read_text())
    assert doc["config"]["actuator"]["params"] == "../../params/lab_rsea_light.yaml"

"""`init` writes a parameter set that is consistent by construction (issue 26).

The issue's new user: `init crsea` then N_W = 30 typed into the template kept the template's
worm geometry (A(phi, 0) = 10) and the plant stage refused the set with a message that had the
comparison the wrong way round. Now `init` takes the values as flags and derives the dependent
ones (worm_radius_ratio = N_W / tan(phi), I_ww = (I_E - I_M) N_W^2); a value typed into the
template by hand is refused by the plant stage naming the value to change.
"""

from __future__ import annotations

import json
import math
import subprocess
import sys

import pytest
import yaml

from rsea_design.analysis.plant import check_ideal_inertia, check_worm_geometry, worm_plant
from rsea_design.cli import main
from rsea_design.errors import ConfigError
from rsea_design.models.worm import worm_amplification
from rsea_design.params import load_params

#: the issue's compact RSEA: worm 30, spur 4, k = 25 N m/rad, I_E = 6.2e-5 kg m^2, 1 kHz
FLAGS = ["--n-worm", "30", "--n-spur", "4", "--spring-k", "25", "--extended-inertia", "6.2e-5",
         "--sample-time", "0.001", "--set", "motor_inertia_kg_m2=1.6e-5"]


def test_init_with_flags_gives_a_set_the_plant_stage_accepts(tmp_path, capsys):
    assert main(["init", "crsea", str(tmp_path / "act"), *FLAGS]) == 0
    out = json.loads(capsys.readouterr().out)
    p = load_params(out["params"])
    assert (p.n_worm, p.n_spur, p.spring_k_Nm_per_rad, p.sample_time_s) == (30.0, 4.0, 25.0, 1e-3)
    # the two rules, each to rounding (closed forms)
    assert float(worm_amplification(p.worm_angle_rad, 0.0, p.worm_radius_ratio)) == pytest.approx(30.0, rel=1e-12)
    assert p.worm_wheel_inertia_kg_m2 / 30.0 ** 2 + p.motor_inertia_kg_m2 == pytest.approx(6.2e-5, rel=1e-12)
    assert check_worm_geometry(p) == pytest.approx(30.0) and check_ideal_inertia(p) == pytest.approx(6.2e-5)
    assert worm_plant(p).worm_friction_mu == 0.0
    assert "given to rsea-design init" in p.provenance("n_worm")
    assert p.provenance("worm_radius_ratio").startswith("assumed: derived by rsea-design init")
    mapping = yaml.safe_load(open(out["mapping"]))
    assert mapping["format"] == "rsea-design-import-mapping/1"


def test_init_refuses_inconsistent_or_unknown_values(tmp_path, capsys):
    bad = ["--extended-inertia", "6.2e-5", "--set", "motor_inertia_kg_m2=1.6e-5",
           "--set", "worm_wheel_inertia_kg_m2=0.1"]
    assert main(["init", "crsea", str(tmp_path / "a"), *bad]) == 2
    err = capsys.readouterr().err.strip()
    assert "extended_inertia_kg_m2: found 6.2e-05 kg m^2" in err and "\n" not in err
    assert main(["init", "crsea", str(tmp_path / "b"), "--set", "n_wrom=30"]) == 2
    assert "did you mean" in capsys.readouterr().err.lower()
    assert main(["init", "crsea", str(tmp_path / "c"), "--n-worm", "nan"]) == 2
    assert "n_worm: found nan" in capsys.readouterr().err
    assert not (tmp_path / "a").exists() and not (tmp_path / "b").exists()


def test_a_value_typed_into_the_template_is_refused_with_the_remedy(tmp_path, capsys):
    assert main(["init", "crsea", str(tmp_path / "act")]) == 0
    path = tmp_path / "act" / "params.yaml"
    raw = yaml.safe_load(path.read_text())
    raw["values"]["n_worm"]["value"] = 30.0            # edited by hand, nothing else
    path.write_text(yaml.safe_dump(raw, sort_keys=False))
    p = load_params(path)
    with pytest.raises(ConfigError) as err:
        worm_plant(p, params_file=str(path))
    msg = str(err.value)
    ratio = 30.0 / math.tan(p.worm_angle_rad)
    assert "A(phi, 0) = (r_ww/r_wg) tan(phi) = 10" in msg and "values.n_worm = 30" in msg
    assert f"{ratio:.6g}" in msg and "init crsea DIR --n-worm 30" in msg


@pytest.mark.slow      # ~70 s: the bench's experiments and the whole study
def test_init_bench_and_study_of_the_new_crsea_complete_and_export_in_float(tmp_path):
    """issue 26's done-when: `init crsea DIR --n-worm 30 ...` gives a set whose study completes
    and exports in float. The user states the drive they measured (here the bench's: no delay,
    50 us) and the PID the FRF logs were measured with (stable on it at 1 kHz: K_P 2, K_I 10,
    K_D 0.1, tests/test_new_actuators.py), and runs it from another working directory."""
    d, work = tmp_path / "act", tmp_path / "work"
    work.mkdir()
    cli = [sys.executable, "-m", "rsea_design"]
    pid = ["--set", "pid_kp=2.0", "--set", "pid_ki=10.0", "--set", "pid_kd=0.1"]
    subprocess.run([*cli, "init", "crsea", str(d), *FLAGS, *pid], check=True, cwd=work,
                   capture_output=True)
    with open(d / "params.yaml", "a", encoding="utf-8") as fh:
        fh.write("drive:\n"
                 "  delay_samples: {value: 0, unit: samples, measured: \"scope (test)\"}\n"
                 "  current_lag_s: {value: 5.0e-5, unit: s, datasheet: \"amplifier (test)\"}\n")
    subprocess.run([*cli, "bench", "all", "--params", str(d / "params.yaml"), "--seed", "7",
                    "--out", str(d / "logs")], check=True, cwd=work, capture_output=True)
    r = subprocess.run([*cli, "run", str(d / "study.yaml"), "--out", str(tmp_path / "out"),
                        "--quiet", "--json"], cwd=work, capture_output=True, text=True)
    assert r.returncode == 0, r.stderr[-3000:]
    header = (tmp_path / "out" / "rsea_gains.h").read_text()
    assert "typedef float rsea_real_t" in header and "RSEA_SAMPLE_TIME_S 0.001f" in header

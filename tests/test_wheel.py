"""The built wheel carries its data: installed into a fresh venv and run from a folder outside
the checkout, it runs `bench`, `examples` and a study from the copied examples up to `export`.

The wheel is built (no build isolation: setuptools comes from the lock) from a copy of the
checkout; the fresh venv sees the project venv's dependencies through a `.pth` line (not its
editable install of rsea_design: a plain path line does not run that folder's own `.pth` files),
so nothing is downloaded. The full shipped kong study (about 30 s and more) and `export --verify`
are the slow test.
"""

import filecmp
import json
import os
import shutil
import subprocess
import sys
import sysconfig
from pathlib import Path

import pytest
import yaml

ROOT = Path(__file__).resolve().parents[1]
SOURCES = ("rsea_design", "studies", "data", "pyproject.toml", "setup.py", "MANIFEST.in",
           "README.md", "requirements.lock")


def _run(cmd, cwd, timeout=600, ok=True):
    env = {k: v for k, v in os.environ.items() if k not in ("PYTHONPATH", "PYTHONHOME")}
    env["MPLBACKEND"] = "Agg"
    out = subprocess.run([str(c) for c in cmd], cwd=cwd, capture_output=True, text=True,
                         timeout=timeout, env=env)
    if ok:
        assert out.returncode == 0, f"{cmd}: exit {out.returncode}\n{out.stderr[-3000:]}"
    return out


@pytest.fixture(scope="module")
def wheel_venv(tmp_path_factory):
    tmp = tmp_path_factory.mktemp("wheel")
    src = tmp / "src"
    src.mkdir()
    for name in SOURCES:
        p = ROOT / name
        if p.is_dir():
            shutil.copytree(p, src / name, ignore=shutil.ignore_patterns("__pycache__", "*.pyc"))
        else:
            shutil.copy2(p, src / name)
    _run([sys.executable, "-m", "pip", "wheel", "--quiet", "--no-deps", "--no-build-isolation",
          "-w", tmp / "dist", src], cwd=tmp)
    (wheel,) = (tmp / "dist").glob("rsea_design-*.whl")
    venv = tmp / "venv"
    _run([sys.executable, "-m", "venv", "--without-pip", venv], cwd=tmp)
    py = venv / "bin" / "python"
    site = Path(_run([py, "-c", "import sysconfig; print(sysconfig.get_paths()['purelib'])"],
                     cwd=tmp).stdout.strip())
    # the project venv's packages (numpy, casadi, ...) as a plain path: no editable finder
    (site / "project_deps.pth").write_text(sysconfig.get_paths()["purelib"] + "\n")
    _run([sys.executable, "-m", "pip", "--python", py, "install", "--quiet", "--no-deps",
          wheel], cwd=tmp)
    work = tmp / "work"
    work.mkdir()
    return {"venv": venv, "wheel": wheel, "work": work, "bin": venv / "bin"}


def test_wheel_imports_from_the_venv_not_the_checkout(wheel_venv):
    out = _run([wheel_venv["bin"] / "python", "-c",
                "import rsea_design, rsea_design.params as p; print(rsea_design.__file__); "
                "print(p.available_params())"], cwd=wheel_venv["work"])
    path, names = out.stdout.splitlines()
    assert Path(path).is_relative_to(wheel_venv["venv"]), path
    assert names == "['bae2011_rsea', 'kong2012_crsea']"


def test_wheel_holds_package_data_and_examples_with_licence_notes(wheel_venv):
    import zipfile

    names = set(zipfile.ZipFile(wheel_venv["wheel"]).namelist())
    for f in ("rsea_design/data/params/kong2012_crsea.yaml", "rsea_design/data/gait/healthy_young.csv",
              "rsea_design/data/gait/SOURCE.md", "rsea_design/data/logs/walking.csv",
              "rsea_design/export/templates/rsea_gains.h.j2",
              "rsea_design/examples/studies/kong2012_crsea.yaml",
              "rsea_design/examples/data/logs/inertia.csv",
              "rsea_design/examples/data/real/gait/gaitprint/SOURCE.md",
              "rsea_design/examples/data/real/friction/tro2021/LICENSE"):
        assert f in names, f


def test_wheel_runs_bench_and_its_check_outside_the_checkout(wheel_venv):
    rsea, work = wheel_venv["bin"] / "rsea-design", wheel_venv["work"]
    _run([rsea, "bench", "walking", "--out", "logs"], cwd=work)   # replays the packaged walk
    out = _run([rsea, "bench", "walking", "--out", "logs", "--check"], cwd=work)
    assert "walking.csv: ok, byte-identical" in out.stderr
    # the same bytes as the checkout's shipped log (and its packaged copy)
    assert (work / "logs" / "walking.csv").read_bytes() == (ROOT / "data/logs/walking.csv").read_bytes()


def test_wheel_examples_then_a_study_to_export(wheel_venv):
    rsea, work = wheel_venv["bin"] / "rsea-design", wheel_venv["work"]
    out = json.loads(_run([rsea, "examples", "ex"], cwd=work).stdout)
    assert sorted(Path(s).name for s in out["studies"]) == sorted(
        p.name for p in (ROOT / "studies").glob("*.yaml"))
    again = _run([rsea, "examples", "ex"], cwd=work, ok=False)
    assert again.returncode == 2 and "folder is not empty" in again.stderr
    # a small study on the copied shipped logs that reaches the firmware export: two FRF logs,
    # the paper's PID and Q, the identified plant (inertia log), no Monte Carlo
    study = {"name": "wheel_mini", "actuator": {"type": "crsea", "params": "kong2012_crsea"},
             "identify": {"inertia": {"log": "../data/logs/inertia.csv"},
                          "frf": {"logs": ["../data/logs/closed_loop_frf_0.2Nm.csv",
                                           "../data/logs/closed_loop_frf_1.0Nm.csv"]}},
             "uncertainty": {"nominal": 1, "order": 2, "margin_db": 0.0},
             "synthesis": {"pid": {"method": "poles", "poles_rad_s": [10, 10], "kp": 5.0},
                           "q_filter": {"source": "paper", "margin_db": 10.0},
                           "discretization": {"method": "matched"},   # the set's 4 kHz
                           # the paper PID's margins on the bench's drive (studies/kong2012_crsea.yaml)
                           "margins": {"delay_margin_samples": 0.1, "gain_margin_db": 2.0,
                                       "phase_margin_deg": 3.0, "peak_sensitivity_db": 25.0},
                           "compare_paper_q": False},
             "report": {"formats": ["png"]},
             "export": {"header": "rsea_gains.h", "precision": "double",
                        "controller": "torque_loop"}}
    (work / "ex" / "studies" / "wheel_mini.yaml").write_text(yaml.safe_dump(study))
    res = json.loads(_run([rsea, "run", "ex/studies/wheel_mini.yaml", "--out", "out", "--quiet",
                           "--json"], cwd=work).stdout)
    assert res["exported"], res
    header = (work / "out" / "rsea_gains.h").read_text()
    assert "#define RSEA_PID_KP" in header


def test_packaged_copies_equal_the_data_files():
    # the code's copies in rsea_design/data/ and the studies' files in data/ must not drift apart
    pairs = [("rsea_design/data/gait/healthy_young.csv", "data/real/gait/gaitprint/healthy_young.csv"),
             ("rsea_design/data/gait/SOURCE.md", "data/real/gait/gaitprint/SOURCE.md"),
             ("rsea_design/data/logs/walking.csv", "data/logs/walking.csv")]
    for a, b in pairs:
        assert filecmp.cmp(ROOT / a, ROOT / b, shallow=False), f"{a} differs from {b}"


@pytest.mark.slow
def test_wheel_runs_the_shipped_kong_study(wheel_venv):
    rsea, work = wheel_venv["bin"] / "rsea-design", wheel_venv["work"]
    if not (work / "ex").exists():
        _run([rsea, "examples", "ex"], cwd=work)
    res = json.loads(_run([rsea, "run", "ex/studies/kong2012_crsea.yaml", "--out", "kong",
                           "--quiet", "--json"], cwd=work, timeout=1800).stdout)
    assert res["exported"] and (work / "kong" / "rsea_gains.h").exists()
    # export again from results.json with --verify: the packaged walk and bench walking log
    if shutil.which("cc") or shutil.which("gcc") or shutil.which("clang"):
        ver = json.loads(_run([rsea, "export", "kong", "--header", "again.h", "--verify",
                               "--json"], cwd=work).stdout)
        assert ver["verify"]["passed"] and len(ver["verify"]["trajectories"]) == 3

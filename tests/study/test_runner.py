"""Runner and cache: what re-runs when an input changes (the run's own log of stages), --force,
results.json provenance, and the report rebuilt from results.json alone."""

import json

import pytest
import yaml

from rsea_design import __version__
from rsea_design.cli import main
from rsea_design.study.runner import load_results, run_study

from .conftest import dwell_log, synthetic_frfs


def _study(d, **changes):
    data = {"name": "cache-test", "actuator": {"params": "kong2012_crsea"},
            "identify": {"frf": {"logs": ["dwell.csv"]}},
            "uncertainty": {"frfs": ["g0.csv", "g1.csv"], "order": 1},
            "report": {"formats": ["png"]}}
    data.update(changes)
    p = d / "study.yaml"
    p.write_text(yaml.safe_dump(data), encoding="utf-8")
    return p


@pytest.fixture
def frf_files(study_dir):
    synthetic_frfs(study_dir, n=25, w_max_exp=2.5)
    return study_dir


def test_cache_reruns_only_what_changed(frf_files):
    d = frf_files
    out = d / "out"
    first = run_study(_study(d), out, quiet=True)
    assert first.ran == ["actuator", "identify.frf", "uncertainty"] and first.cached == []
    doc1 = json.loads((out / "results.json").read_text())

    again = run_study(_study(d), out, quiet=True)
    assert again.ran == [] and again.cached == ["actuator", "identify.frf", "uncertainty"]
    assert json.loads((out / "results.json").read_text()) == doc1

    # one uncertainty setting changed: only the uncertainty stage re-runs
    changed = run_study(_study(d, uncertainty={"frfs": ["g0.csv", "g1.csv"], "order": 2}), out, quiet=True)
    assert changed.ran == ["uncertainty"] and changed.cached == ["actuator", "identify.frf"]

    # an input file changed: its stage and the ones that may read its result re-run (the
    # uncertainty stage takes the identify.frf result when the study has one, whatever its
    # frfs key says: its signature is its key)
    dwell_log(d / "dwell.csv", gain=0.9)
    changed = run_study(_study(d), out, quiet=True)
    assert changed.ran == ["identify.frf", "uncertainty"] and changed.cached == ["actuator"]

    forced = run_study(_study(d), out, force=True, quiet=True)
    assert forced.ran == ["actuator", "identify.frf", "uncertainty"]


def test_changed_stage_code_reruns_every_stage_but_report_code_does_not(frf_files, monkeypatch):
    # a model or simulation edited between commits keeps the version string: the stages are
    # keyed by the hash of the source outside report/, export/ and cli/ as well
    from rsea_design.study import runner

    d = frf_files
    out = d / "out"
    run_study(_study(d), out, quiet=True)
    real = runner.code_hash
    assert real(exclude=("report", "export", "cli")) != real()
    monkeypatch.setattr(runner, "code_hash", lambda exclude=(): real(exclude) + ("x" if exclude else ""))
    r = run_study(_study(d), out, quiet=True)
    assert r.ran == ["actuator", "identify.frf", "uncertainty"] and r.cached == []
    monkeypatch.setattr(runner, "code_hash", lambda exclude=(): real(exclude) + ("x" if exclude else "y"))
    r = run_study(_study(d), out, quiet=True)
    assert r.ran == [], "only the report and export steps read report/export code"


def test_downstream_of_a_changed_result_reruns(study_dir):
    d = study_dir
    study = _study(d, uncertainty={"order": 1})  # W from identify.frf's result
    out = d / "out"
    run_study(study, out, quiet=True)
    dwell_log(d / "dwell.csv", gain=0.95)
    r = run_study(study, out, quiet=True)
    assert r.ran == ["identify.frf", "uncertainty"] and r.cached == ["actuator"]


def test_results_json_provenance_and_round_trip(frf_files):
    d = frf_files
    out = d / "out"
    run = run_study(_study(d), out, quiet=True)
    doc, results = load_results(out)
    prov = doc["provenance"]
    assert prov["toolkit_version"] == __version__
    # one path rule: results.json's paths are relative to its own folder (out = study/out)
    assert set(prov["inputs"]) >= {"../dwell.csv", "../g0.csv", "../g1.csv"}
    assert all(len(h) == 64 for h in prov["inputs"].values())
    assert len(prov["config_hash"]) == 64
    assert doc["config"]["identify"]["frf"]["logs"] == ["../dwell.csv"]  # relative, portable
    assert (out / prov["study_file"]).resolve() == (d / "study.yaml").resolve()
    for name, res in run.results.items():
        assert results[name] == res, name  # exact JSON round trip
        assert doc["stages"][name]["kind"] == type(res).kind
    # the FRF of the first-order lag 1/(1 + s/50) at 2 rad/s (closed form, 1e-6)
    frf = results["identify.frf"].frfs[0]
    assert abs(frf.response[0] - 1 / (1 + 2j / 50)) < 1e-6


def test_config_hash_independent_of_location(frf_files, tmp_path):
    import shutil

    d = frf_files
    run_study(_study(d), d / "out", quiet=True)
    d2 = tmp_path / "elsewhere" / "copy"
    shutil.copytree(d, d2, ignore=shutil.ignore_patterns("out"))
    run_study(d2 / "study.yaml", d2 / "out", quiet=True)
    h1 = load_results(d / "out")[0]["provenance"]["config_hash"]
    h2 = load_results(d2 / "out")[0]["provenance"]["config_hash"]
    assert h1 == h2


def test_report_rebuilds_from_results_json_alone(frf_files, monkeypatch, capsys):
    d = frf_files
    out = d / "out"
    run_study(_study(d), out, quiet=True)
    html1 = (out / "report.html").read_text()
    (out / "report.html").unlink()

    def boom(*a, **k):
        raise AssertionError("a stage was recomputed by `rsea-design report`")

    import rsea_design.identify.frf as ifrf
    import rsea_design.study.stages as stages
    import rsea_design.uncertainty as unc
    import rsea_design.uncertainty.weight as uw

    for mod, name in ((ifrf, "frf_from_file_or_log"), (unc, "fit_weight"), (uw, "fit_weight"),
                      (stages, "frf_from_file_or_log"), (stages, "fit_weight"),
                      (stages, "run_uncertainty"), (stages, "run_identify_frf")):
        monkeypatch.setattr(mod, name, boom)
    assert main(["report", str(out)]) == 0
    assert "report:" in capsys.readouterr().out
    assert (out / "report.html").read_text() == html1


def test_progress_lines_unless_quiet(frf_files, capsys):
    d = frf_files
    run_study(_study(d), d / "out", progress=True)
    err = capsys.readouterr().err
    assert "[1/3] actuator" in err and "wrote" in err
    run_study(_study(d), d / "out", progress=True, quiet=True)
    assert capsys.readouterr().err == ""
    run_study(_study(d), d / "out", progress=False)
    assert capsys.readouterr().err == ""
    # stderr is not a terminal under pytest (a CI log): nothing by default (issue 26: progress
    # on a terminal only, unless asked with progress=True / --progress, as above)
    run_study(_study(d), d / "out")
    assert capsys.readouterr().err == ""


def test_report_of_a_folder_without_results(tmp_path, capsys):
    assert main(["report", str(tmp_path)]) == 2
    assert "results.json: no such file" in capsys.readouterr().err


def test_unchanged_run_does_not_redraw_the_report(frf_files, monkeypatch):
    import rsea_design.study.runner as runner

    d = frf_files
    out = d / "out"
    run_study(_study(d), out, quiet=True)
    html = (out / "report.html").read_text()

    def boom(*a, **k):
        raise AssertionError("report redrawn although nothing changed")

    monkeypatch.setattr(runner, "build_report", boom)     # where the runner calls it
    again = run_study(_study(d), out, quiet=True)
    assert again.report_path.read_text() == html and again.figures
    # a report file gone (or edited): the report step runs again
    (out / "report.html").unlink()
    with pytest.raises(AssertionError, match="report redrawn"):
        run_study(_study(d), out, quiet=True)


def test_friction_stage_fits_a_folder_of_steady_state_runs(tmp_path):
    # identify.friction.log may be a folder of EPOS constant-speed runs: a friction map.
    # Reference: the real 60:1 worm drive of TRO 2021 (data/real/friction/tro2021/driveNo3),
    # whose fitted RMS residual must stay below 10 % of the Coulomb term (issue 3).
    from pathlib import Path

    from rsea_design.study import run_study

    root = Path(__file__).resolve().parents[2]
    folder = root / "data/real/friction/tro2021/driveNo3/steady_state/0.096kg"
    study = tmp_path / "s.yaml"
    study.write_text(f"name: fmap\nactuator: {{params: kong2012_crsea}}\n"
                     f"identify:\n  friction: {{log: {folder}, use_in_design: false}}\n")
    run = run_study(study, tmp_path / "out", quiet=True)
    fit = run.results["identify.friction"]
    assert type(fit).__name__ == "FrictionMapFit"
    assert fit.to_dict()["rms_residual_Nm"] < 0.1 * abs(fit.to_dict()["a2_Nm"])

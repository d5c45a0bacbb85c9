"""`rsea-design report` takes DIR or DIR/results.json; any other file is one clear error."""

from __future__ import annotations

import yaml

from rsea_design.cli import main
from rsea_design.study.runner import run_study


def _study(tmp_path):
    study = tmp_path / "study.yaml"
    study.write_text(yaml.safe_dump({"name": "tiny", "actuator": {"params": "kong2012_crsea"},
                                     "report": {"figures": False}}), encoding="utf-8")
    out = tmp_path / "out"
    run_study(study, out, quiet=True)
    return out


def test_report_of_results_json_writes_into_its_folder(tmp_path, capsys):
    out = _study(tmp_path)
    (out / "report.html").unlink()
    assert main(["report", str(out / "results.json")]) == 0
    assert (out / "report.html").is_file()
    assert not (out / "results.json").is_dir()
    assert str(out / "report.html") in capsys.readouterr().out


def test_report_of_another_file_is_one_line_exit_2(tmp_path, capsys):
    f = tmp_path / "friction.csv"
    f.write_text("t\n0\n", encoding="utf-8")
    assert main(["report", str(f)]) == 2
    err = capsys.readouterr().err
    assert err.count("\n") == 1 and "is a file; expected a folder" in err

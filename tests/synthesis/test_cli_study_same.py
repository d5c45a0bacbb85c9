"""`rsea-design synthesize` and `rsea-design run` give the same design for the same inputs
(issue 22): the command runs the study's stages on the study its flags make
(cmd_synthesize.study_of), so the FRFs are re-looped to the designed PID, W is checked on the
designed loop and the sampled loop is checked on the stated drive exactly as in the study.

Each path writes the study a user would write for the same inputs, runs it with
`rsea-design run`, and compares its results.json with `synthesize --json`: the same code on the
same numbers, so equal to the last digit (no tolerance)."""

from __future__ import annotations

import json
from pathlib import Path

import pytest
import yaml

from rsea_design.cli import main
from rsea_design.controller.sos import firmware_sos

ROOT = Path(__file__).resolve().parents[2]
#: two of the shipped sine-dwell logs (measured with K_P 5, K_I 25.1, K_D 0.251, c_I 1 at 4 kHz)
LOGS = [str(ROOT / "data" / "logs" / f"closed_loop_frf_{a}Nm.csv") for a in ("0.2", "0.6")]


def _both(tmp_path, capsys, flags: list[str], study: dict, logs=LOGS):
    # W as a user makes it: `rsea-design uncertainty` on the measured loop's FRFs
    w = tmp_path / "W.json"
    assert main(["uncertainty", *LOGS, "--order", "2", "--out", str(w)]) == 0
    capsys.readouterr()
    assert main(["synthesize", "--uncertainty", str(w), *(["--frf", *logs] if logs else []),
                 "--starts", "1", *flags, "--json"]) == 0
    cap = capsys.readouterr()
    cli = json.loads(cap.out)
    study = {"name": "same", "actuator": {"type": "crsea", "params": "kong2012_crsea",
                                           **study.pop("actuator", {})},
             **({"identify": {"frf": {"logs": logs}}} if logs else {}), **study}
    study["synthesis"]["uncertainty"] = str(w)
    study["synthesis"]["q_filter"] = {"starts": 1, **study["synthesis"].get("q_filter", {})}
    study["synthesis"]["compare_paper_q"] = False
    path = tmp_path / "same.yaml"
    path.write_text(yaml.safe_dump(study), encoding="utf-8")
    assert main(["run", str(path), "--out", str(tmp_path / "run"), "--quiet"]) in (0, None)
    capsys.readouterr()
    doc = json.loads((tmp_path / "run" / "results.json").read_text())
    return cli, cap.err, {k: v["result"] for k, v in doc["stages"].items()}


def _same_design(cli, res):
    syn, chk = res["synthesis"], res["discrete_check"]
    assert cli["Q"] == {"num": syn["q_num"], "den": syn["q_den"]}
    assert cli["pid"] == {"KP": syn["pid"]["KP"], "KI": syn["pid"]["KI"], "KD": syn["pid"]["KD"]}
    assert cli["margin_db"] == syn["margin_db"]
    # the CLI's Q_sos keeps the firmware's five numbers a section, results.json SciPy's six
    assert cli["discrete"]["Q_sos"] == [list(s) for s in firmware_sos(syn["discrete"]["q_sos"])]
    assert cli["inertia_compensation"] == syn["discrete"]["inertia_compensation"]
    assert cli["discrete_check"]["max_pole_abs"] == chk["max_pole_abs"]
    assert cli["margins"]["worst"] == chk["worst_margins"]
    assert cli["drive"] == res["actuator"]["drive"]


def test_another_pid_on_a_stated_drive_is_relooped_alike(tmp_path, capsys):
    # pole placement at K_P 4.8 (the logs' PID is K_P 5; further off, the W fitted to the
    # measured loop no longer covers the re-looped FRFs and both refuse it): the FRFs are carried
    # over to the designed loop in both; the drive stated for the run (one sample, 0.2 ms)
    cli, err, res = _both(
        tmp_path, capsys, ["--kp", "4.8", "--delay-samples", "1", "--current-lag", "2e-4"],
        {"actuator": {"drive": {"delay_samples": 1.0, "current_lag_s": 2e-4}},
         "synthesis": {"pid": {"method": "poles", "kp": 4.8}}})
    _same_design(cli, res)
    assert cli["drive"]["delay_samples"] == 1.0 and cli["drive"]["current_lag_s"] == 2e-4
    assert cli["drive"]["provenance"]["delay_samples"].startswith("stated: ")
    # the command now designs on the re-looped FRFs, as the study does, and says so; and, as the
    # plant stage does, it compares the stated drive with the one the FRFs show (the bench's:
    # no delay)
    assert "closed_loop_frf_0.2Nm.csv: re-looped from the measurement's controller" in err
    assert any("re-looped" in d for d in res["synthesis"]["diagnostics"])
    assert "warning: drive delay disagrees with the FRFs" in err
    assert cli["plant"] == res["plant"]


@pytest.mark.slow
def test_pid_optimize_on_the_stated_drive_is_the_studys(tmp_path, capsys):
    # `pid: optimize` on the stated drive (one sample, 0.2 ms) at c_I 0, on W alone (its PID is
    # far from the logs' K_P 5, whose W would not cover the re-looped FRFs): the same PID
    # (optimized on the same sampled loop, mu grid and margin targets), Q and margins (the
    # optimizer runs twice)
    cli, _, res = _both(
        tmp_path, capsys,
        ["--pid", "optimize", "--delay-samples", "1", "--current-lag", "2e-4",
         "--inertia-compensation", "0"],
        {"actuator": {"drive": {"delay_samples": 1.0, "current_lag_s": 2e-4}},
         "synthesis": {"pid": {"method": "optimize", "inertia_compensation": 0.0}}}, logs=None)
    _same_design(cli, res)

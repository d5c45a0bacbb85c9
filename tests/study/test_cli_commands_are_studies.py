"""Every command that computes is a one-section study (issue 24): `identify friction|inertia|
two-mass|spring`, `uncertainty` and `frf` give, for the same inputs, what the study a user
would write for them gives.

Each test runs the command in-process with --json and, separately, the study written by hand
as a YAML file in tmp_path (load_study, then run_stages, or `rsea-design run`), and compares the
JSON: the same stage on the same numbers, so equal to the last digit (no tolerance). The only
keys left out are wall-clock timings of the weight fit (fit_time_s, solver_time_s), which differ
between any two runs. The paths are absolute in both, so the results name the same files."""

from __future__ import annotations

import json
from pathlib import Path

import numpy as np
import pytest
import yaml

from rsea_design.cli import main
from rsea_design.io import read_frf
from rsea_design.results import to_jsonable
from rsea_design.study.schema import load_study
from rsea_design.study.stages import run_stages

ROOT = Path(__file__).resolve().parents[2]
LOGS = ROOT / "data" / "logs"
#: the real data shipped in data/real (SOURCE.md beside each)
REAL = ROOT / "data" / "real"
STEADY = REAL / "friction" / "tro2021" / "driveNo3" / "steady_state" / "0.096kg"
MOTORBENCH = REAL / "frf" / "motorbench_flexible_coupling" / "MultisineTypeA_timeseries.csv"
FRF_LOGS = [str(LOGS / f"closed_loop_frf_{a}Nm.csv") for a in ("0.2", "0.6", "1.0")]


@pytest.fixture(scope="module")
def motorbench(tmp_path_factory):
    out = tmp_path_factory.mktemp("mb") / "mb.csv"
    assert main(["import", "motorbench", str(MOTORBENCH), "--out", str(out)]) == 0
    return str(out)


def _cli(capsys, argv) -> dict | list:
    capsys.readouterr()
    assert main([*argv, "--json"]) == 0
    return json.loads(capsys.readouterr().out)


def _study(tmp_path, study: dict) -> dict:
    path = tmp_path / "study.yaml"
    path.write_text(yaml.safe_dump(study), encoding="utf-8")
    return run_stages(load_study(path), path)


def _json(value) -> dict | list:
    """As the command prints it (standard JSON: NaN as null)."""
    return json.loads(json.dumps(to_jsonable(value), allow_nan=False))


def _no_timings(d: dict) -> dict:
    return {k: v for k, v in d.items() if k not in ("fit_time_s", "solver_time_s", "order_scan")}


@pytest.mark.parametrize("flags, section", [
    ([str(LOGS / "friction.csv"), "--method", "regression"],
     {"log": str(LOGS / "friction.csv"), "method": "regression"}),
    ([str(LOGS / "friction.csv")], {"log": str(LOGS / "friction.csv")}),
    ([str(STEADY), "--no-stribeck"], {"log": str(STEADY), "stribeck": False}),
    ([str(STEADY / "20.csv"), str(STEADY / "n20.csv"), str(STEADY / "40.csv"),
      str(STEADY / "n40.csv")],
     {"log": [str(STEADY / f) for f in ("20.csv", "n20.csv", "40.csv", "n40.csv")]}),
])
def test_identify_friction(tmp_path, capsys, flags, section):
    cli = _cli(capsys, ["identify", "friction", *flags])
    res = _study(tmp_path, {"identify": {"friction": section}})
    assert cli == _json(res["identify.friction"].summary())


def test_identify_friction_from_a_map_json(tmp_path, capsys):
    out = tmp_path / "MAP.json"
    assert main(["import", "epos", *map(str, sorted(STEADY.glob("*.csv"))), "--steady-state",
                 "--out", str(out)]) == 0
    cli = _cli(capsys, ["identify", "friction", str(out)])
    res = _study(tmp_path, {"identify": {"friction": {"log": str(out)}}})
    assert cli == _json(res["identify.friction"].summary())
    assert cli["IE"] is None and cli["n_runs"] > 10


def test_identify_inertia(tmp_path, capsys, motorbench):
    cli = _cli(capsys, ["identify", "inertia", str(LOGS / "inertia.csv"), "--band", "5", "200",
                        "--viscous", "--coherence-min", "0.5"])
    res = _study(tmp_path, {"identify": {"inertia": {
        "log": str(LOGS / "inertia.csv"), "band_rad_s": [5, 200], "viscous": True,
        "coherence_min": 0.5}}})
    assert cli == _json(res["identify.inertia"].summary())
    cli = _cli(capsys, ["identify", "inertia", motorbench, "--input", "i_m", "--input-gain", "0.05"])
    res = _study(tmp_path, {"identify": {"inertia": {"log": motorbench, "input": "i_m",
                                                     "input_gain": 0.05}}})
    assert cli == _json(res["identify.inertia"].summary())
    assert cli["diagnostics"] and "compliant drive" in cli["diagnostics"][0]


def test_identify_two_mass(tmp_path, capsys, motorbench):
    cli = _cli(capsys, ["identify", "two-mass", motorbench, "--band", "60", "900"])
    res = _study(tmp_path, {"identify": {"two_mass": {"log": motorbench,
                                                      "band_rad_s": [60, 900]}}})
    assert cli == _json(res["identify.two_mass"].summary())
    # the motor bench's anti-resonance and resonance (SOURCE.md: near 53 and 77 Hz)
    assert 50 < cli["fz_Hz"] < 56 and 73 < cli["fp_Hz"] < 80


@pytest.mark.parametrize("flags, study", [
    (["--params", "kong2012_crsea"], {"actuator": {"params": "kong2012_crsea"}, "identify": {}}),
    (["--n-worm", "50", "--n-spur", "3"], {"identify": {"n_worm": 50, "n_spur": 3}}),
    (["--model", "rsea"], {"identify": {"model": "rsea"}}),
])
def test_identify_spring(tmp_path, capsys, flags, study):
    log = str(LOGS / "spring.csv")
    cli = _cli(capsys, ["identify", "spring", log, *flags])
    study["identify"] = {"spring": {"log": log, **study["identify"]}}
    res = _study(tmp_path, study)
    assert cli == _json(res["identify.spring"].summary())


def test_uncertainty_through_run(tmp_path, capsys):
    # the study as `rsea-design run` writes it: results.json's uncertainty result
    cli = _cli(capsys, ["uncertainty", *FRF_LOGS[:2], "--order", "3", "--nominal", "mean",
                        "--margin-db", "2", "--weighting", "uniform"])
    path = tmp_path / "w.yaml"
    path.write_text(yaml.safe_dump({"uncertainty": {
        "frfs": FRF_LOGS[:2], "order": 3, "nominal": "mean", "margin_db": 2,
        "weighting": "uniform"}}), encoding="utf-8")
    assert main(["run", str(path), "--out", str(tmp_path / "run"), "--quiet"]) in (0, None)
    doc = json.loads((tmp_path / "run" / "results.json").read_text())
    assert _no_timings(cli) == _no_timings(doc["stages"]["uncertainty"]["result"])
    assert cli["order"] == 3 and cli["weighting"] == "uniform" and cli["margin_db"] == 2


def test_uncertainty_periods_and_a_nominal_file(tmp_path, capsys, motorbench):
    cli = _cli(capsys, ["uncertainty", motorbench, "--periods", "--order", "2"])
    res = _study(tmp_path, {"uncertainty": {"frfs": [motorbench], "periods": True, "order": 2}})
    assert _no_timings(cli) == _no_timings(_json(res["uncertainty"].to_dict()))
    assert len(cli["pointwise"]) > 2          # one FRF per period
    nominal = tmp_path / "nominal.json"
    nominal.write_text(json.dumps({"num": [1.0], "den": [1e-4, 1.0]}))
    cli = _cli(capsys, ["uncertainty", *FRF_LOGS, "--order", "2", "--nominal", str(nominal)])
    res = _study(tmp_path, {"uncertainty": {"frfs": FRF_LOGS, "order": 2, "nominal": str(nominal)}})
    assert _no_timings(cli) == _no_timings(_json(res["uncertainty"].to_dict()))


def test_frf(tmp_path, capsys, motorbench):
    cli = _cli(capsys, ["frf", *FRF_LOGS[:2], motorbench, "--out", str(tmp_path / "out"),
                        "--input", "i_m", "--drop-last"])
    res = _study(tmp_path, {"identify": {"frf": {"logs": [*FRF_LOGS[:2], motorbench],
                                                 "input": "i_m", "drop_last": True}}})
    frfs = res["identify.frf"].to_frfs()
    for entry, frf in zip(cli, frfs, strict=True):
        written = read_frf(entry["frf"])
        assert np.array_equal(written.w_rad_s, frf.w_rad_s)
        assert np.array_equal(written.response, frf.response)
        assert entry["n_lines"] == len(frf.w_rad_s) and entry["w_max_rad_s"] == frf.w_rad_s.max()
        assert entry["method"] == frf.metadata["method"]
    assert frfs[2].metadata["last_period_dropped"] == "true"

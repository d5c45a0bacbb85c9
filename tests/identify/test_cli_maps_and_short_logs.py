"""identify friction MAP.json, the start-stop message, frf on logs too short for their method,
and frf honouring the log's drop_last_period metadata (issue 17)."""

from __future__ import annotations

import json
from pathlib import Path

import numpy as np
import pytest

from rsea_design.cli import main
from rsea_design.errors import IdentificationError
from rsea_design.identify.frf import frf_from_file_or_log, h1_frf
from rsea_design.io import Log, read_frf, read_log, write_log

ROOT = Path(__file__).resolve().parents[2]
TRO = ROOT / "data" / "real" / "friction" / "tro2021"
MOTORBENCH = ROOT / "data" / "real" / "frf" / "motorbench_flexible_coupling" / "MultisineTypeA_timeseries.csv"


def _json(capsys, argv):
    assert main(argv) == 0
    return json.loads(capsys.readouterr().out)


def test_identify_friction_reads_the_map_json_of_import_steady_state(tmp_path, capsys):
    runs = TRO / "driveNo3" / "steady_state" / "0.096kg"
    out = tmp_path / "MAP.json"
    assert main(["import", "epos", *map(str, sorted(runs.glob("*.csv"))), "--steady-state",
                 "--out", str(out)]) == 0
    capsys.readouterr()
    from_json = _json(capsys, ["identify", "friction", str(out), "--json"])
    from_folder = _json(capsys, ["identify", "friction", str(runs), "--json"])
    # the same runs (mean speed, torque, std per run) give the same fit
    for key in ("a1", "a2", "a3", "rms_residual"):
        assert from_json[key] == pytest.approx(from_folder[key], rel=1e-9)
    assert from_json["IE"] is None and from_json["method"] == from_folder["method"]
    bad = tmp_path / "bad.json"
    bad.write_text(json.dumps({"speed_rad_s": [1.0, 2.0], "torque": [0.1, 0.2]}))
    assert main(["identify", "friction", str(bad)]) == 2
    err = capsys.readouterr().err
    assert err.count("\n") == 1 and "bad.json: expected a steady-state friction map with keys speed_rad_s" in err
    bad.write_text(json.dumps({"speed_rad_s": [1.0, 2.0], "torque_Nm": [0.1]}))
    assert main(["identify", "friction", str(bad)]) == 2
    assert "'torque_Nm' has 1 values for 2 speeds" in capsys.readouterr().err


def test_a_folder_of_start_stop_runs_says_what_it_found(capsys):
    folder = TRO / "driveNo3" / "start_stop"
    assert main(["identify", "friction", str(folder)]) == 2
    err = capsys.readouterr().err
    assert err.count("\n") == 1
    # both runs, named, with their speed ranges (the files: -1.9..2.0 and -21.5..21.8 rad/s)
    assert "2 run(s) whose speed reverses within the run" in err
    assert "10.csv: -1.88 to 1.99 rad/s" in err and "200.csv: -21.5 to 21.8 rad/s" in err
    assert "start-stop profiles, not constant-speed runs" in err


def test_frf_refuses_one_period_and_one_welch_segment(tmp_path, capsys):
    # one period of a multisine, what splitting a record gives: the drift of a free shaft
    # cannot be told from its periodic part, and the coherence would be 1 whatever the data
    n = 500
    t = np.arange(n) * 1e-3
    u = sum(np.cos(2 * np.pi * k * t + k) for k in (4, 8, 12))
    log = Log({"t": t, "tau_m": u, "theta_m": np.cumsum(np.cumsum(u)) * 1e-6},
              {"period_samples": str(n)}, "one_period.csv")
    with pytest.raises(IdentificationError, match=r"one_period.csv: 500 samples hold 1 whole period.*"
                                                  r"needs at least 2 periods"):
        frf_from_file_or_log(log)
    p = write_log(tmp_path / "one_period.csv", log)
    assert main(["frf", str(p), "--out", str(tmp_path / "out")]) == 2
    err = capsys.readouterr().err
    assert err.count("\n") == 1 and "too short for a periodic FRF" in err
    short = Log({"t": t[:80], "u": u[:80], "y": 2 * u[:80]}, {}, "short.csv")
    with pytest.raises(IdentificationError, match=r"short.csv: 80 samples give one Welch segment of 64"):
        h1_frf(short, "u", "y")


def test_frf_honours_drop_last_period_metadata(tmp_path, capsys):
    out = tmp_path / "mb.csv"
    assert main(["import", "motorbench", str(MOTORBENCH), "--out", str(out)]) == 0
    assert read_log(out).metadata["drop_last_period"] == "true"
    capsys.readouterr()
    listed = _json(capsys, ["frf", str(out), "--out", str(tmp_path / "a"), "--json"])
    frf = read_frf(listed[0]["frf"])
    # 20 periods: the last dropped (metadata), the first skipped as a transient -> 18
    assert frf.metadata["periods"] == "18"
    again = _json(capsys, ["frf", str(out), "--out", str(tmp_path / "b"), "--drop-last", "--json"])
    np.testing.assert_allclose(read_frf(again[0]["frf"]).response, frf.response, rtol=1e-6)
    # without the metadata the last period (its last sample is 0) is kept: 19 periods
    log = read_log(out)
    meta = {k: v for k, v in log.metadata.items() if k != "drop_last_period"}
    p = write_log(tmp_path / "kept.csv", Log(log.columns, meta, "kept.csv"))
    kept = _json(capsys, ["frf", str(p), "--out", str(tmp_path / "c"), "--json"])
    assert read_frf(kept[0]["frf"]).metadata["periods"] == "19"

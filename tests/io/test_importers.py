"""Importers on the real files in data/real/ (units, signs, provenance) and on bad input.

Reference ranges come from each folder's SOURCE.md (what its authors and the copier saw
in the data) or from the raw files themselves, converted by hand here.
"""

from __future__ import annotations

import json
import math
from pathlib import Path

import numpy as np
import pytest

from rsea_design.cli import main
from rsea_design.errors import InputError
from rsea_design.io import read_log
from rsea_design.io.importers import SteadyStateMap, import_file, steady_state_map
from rsea_design.io.validate import log_problems

REAL = Path(__file__).resolve().parents[2] / "data" / "real"
GAIT = REAL / "gait" / "gaitprint" / "healthy_young.csv"
FUKUCHI = REAL / "gait" / "fukuchi2018"
TRO = REAL / "friction" / "tro2021"
DRIVE3 = TRO / "driveNo3" / "steady_state" / "0.096kg"
DRIVE1 = TRO / "driveNo1" / "steady_state" / "0.096kg"
BENCH = REAL / "frf" / "motorbench_flexible_coupling" / "MultisineTypeA_timeseries.csv"

pytestmark = pytest.mark.skipif(not REAL.is_dir(), reason="data/real not present")


def rate(log):
    return 1.0 / float(np.median(np.diff(log["t"])))


# ---- gaitprint ----------------------------------------------------------------------


@pytest.mark.parametrize("side", ["rt", "lt"])
def test_gaitprint_units_and_contact(side):
    log = import_file("gaitprint", GAIT, side=side)
    assert list(log.columns) == ["t", "theta_h", "theta_hip", "contact"]
    assert log_problems(log) == []
    # SOURCE.md: 10000 rows, 200 Hz, knee -5..70 deg
    assert log.n_samples == 10000 and rate(log) == pytest.approx(200.0, rel=1e-9)
    knee_deg = np.degrees(log["theta_h"])
    assert -10 < knee_deg.min() < 5 and 60 < knee_deg.max() < 75
    assert set(np.unique(log["contact"])) == {0.0, 1.0}
    # SOURCE.md: stance about 60 % of the time
    assert 0.5 < log["contact"].mean() < 0.7
    # the raw file, converted by hand: knee flexion of row 1 (deg) -> rad
    with open(GAIT) as fh:
        names = fh.readline().strip().split(",")
        row = [float(x) for x in fh.readline().split(",")]
    raw = row[names.index(f"knee_flexion_{side}_deg")]
    assert log["theta_h"][0] == pytest.approx(raw * math.pi / 180, rel=1e-15)
    assert log.metadata["side"] == side and "Wiles" in log.metadata["citation"]
    assert "knee_flexion" in log.metadata["conversions"]


def test_gaitprint_bad_side():
    with pytest.raises(InputError, match=r"option side='middle' is not known; expected one of"):
        import_file("gaitprint", GAIT, side="middle")


# ---- fukuchi ------------------------------------------------------------------------


@pytest.mark.parametrize("trial", ["T05", "T06", "T07"])
def test_fukuchi_vertical_force(trial):
    path = FUKUCHI / f"WBDS04walk{trial}grf.txt"
    right = import_file("fukuchi", path, side="rt")
    left = import_file("fukuchi", path, side="lt")
    both = import_file("fukuchi", path, belts="sum")
    for log in (right, left, both):
        assert list(log.columns) == ["t", "grf"] and log_problems(log) == []
        # SOURCE.md: 300 Hz, 9000 frames, t = (Time - 1) / 300
        assert log.n_samples == 9000 and log["t"][0] == 0.0
        assert log["t"][-1] == pytest.approx(8999 / 300, rel=1e-12)
    # vertical peaks per belt: SOURCE.md says about 700-940 N; the files show 668-822 N
    for log in (right, left):
        assert 600 < log["grf"].max() < 1000
        # raw data kept: the swing offsets (-20..-35 N, SOURCE.md) are not removed
        assert -50 < log["grf"].min() < -10
    np.testing.assert_allclose(both["grf"], right["grf"] + left["grf"], rtol=0, atol=1e-9)
    assert "N median" in right.metadata["swing_offset_rt"]
    assert "not removed" in right.metadata["note"] or "are not removed" in right.metadata["note"]
    assert "Fy2" in right.metadata["conversions"] and "Fy1" in left.metadata["conversions"]


def test_fukuchi_mean_force_is_body_weight_scale():
    # SOURCE.md: body weight from the mean vertical force over whole strides, both belts;
    # an adult walking: 400..1200 N (no mass in the files, so only a plausibility range)
    both = import_file("fukuchi", FUKUCHI / "WBDS04walkT06grf.txt", belts="sum")
    assert 400 < both["grf"].mean() < 1200


def test_fukuchi_given_a_gaitprint_file_names_file_and_expected_header():
    with pytest.raises(InputError, match=r"healthy_young\.csv: not a Fukuchi force file .*"
                                         r"expected .*tab-separated header 'Time"):
        import_file("fukuchi", GAIT)


# ---- epos ---------------------------------------------------------------------------


def test_epos_units_and_sign():
    path = DRIVE1 / "20.csv"
    log = import_file("epos", path)
    assert list(log.columns) == ["t", "omega_m", "tau_m"] and log_problems(log) == []
    # first row of the file: 0.000;-20;-26.1 -> t 0, +20 rpm * pi/30, +26.1 % * 9.84e-3 N m
    assert log["t"][0] == 0.0
    assert log["omega_m"][0] == pytest.approx(20 * math.pi / 30, rel=1e-12)
    assert log["tau_m"][0] == pytest.approx(0.261 * 9.84e-3, rel=1e-12)
    # 'Sampling period:;32.000' ms -> 31.25 Hz
    assert rate(log) == pytest.approx(31.25, rel=1e-9)
    assert log.metadata["epos_sampling_period_ms"] == "32.000"
    assert "MIT" in log.metadata["license"] and "Mablekos" in log.metadata["citation"]
    # options: the sign and the nominal torque
    raw = import_file("epos", path, sign=1, nominal_torque_Nm=1.0)
    assert raw["omega_m"][0] == pytest.approx(-20 * math.pi / 30, rel=1e-12)
    assert raw["tau_m"][0] == pytest.approx(-0.261, rel=1e-12)


def test_epos_notes_after_comma_kept_in_metadata():
    log = import_file("epos", DRIVE3 / "1.csv")
    assert log.n_samples == 500
    assert "was -8.9" in log.metadata["row_notes"]
    # the hand-written first sample is read as it stands (-1200 % -> +0.118 N m)
    assert log["tau_m"][0] == pytest.approx(12.0 * 9.84e-3, rel=1e-12)


def test_steady_state_map_drive3_outliers_and_signs():
    paths = sorted(DRIVE3.glob("*.csv"))
    m = steady_state_map(paths)
    assert isinstance(m, SteadyStateMap) and len(m.speed_rad_s) == len(paths) == 46
    assert list(m.speed_rad_s) == sorted(m.speed_rad_s)
    # exactly the three hand-overwritten samples (SOURCE.md) are dropped
    dropped = {Path(f).name: d for f, d in zip(m.source_files, m.n_dropped) if d}
    assert dropped == {"1.csv": 1, "2.csv": 1, "n1.csv": 1}
    assert m.metadata["outliers_dropped"] == "n1.csv: 1, 1.csv: 1, 2.csv: 1"
    # sign convention of the authors (speed = -rpm*pi/30): an 'n<rpm>' file is recorded at
    # positive rpm and becomes a negative speed
    for f, w in zip(m.source_files, m.speed_rad_s):
        assert (w < 0) == Path(f).stem.startswith("n"), f
    w, tau = (np.array(m.speed_rad_s), np.array(m.torque_Nm))
    # and the torque the motor supplies against friction has the speed's sign (dissipation)
    # once clear of zero speed (> 0.5 rad/s), with torque = -percent/100*9.84e-3
    assert tau[w > 0.5].min() > 0 and tau[w < -0.5].max() < 0
    # SOURCE.md: Coulomb level about 1.4-4.8 mN m; the payload adds a bias: the two
    # branches' half difference is the Coulomb level
    coulomb = 0.5 * (tau[w > 0].min() - tau[w < 0].max())
    assert 1.0e-3 < coulomb < 5e-3
    # the 1.csv run without its outlier: mean of the other 499 samples
    log = import_file("epos", DRIVE3 / "1.csv")
    i = [Path(f).name for f in m.source_files].index("1.csv")
    assert m.torque_Nm[i] == pytest.approx(log["tau_m"][1:].mean(), rel=1e-12)
    assert m.n_samples[i] == 499
    # unpacks as (speed, torque) arrays too
    speed, torque = m
    np.testing.assert_array_equal(speed, w)
    assert SteadyStateMap.from_json(m.to_json()) == m


def test_steady_state_map_drive1_keeps_everything():
    m = steady_state_map(sorted(DRIVE1.glob("*.csv")))
    assert sum(m.n_dropped) == 0 and m.metadata["outliers_dropped"] == "none"


def test_epos_given_a_motorbench_file():
    with pytest.raises(InputError, match=r"MultisineTypeA_timeseries\.csv: not an EPOS Studio "
                                         r"export .*expected a Maxon EPOS"):
        import_file("epos", BENCH)


# ---- motorbench ---------------------------------------------------------------------


def test_motorbench_rate_and_mapping():
    motor = import_file("motorbench", BENCH)
    load = import_file("motorbench", BENCH, output="load")
    for log in (motor, load):
        assert list(log.columns) == ["t", "i_m", "theta_m"] and log_problems(log) == []
        # SOURCE.md: 2500 Hz, 20 periods of 2500 samples
        assert log.n_samples == 50000 and rate(log) == pytest.approx(2500.0, rel=1e-6)
        assert log.metadata["period_samples"] == "2500"
        assert log.metadata["excited_lines_hz"] == "11..250"
        assert log.metadata["drop_last_period"] == "true"
    # the first row of the file: 0,12.97525,10.9882,-7.456285,0.6056647
    assert motor["i_m"][0] == 10.9882 and motor["theta_m"][0] == -7.456285
    assert load["theta_m"][0] == -0.6056647
    assert load.metadata["output_angle"] == "load" and "-theta_load_rad" in load.metadata["conversions"]


# ---- import_file and the CLI -----------------------------------------------------------


def test_import_file_errors(tmp_path):
    with pytest.raises(InputError, match=r"unknown import kind 'gaitprnt' \(did you mean 'gaitprint'\?\)"):
        import_file("gaitprnt", GAIT)
    with pytest.raises(InputError, match=r"unknown option 'sid' \(did you mean 'side'\?\)"):
        import_file("gaitprint", GAIT, sid="rt")
    with pytest.raises(InputError, match=r"2 files given, expected one file per log"):
        import_file("gaitprint", [GAIT, GAIT])
    with pytest.raises(InputError, match=r"nope\.csv: no such file"):
        import_file("motorbench", tmp_path / "nope.csv")
    bad = tmp_path / "bad.csv"
    bad.write_text("time,knee_flexion_rt_deg,hip_flexion_rt_deg,contact_rt\n0,1,2,0\n0.005,x,2,0\n")
    with pytest.raises(InputError, match=r"bad\.csv: line 3, column 'knee_flexion_rt_deg': found 'x'"):
        import_file("gaitprint", bad)
    with pytest.raises(InputError, match=r"missing column\(s\) knee_flexion_lt_deg"):
        import_file("gaitprint", bad, side="lt")


def test_cli_import_writes_valid_log(tmp_path, capsys):
    out = tmp_path / "knee.csv"
    assert main(["import", "gaitprint", str(GAIT), "--out", str(out), "--side", "lt"]) == 0
    line = capsys.readouterr().out.strip()
    assert line == (f"wrote {out}: gaitprint from {GAIT}, columns t,theta_h,theta_hip,contact, "
                    "10000 samples, 200 Hz, 49.995 s")
    log = read_log(out)
    assert log.metadata["importer"] == "gaitprint" and log.metadata["side"] == "lt"
    assert main(["validate", str(out)]) == 0


def test_cli_import_json_and_wrong_kind(tmp_path, capsys):
    out = tmp_path / "f.csv"
    assert main(["import", "fukuchi", str(FUKUCHI / "WBDS04walkT05grf.txt"), "--out", str(out),
                 "--json"]) == 0
    s = json.loads(capsys.readouterr().out)
    assert s["kind"] == "fukuchi" and s["samples"] == 9000 and s["columns"] == ["t", "grf"]
    assert s["rate_hz"] == pytest.approx(300.0, rel=1e-9) and s["out"] == str(out)
    assert main(["import", "fukuchi", str(GAIT), "--out", str(tmp_path / "x.csv")]) == 2
    err = capsys.readouterr().err
    assert "healthy_young.csv: not a Fukuchi force file" in err and "Traceback" not in err
    assert not (tmp_path / "x.csv").exists()
    assert main(["import", "motorbench", str(BENCH), "--side", "rt", "--out", str(out)]) == 2
    assert "--side does not apply to motorbench" in capsys.readouterr().err


def test_cli_import_epos_steady_state_map(tmp_path, capsys):
    out = tmp_path / "map.json"
    files = [str(DRIVE3 / f) for f in ("1.csv", "n1.csv", "10.csv")]
    assert main(["import", "epos", *files, "--steady-state", "--out", str(out)]) == 0
    assert "steady-state map of 3 runs" in capsys.readouterr().out
    m = SteadyStateMap.from_json(out.read_text())
    assert m.n_dropped == (1, 1, 0)  # sorted by speed: n1 (negative), 1, 10
    assert main(["import", "epos", *files, "--out", str(tmp_path / "x.csv")]) == 2
    assert "3 files given" in capsys.readouterr().err


@pytest.mark.parametrize("kind, path", [("epos", DRIVE3 / "2.csv"), ("gaitprint", GAIT),
                                        ("fukuchi", FUKUCHI / "WBDS04walkT05grf.txt"),
                                        ("motorbench", BENCH)])
def test_validate_recognizes_real_foreign_files(kind, path, capsys):
    from rsea_design.io.importers import detect_kind

    assert detect_kind(path) == kind
    assert main(["validate", str(path)]) == 2
    assert f"rsea-design import {kind} {path} --out LOG.csv" in capsys.readouterr().err


def test_cli_import_out_extension(tmp_path, capsys):
    assert main(["import", "gaitprint", str(GAIT), "--out", str(tmp_path / "k.mat")]) == 2
    assert "logs are written as CSV" in capsys.readouterr().err
    assert main(["import", "epos", str(DRIVE3 / "1.csv"), "--steady-state",
                 "--out", str(tmp_path / "m.csv")]) == 2
    assert "expected a file name ending in .json" in capsys.readouterr().err


def test_epos_unsupported_channel_and_bad_row(tmp_path):
    head = (DRIVE1 / "20.csv").read_text().splitlines()[:14]
    p = tmp_path / "pos.csv"
    p.write_text("\n".join(head[:12] + [";Position actual value", "ms;qc", "0.000;12"]) + "\n")
    with pytest.raises(InputError, match=r"pos\.csv: channel 'Position actual value' in \[qc\] "
                                         r"is not supported"):
        import_file("epos", p)
    q = tmp_path / "row.csv"
    q.write_text("\n".join(head + ["0.000;-20;-26.1", "32.000;-20;abc"]) + "\n")
    with pytest.raises(InputError, match=r"row\.csv: line 16, column 'Torque actual value "
                                         r"averaged': found 'abc', expected a number"):
        import_file("epos", q)
    r = tmp_path / "short.csv"
    r.write_text("\n".join(head + ["0.000;-20;-26.1", "32.000;-20;-26.0"]) + "\n")
    assert "2 rows, the recorder says 500 samples" in import_file("epos", r).metadata["warning"]

"""`import csv`: a lab logger's own columns and units, through a mapping file, into the log format.

The lab file is written from a log of the independent friction simulator
(tests/identify/independent_sim.py, not the bench) the way a lab logger would: time in ms,
the motor command in mN m, the motor encoder in raw counts with the opposite sign, a
preamble line, its own column names. Imported with a mapping, it must pass `validate` and
identify the same friction as the log converted by hand (the simulator's own SI log): the
conversions are exact up to rounding of the ms and mN m products (relative 1e-12 on the data),
so the estimates agree to 1e-6 relative (the regression is a smooth function of the data).
"""

from __future__ import annotations

import json
import math
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest

from rsea_design.errors import InputError
from rsea_design.identify.friction import friction_regression
from rsea_design.io import read_log, write_log
from rsea_design.io.importers import import_file

from tests.identify.independent_sim import TRUTHS, friction_log

CPR = 10000          # friction_log's default encoder resolution

MAPPING = """\
format: rsea-design-import-mapping/1
experiment: friction
skip_lines: 1
time: {column: time_ms, unit: ms}
columns:
  tau_m: {column: motor_cmd_mNm, unit: mN m}
  theta_m: {column: enc_motor, unit: counts, counts_per_rev: 10000, sign: -1}
metadata:
  rig_current_lag_s: 0.0006
  rig_delay_samples: 2
  rig_sample_time_s: 0.001
"""


def _lab_file(log, path: Path) -> None:
    step = 2 * math.pi / CPR
    counts = -np.rint(log["theta_m"] / step).astype(int)
    lines = ["LabLogger v2.3 export, 2026-12-01 14:02", "time_ms,motor_cmd_mNm,enc_motor,spare"]
    for t, u, c in zip(log["t"], log["tau_m"], counts):
        lines.append(f"{float(t) * 1e3!r},{float(u) * 1e3!r},{c},0")
    path.write_text("\n".join(lines) + "\n")


@pytest.fixture(scope="module")
def files(tmp_path_factory):
    d = tmp_path_factory.mktemp("lab")
    sim = friction_log(TRUTHS["C"], seed=5, duration_s=10.0)
    hand = d / "hand.csv"
    write_log(hand, sim)                       # the hand conversion: the simulator's SI log
    _lab_file(sim, d / "lab.csv")
    (d / "map.yaml").write_text(MAPPING)
    return d


def test_import_csv_validates_and_identifies_as_the_hand_converted_log(files):
    out = files / "imported.csv"
    r = subprocess.run([sys.executable, "-m", "rsea_design", "import", "csv", str(files / "lab.csv"),
                        "--mapping", str(files / "map.yaml"), "--out", str(out), "--json"],
                       capture_output=True, text=True)
    assert r.returncode == 0, r.stderr
    summary = json.loads(r.stdout)
    assert summary["columns"] == ["t", "tau_m", "theta_m"]
    v = subprocess.run([sys.executable, "-m", "rsea_design", "validate", str(out)],
                       capture_output=True, text=True)
    assert v.returncode == 0, v.stdout + v.stderr
    imported, hand = read_log(out), read_log(files / "hand.csv")
    assert imported.metadata["experiment"] == "friction"
    assert np.allclose(imported["theta_m"], hand["theta_m"], rtol=0, atol=1e-12)
    assert np.allclose(imported["tau_m"], hand["tau_m"], rtol=1e-12, atol=1e-15)
    a, b = friction_regression(imported), friction_regression(hand)
    for f in ("a1_Nm", "a2_Nm", "a3_Nm_s_per_rad"):
        assert getattr(a, f) == pytest.approx(getattr(b, f), rel=1e-6), f


def test_rate_instead_of_a_time_column(files, tmp_path):
    m = MAPPING.replace("time: {column: time_ms, unit: ms}", "time: {rate_hz: 1000}")
    (tmp_path / "map.yaml").write_text(m)
    log = import_file("csv", files / "lab.csv", mapping=tmp_path / "map.yaml")
    assert log["t"][1] == pytest.approx(1e-3, rel=1e-12) and log["t"][0] == 0.0


@pytest.mark.parametrize("change, message", [
    (("enc_motor, unit", "enc_motr, unit"), "no column 'enc_motr' (mapping"),
    (("unit: mN m", "unit: mN"), "columns.tau_m.unit: found 'mN', expected a unit of torque"),
    (("unit: counts, counts_per_rev: 10000", "unit: counts"), "columns.theta_m.counts_per_rev: found None"),
    (("sign: -1", "sign: 2"), "columns.theta_m.sign: found 2, expected 1 or -1"),
    (("experiment: friction", "experiment: walking"), "columns: missing theta_h, tau_d, tau_o for a walking log"),
    (("experiment: friction", "experiment: frictoin"), "experiment: found 'frictoin'"),
    (("  tau_m:", "  tau_x:"), "columns.tau_x: not a log column"),
    (("format: rsea-design-import-mapping/1", "format: 2"), "format: found 2"),
])
def test_mapping_errors_name_the_key(files, tmp_path, change, message):
    (tmp_path / "map.yaml").write_text(MAPPING.replace(*change))
    with pytest.raises(InputError) as err:
        import_file("csv", files / "lab.csv", mapping=tmp_path / "map.yaml")
    assert message in str(err.value)
    assert "\n" not in str(err.value)


def test_a_bad_cell_names_its_line_and_column(files, tmp_path):
    text = (files / "lab.csv").read_text().splitlines()
    text[10] = text[10].replace(",0", ",n/a", 1)
    (tmp_path / "lab.csv").write_text("\n".join(text) + "\n")
    (tmp_path / "map.yaml").write_text(MAPPING)
    with pytest.raises(InputError, match=r"line 11, column '\w+': found 'n/a"):
        import_file("csv", tmp_path / "lab.csv", mapping=tmp_path / "map.yaml")


def test_csv_without_mapping_says_how(files):
    with pytest.raises(InputError, match="needs --mapping"):
        import_file("csv", files / "lab.csv")

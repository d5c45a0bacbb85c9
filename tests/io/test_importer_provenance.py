"""Importers derive every metadata value from the file they read (issue 17, item 6):
the excitation of a motor-bench record is measured on its own reference, and the
licence comes from the nearest SOURCE.md."""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest

from rsea_design.cli import main
from rsea_design.io import read_log
from rsea_design.io.importers import import_file
from rsea_design.io.importers._common import license_statement, nearest_source_md, provenance

ROOT = Path(__file__).resolve().parents[2]
DATA_DIRS = [ROOT / "data" / "real", Path("/work/shared/data")]
MB = "frf/motorbench_flexible_coupling/MultisineTypeA_timeseries.csv"


def _bench_csv(path: Path, lines_hz, fs=2500.0, period=2500, periods=4, zero_last=False):
    """A motor-bench CSV whose reference is a multisine on exactly ``lines_hz``."""
    n = period * periods
    t = np.arange(n) / fs
    rng = np.random.default_rng(0)
    ref = sum(np.cos(2 * np.pi * f * t + rng.uniform(0, 2 * np.pi)) for f in lines_hz)
    if zero_last:
        ref[-1] = 0.0
    rows = ["time_s,iq_ref_A,iq_meas_A,theta_motor_rad,theta_load_rad"]
    rows += [f"{a!r},{b!r},{0.9 * b!r},{0.01 * b!r},{-0.01 * b!r}"
             for a, b in zip(t.tolist(), ref.tolist())]
    path.write_text("\n".join(rows) + "\n", encoding="utf-8")
    return path


def test_motorbench_lines_come_from_the_file(tmp_path):
    # the lines of "another multisine run of the same bench" (issue 17): 13, 17, ..., 249 Hz
    lines = np.arange(13, 250, 4)
    log = import_file("motorbench", _bench_csv(tmp_path / "run.csv", lines))
    m = log.metadata
    assert m["period_samples"] == "2500"
    assert m["excited_lines_hz"] == "13..249" and m["excited_line_spacing_hz"] == "4"
    assert m["drop_last_period"] == "false"
    assert f"{len(lines)} lines" in m["excitation"] and "4 periods of 1 s" in m["excitation"]
    assert "Schroeder" not in m["excitation"]  # not copied from the shipped record's notes


def test_motorbench_uneven_lines_are_listed_and_a_spoilt_last_period_dropped(tmp_path):
    lines = [20, 31, 70, 113]
    log = import_file("motorbench", _bench_csv(tmp_path / "u.csv", lines, period=500, fs=500.0,
                                               periods=6, zero_last=True))
    m = log.metadata
    assert m["period_samples"] == "500" and m["excited_lines_hz"] == "20, 31, 70, 113"
    assert "excited_line_spacing_hz" not in m
    assert m["drop_last_period"] == "true"


def test_motorbench_without_a_period_says_so(tmp_path):
    f = tmp_path / "noise.csv"
    t = np.arange(2000) / 2500
    ref = np.random.default_rng(1).normal(size=2000)
    f.write_text("time_s,iq_ref_A,iq_meas_A,theta_motor_rad,theta_load_rad\n" +
                 "".join(f"{a!r},{b!r},{b!r},0,0\n" for a, b in zip(t.tolist(), ref.tolist())),
                 encoding="utf-8")
    m = import_file("motorbench", f).metadata
    assert "period_samples" not in m and "excited_lines_hz" not in m
    assert "not periodic" in m["excitation"]


@pytest.mark.parametrize("root", DATA_DIRS, ids=["data-real", "shared-data"])
def test_real_motorbench_excitation_is_measured(root):
    f = root / MB
    if not f.is_file():
        pytest.skip(f"{f} not present")
    m = import_file("motorbench", f).metadata
    # the shipped record: every line 11..250 Hz at 1 Hz (as its SOURCE.md says), 20 x 2500
    # samples, last sample 0 -> drop the last period
    assert (m["period_samples"], m["excited_lines_hz"], m["excited_line_spacing_hz"],
            m["drop_last_period"]) == ("2500", "11..250", "1", "true")
    assert "240 lines" in m["excitation"] and "20 periods" in m["excitation"]
    assert m["license"].startswith("MIT")


@pytest.mark.parametrize("root", DATA_DIRS, ids=["data-real", "shared-data"])
@pytest.mark.parametrize("rel, kind, licence", [
    (MB, "motorbench", "MIT, copyright 2016"),
    ("friction/tro2021/driveNo1/steady_state/0.096kg/100.csv", "epos", "MIT, copyright 2022"),
    ("gait/fukuchi2018/WBDS04walkT05grf.txt", "fukuchi", "CC BY 4.0"),
    ("gait/gaitprint/healthy_young.csv", "gaitprint", "the R package is GPL (>= 3)"),
])
def test_real_files_licence_from_their_source_md(root, rel, kind, licence):
    f = root / rel
    if not f.is_file():
        pytest.skip(f"{f} not present")
    m = provenance(f)
    assert m["license"].startswith(licence)
    # the SOURCE.md of the data set the file belongs to, not one farther up
    assert Path(m["source_notes"]).parent == next(p for p in f.resolve().parents
                                                  if (p / "SOURCE.md").is_file())


def test_licence_from_the_nearest_source_md(tmp_path):
    (tmp_path / "SOURCE.md").write_text("# Outer\n\n- License: CC BY 4.0.\n", encoding="utf-8")
    inner = tmp_path / "a" / "b"
    inner.mkdir(parents=True)
    # British spelling, and another licence named in the prose first
    (inner / "SOURCE.md").write_text(
        "# Inner bench\n\nUnlike the CC BY 4.0 gait data, this is code-licensed.\n\n"
        "- Data: a bench, 2016.\n- Licence: MIT, copyright 2016 X.\n", encoding="utf-8")
    deeper = inner / "c"
    deeper.mkdir()
    for f in (inner / "x.csv", deeper / "y.csv"):
        f.write_text("x\n", encoding="utf-8")
        m = provenance(f)
        assert m["license"] == "MIT, copyright 2016 X."
        assert m["dataset"] == "Inner bench" and m["citation"] == "a bench, 2016."
        assert m["source_notes"] == str(inner / "SOURCE.md")
    # a nearest SOURCE.md without a licence statement: no licence, not the outer one's
    (inner / "SOURCE.md").write_text("# Inner\n\n- Data: a bench.\n", encoding="utf-8")
    assert "license" not in provenance(inner / "x.csv")
    # more than 3 folders below any SOURCE.md: no provenance at all
    far = tmp_path / "1" / "2" / "3" / "4"
    far.mkdir(parents=True)
    (far / "z.csv").write_text("x\n", encoding="utf-8")
    assert nearest_source_md(far / "z.csv") is None and provenance(far / "z.csv") == {}


@pytest.mark.parametrize("text, expected", [
    ("- License: MIT, copyright 2022 A (LICENSE here; keep it).", "MIT, copyright 2022 A (LICENSE here; keep it)."),
    ("- Copied from y, which redistributes them under CC BY 4.0 (its note is kept here as\n"
     "  LICENSE-NOTE.txt).", "CC BY 4.0"),
    ("- License: CC BY-SA 4.0 (pyCGM2's license); ShareAlike applies.", "CC BY-SA 4.0 (pyCGM2's license); ShareAlike applies."),
    ("Released under the GPL (>= 3).", "GPL (>= 3)"),
    ("nothing about terms", None),
])
def test_license_statement(text, expected):
    assert license_statement(text) == expected


def test_imported_log_carries_the_derived_metadata_to_disk(tmp_path, capsys):
    src = _bench_csv(tmp_path / "run.csv", np.arange(13, 250, 4))
    out = tmp_path / "log.csv"
    assert main(["import", "motorbench", str(src), "--out", str(out)]) == 0
    meta = read_log(out).metadata
    assert meta["excited_lines_hz"] == "13..249" and meta["period_samples"] == "2500"

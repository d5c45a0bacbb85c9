"""`rsea-design bench --check` compares numbers: text metadata exactly, numeric metadata and
columns within one unit in the 7th significant digit (the precision the logs are written with)."""

import json
from pathlib import Path

import numpy as np
import pytest

from rsea_design.bench.logs import DIGITS, compare_logs, tolerance
from rsea_design.cli import main

LOGS = Path(__file__).resolve().parents[2] / "data" / "logs"


@pytest.fixture(scope="module")
def spring_dir(tmp_path_factory):
    d = tmp_path_factory.mktemp("spring")
    assert main(["bench", "spring", "--out", str(d)]) == 0
    return d


def _edit_cell(src: Path, dst: Path, column: str, row: int, new_value: str) -> str:
    """Copy ``src`` to ``dst`` with the cell (column, 1-based data row) replaced; the old text."""
    lines = src.read_text().splitlines()
    header = next(i for i, ln in enumerate(lines) if not ln.startswith("#"))
    j = lines[header].split(",").index(column)
    cells = lines[header + row].split(",")
    old, cells[j] = cells[j], new_value
    lines[header + row] = ",".join(cells)
    dst.write_text("\n".join(lines) + "\n")
    return old


def _check(d: Path, capsys):
    capsys.readouterr()
    rc = main(["bench", "spring", "--out", str(d), "--check"])
    out = capsys.readouterr()
    return rc, out.out, out.err


def test_demo_first_step_passes_on_the_shipped_logs(capsys):
    # exactly what `make demo` runs first: every shipped log against its seed-0 regeneration
    assert main(["bench", "all", "--out", str(LOGS), "--check"]) == 0
    out = capsys.readouterr()
    report = json.loads(out.out)
    assert report["check"] == "ok" and len(report["files"]) == 9
    assert all(f["max_tolerance_ratio"] <= 1.0 and not f["problems"] for f in report["files"])
    assert out.err.count(": ok, ") == 9


def test_fresh_logs_are_byte_identical_on_this_machine(spring_dir, capsys):
    rc, out, err = _check(spring_dir, capsys)
    assert rc == 0
    assert "spring.csv: ok, byte-identical" in err
    assert json.loads(out)["files"][0]["identical_bytes"] is True


def test_a_cell_changed_beyond_the_tolerance_fails_naming_column_and_row(spring_dir, tmp_path,
                                                                         capsys):
    f = tmp_path / "spring.csv"
    row = 150
    old = _edit_cell(spring_dir / "spring.csv", f, "tau_o", row, "0")
    old = float(old)
    # the new value: 3 units in the 7th significant digit away (tolerance: 1 unit)
    unit = 10.0 ** (np.floor(np.log10(abs(old))) - (DIGITS - 1))
    new = f"{old + 3 * unit:.{DIGITS}g}"
    _edit_cell(spring_dir / "spring.csv", f, "tau_o", row, new)
    rc, out, err = _check(tmp_path, capsys)
    assert rc == 2 and out == ""
    assert "spring.csv: FAILED (1 problem(s))" in err
    assert f"column 'tau_o', row {row} (line " in err
    assert "more than the tolerance" in err


def test_a_cell_changed_below_the_tolerance_passes_and_is_reported(spring_dir, tmp_path, capsys):
    f = tmp_path / "spring.csv"
    row = 150
    old = float(_edit_cell(spring_dir / "spring.csv", f, "tau_o", row, "0"))
    unit = 10.0 ** (np.floor(np.log10(abs(old))) - (DIGITS - 1))
    # 0.4 units: what a last-bit difference of another build can do after rounding to 7 digits
    _edit_cell(spring_dir / "spring.csv", f, "tau_o", row, repr(float(old + 0.4 * unit)))
    rc, out, err = _check(tmp_path, capsys)
    assert rc == 0
    assert f"largest difference" in err and f"in column 'tau_o', row {row}" in err
    rep = json.loads(out)["files"][0]
    assert rep["identical_bytes"] is False and rep["worst_column"] == "column 'tau_o'"
    assert rep["worst_row"] == row and 0.3 < rep["max_tolerance_ratio"] < 0.5


def test_text_metadata_must_match_exactly(spring_dir, tmp_path):
    text = (spring_dir / "spring.csv").read_text()
    f = tmp_path / "spring.csv"
    f.write_text(text.replace("# tau_o_model: tau_o = N_S k", "# tau_o_model: tau_o = k"))
    c = compare_logs(f, spring_dir / "spring.csv")
    assert not c.ok
    assert any("metadata 'tau_o_model'" in p and "must match exactly" in p for p in c.problems)


def test_numeric_metadata_within_and_beyond_the_tolerance(spring_dir, tmp_path):
    text = (spring_dir / "spring.csv").read_text()
    assert "# truth_spring_k_Nm_per_rad: 12.0\n" in text
    f = tmp_path / "spring.csv"
    f.write_text(text.replace("# truth_spring_k_Nm_per_rad: 12.0\n",
                              "# truth_spring_k_Nm_per_rad: 12.000000000001\n"))
    assert compare_logs(f, spring_dir / "spring.csv").ok          # 1e-12: a last-bit change
    f.write_text(text.replace("# truth_spring_k_Nm_per_rad: 12.0\n",
                              "# truth_spring_k_Nm_per_rad: 12.0001\n"))
    c = compare_logs(f, spring_dir / "spring.csv")
    assert not c.ok and "metadata 'truth_spring_k_Nm_per_rad', value 1" in c.problems[0]


def test_structure_changes_fail(spring_dir, tmp_path):
    lines = (spring_dir / "spring.csv").read_text().splitlines()
    f = tmp_path / "spring.csv"
    f.write_text("\n".join(lines[:-1]) + "\n")                    # one row fewer
    assert any(p.startswith("rows: found") for p in compare_logs(f, spring_dir / "spring.csv").problems)
    f.write_text("\n".join(lines[:-1] + [lines[-1].replace(",", ",x", 1)]) + "\n")
    c = compare_logs(f, spring_dir / "spring.csv")
    cell = "x" + lines[-1].split(",")[1]
    assert c.problems == [f"column 'tau_m', line {len(lines)}: found {cell!r}, expected a number"]
    assert c.summary() == f"{f}: FAILED (1 problem(s))"
    f.write_text("\n".join(ln for ln in lines if not ln.startswith("# truth_n_spur")) + "\n")
    p = compare_logs(f, spring_dir / "spring.csv").problems
    assert p == ["metadata 'truth_n_spur': missing (the regenerated log has '6.0')"]


def test_tolerance_is_one_unit_in_the_7th_digit():
    # closed form: 10^(floor(log10(max |x|)) - 6), floored at 1e-12 of the column scale
    tol = tolerance(np.array([1.234567, -0.0012, 0.0, 9.9999995]),
                    np.array([1.234568, -0.0012, 0.0, 10.0]), scale=10.0)
    np.testing.assert_allclose(tol, [1e-6, 1e-9, 1e-11, 1e-5], rtol=1e-8)

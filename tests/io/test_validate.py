"""`validate` against each problem the log/FRF format contract lists (issue 2).

Every bad file is written under tmp_path; each test checks the exit code of
`rsea-design validate` (0 valid, 2 problems) and the text of the message: the file,
the line or column, what was found and what was expected.
"""

from __future__ import annotations

import json

import numpy as np
import pytest
import scipy.io

from rsea_design.cli import main
from rsea_design.errors import InputError
from rsea_design.io import Log, read_frf, read_log, write_frf, write_log
from rsea_design.io.logs import Frf
from rsea_design.io.validate import FileReport, frf_problems, log_problems
from rsea_design.validate import validate_file

N = 200  # samples of a good log (the format asks for >= 100)
DT = 1e-3


def good_log(n=N, **extra):
    t = np.arange(n) * DT
    cols = {"t": t, "tau_m": np.sin(2 * np.pi * 5 * t), "theta_m": 0.1 * t}
    cols.update(extra)
    return Log(cols, {"experiment": "unit test"})


def csv_lines(tmp_path, name="good.csv", log=None):
    path = write_log(tmp_path / name, log or good_log())
    return path, path.read_text().splitlines()


def write_lines(tmp_path, name, lines):
    p = tmp_path / name
    p.write_text("\n".join(lines) + "\n")
    return p


def run_validate(capsys, *paths, json_out=False):
    argv = ["validate", *map(str, paths)] + (["--json"] if json_out else [])
    code = main(argv)
    out = capsys.readouterr()
    return code, out.out, out.err


# ---- valid files -------------------------------------------------------------------


def test_valid_log_summary_and_exit_0(tmp_path, capsys):
    path, _ = csv_lines(tmp_path)
    code, out, err = run_validate(capsys, path)
    assert code == 0 and err == ""
    # 200 samples at 1 ms: rate 1000 Hz, duration 199 ms (closed form)
    assert out.strip() == f"{path}: log, columns t,tau_m,theta_m, {N} samples, 1000 Hz, 0.199 s"


def test_valid_frf_summary(tmp_path, capsys):
    w = np.logspace(0, 2, 30)
    path = write_frf(tmp_path / "h.csv", Frf(w, 1 / (1j * w + 1), np.full(30, 0.9)))
    code, out, _ = run_validate(capsys, path)
    assert code == 0
    assert out.strip() == f"{path}: frf, columns w,re,im,coherence, 30 frequencies, w 1..100 rad/s"


def test_valid_mat_log(tmp_path, capsys):
    t = np.arange(N) * DT
    p = tmp_path / "log.mat"
    scipy.io.savemat(p, {"t": t, "tau_m": np.cos(t), "experiment": "mat test"})
    code, out, _ = run_validate(capsys, p)
    assert code == 0 and "log, columns t,tau_m, 200 samples, 1000 Hz" in out
    log = read_log(p)
    assert log.metadata["experiment"] == "mat test"
    np.testing.assert_array_equal(log["t"], t)


def test_mat_frf_mag_phase(tmp_path):
    w = np.array([1.0, 2.0, 4.0])
    p = tmp_path / "frf.mat"
    scipy.io.savemat(p, {"w": w, "mag_db": np.array([0.0, -6.0, -20.0]),
                         "phase_deg": np.array([0.0, -90.0, -180.0])})
    assert validate_file(p).problems == ()
    frf = read_frf(p)
    # -20 dB at -180 deg is -0.1 (closed form)
    np.testing.assert_allclose(frf.response[2], -0.1, atol=1e-12)


def test_mixed_valid_and_invalid_exit_2_summarizes_valid(tmp_path, capsys):
    good, lines = csv_lines(tmp_path)
    bad = write_lines(tmp_path, "short.csv", lines[:50])
    code, out, err = run_validate(capsys, good, bad)
    assert code == 2
    assert f"{good}: log" in out            # the valid one is still summarized
    assert f"{bad}: 48 samples, expected at least 100" in err  # 50 lines - metadata - header
    assert "1 problem in 1 of 2 files" in err


def test_json_reports(tmp_path, capsys):
    good, lines = csv_lines(tmp_path)
    bad = write_lines(tmp_path, "short.csv", lines[:50])
    code, out, _ = run_validate(capsys, good, bad, json_out=True)
    assert code == 2
    data = json.loads(out)
    assert [d["kind"] for d in data] == ["log", "log"]
    assert data[0]["problems"] == [] and data[0]["samples"] == N
    assert data[0]["rate_hz"] == pytest.approx(1000.0, rel=1e-9)
    assert len(data[1]["problems"]) == 1
    assert FileReport.from_dict(data[1]) == validate_file(bad)


def test_filereport_json_round_trip(tmp_path):
    path, _ = csv_lines(tmp_path)
    r = validate_file(path)
    assert FileReport.from_json(r.to_json()) == r


# ---- each problem -----------------------------------------------------------------


def problems_of(capsys, path):
    code, _, err = run_validate(capsys, path)
    assert code == 2
    return [ln for ln in err.splitlines() if not ln.startswith("rsea-design validate:")]


def test_missing_t(tmp_path, capsys):
    p = write_lines(tmp_path, "no_t.csv", ["time,tau_m"] + [f"{i * DT},0" for i in range(N)])
    (msg,) = problems_of(capsys, p)
    assert msg.startswith(f"{p}: missing required column 't' [s]")
    assert "rename 'time' to 't'" in msg and "found time, tau_m" in msg


@pytest.mark.parametrize("bad, fix, why", [
    ("tau_m_mNm", "tau_m", "unknown unit suffix 'mNm'"),
    ("theta_h_deg", "theta_h", "unknown unit suffix 'deg'"),
    ("theta_M", "theta_m", "case-sensitive"),
    ("tau_mm", "tau_m", "unknown column"),
])
def test_misspelt_or_suffixed_column(tmp_path, capsys, bad, fix, why):
    path, lines = csv_lines(tmp_path, log=Log({"t": np.arange(N) * DT, bad: np.zeros(N)}))
    (msg,) = problems_of(capsys, path)
    assert msg.startswith(f"{path}: column '{bad}': ")
    assert why in msg and f"did you mean '{fix}'?" in msg


def test_unrelated_extra_column_is_allowed_and_declared_one_too(tmp_path):
    t = np.arange(N) * DT
    assert log_problems(Log({"t": t, "iq_ref": t}, source="x")) == []
    # 'tau_s' is close to tau_m/tau_d/tau_o: a problem unless declared
    assert "did you mean" in log_problems(Log({"t": t, "tau_s": t}, source="x"))[0]
    assert log_problems(Log({"t": t, "tau_s": t}, {"extra_columns": "tau_s, phi"}, "x")) == []


def test_non_numeric_cells_all_listed(tmp_path, capsys):
    path, lines = csv_lines(tmp_path)
    hdr = next(i for i, ln in enumerate(lines) if ln.startswith("t,"))
    lines[hdr + 5] = lines[hdr + 5].rsplit(",", 1)[0] + ",abc"
    lines[hdr + 9] = "0.008,,1.0"
    p = write_lines(tmp_path, "cells.csv", lines)
    msgs = problems_of(capsys, p)
    l1, l2 = hdr + 6, hdr + 10  # 1-based file lines
    assert msgs == [f"{p}: line {l1}, column 'theta_m': found 'abc', expected a number",
                    f"{p}: line {l2}, column 'tau_m': found '', expected a number"]
    # the reader stops at the first one
    with pytest.raises(InputError, match=rf"line {l1}, column 'theta_m': found 'abc'"):
        read_log(p)


def test_nan_and_inf(tmp_path, capsys):
    tau = np.zeros(N)
    tau[3], tau[7] = np.nan, np.inf
    path, lines = csv_lines(tmp_path, log=good_log(tau_m=tau))
    hdr = next(i for i, ln in enumerate(lines) if ln.startswith("t,")) + 1
    msgs = problems_of(capsys, path)
    assert msgs == [
        f"{path}: line {hdr + 4}, column 'tau_m': found nan, expected a finite number",
        f"{path}: line {hdr + 8}, column 'tau_m': found inf, expected a finite number"]


@pytest.mark.parametrize("kind, edit, text", [
    ("duplicated", lambda t: np.r_[t[:10], t[9], t[11:]], "t = 0.009 repeats 0.009"),
    ("decreasing", lambda t: np.r_[t[:10], 0.0005, t[11:]], "t = 0.0005 goes back from 0.009"),
])
def test_time_not_increasing(tmp_path, capsys, kind, edit, text):
    t = edit(np.arange(N) / 1000)  # exact decimals: 9/1000 prints as 0.009
    path, lines = csv_lines(tmp_path, log=Log({"t": t, "tau_m": np.zeros(N)}))
    hdr = next(i for i, ln in enumerate(lines) if ln.startswith("t,")) + 1
    msgs = problems_of(capsys, path)
    # the bad sample is row 11 (index 10): file line header + 11, previous one line earlier
    assert msgs[0] == (f"{path}: line {hdr + 11}, column 't': {text} at line {hdr + 10}; "
                       "expected strictly increasing time")


def test_non_uniform_sampling_says_where_and_how_much(tmp_path, capsys):
    t = np.arange(N) * DT
    t[150:] += 0.5e-4  # one step of 1.05 ms: 5 % off the median 1 ms
    path, lines = csv_lines(tmp_path, log=Log({"t": t}))
    hdr = next(i for i, ln in enumerate(lines) if ln.startswith("t")) + 1
    (msg,) = problems_of(capsys, path)
    assert "non-uniform sampling: 1 of 199 time steps" in msg
    assert f"first at line {hdr + 151} (step 0.00105 s, 5 %)" in msg
    assert "expected uniform within 1 %" in msg


def test_jitter_within_1_percent_is_fine(tmp_path):
    rng = np.random.default_rng(0)
    t = np.arange(N) * DT + rng.uniform(-2e-6, 2e-6, N)  # steps within +-0.4 %
    assert log_problems(Log({"t": t}, source="j")) == []


def test_fewer_than_100_samples(tmp_path, capsys):
    path, _ = csv_lines(tmp_path, log=good_log(n=99))
    assert problems_of(capsys, path) == [f"{path}: 99 samples, expected at least 100"]


def test_empty_file(tmp_path, capsys):
    p = tmp_path / "empty.csv"
    p.write_text("")
    assert problems_of(capsys, p) == [
        f"{p}: empty file; expected a CSV header of column names and data rows"]
    with pytest.raises(InputError, match="empty file"):
        read_log(p)
    q = write_lines(tmp_path, "meta_only.csv", ["# experiment: x"])
    assert "metadata only, no header row" in problems_of(capsys, q)[0]


def test_binary_file(tmp_path, capsys):
    p = tmp_path / "data.csv"
    p.write_bytes(bytes(range(256)) * 4)
    assert problems_of(capsys, p) == [
        f"{p}: binary content (NUL bytes), not a CSV text file; expected CSV or .mat"]
    with pytest.raises(InputError, match="not a CSV text file"):
        read_log(p)


def test_wrong_extension(tmp_path, capsys):
    path, lines = csv_lines(tmp_path)
    p = write_lines(tmp_path, "log.xlsx", lines)
    assert problems_of(capsys, p) == [
        f"{p}: extension '.xlsx' is not a known format; expected a .csv or .mat file"]


def test_not_a_mat_file(tmp_path, capsys):
    p = tmp_path / "fake.mat"
    p.write_text("t,tau_m\n1,2\n")
    (msg,) = problems_of(capsys, p)
    assert msg.startswith(f"{p}: not a readable MATLAB .mat file")


def test_mat_matrix_variable(tmp_path, capsys):
    p = tmp_path / "m.mat"
    scipy.io.savemat(p, {"t": np.arange(N) * DT, "M": np.ones((3, 4))})
    assert problems_of(capsys, p) == [
        f"{p}: variable 'M': found a 3x4 float64 value, expected a numeric vector (one column) "
        "or a string (metadata)"]


def test_ragged_row(tmp_path, capsys):
    path, lines = csv_lines(tmp_path)
    hdr = next(i for i, ln in enumerate(lines) if ln.startswith("t,"))
    lines[hdr + 3] += ",7"
    p = write_lines(tmp_path, "ragged.csv", lines)
    assert problems_of(capsys, p) == [
        f"{p}: line {hdr + 4}: 4 cells, expected 3 (one per column)"]


def test_duplicated_column(tmp_path, capsys):
    p = write_lines(tmp_path, "dup.csv", ["t,tau_m,tau_m"] + [f"{i * DT},0,0" for i in range(N)])
    assert problems_of(capsys, p) == [
        f"{p}: line 1: duplicated column(s) tau_m; expected each column once"]


# ---- FRF files --------------------------------------------------------------------


def frf_file(tmp_path, header, rows, name="h.csv"):
    return write_lines(tmp_path, name, [header] + [",".join(map(str, r)) for r in rows])


def test_frf_frequencies_not_positive_increasing(tmp_path, capsys):
    p = frf_file(tmp_path, "w,re,im", [(1, 1, 0), (2, 1, 0), (2, 1, 0), (-1, 1, 0)])
    assert problems_of(capsys, p) == [
        f"{p}: line 5, column 'w': found -1.0 (1 such value), expected positive frequencies [rad/s]",
        f"{p}: line 4, column 'w': found 2.0 after 2.0, expected strictly increasing frequencies",
        f"{p}: line 5, column 'w': found -1.0 after 2.0, expected strictly increasing frequencies"]


def test_frf_re_without_im_and_mag_without_phase(tmp_path, capsys):
    p = frf_file(tmp_path, "w,re", [(1, 1), (2, 1)])
    assert problems_of(capsys, p) == [
        f"{p}: column 're' without 'im'; expected both re,im (or mag_db,phase_deg)"]
    q = frf_file(tmp_path, "w,mag_db", [(1, 1), (2, 1)], name="m.csv")
    assert problems_of(capsys, q) == [
        f"{q}: column 'mag_db' without 'phase_deg'; expected both mag_db,phase_deg (or re,im)"]
    with pytest.raises(InputError, match="column 're' without 'im'"):
        read_frf(p)


def test_frf_missing_w(tmp_path):
    log = Log({"re": np.ones(3), "im": np.zeros(3)}, source="h.csv")
    assert frf_problems(log) == ["h.csv: missing required column 'w' [rad/s]; found re, im"]
    # a file without 't' but with FRF columns is checked as an FRF
    assert validate_file(frf_file(tmp_path, "re,im", [(1, 0)])).kind == "frf"


def test_frf_coherence_outside_0_1(tmp_path, capsys):
    p = frf_file(tmp_path, "w,re,im,coherence", [(1, 1, 0, 0.5), (2, 1, 0, 1.2), (3, 1, 0, -0.1)])
    assert problems_of(capsys, p) == [
        f"{p}: line 3, column 'coherence': found 1.2 (2 such values), expected a value in [0, 1]"]


def test_frf_misspelt_column(tmp_path, capsys):
    p = frf_file(tmp_path, "w,re,im,coherance", [(1, 1, 0, 0.5)])
    (msg,) = problems_of(capsys, p)
    assert "column 'coherance': unknown column (did you mean 'coherence'?)" in msg


def test_contact_not_0_1(tmp_path):
    c = np.zeros(N)
    c[4] = 1000.0
    msgs = log_problems(good_log(contact=c), lines=None)
    assert msgs == ["log: sample 5, column 'contact': found 1000.0 (1 such value), expected 0 or 1"]


def test_many_bad_cells_are_capped(tmp_path, capsys):
    p = write_lines(tmp_path, "many.csv", ["t,tau_m"] + [f"{i * DT},x" for i in range(N)])
    msgs = problems_of(capsys, p)
    # 10 located problems, then one line counting the rest (200 - 10)
    assert len(msgs) == 11
    assert msgs[-1] == f"{p}: column 'tau_m': 190 more non-numeric cells (expected numbers)"


def test_missing_file_and_directory(tmp_path, capsys):
    assert problems_of(capsys, tmp_path / "nope.csv") == [f"{tmp_path / 'nope.csv'}: no such file"]
    assert "is a directory" in problems_of(capsys, tmp_path)[0]


def test_semicolon_separated(tmp_path, capsys):
    p = write_lines(tmp_path, "semi.csv", ["t;tau_m"] + [f"{i * DT};0" for i in range(N)])
    assert problems_of(capsys, p) == [
        f"{p}: line 1: header cells separated by ';', expected ',' (comma-separated values)"]


def test_foreign_format_points_to_import(tmp_path, capsys):
    # a GaitPrint-like header (the real files are tested in test_importers.py)
    p = write_lines(tmp_path, "walk.csv", ["time,knee_flexion_rt_deg,contact_rt"]
                    + [f"{i / 200},10,1000" for i in range(N)])
    expected = (f"{p}: looks like a 'gaitprint' file (a foreign format), not a log; convert "
                f"it with: rsea-design import gaitprint {p} --out LOG.csv")
    assert problems_of(capsys, p) == [expected]
    with pytest.raises(InputError, match="rsea-design import gaitprint"):
        read_log(p)


def test_quoted_header_and_mat_scalar_are_fine(tmp_path):
    p = write_lines(tmp_path, "q.csv", ['"t","tau_m"'] + [f"{i * DT},0" for i in range(N)])
    assert validate_file(p).columns == ("t", "tau_m") and validate_file(p).problems == ()
    m = tmp_path / "s.mat"
    scipy.io.savemat(m, {"t": np.arange(N) * DT, "Ts": 1e-3})
    assert validate_file(m).problems == ()


def test_mat_nan_located_by_sample_and_unit_suffix_of_w(tmp_path, capsys):
    t = np.arange(N) * DT
    tau = np.zeros(N)
    tau[41] = np.nan
    m = tmp_path / "n.mat"
    scipy.io.savemat(m, {"t": t, "tau_m": tau})
    assert problems_of(capsys, m) == [
        f"{m}: sample 42, column 'tau_m': found nan, expected a finite number"]
    p = frf_file(tmp_path, "w_Hz,re,im", [(1, 1, 0), (2, 1, 0)])
    msgs = problems_of(capsys, p)
    assert msgs[0] == (f"{p}: column 'w_Hz': unknown unit suffix 'Hz' (did you mean 'w'?); FRF "
                       "columns carry no suffix and are SI: 'w' is in [rad/s]")
    assert msgs[1].startswith(f"{p}: missing required column 'w' [rad/s]")

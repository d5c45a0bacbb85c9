"""Untrusted input files (issue 12): output paths never come from data, inputs are never
overwritten, every user error is one line, inputs are regular files of bounded size."""

from __future__ import annotations

import json
import os
import shutil
import time
from pathlib import Path

import numpy as np
import pytest

from rsea_design.atomic import check_outputs, child_path
from rsea_design.cli import main
from rsea_design.errors import InputError, OutputError, RseaError
from rsea_design.io import Log, read_log, write_log
from rsea_design.limits import check_input_file, load_json_file, read_input_text
from rsea_design.validate import validate_file

ROOT = Path(__file__).resolve().parents[2]
DWELL = ROOT / "data" / "logs" / "closed_loop_frf_0.2Nm.csv"
MOTORBENCH = ROOT / "data" / "real" / "frf" / "motorbench_flexible_coupling" / \
    "MultisineTypeA_timeseries.csv"
GAITPRINT = ROOT / "data" / "real" / "gait" / "gaitprint" / "healthy_young.csv"


def one_line_error(capsys, argv, *needles) -> str:
    """Run the CLI in-process; assert exit 2 and exactly one line on stderr holding needles."""
    assert main([str(a) for a in argv]) == 2
    err = capsys.readouterr().err
    assert err.count("\n") == 1 and "Traceback" not in err, err
    for n in needles:
        assert str(n) in err, (n, err)
    return err


def small_log(path: Path, n: int = 200, **meta) -> Path:
    t = np.arange(n) * 1e-3
    return write_log(path, Log({"t": t, "tau_m": np.sin(50 * t), "theta_m": np.cos(50 * t)},
                               metadata=meta))


# ---- 1. output paths never come from data ------------------------------------------------

def _dwell_with(path: Path, amplitude: str) -> Path:
    text = DWELL.read_text(encoding="utf-8").splitlines(keepends=True)
    out = [f"# amplitude_Nm: {amplitude}\n" if ln.startswith("# amplitude_Nm:") else ln
           for ln in text]
    assert out != text, "the shipped dwell log carries amplitude_Nm metadata"
    path.write_text("".join(out), encoding="utf-8")
    return path


def test_frf_output_name_ignores_hostile_metadata(tmp_path, capsys):
    a, b = tmp_path / "a", tmp_path / "b"
    a.mkdir(), b.mkdir()
    _dwell_with(a / "run.csv", "/../../../ESCAPED")
    _dwell_with(b / "run.csv", "../../x")
    out = tmp_path / "deep" / "out"
    assert main(["frf", str(a / "run.csv"), str(b / "run.csv"), "--out", str(out), "--json"]) == 0
    written = json.loads(capsys.readouterr().out)
    # one file per input, numbered because the two file names collide, all inside --out
    assert sorted(p.name for p in out.iterdir()) == ["run_1_frf.csv", "run_2_frf.csv"]
    assert [Path(w["frf"]).name for w in written] == ["run_1_frf.csv", "run_2_frf.csv"]
    assert all(w["amplitude_Nm"] is None for w in written)  # not a number: not reported as one
    assert not any("ESCAPED" in p.name for p in tmp_path.rglob("*"))
    assert not (tmp_path.parent / "ESCAPED").exists()


def test_frf_refuses_to_overwrite_an_input(tmp_path, capsys):
    # a log named like the output of another log in the same folder
    shutil.copy(DWELL, tmp_path / "x.csv")
    shutil.copy(DWELL, tmp_path / "x_frf.csv")
    before = (tmp_path / "x_frf.csv").read_bytes()
    one_line_error(capsys, ["frf", tmp_path / "x.csv", tmp_path / "x_frf.csv", "--out", tmp_path],
                   "x_frf.csv", "is the input")
    assert (tmp_path / "x_frf.csv").read_bytes() == before


def test_frf_refuses_names_that_collide_after_numbering(tmp_path, capsys):
    for d in ("a", "b", "c"):
        (tmp_path / d).mkdir()
    shutil.copy(DWELL, tmp_path / "a" / "run.csv")
    shutil.copy(DWELL, tmp_path / "b" / "run.csv")
    shutil.copy(DWELL, tmp_path / "c" / "run_1.csv")
    one_line_error(capsys, ["frf", tmp_path / "a" / "run.csv", tmp_path / "b" / "run.csv",
                            tmp_path / "c" / "run_1.csv", "--out", tmp_path / "out"],
                   "run_1_frf.csv", "distinct file names")
    assert not (tmp_path / "out").exists()


def test_child_path_refuses_folders():
    assert child_path("out", "a_frf.csv") == Path("out") / "a_frf.csv"
    for bad in ("../a.csv", "/etc/passwd", "a/b.csv", "..", ".", "", "a\x00b"):
        with pytest.raises(OutputError, match="not a plain file name"):
            child_path("out", bad)


def test_check_outputs_sees_links_and_dots(tmp_path):
    f = tmp_path / "in.csv"
    f.write_text("x\n")
    (tmp_path / "link.csv").symlink_to(f)
    for alias in (f, tmp_path / "sub" / ".." / "in.csv", tmp_path / "link.csv"):
        (tmp_path / "sub").mkdir(exist_ok=True)
        with pytest.raises(OutputError, match="is the input|is a symbolic link"):
            check_outputs(alias, [f])
    check_outputs(tmp_path / "other.csv", [f])  # a new file: fine


@pytest.mark.parametrize("argv", [
    ["import", "motorbench", "{raw}", "--out", "{raw}"],
    ["import", "gaitprint", "{gait}", "--out", "{here}/./{gait_name}"],
    ["import", "epos", "{raw}", "{json}", "--steady-state", "--out", "{json}"],
    ["uncertainty", "{frf}", "--out", "{frf}"],
    ["uncertainty", "{frf}", "--nominal", "{json}", "--out", "{json}"],
    ["synthesize", "--uncertainty", "{json}", "--out", "{json}"],
    ["synthesize", "--uncertainty", "{json}", "--frf", "{frf}", "--out", "{frf}"],
])
def test_out_equal_to_an_input_is_refused(tmp_path, capsys, argv):
    raw = tmp_path / "raw.csv"
    shutil.copy(MOTORBENCH, raw)
    gait = tmp_path / "gait.csv"
    shutil.copy(GAITPRINT, gait)
    frf = tmp_path / "frf.csv"
    frf.write_text("w,re,im\n1,1,0\n2,1,0\n", encoding="utf-8")
    wj = tmp_path / "w.json"
    wj.write_text('{"num": [1], "den": [1, 1]}', encoding="utf-8")
    files = {p: p.read_bytes() for p in (raw, gait, frf, wj)}
    fmt = dict(raw=raw, gait=gait, gait_name=gait.name, here=tmp_path, frf=frf, json=wj)
    one_line_error(capsys, [a.format(**fmt) for a in argv], "is the input")
    assert {p: p.read_bytes() for p in files} == files


# ---- 2. one line for every user error ----------------------------------------------------

NOT_UTF8 = b"num: [1]\nden: [1, \xff\xfe 1]\n"


def test_non_utf8_weight_nominal_and_gait(tmp_path, capsys):
    w = tmp_path / "w.json"
    w.write_bytes(NOT_UTF8)
    one_line_error(capsys, ["synthesize", "--uncertainty", w], str(w), "not UTF-8")
    frf = tmp_path / "frf.csv"
    frf.write_text("w,re,im\n1,1,0\n2,1,0\n", encoding="utf-8")
    one_line_error(capsys, ["uncertainty", frf, "--nominal", w], str(w), "not UTF-8")
    g = tmp_path / "gait.csv"
    g.write_bytes(b"time,knee_flexion_rt_deg\n0,\xff\n")
    from rsea_design.smc.gait import read_gait

    with pytest.raises(RseaError, match="gait.csv"):
        read_gait(g)


def test_directory_fifo_and_device_are_refused_before_reading(tmp_path, capsys):
    from rsea_design.smc.gait import read_gait

    with pytest.raises(InputError, match="is a directory"):
        read_gait(tmp_path)
    fifo = tmp_path / "pipe.csv"
    os.mkfifo(fifo)
    t0 = time.monotonic()
    for path, what in ((fifo, "FIFO"), (Path("/dev/zero"), "character device")):
        rep = validate_file(path)
        assert len(rep.problems) == 1 and what in rep.problems[0]
        with pytest.raises(InputError, match=what):
            read_log(path)
        with pytest.raises(InputError, match=what):
            load_json_file(path)
        one_line_error(capsys, ["synthesize", "--uncertainty", path], what)
        one_line_error(capsys, ["import", "motorbench", path, "--out", tmp_path / "o.csv"], what)
        one_line_error(capsys, ["frf", path, "--out", tmp_path / "o"], what)
    assert time.monotonic() - t0 < 60  # nothing blocked (a FIFO read without a writer would)


def test_input_size_is_bounded(tmp_path):
    import rsea_design.limits as limits

    f = small_log(tmp_path / "log.csv")
    with pytest.raises(InputError, match="larger than"):
        limits.read_input_bytes(f, max_bytes=100)
    size = f.stat().st_size
    with pytest.raises(InputError, match=f"log.csv: {size} bytes, larger than the 100 bytes read"):
        check_input_file(f, max_bytes=100)


def test_deep_json_is_one_line(tmp_path, capsys):
    deep = tmp_path / "deep.json"
    deep.write_text('{"num": ' + "[" * 50000 + "]" * 50000 + ', "den": [1]}', encoding="utf-8")
    one_line_error(capsys, ["synthesize", "--uncertainty", deep], "nested deeper than 64")


def test_validate_reports_deep_json_in_one_problem(tmp_path):
    deep = tmp_path / "deep.json"
    deep.write_text("[" * 100000 + "]" * 100000, encoding="utf-8")
    assert validate_file(deep).problems == (f"{deep}: nested deeper than 64 levels; expected "
                                            "a JSON file of a documented format",)


def test_read_input_text_names_the_byte(tmp_path):
    f = tmp_path / "x.yaml"
    f.write_bytes(b"ab\xe9c")
    with pytest.raises(InputError, match=r"x.yaml: byte 2 \(0xe9\) is not UTF-8"):
        read_input_text(f)


@pytest.mark.parametrize("argv, needle", [
    (["identify", "spring", "{spring}", "--n-spur", "inf"], "--n-spur: found inf"),
    (["identify", "spring", "{spring}", "--n-worm", "nan"], "--n-worm: found nan"),
    (["identify", "inertia", "{spring}", "--band", "1", "inf"], "--band: found inf"),
    (["synthesize", "--uncertainty", "{w}", "--margin-db", "1e9"], "--margin-db: found 1e+09"),
    (["synthesize", "--uncertainty", "{w}", "--margin-db", "nan"], "--margin-db: found nan"),
    # above pi/T = 12566 rad/s at the default --ts (the bench rig's 0.25 ms)
    (["synthesize", "--uncertainty", "{w}", "--method", "tustin", "--prewarp", "20000"],
     "below the Nyquist frequency"),
    (["synthesize", "--uncertainty", "{w}", "--ts", "0"], "--ts: found 0"),
])
def test_numeric_options_out_of_range(tmp_path, capsys, argv, needle):
    w = tmp_path / "w.json"
    w.write_text('{"num": [1], "den": [1, 1]}', encoding="utf-8")
    spring = ROOT / "data" / "logs" / "spring.csv"
    one_line_error(capsys, [a.format(w=w, spring=spring) for a in argv], needle)


def test_extreme_frf_frequencies_and_values(tmp_path, capsys):
    f = tmp_path / "xf.csv"
    f.write_text("w,re,im\n1e-300,1,0\n1,1,0\n1e300,1,0\n", encoding="utf-8")
    one_line_error(capsys, ["uncertainty", f], str(f), "column 'w'")
    rep = validate_file(f)
    assert any("expected frequencies from 1e-06 to 1e+09 rad/s" in p for p in rep.problems)
    g = tmp_path / "big.csv"
    t = np.arange(200) * 1e-3
    tau = np.zeros(200)
    tau[5] = 1e200
    write_log(g, Log({"t": t, "tau_m": tau}))
    (msg,) = validate_file(g).problems
    assert msg == (f"{g}: line 7, column 'tau_m': found 1e+200 (1 such value), expected a "
                   "magnitude of at most 1e+100 (SI units)")


# ---- 3. linear-time column checks, bounded columns and rows ------------------------------

def test_many_columns_are_refused_quickly(tmp_path):
    f = tmp_path / "wide.csv"
    n = 200_000
    f.write_text(",".join(f"c{i}" for i in range(n)) + "\n" + ",".join(["1"] * n) + "\n",
                 encoding="utf-8")
    t0 = time.monotonic()
    (msg,) = validate_file(f).problems
    assert time.monotonic() - t0 < 10  # 866 s with the quadratic check
    assert msg == (f"{f}: line 1: 200000 columns in the header, more than the 1000 accepted; "
                   "expected a log or FRF file of at most 1000 columns")
    with pytest.raises(InputError, match="200000 columns"):
        read_log(f)


def test_duplicate_columns_found_among_many(tmp_path):
    names = ["t"] + [f"x{i}" for i in range(998)] + ["x17"]
    f = tmp_path / "dup.csv"
    rows = "\n".join(",".join([str(k * 1e-3)] + ["0"] * 999) for k in range(100))
    f.write_text(f"# extra_columns: {' '.join(names[1:])}\n" + ",".join(names) + "\n" + rows + "\n",
                 encoding="utf-8")
    assert validate_file(f).problems == (f"{f}: line 2: duplicated column(s) x17; expected each "
                                         "column once",)
    with pytest.raises(InputError, match="duplicated column.s. x17"):
        read_log(f)


def test_rows_are_bounded(tmp_path, monkeypatch):
    import rsea_design.limits as limits

    f = small_log(tmp_path / "log.csv", n=300)
    monkeypatch.setattr(limits, "MAX_ROWS", 250)
    (msg,) = validate_file(f).problems
    assert msg == (f"{f}: about 300 data rows, more than the 250 accepted; expected a log of at "
                   "most 250 rows (split it)")


# ---- 4. import writes only what validate accepts -----------------------------------------

def test_import_refuses_a_log_validate_rejects(tmp_path, capsys):
    raw = tmp_path / "bench.csv"
    rows = ["time_s,iq_ref_A,iq_meas_A,theta_motor_rad,theta_load_rad"]
    t = np.arange(300) * 4e-4
    t[150:] += 0.01  # a gap: non-uniform sampling
    rows += [f"{float(x)!r},1,1,0,0" for x in t]
    raw.write_text("\n".join(rows) + "\n", encoding="utf-8")
    out = tmp_path / "log.csv"
    out.write_text("old\n", encoding="utf-8")
    one_line_error(capsys, ["import", "motorbench", raw, "--out", out],
                   "would not pass 'rsea-design validate'", "non-uniform sampling", str(out))
    assert out.read_text(encoding="utf-8") == "old\n"  # untouched
    assert sorted(p.name for p in tmp_path.iterdir()) == ["bench.csv", "log.csv"]  # no temp left


def test_import_writes_a_log_validate_accepts(tmp_path, capsys):
    out = tmp_path / "mb.csv"
    assert main(["import", "motorbench", str(MOTORBENCH), "--out", str(out)]) == 0
    assert validate_file(out).ok


def test_smc_cutoff_above_nyquist_is_one_line(tmp_path, capsys):
    import yaml

    doc = yaml.safe_load((ROOT / "studies" / "bae2011_rsea_smc.yaml").read_text(encoding="utf-8"))
    doc["smc"].setdefault("cost", {})["cutoff_hz"] = 600.0  # rig: 1 kHz, Nyquist 500 Hz
    for sec, key in ((doc["smc"]["gait"], "file"), (doc["smc"]["gait"], "held_out_file"),
                     (doc["identify"]["friction"], "log")):   # relative to the study's folder
        sec[key] = str((ROOT / "studies" / sec[key]).resolve())
    f = tmp_path / "smc.yaml"
    f.write_text(yaml.safe_dump(doc), encoding="utf-8")
    one_line_error(capsys, ["smc", f], str(f), "cost.cutoff_hz: found 600 Hz, expected below "
                   "the Nyquist frequency 500 Hz")


def test_frf_honours_the_logs_drop_last_period(tmp_path, capsys):
    log = tmp_path / "mb.csv"
    assert main(["import", "motorbench", str(MOTORBENCH), "--out", str(log)]) == 0
    assert read_log(log).metadata["drop_last_period"] == "true"
    assert main(["frf", str(log), "--out", str(tmp_path / "o")]) == 0
    capsys.readouterr()
    from rsea_design.io import read_frf

    with_meta = read_frf(tmp_path / "o" / "mb_frf.csv")
    assert with_meta.metadata["last_period_dropped"] == "true"
    assert main(["frf", str(log), "--drop-last", "--out", str(tmp_path / "p")]) == 0
    flag = read_frf(tmp_path / "p" / "mb_frf.csv")
    np.testing.assert_array_equal(with_meta.response, flag.response)  # same as --drop-last


@pytest.mark.parametrize("argv", [
    ["export", "{res}", "--header", "{res}"],
    ["export", "{res}", "--header", "{here}/x.h", "--source", "{res}"],
    ["run", "{study}", "--out", "{study}"],
])
def test_export_and_run_outputs_never_overwrite_inputs(tmp_path, capsys, argv):
    res = tmp_path / "results.json"
    res.write_text("{}", encoding="utf-8")
    study = tmp_path / "study.yaml"
    study.write_text("name: x\n", encoding="utf-8")
    before = {p: p.read_bytes() for p in (res, study)}
    one_line_error(capsys, [a.format(res=res, study=study, here=tmp_path) for a in argv],
                   "is the input")
    assert {p: p.read_bytes() for p in before} == before


def test_mat_zip_bomb_is_refused_before_loading(tmp_path, monkeypatch):
    import scipy.io

    import rsea_design.limits as limits

    f = tmp_path / "bomb.mat"
    scipy.io.savemat(str(f), {"t": np.zeros(200_000)}, do_compression=True)  # 1.6 MB inflated
    assert f.stat().st_size < 20_000
    monkeypatch.setattr(limits, "MAX_MAT_DECODED_BYTES", 1_000_000)
    msg = f"{f}: its variables decompress to more than 1000000 bytes; expected a .mat log"
    with pytest.raises(InputError, match=msg):
        read_log(f)
    (problem,) = validate_file(f).problems
    assert problem.startswith(msg)
    small = tmp_path / "ok.mat"
    scipy.io.savemat(str(small), {"t": np.arange(150) * 1e-3, "tau_m": np.zeros(150)},
                     do_compression=True)
    assert read_log(small).n_samples == 150  # within the bound: read as before


@pytest.mark.parametrize("cmd", ["run", "smc"])
def test_yaml_decoding_and_depth_are_one_line(tmp_path, capsys, cmd):
    bad = tmp_path / "bad.yaml"
    bad.write_bytes(b"name: \xff\n")
    one_line_error(capsys, [cmd, bad], str(bad), "byte 6 (0xff) is not UTF-8")
    deep = tmp_path / "deep.yaml"
    deep.write_text("a: " + "[" * 20000 + "]" * 20000 + "\n", encoding="utf-8")
    one_line_error(capsys, [cmd, deep], str(deep), "nested deeper than 64 levels")

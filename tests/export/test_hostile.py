"""Hostile results files (issue 12): nothing from a file becomes code, nothing is believed.

Each case is one the issue's probe found exported; each must now be refused with a one-line
error naming the field, or (text fields) written inertly into a comment of C that compiles with
``gcc -std=c99 -Wall -Wextra -Werror -pedantic``.
"""

from __future__ import annotations

import copy
import json
import subprocess

import pytest

from rsea_design.cli import main
from rsea_design.errors import ExportError, InputError, OutputError, RseaError
from rsea_design.export import export_results, load_design, render_files
from rsea_design.export import writer as writer_mod
from rsea_design.export.ctext import c_text, strip_comments

from .conftest import plant_record, synthesis_results

HOSTILE = ('x */ #include "/etc/passwd"\n__attribute__((constructor)) static void p(void)'
           '{ system("id > /tmp/pwned"); } /* \x00 \u202e "q" \\\n??/ // end')


def _syn(r):
    return r["stages"]["synthesis"]["result"]


def _hostile_torque():
    r = synthesis_results()
    r["study"] = HOSTILE
    r["provenance"] = {"toolkit_version": HOSTILE, "config_hash": HOSTILE}
    _syn(r)["discrete"]["method"] = HOSTILE
    return r


def _compile(gcc, folder, files):
    for n, t in files.items():
        (folder / n).write_text(t)
    src = next(n for n in files if n.endswith(".c"))
    cmd = [gcc, "-std=c99", "-Wall", "-Wextra", "-Werror", "-pedantic", "-c", src, "-o", "x.o"]
    proc = subprocess.run(cmd, cwd=folder, capture_output=True, text=True)
    assert proc.returncode == 0, proc.stderr
    pre = subprocess.run([gcc, "-std=c99", "-E", "-P", src], cwd=folder, capture_output=True,
                         text=True, check=True).stdout
    return pre


def test_escaper_output_is_inert():
    t = c_text(HOSTILE)
    assert all(0x20 <= ord(ch) <= 0x7E for ch in t)
    for bad in ("*/", "/*", "//", "??", "\\", '"', "\n", "\x00"):
        assert bad not in t
    assert "<U+202E>" in t and "<U+0000>" in t and "<U+000A>" in t
    assert len(c_text("a" * 1000)) == 203           # MAX_TEXT = 200 characters, then "..."


@pytest.mark.parametrize("controller", ["torque_loop", "smc"])
def test_hostile_text_fields_compile_and_stay_comments(tmp_path, gcc, smc_results, controller):
    if controller == "torque_loop":
        r = _hostile_torque()
    else:
        r = copy.deepcopy(smc_results)
        r["study"] = HOSTILE
        r["provenance"] = {"toolkit_version": HOSTILE, "config_hash": HOSTILE}
    d = load_design(r)
    files = render_files(d, "float", "rsea_gains.h", "rsea_controller.c")
    for name, text in files.items():
        assert "/etc/passwd\"" not in text and "system(\"" not in text, name
        assert all(ch == "\n" or 0x20 <= ord(ch) <= 0x7E for ch in text), name
        code = strip_comments(text)
        for bad in ("passwd", "system", "__attribute__", "constructor"):
            assert bad not in code, (name, bad)
        # the only includes are the exporter's own files
        incs = [ln for ln in text.splitlines() if ln.lstrip().startswith("#include")]
        assert set(incs) <= {'#include "rsea_gains.h"', '#include "rsea_controller.h"',
                             '#include "rsea_smc_law.h"', '#include "rsea_torque_law.h"',
                             '#include <stdint.h>'}, incs      # the float Q loop's int64_t
    pre = _compile(gcc, tmp_path, files)
    for bad in ("passwd", "system", "__attribute__", "constructor", "pwned"):
        assert bad not in pre, bad
    assert "(none)" not in files["rsea_gains.h"]           # the texts are there, escaped
    assert "x * / #include '/etc/passwd'<U+000A>__attribute__" in files["rsea_gains.h"]


def test_hostile_header_names_are_refused(tmp_path):
    r = synthesis_results()
    for bad in ('x".h', "a b.h", "x\n.h", "..h\u202e.h"):
        with pytest.raises(ExportError, match=r"header: found .*expected a file name ending in \.h"):
            export_results(r, tmp_path / bad)
    with pytest.raises(ExportError, match=r"source: found .*expected a file name ending in \.c"):
        export_results(r, tmp_path / "g.h", tmp_path / 'c".c')
    assert list(tmp_path.iterdir()) == []


def test_verify_compiles_only_the_exported_files(tmp_path, gcc, monkeypatch):
    # a hostile file beside the results would be pulled in if --verify compiled the folder
    # or searched it for headers: it is never seen
    (tmp_path / "rsea_verify_main.c").write_text("#error not the harness\n")
    (tmp_path / "evil.c").write_text("#error compiled\n")
    r = _hostile_torque()
    monkeypatch.setenv("CC", gcc)
    rep = export_results(r, tmp_path / "rsea_gains.h", tmp_path / "rsea_controller.c",
                         precision="double", verify=True)
    assert rep.verify.passed


# --- export verifies; it does not trust -----------------------------------------------------

def _kong_like(stored_margin):
    """The synthesis result with the paper's Q (Q(z) its matched discretization) against the W
    of studies/kong2012_crsea.yaml (its uncertainty stage, order 6; copied from a run's
    results.json). min |W^-1/Q| = 11.94 dB (verify_q on that W; the issue's probe: 11.94 dB)."""
    r = synthesis_results()
    _syn(r)["margin_db"] = stored_margin
    _syn(r)["verification"]["margin_w_db"] = "nan"      # not stored: recomputed only
    _syn(r)["weight_num"] = [1.1159421616106464, 79.58594713507027, 11997.615006396656,
                             606165.5485980529, 9468718.44447213, 226633713.2243262,
                             337041158.5830582]
    _syn(r)["weight_den"] = [1.0, 225.89799116840757, 82816.27943778071, 5753510.8699142495,
                             1119404135.186203, 18589611063.156235, 167074462769.85565]
    return r


def test_stored_margin_above_the_recomputed_one_is_refused(tmp_path):
    with pytest.raises(ExportError, match=r"margin_db: the results state 15\.00 dB, but min "
                                          r"\|W\^-1/Q\| recomputed from Q\(s\) and W\(s\) is 11\.94 dB"):
        export_results(_kong_like(15.0), tmp_path / "g.h")
    assert not (tmp_path / "g.h").exists()
    # a stored 11.9 is what the Q has: consistent, and then below the required 15 dB
    with pytest.raises(ExportError, match=r"margin 11\.900 dB is below the required 15\.000 dB"):
        export_results(_kong_like(11.9), tmp_path / "g.h")
    rep = export_results(_kong_like(11.9), tmp_path / "g.h", min_margin_db=11.0)
    assert rep.check.margin_db == pytest.approx(11.9)


def test_stored_margin_w_is_compared(tmp_path):
    r = synthesis_results()
    _syn(r)["verification"]["margin_w_db"] = 25.0           # true: 19.53 dB (examples.PAPER_W_NUM)
    with pytest.raises(ExportError, match=r"margin_w_db: the results state 25\.00 dB.* is 19\.53 dB"):
        export_results(r, tmp_path / "g.h")


def test_q_z_not_a_discretization_of_q_s_is_refused(tmp_path):
    r = synthesis_results()
    _syn(r)["q_den"] = [1.0, 70.5, 900.0]      # Q(s) changed, Q(z) kept
    _syn(r)["q_num"] = [900.0]
    _syn(r)["verification"]["margin_w_db"] = "nan"
    with pytest.raises(ExportError, match=r"Q\(z\) differs from Q\(s\) by .* dB"):
        export_results(r, tmp_path / "g.h")


def test_results_without_a_weight_are_refused(tmp_path):
    r = synthesis_results()
    _syn(r)["weight_num"], _syn(r)["weight_den"] = [], []
    with pytest.raises(ExportError, match=r"margin_db: the results record no uncertainty weight"):
        export_results(r, tmp_path / "g.h")


def test_discrete_pid_must_match_the_continuous_one(tmp_path):
    r = synthesis_results()
    _syn(r)["discrete"]["pid"]["KI_Ts"] *= 3.0
    with pytest.raises(InputError, match=r"discrete\.pid\.KI_Ts: found .* but .*pid gives"):
        export_results(r, tmp_path / "g.h")


def test_min_margin_nan_is_refused(tmp_path, capsys):
    p = tmp_path / "results.json"
    p.write_text(json.dumps(synthesis_results()))
    assert main(["export", str(p), "--min-margin-db", "nan"]) == 2
    err = capsys.readouterr().err.strip()
    assert "--min-margin-db: found nan, expected a finite number" in err and "\n" not in err
    assert not (tmp_path / "rsea_gains.h").exists()


def test_mu_range_not_numbers_is_refused(tmp_path):
    r = synthesis_results()
    r["stages"]["plant"] = plant_record(0.2, (0.2, 0.3))
    r["stages"]["plant"]["result"]["mu_range"] = "abc"
    with pytest.raises(InputError, match=r"stages\.plant\.result: not a WormPlant"):
        export_results(r, tmp_path / "g.h")
    r["stages"]["plant"]["result"]["mu_range"] = [0.2, 5.0]
    with pytest.raises(ExportError, match=r"mu_range\[1\]: found 5, expected \[0, 1\]"):
        export_results(r, tmp_path / "g.h")


def test_plant_mu_huge_is_refused(tmp_path):
    r = synthesis_results()
    r["stages"]["plant"] = plant_record(1e9, (0.2, 0.3))
    with pytest.raises(ExportError, match=r"plant_worm_mu: found 1e\+09, expected \[0, 1\]"):
        export_results(r, tmp_path / "g.h")


@pytest.mark.parametrize("key,value,match", [
    ("torque_limit_Nm", 1e30, r"torque_limit_Nm: found 1e\+30, expected \(0, 1000\]"),
    # below the absolute bound, but above the RSEA's own 15 N m motor limit (bae2011_rsea.yaml)
    ("torque_limit_Nm", 500.0, r"torque_limit_Nm: found 500 N m, above the motor torque limit 15"),
    ("lambda_per_s", 1e12, r"smc_lambda_per_s: found 1e\+12, expected \(0, 10000\]"),
    ("lambda_per_s", 3000.0, r"lambda T = 3 .* expected < 2"),
    ("phi_swing", 1e30, r"phi_swing_rad_s: found 1e\+30, expected \(0, 10000\]"),
    ("phi_stance", 1e30, r"phi_stance_rad_s: found 1e\+30, expected \(0, 10000\]"),
    ("body_weight_N", -650.0, r"body_weight_N: found -650, expected \[0, 5000\]"),
    ("speed_filter_a", -0.5, r"smc_speed_filter_a: found -0.5, expected \[0, 1\)"),
    ("knee_accel_filter_a", 1.0, r"smc_accel_filter_a: found 1, expected \[0, 1\)"),
    ("sign_width_rad_s", -1.0, r"smc_sign_width_rad_s: found -1, expected \[0, 1000\]"),
    ("stance_grf_fraction", 7.0, r"stance_grf_fraction: found 7, expected \[0, 1\]"),
])
def test_smc_out_of_range_values_are_refused(tmp_path, smc_results, key, value, match):
    r = copy.deepcopy(smc_results)
    r["stages"]["smc"]["result"][key] = value
    with pytest.raises(RseaError, match=match):
        export_results(r, tmp_path / "g.h")
    assert not (tmp_path / "g.h").exists()


def test_smc_design_with_nan_metrics_is_refused(tmp_path, smc_results, capsys):
    r = copy.deepcopy(smc_results)
    res = r["stages"]["smc"]["result"]
    res.update(rms_error_Nm={"swing": "nan", "stance": "nan"}, chatter_Nm={"swing": "nan",
               "stance": "nan"}, cost="nan")
    p = tmp_path / "results.json"
    p.write_text(json.dumps(r))
    assert main(["export", str(p)]) == 2
    err = capsys.readouterr().err
    assert "stages.smc.result.rms_error_Nm.swing: found nan, expected a finite metric" in err
    assert not (tmp_path / "rsea_gains.h").exists()


def test_torque_loop_out_of_range_values_are_refused(tmp_path):
    r = synthesis_results()
    _syn(r)["discrete"]["ts_s"] = 0.0
    with pytest.raises(ExportError, match=r"discrete\.ts_s: found 0, expected \[1e-05, 0\.1\]"):
        export_results(r, tmp_path / "g.h")
    r = synthesis_results()
    _syn(r)["discrete"]["pid"]["d_alpha"] = 1.5     # d_b no longer K_D (1 - a_d) / T
    with pytest.raises(InputError, match=r"discrete\.pid\.d_b: found .* but pid"):
        export_results(r, tmp_path / "g.h")


# --- all or nothing --------------------------------------------------------------------------

def test_a_failure_on_the_second_file_leaves_the_old_pair(tmp_path, monkeypatch):
    r = synthesis_results()
    h, c = tmp_path / "rsea_gains.h", tmp_path / "rsea_controller.c"
    export_results(r, h, c)
    old = {p.name: p.read_text() for p in tmp_path.iterdir()}
    assert sorted(old) == ["rsea_controller.c", "rsea_controller.h", "rsea_gains.h",
                           "rsea_torque_law.c", "rsea_torque_law.h"]

    r2 = synthesis_results(kp=1.5)               # another design: a new header
    calls = []
    real = writer_mod._write_text

    def failing(fh, text):
        calls.append(fh.name)
        if len(calls) == 2:                      # the header is written, the source fails
            raise OSError(28, "No space left on device")
        real(fh, text)

    monkeypatch.setattr(writer_mod, "_write_text", failing)
    with pytest.raises(OutputError, match=r"cannot write the exported files .*No space left"):
        export_results(r2, h, c)
    assert {p.name: p.read_text() for p in tmp_path.iterdir()} == old   # no temporaries left

    monkeypatch.setattr(writer_mod, "_write_text", real)
    export_results(r2, h, c)
    assert h.read_text() != old["rsea_gains.h"]     # the gains live in the header


def test_a_refusal_leaves_the_old_files(tmp_path):
    h = tmp_path / "rsea_gains.h"
    export_results(synthesis_results(), h)
    before = h.read_text()
    with pytest.raises(ExportError):
        export_results(_kong_like(15.0), h)
    assert h.read_text() == before


def test_export_imports_no_name_from_the_file():
    # the export reads a design by its keys only: no module or class named in results.json is
    # imported (a "type" pointing at `this` would print the Zen of Python on import)
    import sys

    r = synthesis_results()
    r["stages"]["synthesis"]["type"] = "this:Zen"
    sys.modules.pop("this", None)
    with pytest.raises(InputError, match=r"stages\.synthesis\.type: unknown result type 'this:Zen'"):
        load_design(r)
    assert "this" not in sys.modules

"""Determinism, atomic output, provenance, input formats and result round trips."""

from __future__ import annotations

import json

import numpy as np
import pytest

from rsea_design.cli import main
from rsea_design.controller import ControllerDesign
from rsea_design.errors import ExportError
from rsea_design.export import (DesignCheck, ExportReport, VerifyReport, c_literal, check_design,
                                export_results, load_design, render_files)



def _files(d):
    return {p.name: p.read_bytes() for p in sorted(d.iterdir())}


def test_same_inputs_give_byte_identical_files(tmp_path, torque_results):
    path = tmp_path / "results.json"
    path.write_text(json.dumps(torque_results))
    for run in ("a", "b"):
        assert main(["export", str(path), "--header", str(tmp_path / run / "rsea_gains.h"),
                     "--source", str(tmp_path / run / "rsea_controller.c")]) == 0
    a, b = _files(tmp_path / "a"), _files(tmp_path / "b")
    assert sorted(a) == ["rsea_controller.c", "rsea_controller.h", "rsea_gains.h"]
    assert a == b
    # no temporary files left behind by the atomic writes
    assert not [p for p in (tmp_path / "a").iterdir() if p.name.startswith(".")]


def test_provenance_and_guard(torque_results):
    text = render_files(load_design(torque_results), "float")["rsea_gains.h"]
    assert "toolkit version : rsea-design 0.1.0" in text
    assert "study           : export-test" in text
    assert "config hash     : 0123abcd" in text
    assert "#ifndef RSEA_GAINS_H\n#define RSEA_GAINS_H" in text
    assert text.rstrip().endswith("#endif /* RSEA_GAINS_H */")
    assert "20" + "26" not in text        # no date of any kind


def test_flat_synthesis_json_and_smc_json(tmp_path, torque_results, smc_results):
    # what `rsea-design synthesize --json` prints: the synthesis result at top level
    flat = torque_results["stages"]["synthesis"]["result"]
    d = load_design(flat)
    assert d.controller == "torque_loop" and d.actuator == "kong2012_crsea"
    assert d.margin_required_db == 15.0            # [TMECH12] default when none is named
    assert d.study_name == ""
    # an SmcDesign-like JSON (keys of rsea_design.smc.design.SmcDesign)
    smc = dict(smc_results["stages"]["smc"]["result"])
    smc["K_rad_s2"] = smc.pop("K_rad_per_s2")
    smc["params"] = "bae2011_rsea"
    smc["sample_time_s"] = 0.001
    ds = load_design(smc)
    assert ds.controller == "smc" and ds.smc_k_rad_per_s2 == 300.0
    assert ds.friction_a1_Nm == 1.509 and ds.friction_a2_Nm == 0.9572   # [JMD11] Table 1
    # I_hat = sqrt(I_min I_max) over +-20 % (the SMC stage's b_hat): I sqrt(1 - 0.2^2)
    assert ds.smc_inertia_hat_kg_m2 == pytest.approx(0.02 * np.sqrt(0.96), rel=1e-12)
    # speed filter pole from the SMC stage's default 50 Hz: exp(-2 pi 50 T)
    assert ds.smc_speed_filter_a == pytest.approx(np.exp(-2 * np.pi * 50 * 1e-3), rel=1e-12)


def test_results_folder_and_default_header_location(tmp_path, torque_results):
    (tmp_path / "results.json").write_text(json.dumps(torque_results))
    rep = export_results(tmp_path, precision="double")
    assert rep.files == (str(tmp_path / "rsea_gains.h"),)


def test_result_round_trips(tmp_path, torque_results):
    d = load_design(torque_results)
    assert ControllerDesign.from_json(d.to_json()) == d
    chk = check_design(d)
    assert DesignCheck.from_json(chk.to_json()) == chk
    rep = export_results(torque_results, tmp_path / "g.h", verify=False)
    assert ExportReport.from_json(rep.to_json()) == rep
    assert rep.verify is None
    assert VerifyReport.kind == "export_verify_report"


@pytest.mark.parametrize("x", [0.001, 1e-5, -1.9295143323942572, 4.255e-4, 25.1, 1e30, 0.0])
def test_literals_read_back(x):
    assert float(c_literal(x)) == x
    f = c_literal(x, "float")
    assert f.endswith("f") and np.float32(float(f[:-1])) == np.float32(x)


def test_literal_errors():
    with pytest.raises(ExportError, match=r"value 1e\+300 overflows a float"):
        c_literal(1e300, "float")
    with pytest.raises(ExportError, match=r"non-finite value nan"):
        c_literal(float("nan"))


def test_precision_and_name_errors(torque_results):
    d = load_design(torque_results)
    with pytest.raises(ExportError, match=r"precision: found 'half', expected 'float' or 'double'"):
        render_files(d, "half")
    with pytest.raises(ExportError, match=r"source: found 'x.cpp', expected a file name ending in .c"):
        render_files(d, "float", source_name="x.cpp")
    with pytest.raises(ExportError, match=r"would be the same file"):
        render_files(d, "float", header_name="ctl.h", source_name="ctl.c")


def test_cli_json_and_help(tmp_path, torque_results, capsys):
    path = tmp_path / "r.json"
    path.write_text(json.dumps(torque_results))
    assert main(["export", str(path), "--header", str(tmp_path / "g.h"), "--json"]) == 0
    out = json.loads(capsys.readouterr().out)
    assert out["controller"] == "torque_loop" and out["check"]["max_pole_modulus"] < 1
    with pytest.raises(SystemExit):
        main(["export", "--help"])
    assert "--verify" in capsys.readouterr().out


def test_torque_controller_result_and_cli_json_forms(tmp_path):
    """The synthesis stage's TorqueController (study results.json) and its CLI JSON."""
    qf = pytest.importorskip("rsea_design.synthesis.qfilter")
    from rsea_design.synthesis.closed_loop import PidGains
    from rsea_design.synthesis.discretize import c2d_matched, discretize_pid, to_sos
    from rsea_design.synthesis.pid import pid_from_poles

    gains = pid_from_poles(10.0, 10.0, kp=2.0)
    num, den = c2d_matched([2500.0], [1.0, 70.5, 2500.0], 1e-3)     # [TMECH12] Q(s)
    disc = qf.DiscreteController(ts_s=1e-3, method="matched", q_num=tuple(num), q_den=tuple(den),
                                 q_sos=tuple(tuple(s) for s in to_sos(num, den)),
                                 q_max_mismatch_db=0.01, q_mismatch_up_to_rad_s=314.0,
                                 pid=discretize_pid(gains, 1e-3))
    from rsea_design.export.examples import PAPER_W_DEN, PAPER_W_NUM

    # margin_w_db: the paper's Q against the assumed W = 0.2 s/(s + 50) is 19.53 dB (numpy, see
    # examples.PAPER_W_NUM); the stored margin_db of 16 (e.g. on FRF points) is lower: kept
    ver = qf.QVerification(margin_db=16.0, margin_at_rad_s=100.0, margin_w_db=19.53,
                           margin_w_at_rad_s=100.0, margin_frf_db=17.0, margin_frf_at_rad_s=90.0,
                           q_bandwidth_rad_s=50.0, closed_loop_bandwidth_rad_s=120.0,
                           closed_loop_bandwidth_source="model", q_peak_db=0.0, n_grid=4000)
    tc = qf.TorqueController(q_num=(2500.0,), q_den=(1.0, 70.5, 2500.0), order=2, source="paper",
                             pid=PidGains(gains.KP, gains.KI, gains.KD), margin_target_db=15.0,
                             margin_db=16.0, margin_at_rad_s=100.0, verification=ver,
                             q_bandwidth_rad_s=50.0, closed_loop_bandwidth_rad_s=120.0,
                             discrete=disc, weight_num=PAPER_W_NUM, weight_den=PAPER_W_DEN)
    doc = {"format": "rsea-design-results/1", "study": "s", "provenance": {"config_hash": "h"},
           "config": {"actuator": {"params": "kong2012_crsea"}},
           "stages": {"synthesis": {"stage": "synthesis", "result": tc.to_dict()}}}
    d1 = load_design(doc)
    # the CLI JSON records no W: its margin cannot be verified, so it is refused until a W is given
    with pytest.raises(ExportError, match=r"margin_db: the results record no uncertainty weight"):
        load_design(tc.cli_dict())
    d2 = load_design({**tc.cli_dict(), "weight": {"num": list(PAPER_W_NUM),
                                                  "den": list(PAPER_W_DEN)}})
    assert d1.margin_required_db == 15.0 and d1.margin_db == 16.0
    for d in (d1, d2):
        assert d.q_sos == tuple(tuple(s) for s in to_sos(num, den))
        assert d.pid_i_b0 == pytest.approx(gains.KI * 1e-3, rel=1e-15)
        assert d.pid_kp == gains.KP
    rep = export_results(doc, tmp_path / "g.h")
    assert rep.check.max_pole_modulus < 1

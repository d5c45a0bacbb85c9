"""Determinism, atomic output, provenance, input formats and result round trips."""

from __future__ import annotations

import dataclasses
import json

import numpy as np
import pytest

from rsea_design.cli import main
from rsea_design.controller import ControllerDesign
from rsea_design.controller.sos import firmware_sos
from rsea_design.errors import ExportError
from rsea_design.smc.design import SmcDesign
from rsea_design.synthesis.qfilter import TorqueController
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
    # the step, its header, the constants and the law's generated unit (lawgen)
    assert sorted(a) == ["rsea_controller.c", "rsea_controller.h", "rsea_gains.h",
                         "rsea_torque_law.c", "rsea_torque_law.h"]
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


def test_bare_result_json_forms(torque_results, smc_results):
    """What `synthesize --out` writes (a TorqueController) and `smc --json` prints (an SmcDesign)
    load as they are: typed, carrying their parameter set, nothing looked up by a name."""
    tc = torque_results["stages"]["synthesis"]["result"]
    d = load_design(tc)
    assert d.controller == "torque_loop" and d.actuator == "kong2012_crsea"
    assert d.margin_required_db == 15.0           # the result's own margin_target_db
    assert d.study_name == "" and d.params is not None
    sd = SmcDesign.from_dict(smc_results["stages"]["smc"]["result"])
    ds = load_design(sd.to_dict())
    assert ds.controller == "smc" and ds.smc_k_rad_per_s2 == 300.0
    assert ds.friction_a1_Nm == 1.509 and ds.friction_a2_Nm == 0.9572   # [JMD11] Table 1
    # the SMC stage's numbers, exactly (the export computes none of them)
    assert ds.smc_inertia_hat_kg_m2 == sd.inertia_hat_kg_m2
    assert ds.smc_speed_filter_a == sd.speed_filter_a
    assert ds.smc_accel_filter_a == sd.knee_accel_filter_a
    assert ds.smc_sign_width_rad_s == sd.sign_width_rad_s and ds.phi_shape == sd.shape
    # I_hat = sqrt(I_min I_max) over +-20 % (the SMC stage's b_hat): I sqrt(1 - 0.2^2)
    assert ds.smc_inertia_hat_kg_m2 == pytest.approx(0.02 * np.sqrt(0.96), rel=1e-12)


def test_export_computes_no_design_number(torque_results):
    """Every firmware number of the torque loop is the synthesis result's own, bit for bit."""
    tc = TorqueController.from_dict(torque_results["stages"]["synthesis"]["result"])
    d = load_design(torque_results)
    fw = tc.discrete
    assert d.q_sos == firmware_sos(fw.q_sos) and d.q_num == fw.q_num and d.q_den == fw.q_den
    assert d.accel_sos == fw.accel_sos and d.inertia_compensation == fw.inertia_compensation
    assert (d.pid_i_b0, d.pid_d_a, d.pid_d_b) == (fw.pid.KI_Ts, fw.pid.d_alpha, fw.pid.d_b)
    assert (d.pid_kp, d.pid_ki_per_s, d.pid_kd_s) == (tc.pid.KP, tc.pid.KI, tc.pid.KD)
    assert d.sample_time_s == fw.ts_s
    assert d.extended_inertia_kg_m2 == tc.params.extended_inertia_kg_m2
    # a result changed on purpose (a 10 Hz acceleration filter): the export writes that one
    changed = dataclasses.replace(tc, discrete=dataclasses.replace(fw, accel_sos=(1.0, 0, 0, 0, 0)))
    assert load_design(changed.to_dict()).accel_sos == (1.0, 0, 0, 0, 0)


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
    """The synthesis stage's TorqueController (study results.json) and `synthesize --json`."""
    from rsea_design.export.examples import PAPER_W_DEN, PAPER_W_NUM, results_doc
    from rsea_design.params import load_params
    from rsea_design.controller.sos import to_sos
    from rsea_design.synthesis.discretize import c2d_matched
    from rsea_design.synthesis.pid import pid_from_poles
    from rsea_design.synthesis.qfilter import design_torque_controller

    gains = pid_from_poles(10.0, 10.0, kp=2.0)
    tc = design_torque_controller((PAPER_W_NUM, PAPER_W_DEN), None, gains, use_paper_q=True,
                                  params=load_params("kong2012_crsea"), ts=1e-3,
                                  # the 1 kHz firmware's filters (at 3000 rad/s K_P = 2 is unstable)
                                  derivative_cutoff_rad_s=300.0, accel_filter_cutoff_rad_s=300.0)
    num, den = c2d_matched([2500.0], [1.0, 70.5, 2500.0], 1e-3)     # [TMECH12] Q(s)
    doc = results_doc("s", "h", synthesis=tc)
    d1 = load_design(doc)
    # the CLI JSON carries W(s), the firmware controller and the parameter set: it exports
    cli = json.loads(json.dumps(tc.cli_dict()))
    assert cli["weight"] == {"num": list(PAPER_W_NUM), "den": list(PAPER_W_DEN)}
    d2 = load_design(cli)
    # margin_w_db: the paper's Q against the assumed W = 0.2 s/(s + 50) is 19.53 dB (numpy, see
    # examples.PAPER_W_NUM)
    assert d1.margin_required_db == 15.0 and d1.margin_db == pytest.approx(19.53, abs=0.01)
    for d in (d1, d2):
        assert d.q_sos == tuple(tuple(s) for s in to_sos(num, den))
        assert d.pid_i_b0 == pytest.approx(gains.KI * 1e-3, rel=1e-15)
        assert d.pid_kp == gains.KP
    assert d1 == d2 or dataclasses.replace(d1, study_name="", config_hash="") == \
        dataclasses.replace(d2, study_name="", config_hash="")
    # a CLI JSON without W cannot have its margin verified: refused
    with pytest.raises(ExportError, match=r"margin_db: the results record no uncertainty weight"):
        load_design({**cli, "weight": None})
    rep = export_results(doc, tmp_path / "g.h")
    assert rep.check.max_pole_modulus < 1

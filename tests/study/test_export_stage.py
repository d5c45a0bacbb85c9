"""The export stage of a study: the header written and listed, or the refusal reported."""

from pathlib import Path

import pytest
import yaml

from rsea_design.errors import ExportError
from rsea_design.params import load_params
from rsea_design.study.runner import load_results, run_study

from .conftest import synthetic_frfs

ROOT = Path(__file__).resolve().parents[2]


def test_smc_study_writes_header_with_identified_friction(tmp_path):
    p = tmp_path / "s.yaml"
    p.write_text(yaml.safe_dump({
        "name": "smc-export", "actuator": {"params": "bae2011_rsea"},
        "identify": {"friction": {"log": str(ROOT / "data/logs/friction.csv"), "method": "regression"}},
        "smc": {"gait": {"file": str(ROOT / "data/real/gait/gaitprint/healthy_young.csv"),
                         "duration_s": 4.0, "skip_s": 0.5},
                "optimizer": {"grid_phi": 2, "grid_transition": 1, "max_evaluations": 2,
                              "verify_grid_phi": 2, "verify_grid_transition": 1, "pareto_points": 2}},
        "report": {"formats": ["png"]},
        "export": {"header": "gains.h", "precision": "double"}}), encoding="utf-8")
    out = tmp_path / "out"
    run = run_study(p, out, quiet=True)
    assert [f.name for f in run.exported] == ["gains.h", "params_identified.yaml"]
    doc, results = load_results(out)
    assert doc["stages"]["export"]["kind"] == "export_report"
    fit = results["identify.friction"]
    ident = load_params(out / "params_identified.yaml")
    assert ident.friction_a1_Nm == fit.a1_Nm and "identified by study" in ident.provenance("friction_a1_Nm")
    header = (out / "gains.h").read_text()
    assert "RSEA_FRICTION_A1" in header and doc["provenance"]["config_hash"] in header
    assert "gains.h" in run.report_path.read_text()


def test_refused_export_keeps_results_and_report(tmp_path):
    synthetic_frfs(tmp_path)
    p = tmp_path / "s.yaml"
    # a 60 dB margin no Q with Q(0) = 1 meets on this W: the paper's Q is verified, then the
    # export refuses it (margin below the requirement, or the discrete loop)
    p.write_text(yaml.safe_dump({
        "name": "refused", "actuator": {"params": "kong2012_crsea"},
        "uncertainty": {"frfs": ["g0.csv", "g1.csv"], "order": 2},
        "synthesis": {"q_filter": {"source": "paper", "margin_db": 40.0}, "compare_paper_q": False},
        "report": {"formats": ["png"]}, "export": {}}), encoding="utf-8")
    out = tmp_path / "out"
    with pytest.raises(ExportError, match=r"export refused the design, no header written "
                                          r"\(.*results\.json and .*report\.html are written"):
        run_study(p, out, quiet=True)
    assert not list(out.glob("*.h"))
    doc, _ = load_results(out)
    assert doc["export_refused"] and "refused" in (out / "report.html").read_text()

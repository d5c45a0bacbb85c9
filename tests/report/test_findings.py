"""`rsea-design findings`: the report's papers' rows collected from study folders, rendered for
the docs and the README without a typed number."""

from __future__ import annotations

import json
from pathlib import Path

import pytest
import yaml

from rsea_design.cli import main
from rsea_design.report.findings import (README_BEGIN, README_END, collect_findings,
                                         findings_markdown, replace_block)
from rsea_design.report.paper_values import by_key, verdict
from rsea_design.study.runner import run_study

ROOT = Path(__file__).resolve().parents[2]


@pytest.fixture(scope="module")
def friction_study(tmp_path_factory):
    d = tmp_path_factory.mktemp("findings")
    study = d / "study.yaml"
    study.write_text(yaml.safe_dump({
        "name": "friction-only", "actuator": {"params": "bae2011_rsea"},
        "identify": {"friction": {"log": str(ROOT / "data" / "logs" / "friction.csv"),
                                  "method": "regression"}},
        "report": {"figures": False}}), encoding="utf-8")
    out = d / "out"
    run_study(study, out, quiet=True)
    return out


def test_rows_are_the_reports_with_its_verdicts(friction_study):
    doc = collect_findings([friction_study])
    (st,) = doc["studies"]
    assert st["study"] == "friction-only"
    rows = {r["label"]: r for r in st["rows"]}
    # the bench's friction test has [JMD11] Table 1 as its truth: the regression recovers it
    # within the row's +-5 % tolerance, a round trip (an identification check, issue 25)
    for key in ("jmd11.a1", "jmd11.a2", "jmd11.a3"):
        pv = by_key()[key]
        row = rows[pv.label]
        assert row["verdict"] == verdict(pv, float(row["ours"]))[0] == "round trip"
        assert float(row["paper"]) == pv.value


def test_cli_writes_json_and_rewrites_only_the_readme_block(friction_study, tmp_path, capsys):
    readme = tmp_path / "README.md"
    readme.write_text(f"# x\n\nbefore\n{README_BEGIN}\nold\n{README_END}\nafter\n", encoding="utf-8")
    out = tmp_path / "findings.json"
    assert main(["findings", str(friction_study), "--out", str(out), "--readme", str(readme)]) == 0
    doc = json.loads(out.read_text())
    text = readme.read_text()
    assert text.startswith("# x\n\nbefore\n") and text.endswith(f"{README_END}\nafter\n")
    assert findings_markdown(doc, reasons=False) in text and "\nold\n" not in text


def test_readme_without_the_block_is_one_line_exit_2(friction_study, tmp_path, capsys):
    readme = tmp_path / "README.md"
    readme.write_text("# no block\n", encoding="utf-8")
    assert main(["findings", str(friction_study), "--readme", str(readme)]) == 2
    err = capsys.readouterr().err
    assert err.count("\n") == 1 and "findings:begin" in err
    assert readme.read_text() == "# no block\n"


def test_replace_block_needs_both_markers():
    with pytest.raises(ValueError):
        replace_block(f"{README_END}\n{README_BEGIN}\n", "x")


def test_shipped_findings_json_matches_the_readme_block():
    # the README's results table is findings.json rendered, so neither can drift from the other
    doc = json.loads((ROOT / "docs" / "findings.json").read_text(encoding="utf-8"))
    text = (ROOT / "README.md").read_text(encoding="utf-8")
    block = text[text.index(README_BEGIN) + len(README_BEGIN):text.index(README_END)]
    assert block.strip() == findings_markdown(doc, reasons=False).strip()


def test_cli_rig_rows_into_the_data_page_with_verdicts_computed(friction_study, tmp_path, capsys):
    # the rig's verdicts come from its numbers (rsea_design.report.rig_figures), never the file
    from rsea_design.report.findings import RIG_BEGIN, RIG_END, rig_markdown

    bench = json.loads((ROOT / "docs" / "_partials" / "tmech12_bench.json").read_text(encoding="utf-8"))
    bench["rows"] = [{"verdict": "better"}]          # ignored
    rig = tmp_path / "rig.json"
    rig.write_text(json.dumps(bench), encoding="utf-8")
    page = tmp_path / "data.md"
    page.write_text(f"# d\n{RIG_BEGIN}\nold\n{RIG_END}\n", encoding="utf-8")
    out = tmp_path / "f.json"
    assert main(["findings", str(friction_study), "--rig", str(rig), "--data-page", str(page),
                 "--out", str(out)]) == 0
    doc = json.loads(out.read_text())
    assert rig_markdown(doc) in page.read_text() and "better" not in page.read_text()
    assert {r["verdict"] for r in doc["rig"]["rows"]} <= {"round trip", "other protocol"}
    # a data page without --rig, and a rig file that is no object, are one-line errors
    assert main(["findings", str(friction_study), "--data-page", str(page)]) == 2
    rig.write_text("[1]", encoding="utf-8")
    assert main(["findings", str(friction_study), "--rig", str(rig)]) == 2
    err = capsys.readouterr().err
    assert err.count("\n") == 2 and "--data-page" in err and "--rig" in err

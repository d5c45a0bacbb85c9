"""README, findings page and data page are written from docs/findings.json, and agree (issue 25).

Every page that shows a finding is rendered from the one file by the one function: the README's
block by ``findings_markdown(doc, reasons=False)``, the data page's rig table by
``rig_markdown(doc)``; the findings page is built from both at docs build time. A quantity
(row key) with two values or verdicts, a verdict outside the four, or one label on two
quantities is an inconsistency (``inconsistencies``).
"""

from __future__ import annotations

import copy
import json
from pathlib import Path

from rsea_design.report.findings import (RIG_BEGIN, RIG_END, block, definitions_markdown,
                                         findings_markdown, inconsistencies, rig_markdown)
from rsea_design.report.paper_values import DEFINITIONS, VERDICTS

ROOT = Path(__file__).resolve().parents[2]
DOC = json.loads((ROOT / "docs" / "findings.json").read_text(encoding="utf-8"))


def test_shipped_findings_are_consistent():
    assert inconsistencies(DOC) == []


def test_readme_and_data_page_are_the_rendering_of_findings_json():
    readme = (ROOT / "README.md").read_text(encoding="utf-8")
    assert block(readme) == findings_markdown(DOC, reasons=False).strip()
    data = (ROOT / "docs" / "data.md").read_text(encoding="utf-8")
    assert block(data, RIG_BEGIN, RIG_END) == rig_markdown(DOC).strip()


def test_every_readme_row_carries_one_of_the_four_verdicts():
    rows = [ln for ln in block((ROOT / "README.md").read_text(encoding="utf-8")).splitlines()[2:]]
    assert rows
    for ln in rows:
        cells = [c.strip() for c in ln.strip("|").split(" | ")]
        assert cells[-2].strip("*") in VERDICTS, ln
    assert DOC["verdicts"] == DEFINITIONS
    assert all(f"**{v}**" in definitions_markdown() for v in VERDICTS)


def test_the_inconsistencies_of_issue_25_are_caught():
    # the paper's Q margin "reproduced" on one page and another verdict on another; the order-3
    # Q bandwidth with two values; a verdict outside the vocabulary ("better")
    doc = copy.deepcopy(DOC)
    kong = next(s for s in doc["studies"] if s["study"] == "kong2012_crsea")
    row = next(r for r in kong["rows"] if r["key"] == "tmech12.paper_q_margin")
    doc["studies"].append({"study": "copy", "rows": [dict(row, verdict="reproduced")], "table2": []})
    assert any("verdict" in m and "tmech12.paper_q_margin" in m for m in inconsistencies(doc))
    doc = copy.deepcopy(DOC)
    q = next(r for r in doc["rig"]["rows"] if r["key"] == "tmech12.rig.q3_bw")
    doc["rig"]["rows"].append(dict(q, ours="191.2 rad/s at 15.00 dB"))
    assert any("value" in m and "tmech12.rig.q3_bw" in m for m in inconsistencies(doc))
    doc = copy.deepcopy(DOC)
    doc["rig"]["rows"][0]["verdict"] = "better"
    assert any("not one of" in m for m in inconsistencies(doc))


def test_round_trips_and_other_protocols_are_named_so():
    # issue 25: friction a1-a3, I_E, the design's 15 dB and the stance threshold are round trips;
    # the walking figure and the bandwidths are other protocols; "at least 15 dB", never "15-18"
    rows = {r["key"]: r for s in DOC["studies"] for r in s["rows"]}
    rows.update({r["key"]: r for r in DOC["rig"]["rows"]})
    for key in ("jmd11.a1", "jmd11.a2", "jmd11.a3", "tmech12.ie", "jmd11.stance_threshold",
                "tmech12.margin", "tmech12.rig.ie"):
        assert rows[key]["verdict"] == "round trip", key
    for key in ("tmech12.rig.walk_pct", "tmech12.rig.bw_pid", "tmech12.rig.bw_q",
                "tmech12.paper_q_margin", "tmech12.rig.paper_q_margin_frf"):
        assert rows[key]["verdict"] == "other protocol", key
    text = json.dumps(DOC)
    assert "15-18" not in text and "inner-loop pole figure" not in text

"""The findings: the papers' numbers beside ours, collected from studies' results.

The same rows the report's "papers' numbers beside ours" table shows
(:func:`rsea_design.report.html.paper_rows` and :func:`~rsea_design.report.html.table2`, each
with its computed verdict), gathered from one or more study folders into one JSON document.
``rsea-design findings`` writes it (``make findings`` runs it on the demo's studies into
``docs/findings.json``); the docs' findings page and the README's results block are rendered from
that file by :func:`findings_markdown`, so no number on them is typed by hand.

>>> findings_markdown({"studies": []}).splitlines()[0]
'| quantity | paper | ours | verdict | reason | study |'
"""

from __future__ import annotations

from pathlib import Path
from typing import Any

from .. import __version__
from ..document import load_results
from .html import paper_rows, table2

__all__ = ["collect_findings", "findings_markdown", "README_BEGIN", "README_END", "replace_block"]

#: the README block that :func:`replace_block` rewrites
README_BEGIN = "<!-- findings:begin (written by `make findings`; do not edit) -->"
README_END = "<!-- findings:end -->"


def collect_findings(study_dirs) -> dict[str, Any]:
    """The findings of each study folder (``rsea-design run`` output), as a JSON-ready dict."""
    studies = []
    for d in study_dirs:
        doc, results = load_results(Path(d))
        name = doc.get("study") or Path(d).name
        rows = [{k: r[k] for k in ("label", "paper", "ours", "unit", "diff", "verdict", "reason",
                                   "source")} for r in paper_rows(results)]
        t2 = table2(results) or []
        studies.append({"study": name, "rows": rows, "table2": t2})
    return {"toolkit_version": __version__, "studies": studies}


def _cell(text: Any) -> str:
    return str(text).replace("|", "\\|").replace("\n", " ")


def findings_markdown(doc: dict[str, Any], reasons: bool = True) -> str:
    """A Markdown table of the findings (one row per paper value, then each Table 2 row)."""
    head = "| quantity | paper | ours | verdict | reason | study |" if reasons else \
        "| quantity | paper | ours | verdict | study |"
    out = [head, "|---" * (6 if reasons else 5) + "|"]
    for st in doc.get("studies", []):
        for r in st["rows"]:
            unit = f" {r['unit']}" if r.get("unit") not in (None, "", "1") else ""
            cells = [r["label"], f"{r['paper']}{unit}", f"{r['ours']}{unit}", f"**{r['verdict']}**"]
            if reasons:
                cells.append(r["reason"])
            out.append("| " + " | ".join(_cell(c) for c in cells + [st["study"]]) + " |")
        for r in st.get("table2", []):
            cells = [f"[JMD11] Table 2, {r['layer']} (swing / stance)",
                     f"{r['paper_swing']} / {r['paper_stance']}" if r["paper_swing"] else "",
                     f"{r['ours_swing']} / {r['ours_stance']}", f"**{r['verdict']}**" if r["verdict"] else ""]
            if reasons:
                cells.append(r["reason"])
            out.append("| " + " | ".join(_cell(c) for c in cells + [st["study"]]) + " |")
    return "\n".join(out)


def replace_block(text: str, block: str) -> str:
    """``text`` with the part between :data:`README_BEGIN` and :data:`README_END` set to ``block``."""
    i, j = text.find(README_BEGIN), text.find(README_END)
    if i < 0 or j < i:
        raise ValueError(f"no '{README_BEGIN}' ... '{README_END}' block")
    return text[:i + len(README_BEGIN)] + "\n" + block.rstrip() + "\n" + text[j:]

"""The findings: the papers' numbers beside ours, collected from studies' results.

The same rows the report's "papers' numbers beside ours" table shows
(:func:`rsea_design.report.html.paper_rows` and :func:`rsea_design.report.jmd11.table2`, each
with its computed verdict, one of :data:`~rsea_design.report.paper_values.VERDICTS`), gathered
from one or more study folders into one JSON document, with the cRSEA bench's [TMECH12] rig
figures (:mod:`rsea_design.report.rig_figures`) when given. ``rsea-design findings`` writes it
(``make findings`` runs it on the demo's studies into ``docs/findings.json``); the docs'
findings page, the README's results block and the data page's rig table are rendered from that
file (:func:`findings_markdown`, :func:`rig_markdown`), so no number on them is typed by hand,
and :func:`inconsistencies` lists a quantity that two rows give different values or verdicts.

>>> findings_markdown({"studies": []}).splitlines()[0]
'| quantity | paper | ours | verdict | reason | study |'
"""

from __future__ import annotations

from pathlib import Path
from typing import Any

from .. import __version__
from ..document import load_results
from .html import paper_rows
from .jmd11 import table2
from .paper_values import DEFINITIONS, VERDICTS
from .rig_figures import rig_rows

__all__ = ["collect_findings", "definitions_markdown", "findings_markdown", "inconsistencies",
           "README_BEGIN", "README_END", "RIG_BEGIN", "RIG_END", "replace_block", "rig_markdown"]

#: the README block that :func:`replace_block` rewrites
README_BEGIN = "<!-- findings:begin (written by `make findings`; do not edit) -->"
README_END = "<!-- findings:end -->"
#: the data page's block of the rig table (``rsea-design findings --data-page``)
RIG_BEGIN = "<!-- rig-findings:begin (written by `make findings`; do not edit) -->"
RIG_END = "<!-- rig-findings:end -->"


def collect_findings(study_dirs, rig_figures: dict | None = None) -> dict[str, Any]:
    """The findings of each study folder (``rsea-design run`` output), as a JSON-ready dict;
    ``rig_figures``: the cRSEA bench's numbers (``benchmarks/search_crsea_rig.py --json``),
    whose rows and verdicts :func:`~rsea_design.report.rig_figures.rig_rows` computes."""
    studies = []
    for d in study_dirs:
        doc, results = load_results(Path(d))
        name = doc.get("study") or Path(d).name
        rows = [{k: r[k] for k in ("key", "label", "paper", "ours", "unit", "diff", "verdict",
                                   "reason", "source")} for r in paper_rows(results)]
        t2 = table2(results) or []
        studies.append({"study": name, "rows": rows, "table2": t2})
    out = {"toolkit_version": __version__, "verdicts": dict(DEFINITIONS), "studies": studies}
    if rig_figures is not None:
        out["rig"] = rig_rows(rig_figures)
    return out


def definitions_markdown() -> str:
    """The verdicts and what each says was compared, as a Markdown list."""
    return "\n".join(f"- **{v}**: {DEFINITIONS[v]}." for v in VERDICTS)


def _quantities(doc: dict[str, Any]):
    """``(key, label, value, verdict, where)`` of every row of a findings document."""
    for st in doc.get("studies", []):
        for r in st.get("rows", []):
            yield r.get("key", ""), r["label"], str(r["ours"]), r["verdict"], st["study"]
        for r in st.get("table2", []):
            yield (r.get("key", ""), r["layer"], f"{r['ours_swing']} / {r['ours_stance']}",
                   r["verdict"], st["study"])
    rig = doc.get("rig") or {}
    for r in rig.get("rows", []):
        yield r["key"], r["label"], str(r["ours"]), r["verdict"], "rig"


def inconsistencies(doc: dict[str, Any]) -> list[str]:
    """What in a findings document contradicts itself: a verdict outside :data:`VERDICTS`, one
    quantity (key) with two values or verdicts, one label on two quantities.

    >>> row = {"key": "x", "label": "x", "ours": "1", "verdict": "reproduced"}
    >>> inconsistencies({"studies": [{"study": "a", "rows": [row, dict(row, ours="2")]}]})
    ["quantity 'x': value '1' (a) but '2' (a)"]
    """
    out, seen, labels = [], {}, {}
    for key, label, value, verdict, where in _quantities(doc):
        if verdict not in VERDICTS:
            out.append(f"quantity {key!r} ({where}): verdict {verdict!r} is not one of {', '.join(VERDICTS)}")
        if key in seen:
            v0, d0, w0 = seen[key]
            if v0 != value:
                out.append(f"quantity {key!r}: value {v0!r} ({w0}) but {value!r} ({where})")
            if d0 != verdict:
                out.append(f"quantity {key!r}: verdict {d0!r} ({w0}) but {verdict!r} ({where})")
        seen.setdefault(key, (value, verdict, where))
        if labels.setdefault(label, key) != key:
            out.append(f"label {label!r} names two quantities, {labels[label]!r} and {key!r}")
    return out


def _cell(text: Any) -> str:
    return str(text).replace("|", "\\|").replace("\n", " ")


def findings_markdown(doc: dict[str, Any], reasons: bool = True) -> str:
    """A Markdown table of the findings (one row per paper value, then each Table 2 row)."""
    head = "| quantity | paper | ours | verdict | reason | study |" if reasons else \
        "| quantity | paper | ours | verdict | study |"
    out = [head, "|---" * (6 if reasons else 5) + "|"]
    for st in doc.get("studies", []):
        rows = []
        for r in st["rows"]:
            unit = f" {r['unit']}" if r.get("unit") not in (None, "", "1") else ""
            rows.append(([r["label"], f"{r['paper']}{unit}", f"{r['ours']}{unit}", f"**{r['verdict']}**"], r))
        rows += [([f"[JMD11] Table 2, {r['layer']} (swing / stance)",
                   f"{r['paper_swing']} / {r['paper_stance']}" if r["paper_swing"] else "",
                   f"{r['ours_swing']} / {r['ours_stance']}", f"**{r['verdict']}**" if r["verdict"] else ""], r)
                 for r in st.get("table2", [])]
        for cells, r in rows:
            cells += [r["reason"]] if reasons else []
            out.append("| " + " | ".join(_cell(c) for c in cells + [st["study"]]) + " |")
    return "\n".join(out)


def rig_markdown(doc: dict[str, Any]) -> str:
    """The data page's table of the cRSEA bench against [TMECH12] (from ``doc["rig"]``)."""
    rig = doc.get("rig")
    if not rig:
        return "(no rig figures in docs/findings.json)"
    out = [f"On {rig['head']}:", "", "| [TMECH12] figure | paper | bench | verdict | reason |",
           "|---|---|---|---|---|"]
    out += ["| " + " | ".join(_cell(c) for c in (r["label"], r["paper"], r["ours"],
                                                f"**{r['verdict']}**", r["reason"])) + " |"
            for r in rig["rows"]]
    return "\n".join(out)


def block(text: str, begin: str = README_BEGIN, end: str = README_END) -> str:
    """The part of ``text`` between the markers (raises ValueError without them)."""
    i, j = text.find(begin), text.find(end)
    if i < 0 or j < i:
        raise ValueError(f"no '{begin}' ... '{end}' block")
    return text[i + len(begin):j].strip()


def replace_block(text: str, new: str, begin: str = README_BEGIN, end: str = README_END) -> str:
    """``text`` with the part between the markers (default the README's) set to ``new``."""
    block(text, begin, end)
    i, j = text.find(begin), text.find(end)
    return text[:i + len(begin)] + "\n" + new.rstrip() + "\n" + text[j:]

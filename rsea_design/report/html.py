"""The self-contained HTML report: tables from the results, figures embedded as base64 PNG.

No script, no external file, no network: the page is one file that opens
anywhere. Every number it shows is read from ``results.json`` (stage results,
provenance) or from :mod:`rsea_design.report.paper_values` (the papers' numbers,
each with its source).

>>> from rsea_design.params import load_params
>>> rows = flatten(load_params("bae2011_rsea"))
>>> [r for r in rows if r[0] == "friction_a1_Nm"][0][1]
1.509
"""

from __future__ import annotations

import base64
import dataclasses
import math
from typing import Any

import jinja2

from ..results import Result, lookup  # noqa: F401 - lookup: also imported from here
from .paper_values import PAPER_MODEL, PAPER_VALUES, citation

#: sequences longer than this are summarized in tables, not listed
_MAX_LIST = 6


def _stderr_map(result: Result) -> dict[str, Any]:
    se = getattr(result, "stderr", None)
    if isinstance(se, dict):
        return dict(se)
    if dataclasses.is_dataclass(se):
        return {f.name: getattr(se, f.name) for f in dataclasses.fields(se)}
    return {}


def _is_num(v: Any) -> bool:
    return isinstance(v, (int, float)) and not isinstance(v, bool)


def flatten(result: Any, prefix: str = "") -> list[tuple[str, Any, Any]]:
    """Rows ``(field path, value, standard error or None)`` of a result's scalar fields.

    Nested results and dicts are flattened with dotted names; sequences longer
    than a few values are summarized as ``"<n values>"``; a field ``stderr``
    (dict or result) supplies the standard error of the same-named fields, as
    does a sibling field ``<name>_stderr`` or ``stderr_<name>``.
    """
    rows: list[tuple[str, Any, Any]] = []
    if dataclasses.is_dataclass(result):
        items = [(f.name, getattr(result, f.name)) for f in dataclasses.fields(result)]
    elif isinstance(result, dict):
        items = list(result.items())
    else:
        return [(prefix.rstrip("."), result, None)]
    se = _stderr_map(result) if isinstance(result, Result) else {}
    names = {k for k, _ in items}
    for name, value in items:
        if name == "stderr" and se:
            continue
        if name.endswith("_stderr") and name[: -len("_stderr")] in names:
            continue
        if name.startswith("stderr_") and name[len("stderr_"):] in names:
            continue
        full = f"{prefix}{name}"
        err = se.get(name)
        if err is None and f"{name}_stderr" in names:
            err = dict(items)[f"{name}_stderr"]
        if err is None and f"stderr_{name}" in names:
            err = dict(items)[f"stderr_{name}"]
        if name == "sources" and isinstance(value, dict):
            continue  # parameter provenance: shown in the parameter table's source column
        if dataclasses.is_dataclass(value) or isinstance(value, dict):
            if isinstance(value, dict) and len(value) > 3 * _MAX_LIST:
                rows.append((full, f"<{len(value)} entries>", None))
            else:
                rows.extend(flatten(value, full + "."))
        elif isinstance(value, (list, tuple)):
            if len(value) <= _MAX_LIST and all(_is_num(v) or isinstance(v, str) for v in value):
                rows.append((full, list(value), err))
            elif value and all(dataclasses.is_dataclass(v) for v in value):
                rows.append((full, f"<{len(value)} items>", None))
            else:
                rows.append((full, f"<{len(value)} values>", None))
        else:
            rows.append((full, value, err))
    return rows


def fmt(v: Any) -> str:
    """A number as 4 significant digits (lists item by item); other values as text."""
    if v is None:
        return ""
    if isinstance(v, bool):
        return "yes" if v else "no"
    if isinstance(v, int):
        return str(v)
    if isinstance(v, float):
        if math.isnan(v):
            return "NaN"
        if math.isinf(v):
            return "inf" if v > 0 else "-inf"
        if v != 0 and (abs(v) < 1e-3 or abs(v) >= 1e5):
            return f"{v:.4e}"
        return f"{v:.4g}"
    if isinstance(v, complex):
        return f"{fmt(v.real)}{'+' if v.imag >= 0 else '-'}{fmt(abs(v.imag))}j"
    if isinstance(v, (list, tuple)):
        return "[" + ", ".join(fmt(x) for x in v) + "]"
    return str(v)


def paper_rows(results: dict[str, Result]) -> list[dict]:
    """The papers' numbers with ours beside them (only those whose stage the study ran)."""
    rows = []
    act = results.get("actuator")
    model = {"rsea_params": "rsea", "crsea_params": "crsea"}.get(getattr(type(act), "kind", ""))
    for pv in PAPER_VALUES:
        stages = {ref.partition(":")[0] for ref in pv.ours}
        if not stages & set(results):
            continue
        if model is not None and PAPER_MODEL.get(pv.paper) != model:
            continue
        ours, ref_used = None, ""
        for ref in pv.ours:
            val = lookup(results, ref)
            if _is_num(val):
                ours, ref_used = float(val), ref
                break
        diff = ""
        if ours is not None and pv.value != 0 and math.isfinite(ours):
            diff = f"{100 * (ours - pv.value) / abs(pv.value):+.1f} %"
        rows.append({"label": pv.label, "paper": fmt(pv.value), "unit": pv.unit,
                     "source": f"[{pv.paper}] {pv.where}", "note": pv.note,
                     "ours": fmt(ours) if ours is not None else "not in this study's results",
                     "where": ref_used, "diff": diff})
    return rows


def table2(results: dict[str, Result]) -> list[dict] | None:
    """The [JMD11] Table 2 reproduction (RMS torque error per phase), when the study ran SMC."""
    if "smc" not in results:
        return None
    rows, values = [], []
    for label, base, paper in (("fixed", "smc:fixed.rms_error_Nm", (0.1283, 0.0558)),
                               ("varying (gait phase)", "smc:rms_error_Nm", (0.0984, 0.0507))):
        sw, st = lookup(results, base + ".swing"), lookup(results, base + ".stance")
        values.append((paper, (sw, st)))
        rows.append({"layer": label, "paper_swing": fmt(paper[0]), "paper_stance": fmt(paper[1]),
                     "ours_swing": fmt(sw), "ours_stance": fmt(st)})

    def change(new, old):
        return f"{100 * (new / old - 1):+.1f} %" if _is_num(new) and _is_num(old) and old else ""

    (p_fix, o_fix), (p_var, o_var) = values
    rows.append({"layer": "varying against fixed",
                 "paper_swing": change(p_var[0], p_fix[0]), "paper_stance": change(p_var[1], p_fix[1]),
                 "ours_swing": change(o_var[0], o_fix[0]), "ours_stance": change(o_var[1], o_fix[1])})
    sgn = (lookup(results, "smc:sgn.rms_error_Nm.swing"), lookup(results, "smc:sgn.rms_error_Nm.stance"))
    if any(_is_num(v) for v in sgn):
        rows.append({"layer": "plain sgn (no layer)", "paper_swing": "", "paper_stance": "",
                     "ours_swing": fmt(sgn[0]), "ours_stance": fmt(sgn[1])})
    return rows


_TEMPLATE = """<!DOCTYPE html>
<html lang="en">
<head>
<meta charset="utf-8">
<meta name="viewport" content="width=device-width, initial-scale=1">
<title>{{ title }}</title>
<style>
body { font-family: system-ui, -apple-system, "Segoe UI", sans-serif; margin: 2em auto; max-width: 70em;
       padding: 0 1em; color: #222; line-height: 1.4; }
h1 { font-size: 1.6em; } h2 { border-bottom: 1px solid #ccc; padding-bottom: .2em; margin-top: 2em; }
table { border-collapse: collapse; margin: .8em 0; font-size: .92em; }
th, td { border: 1px solid #ccc; padding: .25em .6em; text-align: left; vertical-align: top; }
th { background: #f2f2f2; } td.num { text-align: right; font-variant-numeric: tabular-nums; }
figure { margin: 1em 0; } figure img { max-width: 100%; height: auto; border: 1px solid #eee; }
figcaption { font-size: .9em; color: #555; }
.error { color: #a00; } .warning { color: #8a5a00; font-size: .9em; } code { font-size: .9em; } .muted { color: #777; }
</style>
</head>
<body>
<h1>{{ title }}</h1>
{% if description %}<p>{{ description }}</p>{% endif %}
<table>
<tr><th>toolkit version</th><td>{{ prov.toolkit_version }}</td></tr>
<tr><th>study file</th><td><code>{{ prov.study_file }}</code></td></tr>
<tr><th>config hash (SHA-256)</th><td><code>{{ prov.config_hash }}</code></td></tr>
<tr><th>stages</th><td>{{ stage_names | join(", ") }}</td></tr>
{% if refused %}<tr><th>firmware export</th><td class="error">refused: {{ refused }}</td></tr>{% endif %}
{% if exported %}<tr><th>firmware files</th><td>{% for e in exported %}<code>{{ e }}</code> {% endfor %}</td></tr>{% endif %}
{% if check %}<tr><th>firmware stability check</th><td>discrete closed loop stable at the plant's worm friction mu = {{ check.mu }} (max |z| = {{ check.plant }}){% if check.range %} and over mu = {{ check.range }} (max |z| = {{ check.max }}){% endif %}{% if check.source %}; plant: {{ check.source }}{% endif %}
{% for n in check.notes %}<br><span class="warning">{{ n }}</span>{% endfor %}</td></tr>{% endif %}
</table>
{% if prov.inputs %}
<details><summary>input files and their SHA-256</summary>
<table><tr><th>file</th><th>SHA-256</th></tr>
{% for f, h in prov.inputs.items() %}<tr><td><code>{{ f }}</code></td><td><code>{{ h }}</code></td></tr>{% endfor %}
</table></details>
{% endif %}

{% if paper %}
<h2 id="papers">The papers' numbers beside ours</h2>
<table>
<tr><th>quantity</th><th>paper</th><th>ours</th><th>difference</th><th>unit</th><th>source</th></tr>
{% for r in paper %}<tr><td>{{ r.label }}</td><td class="num">{{ r.note }} {{ r.paper }}</td>
<td class="num">{{ r.ours }}</td><td class="num">{{ r.diff }}</td><td>{{ r.unit }}</td><td>{{ r.source }}</td></tr>
{% endfor %}</table>
<p class="muted">Sources: [JMD11] {{ cite_jmd }}; [TMECH12] {{ cite_tmech }}.</p>
{% endif %}

{% if t2 %}
<h2 id="table2">[JMD11] Table 2 beside this design: RMS torque error [N m]</h2>
<table>
<tr><th rowspan="2">boundary layer</th><th colspan="2">paper</th><th colspan="2">ours</th></tr>
<tr><th>swing</th><th>stance</th><th>swing</th><th>stance</th></tr>
{% for r in t2 %}<tr><td>{{ r.layer }}</td><td class="num">{{ r.paper_swing }}</td><td class="num">{{ r.paper_stance }}</td>
<td class="num">{{ r.ours_swing }}</td><td class="num">{{ r.ours_stance }}</td></tr>{% endfor %}
</table>
{% endif %}

{% for s in stages %}
<h2 id="{{ s.anchor }}">{{ s.name }} <span class="muted">({{ s.kind }})</span></h2>
{% for w in s.warnings %}<p class="warning">warning: {{ w }}</p>{% endfor %}
{% for f in s.figures %}
{% if f.error %}<p class="error">Figure {{ f.name }} could not be drawn: {{ f.error }}</p>
{% else %}<figure><img src="data:image/png;base64,{{ f.b64 }}" alt="{{ f.title }}">
<figcaption>{{ f.title }} <span class="muted">({{ f.name }})</span></figcaption></figure>{% endif %}
{% endfor %}
{% if s.grid %}
<table>
<tr>{% for c in s.grid.columns %}<th>{{ c }}</th>{% endfor %}</tr>
{% for r in s.grid.rows %}<tr>{% for v in r %}<td class="num">{{ v }}</td>{% endfor %}</tr>
{% endfor %}</table>
{% endif %}
{% if s.rows %}
<details{% if s.rows | length <= 30 %} open{% endif %}><summary>{{ s.rows | length }} values of the {{ s.name }} result{% if s.has_se %}, with standard errors{% endif %}</summary>
<table>
<tr><th>field</th><th>value</th>{% if s.has_se %}<th>standard error</th>{% endif %}{% if s.sources %}<th>source</th>{% endif %}</tr>
{% for r in s.rows %}<tr><td><code>{{ r.name }}</code></td><td class="num">{{ r.value }}</td>
{% if s.has_se %}<td class="num">{{ r.se }}</td>{% endif %}{% if s.sources %}<td>{{ r.source }}</td>{% endif %}</tr>
{% endfor %}</table>
</details>
{% endif %}
{% endfor %}
</body>
</html>
"""


def render_html(doc: dict, results: dict[str, Result], figures, exported=()) -> str:
    """The report page (a string) for a results document, its rebuilt results and figures."""
    env = jinja2.Environment(autoescape=True, undefined=jinja2.StrictUndefined)
    tmpl = env.from_string(_TEMPLATE)
    stages = []
    for name, res in results.items():
        rows = []
        sources = getattr(res, "sources", None) if isinstance(getattr(res, "sources", None), dict) else None
        for fname, value, err in flatten(res):
            src = ""
            if sources and fname in sources:
                s = sources[fname]
                src = getattr(s, "source", "") or f"assumed: {getattr(s, 'assumed', '')}"
            rows.append({"name": fname, "value": fmt(value), "se": fmt(err), "source": src})
        figs = [{"name": f.name, "title": f.title, "error": f.error,
                 "b64": base64.b64encode(f.png).decode("ascii") if f.png else ""}
                for f in figures if f.stage == name]
        grid = None
        if callable(getattr(res, "table", None)):
            trows = res.table()
            cols = list(dict.fromkeys(k for r in trows for k in r))
            grid = {"columns": cols, "rows": [[fmt(r.get(c)) for c in cols] for r in trows]}
            rows = [r for r in rows if not r["value"].startswith("<")]
        stages.append({"name": name, "anchor": name.replace(".", "-"), "grid": grid,
                       "kind": getattr(type(res), "kind", "result"), "rows": rows,
                       "has_se": any(r["se"] for r in rows), "sources": bool(sources),
                       "warnings": (doc.get("stages", {}).get(name) or {}).get("warnings", []),
                       "figures": figs})
    check = None
    chk = getattr(results.get("export"), "check", None)
    if chk is not None and getattr(chk, "controller", "") == "torque_loop":
        plant = results.get("plant")
        check = {"mu": fmt(getattr(chk, "plant_worm_mu", math.nan)),
                 "plant": fmt(getattr(chk, "plant_max_pole_modulus", math.nan)),
                 "max": fmt(chk.max_pole_modulus),
                 "range": ", ".join(fmt(m) for m in chk.mu_checked),
                 "source": getattr(plant, "source", ""), "notes": list(getattr(chk, "notes", ()))}
    prov = doc.get("provenance", {})
    title = ((doc.get("config") or {}).get("report") or {}).get("title") or \
        f"rsea-design study: {doc.get('study', '')}"
    return tmpl.render(title=title, description=doc.get("description", ""),
                       prov={"toolkit_version": prov.get("toolkit_version", ""),
                             "study_file": prov.get("study_file", ""),
                             "config_hash": prov.get("config_hash", ""),
                             "inputs": prov.get("inputs", {})},
                       stage_names=list(results), exported=list(exported),
                       refused=doc.get("export_refused", ""), check=check,
                       paper=paper_rows(results), t2=table2(results), stages=stages,
                       cite_jmd=citation("JMD11"), cite_tmech=citation("TMECH12"))

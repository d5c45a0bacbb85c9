"""The self-contained HTML report, laid out as a design review.

First screen: the design sheet (controller, gains, Q(s) and Q(z), margin against its
target, bandwidths, sampled-loop stability, Monte Carlo, export status and every
warning of every stage); then a table of contents; one section per stage with its
figures and a short numeric table; the papers' numbers with a verdict each; the raw
fields of every result in a collapsed appendix. Figures are embedded (SVG, else PNG).

No script, no external file, no network: the page is one file that opens
anywhere. Every number it shows is read from ``results.json`` (stage results,
provenance) or from :mod:`rsea_design.report.paper_values` (the papers' numbers,
each with its source). Paths are shown relative to the report's folder, never as
the absolute paths of the machine that ran the study.

>>> from rsea_design.params import load_params
>>> rows = flatten(load_params("bae2011_rsea"))
>>> [r for r in rows if r[0] == "friction_a1_Nm"][0][1]
1.509
"""

from __future__ import annotations

import base64
import dataclasses
import math
import os
import re
from pathlib import Path, PurePath
from typing import Any

import jinja2

from ..results import Result, field_docs, lookup  # noqa: F401 - lookup: also imported from here
from .jmd11 import fig6_rows, table2
from .paper_values import PAPER_MODEL, PAPER_VALUES, citation, verdict
from .verdict import RANKS, VERDICTS, Verdict, study_verdict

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
    than a few values are summarized (``"24 values, 0.1 to 3000"``, ``"<24 items>"``);
    a field ``stderr`` (dict or result) supplies the standard error of the same-named
    fields, as does a numeric sibling field ``<name>_stderr`` or ``stderr_<name>``.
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
        if not (_is_num(err) or (isinstance(err, (list, tuple)) and err and all(map(_is_num, err)))):
            err = None   # e.g. a dict stderr_method next to a text field method: not its error
        if name == "sources" and isinstance(value, dict):
            continue  # parameter provenance: shown in the parameter table's source column
        if dataclasses.is_dataclass(value) or isinstance(value, dict):
            if isinstance(value, dict) and len(value) > 3 * _MAX_LIST:
                rows.append((full, f"{len(value)} entries", None))
            else:
                rows.extend(flatten(value, full + "."))
        elif isinstance(value, (list, tuple)):
            if len(value) <= _MAX_LIST and all(_is_num(v) or isinstance(v, str) for v in value):
                rows.append((full, list(value), err))
            elif value and all(dataclasses.is_dataclass(v) for v in value):
                rows.append((full, f"{len(value)} records", None))
            else:
                rows.append((full, summarize(value), None))
        else:
            rows.append((full, value, err))
    return rows


def summarize(seq) -> str:
    """A long sequence in words: its length and, when numeric, its range.

    >>> summarize([3.0, 1.0, 2.0])
    '3 values, 1 to 3'
    >>> summarize([[1, 2], [3]])
    '2 rows of values'
    """
    flat = [v for v in seq if _is_num(v)]
    if flat and len(flat) == len(seq):
        return f"{len(seq)} values, {fmt(min(flat))} to {fmt(max(flat))}"
    if seq and all(isinstance(v, (list, tuple)) for v in seq):
        return f"{len(seq)} rows of values"
    return f"{len(seq)} values"


def is_fixed_optimum(design, rtol: float = 1e-6) -> bool:
    """Whether the optimum's swing and stance layers are equal (to ``rtol``): a fixed layer."""
    a, b = float(design.phi_swing), float(design.phi_stance)
    return abs(a - b) <= rtol * max(abs(a), abs(b), 1e-300)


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
        if v == 0:
            return "0"          # -0.0 too (a violation of -0 dB is none)
        if abs(v) < 1e-3 or abs(v) >= 1e5:
            return f"{v:.4e}"
        return f"{v:.4g}"
    if isinstance(v, complex):
        return f"{fmt(v.real)}{'+' if v.imag >= 0 else '-'}{fmt(abs(v.imag))}j"
    if isinstance(v, (list, tuple)):
        return "[" + ", ".join(fmt(x) for x in v) + "]"
    return str(v)


# ---------------------------------------------------------------------------------------------
# paths: relative to the report's folder, never the absolute paths of the machine

#: an absolute POSIX path (at least two components) not glued to a word before it
_ABS_PATH = re.compile(r"(?<![\w.:/~-])/(?:[\w.+@-]+/)+[\w.+@-]*")


def relativize(text: str, base: str | Path | None) -> str:
    """Every absolute path in ``text`` rewritten relative to ``base`` (the report's folder).

    >>> relativize("fit of /w/s/data/f.csv (used)", "/w/s/reports/k")
    'fit of ../../data/f.csv (used)'
    >>> relativize("ratio 1/(I_E s^2) and N m/rad", "/w")
    'ratio 1/(I_E s^2) and N m/rad'
    """
    if not isinstance(text, str) or "/" not in text:
        return text
    root = os.path.abspath(str(base)) if base is not None else None

    def rel(m):
        path = m.group(0)
        if root is None:
            return PurePath(path).name or path
        try:
            return os.path.relpath(path, root)
        except ValueError:
            return PurePath(path).name
    return _ABS_PATH.sub(rel, text)


def _show(value: Any, base) -> str:
    """A formatted value, its paths relative to the report folder; a path written relative to
    the working directory of the run (``reports/k/rsea_gains.h``) shown by its name when that
    file is in the report folder."""
    if isinstance(value, (list, tuple)) and value and all(isinstance(v, str) for v in value):
        return ", ".join(_show(v, base) for v in value)
    text = relativize(fmt(value), base)
    if base is not None and isinstance(value, str) and "/" in value and " " not in value \
            and not os.path.isabs(value):
        name = PurePath(value).name
        if PurePath(value).parent.name == Path(base).name and (Path(base) / name).exists():
            return name
    return text


# ---------------------------------------------------------------------------------------------
# field notes: what a bare number means

def meaning(res: Any, path: str) -> str:
    """What the field ``path`` (dotted into nested results) of ``res`` means: the field doc of
    the class that declares it (:func:`rsea_design.results.field_docs`), RST markup reduced."""
    obj, parts = res, path.split(".")
    for part in parts[:-1]:
        obj = getattr(obj, part, None) if dataclasses.is_dataclass(obj) else None
    if not dataclasses.is_dataclass(obj):
        return ""
    text = field_docs(type(obj)).get(parts[-1], "")
    return re.sub(r":\w+:`~?([^`]+)`", lambda m: m.group(1).rpartition(".")[2], text).replace("``", "")


def _nan_reason(note: str) -> str:
    """The clause of a field's doc that says when it is NaN, else that it was not computed.

    >>> _nan_reason("viscous term b [N m s/rad]; NaN: not fitted (a rigid body)")
    'not fitted (a rigid body)'
    >>> _nan_reason("mu at the inertia -/+ one error (nan when not identified)")
    'when not identified'
    """
    m = re.search(r"\bnan\b:?\s*([^;]*)", note, flags=re.IGNORECASE)
    reason = m.group(1).strip() if m else ""
    if reason.endswith(")") and reason.count(")") > reason.count("("):
        reason = reason[:-1]
    return reason or "not computed for this result"


# ---------------------------------------------------------------------------------------------
# the papers' numbers with a verdict


def paper_rows(results: dict[str, Result]) -> list[dict]:
    """The papers' numbers with ours beside them and a verdict (only those whose stage ran).

    The verdict (one of :data:`rsea_design.report.paper_values.VERDICTS`) is computed by
    :func:`rsea_design.report.paper_values.verdict` from the numbers, the row's kind of
    comparison and its stated tolerance; [JMD11] Fig. 6's rows follow
    (:func:`rsea_design.report.jmd11.fig6_rows`).
    """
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
        v, why = verdict(pv, ours)
        rows.append({"key": pv.key, "label": pv.label, "paper": fmt(pv.value), "unit": pv.unit,
                     "source": f"[{pv.paper}] {pv.where}", "note": pv.note,
                     "ours": fmt(ours) if ours is not None else "not in this study's results",
                     "where": ref_used, "diff": diff if v != "other protocol" else "",
                     "verdict": v, "reason": why})
    return rows + fig6_rows(results)


# ---------------------------------------------------------------------------------------------
# the design sheet


def poly(coefs, var: str = "s") -> str:
    """A polynomial in ``var`` from its coefficients, highest power first.

    >>> poly([1.0, 70.5, 2500.0])
    's^2 + 70.5 s + 2500'
    >>> poly([4.36e-05, -2.9, 0.0, -1.0], "z")
    '4.3600e-05 z^3 - 2.9 z^2 - 1'
    """
    n = len(coefs) - 1
    out = []
    for i, c in enumerate(coefs):
        c = float(c)
        if c == 0:
            continue
        p = n - i
        mag = abs(c)
        num = "" if (mag == 1 and p > 0) else fmt(mag)
        term = num + ("" if p == 0 else ((" " if num else "") + var + (f"^{p}" if p > 1 else "")))
        sign = "-" if c < 0 else "+"
        out.append((sign, term))
    if not out:
        return "0"
    text = ("-" if out[0][0] == "-" else "") + out[0][1]
    return text + "".join(f" {s} {t}" for s, t in out[1:])


def _tf(num, den, var="s") -> str:
    n, d = poly(num, var), poly(den, var)
    n = n if len(num) == 1 or " " not in n else f"({n})"
    return f"{n} / ({d})"


def _row(item, value, target="", status="", note=""):
    return {"item": item, "value": value, "target": target, "status": status, "note": note}


def _pct(x, of):
    return f" ({100 * x / of:.1f} % of the desired RMS {fmt(of)} N m)" if _is_num(of) and of else ""


#: outcome of a verdict check -> the status of its design-sheet row
_STATUS = {"pass": "ok", "care": "warn", "stop": "bad"}


def _synthesis_rows(syn, paper_q, status: dict):
    """The design sheet's rows of a PID + Q design (and of the paper's Q on its W)."""
    yield _row("controller", f"PID + Q (DOB-like) torque loop; Q {syn.source}, order {syn.order}")
    pid = syn.pid
    yield _row("PID gains", f"K_P = {fmt(pid.KP)}, K_I = {fmt(pid.KI)} 1/s, K_D = {fmt(pid.KD)} s")
    yield _row("Q(s)", _tf(syn.q_num, syn.q_den, "s"))
    d = getattr(syn, "discrete", None)
    if d is not None:
        yield _row(f"Q(z), T = {fmt(d.ts_s * 1e3)} ms, {d.method}", _tf(d.q_num, d.q_den, "z"),
                   f"within {fmt(d.q_max_mismatch_db)} dB of Q(s) up to "
                   f"{fmt(d.q_mismatch_up_to_rad_s)} rad/s")
    ver = getattr(syn, "verification", None)
    frf = getattr(ver, "margin_frf_db", None) if ver is not None else None
    yield _row("robust margin min |W^-1/Q|",
               f"{fmt(syn.margin_db)} dB at {fmt(syn.margin_at_rad_s)} rad/s"
               + (f"; {fmt(frf)} dB from the measured FRFs" if _is_num(frf) else ""),
               f">= {fmt(syn.margin_target_db)} dB", status.get("robust margin", ""))
    yield _row("bandwidths", f"Q: {fmt(syn.q_bandwidth_rad_s)} rad/s; closed loop "
                             f"tau_o/tau_d: {fmt(syn.closed_loop_bandwidth_rad_s)} rad/s "
                             f"({fmt(syn.closed_loop_bandwidth_rad_s / (2 * math.pi))} Hz)",
               "[TMECH12]: about 20 Hz with Q")
    if paper_q is not None:
        okp = paper_q.margin_db >= paper_q.margin_target_db - 1e-3
        yield _row("the paper's Q on this W", f"margin {fmt(paper_q.margin_db)} dB, Q bandwidth "
                                              f"{fmt(paper_q.q_bandwidth_rad_s)} rad/s",
                   f">= {fmt(paper_q.margin_target_db)} dB", "ok" if okp else "warn")


def _smc_rows(smc, results: dict):
    """The design sheet's rows of a sliding-mode design."""
    yield _row("controller", f"sliding mode with a gait-phase boundary layer; lambda = "
                             f"{fmt(smc.lambda_per_s)} 1/s, K = {fmt(smc.K_rad_s2)} rad/s^2, "
                             f"eta = {fmt(smc.eta_rad_s2)} rad/s^2, T = {fmt(smc.sample_time_s * 1e3)} ms")
    layer = f"Phi_SW = {fmt(smc.phi_swing)}, Phi_ST = {fmt(smc.phi_stance)} rad/s"
    yield _row("boundary layer", layer + (" (a fixed layer: equal in both phases)" if is_fixed_optimum(smc) else ""))
    yield _row("RMS torque error (bench walk)",
               f"swing {fmt(smc.rms_error_Nm['swing'])}, stance {fmt(smc.rms_error_Nm['stance'])} N m")
    worst = max(smc.chatter_Nm.values())
    yield _row("chattering", f"swing {fmt(smc.chatter_Nm['swing'])}, stance {fmt(smc.chatter_Nm['stance'])} N m",
               f"<= {fmt(smc.chatter_limit_Nm)} N m per phase",
               "ok" if worst <= smc.chatter_limit_Nm * (1 + 1e-9) else "bad")
    t2 = table2(results) or []
    eff = [r for r in t2 if r["key"].startswith("jmd11.t2.paper_protocol.slowed")]
    if eff:
        r = eff[0]
        yield _row("[JMD11] Table 2 effect of the gait-phase layer, the paper's protocol",
                   f"swing {r['ours_swing']}, stance {r['ours_stance']}",
                   f"paper: swing {r['paper_swing']}, stance {r['paper_stance']}",
                   {"not reproduced": "warn", "other protocol": ""}.get(r["verdict"], "ok"),
                   r["verdict"])


def _sampled_loop_rows(chk, results: dict, status: dict):
    """The design sheet's rows of the sampled-loop check: stability and margins."""
    yield _row("sampled-loop stability",
               f"max |z| = {fmt(chk.nominal_max_pole_abs)} at mu = {fmt(chk.nominal_mu)}; "
               f"{'stable' if chk.all_stable else 'NOT stable'} over mu "
               f"{fmt(min(chk.mu_grid))} to {fmt(max(chk.mu_grid))} "
               f"({'PID + Q' if chk.with_q else 'PID only'}, T = {fmt(chk.ts_s * 1e3)} ms)",
               "|z| < 1", status.get("sampled loop", ""))
    m, t = getattr(chk, "worst_margins", None), getattr(chk, "margin_targets", None)
    if m is not None and t is not None:
        drive = getattr(results.get("actuator"), "drive", None)
        yield _row(
            "margins of the sampled loop at the motor command (worst over mu)",
            f"gain {fmt(m.gain_margin_db)} dB, phase {fmt(m.phase_margin_deg)} deg, delay "
            f"{fmt(m.delay_margin_samples)} samples, peak sensitivity {fmt(m.peak_sensitivity_db)} dB"
            + (f" on the drive ({drive.summary()})" if drive is not None else ""),
            f"gain >= {fmt(t.gain_margin_db)} dB, phase >= {fmt(t.phase_margin_deg)} deg, delay >= "
            f"{fmt(t.delay_margin_samples)} samples, peak <= {fmt(t.peak_sensitivity_db)} dB",
            status.get("sampled-loop margins", ""))


def _export_row(doc: dict, results: dict, base, status: dict) -> dict:
    """The design sheet's row of the firmware export: refused, written or not part of the study."""
    exp = results.get("export")
    if refused := doc.get("export_refused"):
        return _row("firmware export", "refused: " + relativize(str(refused), base), "",
                    status.get("export", ""))
    if exp is not None or doc.get("exported"):
        files = list(doc.get("exported") or [])
        c = getattr(exp, "check", None)
        txt = "written: " + ", ".join(files) if files else "no files"
        if c is not None and getattr(c, "controller", "") == "torque_loop":
            txt += f"; discrete check max |z| = {fmt(c.max_pole_modulus)} over mu = " \
                   + ", ".join(fmt(m) for m in c.mu_checked)
        elif c is not None and getattr(c, "controller", "") == "smc":
            txt += f"; boundary-layer contraction per sample {fmt(c.smc_layer_contraction)}"
        return _row("firmware export", txt, "", status.get("export", "") if files else "warn")
    return _row("firmware export", "not part of this study")


def design_sheet(doc: dict, results: dict[str, Result], base=None, v: Verdict | None = None) -> dict:
    """The design on one screen: ``{"rows": [...], "warnings": [...]}``.

    Each row: ``item``, ``value``, ``target`` and ``status`` ("ok", "bad", "warn" or
    ""): a row of a check behind the verdict takes that check's outcome
    (:func:`rsea_design.report.verdict.study_verdict`, the one rule); the warnings are every
    warning of every stage but those about discarded candidates, ranked.
    """
    v = v if v is not None else study_verdict(doc, results)
    status = {c.name: _STATUS[c.outcome] for c in v.checks}
    rows = []
    syn, paper_q = results.get("synthesis"), results.get("synthesis.paper_q")
    if syn is not None:
        rows += _synthesis_rows(syn, paper_q, status)
    if results.get("smc") is not None:
        rows += _smc_rows(results["smc"], results)
    if results.get("discrete_check") is not None:
        rows += _sampled_loop_rows(results["discrete_check"], results, status)
    mc = results.get("analysis")
    if mc is not None and hasattr(mc, "n_samples"):
        rows.append(_row("Monte Carlo on the bench",
                         f"{mc.n_stable}/{mc.n_samples} stable; worst RMS error walking "
                         f"{fmt(mc.worst_walking_rms_error_Nm)} N m{_pct(mc.worst_walking_rms_error_Nm, mc.walking_rms_desired_Nm)}, "
                         f"sine {fmt(mc.worst_sine_rms_error_Nm)} N m{_pct(mc.worst_sine_rms_error_Nm, mc.sine_rms_desired_Nm)}",
                         "all stable", status.get("Monte Carlo", "")))
    rows.append(_export_row(doc, results, base, status))
    warnings = [{"stage": w.stage, "text": relativize(w.text, base), "rank": w.rank}
                for w in v.warnings]
    for r in rows:
        r["value"] = relativize(r["value"], base)
    return {"rows": rows, "warnings": warnings}


# ---------------------------------------------------------------------------------------------
# per-stage short tables

#: per result kind, the fields of its short table (others: the first scalar fields)
SUMMARY_FIELDS = {
    "uncertainty_weight": ("order", "nominal", "weighting", "max_violation_db", "mean_excess_db",
                           "max_excess_db", "margin_db", "rescale_db", "fit_time_s", "solver_failures"),
    "torque_controller": ("source", "order", "margin_target_db", "margin_db", "margin_at_rad_s",
                          "verification.margin_frf_db", "verification.margin_between_lines_db",
                          "verification.weight_dip_db", "q_bandwidth_rad_s",
                          "closed_loop_bandwidth_rad_s", "verification.q_peak_db",
                          "discrete.q_max_mismatch_db", "stats.solver", "stats.status",
                          "stats.solve_time_s"),
}
_SHORT_MAX = 14


def _shown(v: Any) -> bool:
    """A value that says something: not None, not an empty text or sequence."""
    return not (v is None or (isinstance(v, (str, list, tuple, dict)) and not v))


def _short_rows(res: Result, flat: list, base) -> list[dict]:
    """The short table of a result: its summary fields with their meaning (the field docs), a
    NaN with its reason, and no field without a value."""
    kind = getattr(type(res), "kind", "")
    by = {n: (v, e) for n, v, e in flat}
    want = SUMMARY_FIELDS.get(kind)
    if want is None:
        want = [n for n, v, _ in flat if "." not in n and (_is_num(v) or isinstance(v, bool) or
                (isinstance(v, str) and len(v) <= 60 and not v[:1].isdigit()))][:_SHORT_MAX]
    out = []
    for n in want:
        if n not in by or not _shown(by[n][0]):
            continue
        v, e = by[n]
        nan_se = isinstance(e, float) and math.isnan(e)      # no standard error: left blank
        out.append({"name": n, "value": _cell(res, n, v, base), "se": fmt(e) if _shown(e) and not nan_se else "",
                    "note": meaning(res, n)})
    return out


def _cell(res: Any, name: str, v: Any, base) -> str:
    """A value as shown; a NaN with its reason (the field doc's clause about NaN)."""
    if isinstance(v, float) and math.isnan(v):
        return f"NaN: {_nan_reason(meaning(res, name))}"
    return _show(v, base)


def _records(res: Result, base) -> list[dict]:
    """Grid tables of a result's fields that are sequences of records (one row a record, its
    scalar fields flattened: the walks of ``smc.evaluation``)."""
    out = []
    for f in dataclasses.fields(res):
        seq = getattr(res, f.name)
        if not (isinstance(seq, (list, tuple)) and seq and all(isinstance(r, Result) for r in seq)):
            continue
        raw = [{n: v for n, v, _ in flatten(r) if _shown(v)} for r in seq]
        rows = [{n: _cell(r, n, v, base) for n, v in rw.items()} for r, rw in zip(seq, raw)]
        cols = list(dict.fromkeys(k for r in rows for k in r))
        same = [c for c in cols if len(rows) > 1 and len({r.get(c) for r in rows}) == 1]
        cols = [c for c in cols if c not in same and not re.match(r"\d+ (values|rows)", rows[0].get(c, ""))]
        out.append({"name": f.name, "note": meaning(res, f.name), "columns": cols,
                    "notes": [meaning(seq[0], c) for c in cols],
                    "same": [f"{c} = {rows[0][c]}" for c in same],
                    "rows": [[r.get(c, "") for c in cols] for r in rows],
                    # a number is right-aligned (class num); a text read from a log (metadata,
                    # a path) is shown as text
                    "num": [[_is_num(rw.get(c)) for c in cols] for rw in raw]})
    return out


_TEMPLATE = """<!DOCTYPE html>
<html lang="en">
<head>
<meta charset="utf-8">
<meta name="viewport" content="width=device-width, initial-scale=1">
<title>{{ title }}</title>
<style>
body { font-family: system-ui, -apple-system, "Segoe UI", sans-serif; margin: 1.2em auto; max-width: 72em;
       padding: 0 1em; color: #222; line-height: 1.35; }
h1 { font-size: 1.45em; margin: .2em 0; } h2 { border-bottom: 1px solid #ccc; padding-bottom: .2em; margin-top: 1.8em; }
h3 { font-size: 1.05em; margin: 1.2em 0 .3em; }
table { border-collapse: collapse; margin: .6em 0; font-size: .9em; }
th, td { border: 1px solid #ccc; padding: .2em .55em; text-align: left; vertical-align: top; }
th { background: #f2f2f2; } td.num { text-align: right; font-variant-numeric: tabular-nums; }
table.sheet td:first-child { font-weight: 600; }
td, th { overflow-wrap: break-word; } table { display: block; overflow-x: auto; max-width: 100%; }
.verdict { border: 2px solid; border-radius: 6px; padding: .2em 1em .6em; margin: .8em 0; }
.v0 { border-color: #116611; background: #f1f8f1; } .v1 { border-color: #b07800; background: #fdf7ea; }
.v2 { border-color: #a00; background: #fbeeee; } .verdict h2 { border: 0; }
p.rank { font-weight: 600; margin: .6em 0 0; font-size: .9em; }
.ok { color: #116611; } .bad { color: #a00; font-weight: 600; } .warn { color: #8a5a00; }
td.status { white-space: nowrap; }
.figs { display: flex; flex-wrap: wrap; gap: 1em; align-items: flex-start; }
figure { margin: .6em 0; flex: 0 1 auto; max-width: 100%; } figure img { max-width: 100%; height: auto; border: 1px solid #eee; }
figcaption { font-size: .88em; color: #444; }
.error { color: #a00; } .warning { color: #8a5a00; font-size: .9em; } code { font-size: .9em; } .muted { color: #777; }
nav ol { columns: 14em; font-size: .92em; } ul.warnings { font-size: .9em; color: #8a5a00; margin: .3em 0; }
.meta { font-size: .85em; color: #555; }
</style>
</head>
<body>
<h1>{{ title }}</h1>
<p class="meta">{% if description %}{{ description }} &middot; {% endif %}study <code>{{ prov.study_file }}</code>
&middot; rsea-design {{ prov.toolkit_version }} &middot; config <code>{{ prov.config_hash[:12] }}</code></p>

<section id="verdict" class="verdict v{{ vindex }}">
<h2 style="margin-top:.4em">Verdict: {{ v.verdict }}</h2>
{% if v.reasons %}<ul>{% for r in v.reasons %}<li>{{ r }}</li>{% endfor %}</ul>
{% else %}<p>Every check passed: sampled loop, margins, Monte Carlo, saturation, drive, export.</p>{% endif %}
{% set passed = v.checks | selectattr("outcome", "equalto", "pass") | list %}
{% if passed %}<p class="meta">Passed: {% for c in passed %}<b>{{ c.name }}</b> ({{ c.text }}){{ "; " if not loop.last }}{% endfor %}.</p>{% endif %}
</section>

<section id="design">
<h2>Design sheet</h2>
<table class="sheet">
<tr><th>item</th><th>this design</th><th>target / reference</th><th>status</th></tr>
{% for r in sheet.rows %}<tr><td>{{ r.item }}</td><td>{{ r.value }}</td><td>{{ r.target }}</td>
<td class="status {{ r.status }}">{% if r.note %}{{ r.note }}{% elif r.status == "ok" %}met{% elif r.status == "bad" %}NOT met{% elif r.status == "warn" %}check{% endif %}</td></tr>
{% endfor %}</table>
{% set shown = sheet.warnings | rejectattr("rank", "equalto", ranks[-1]) | list %}
{% if shown %}<h3 id="warnings">{{ shown | length }} warning{{ "s" if shown | length > 1 }}, those that change the verdict first</h3>
{% for rank in ranks[:-1] %}{% set ws = shown | selectattr("rank", "equalto", rank) | list %}{% if ws %}
<p class="rank">{{ rank }}</p><ul class="warnings">{% for w in ws %}<li><b>{{ w.stage }}</b>: {{ w.text }}</li>{% endfor %}</ul>
{% endif %}{% endfor %}
{% else %}<p class="ok">No stage raised a warning about this design.</p>{% endif %}
{% set gone = sheet.warnings | selectattr("rank", "equalto", ranks[-1]) | list %}
{% if gone %}<p class="muted">{{ gone | length }} warning{{ "s" if gone | length > 1 }} about discarded candidates: <a href="#discarded">appendix</a>.</p>{% endif %}
{% for e in figure_errors %}<p class="error">Figure {{ e.name }} could not be drawn: {{ e.error }}</p>{% endfor %}
</section>

<nav id="contents"><h2>Contents</h2><ol>
<li><a href="#verdict">Verdict</a></li>
<li><a href="#design">Design sheet</a></li>
{% if paper %}<li><a href="#papers">The papers' numbers beside ours</a></li>{% endif %}
{% if t2 %}<li><a href="#table2">[JMD11] Table 2</a></li>{% endif %}
{% for s in stages %}<li><a href="#{{ s.anchor }}">{{ s.name }}</a></li>{% endfor %}
<li><a href="#appendix">Appendix: every field</a></li>
</ol></nav>

{% if paper %}
<h2 id="papers">The papers' numbers beside ours</h2>
<table>
<tr><th>quantity</th><th>paper</th><th>ours</th><th>difference</th><th>unit</th><th>verdict</th><th>reason</th><th>source</th></tr>
{% for r in paper %}<tr><td>{{ r.label }}</td><td class="num">{{ r.note }} {{ r.paper }}</td>
<td class="num">{{ r.ours }}</td><td class="num">{{ r.diff }}</td><td>{{ r.unit }}</td>
<td class="status {{ vclass[r.verdict] }}">{{ r.verdict }}</td><td>{{ r.reason }}</td><td>{{ r.source }}</td></tr>
{% endfor %}</table>
<p class="muted">Sources: [JMD11] {{ cite_jmd }}; [TMECH12] {{ cite_tmech }}.</p>
{% endif %}

{% if t2 %}
<h2 id="table2">[JMD11] Table 2 beside this design: RMS torque error [N m]</h2>
<table>
<tr><th rowspan="2">boundary layer</th><th colspan="2">paper</th><th colspan="2">ours</th><th rowspan="2">verdict</th><th rowspan="2">reason</th></tr>
<tr><th>swing</th><th>stance</th><th>swing</th><th>stance</th></tr>
{% for r in t2 %}<tr><td>{{ r.layer }}</td><td class="num">{{ r.paper_swing }}</td><td class="num">{{ r.paper_stance }}</td>
<td class="num">{{ r.ours_swing }}</td><td class="num">{{ r.ours_stance }}</td>
<td class="status {{ vclass.get(r.verdict, '') }}">{{ r.verdict }}</td><td>{{ r.reason }}</td></tr>{% endfor %}
</table>
{% endif %}

{% for s in stages %}
<h2 id="{{ s.anchor }}">{{ s.name }}{% if s.unused %}: a data set not used in this design{% endif %} <span class="muted">({{ s.kind }})</span></h2>
{% if s.unused %}<p class="warning">The study marks this data set <code>use_in_design: false</code>: it is
identified and shown here, but the design, the checks and the firmware use the parameter set's values.</p>{% endif %}
{% for w in s.warnings %}<p class="warning">warning: {{ w }}</p>{% endfor %}
{% if s.figures %}<div class="figs">
{% for f in s.figures %}
{% if f.error %}<p class="error">Figure {{ f.name }} could not be drawn: {{ f.error }}</p>
{% else %}<figure style="width: {{ f.width_px }}px"><img src="data:{{ f.mime }};base64,{{ f.b64 }}" alt="{{ f.name }}" width="{{ f.width_px }}">
<figcaption>{{ f.title }} <span class="muted">({{ f.name }})</span></figcaption></figure>{% endif %}
{% endfor %}</div>{% endif %}
{% if s.grid %}
<table>
<tr>{% for c in s.grid.columns %}<th>{{ c }}</th>{% endfor %}</tr>
{% for r in s.grid.rows %}<tr>{% for v in r %}<td class="num">{{ v }}</td>{% endfor %}</tr>
{% endfor %}</table>
{% endif %}
{% for t in s.records %}
<p class="muted"><code>{{ t.name }}</code>{% if t.note %}: {{ t.note }}{% endif %}</p>
<table>
<tr>{% for c in t.columns %}<th title="{{ t.notes[loop.index0] }}">{{ c }}</th>{% endfor %}</tr>
{% for r in t.rows %}{% set nr = t.num[loop.index0] %}<tr>{% for v in r %}<td{% if nr[loop.index0] %} class="num"{% endif %}>{{ v }}</td>{% endfor %}</tr>
{% endfor %}</table>
{% if t.same %}<p class="meta">The same in every row: {{ t.same | join("; ") }}.</p>{% endif %}
{% endfor %}
{% if s.short %}
<table>
<tr><th>field</th><th>value</th>{% if s.short_se %}<th>standard error</th>{% endif %}<th>meaning</th></tr>
{% for r in s.short %}<tr><td><code>{{ r.name }}</code></td><td class="num">{{ r.value }}</td>
{% if s.short_se %}<td class="num">{{ r.se }}</td>{% endif %}<td class="muted">{{ r.note }}</td></tr>
{% endfor %}</table>
{% endif %}
<p class="muted">Every field: <a href="#raw-{{ s.anchor }}">appendix</a>.</p>
{% endfor %}

<h2 id="appendix">Appendix: every field of every result</h2>
{% if gone %}<h3 id="discarded">Warnings about discarded candidates</h3>
<ul class="warnings">{% for w in gone %}<li><b>{{ w.stage }}</b>: {{ w.text }}</li>{% endfor %}</ul>{% endif %}
{% if prov.inputs %}
<details><summary>input files and their SHA-256</summary>
<table><tr><th>file</th><th>SHA-256</th></tr>
{% for f, h in prov.inputs.items() %}<tr><td><code>{{ f }}</code></td><td><code>{{ h }}</code></td></tr>{% endfor %}
</table></details>
{% endif %}
<p class="meta">config hash (SHA-256) <code>{{ prov.config_hash }}</code>; stages: {{ stage_names | join(", ") }}</p>
{% for s in stages %}
<details id="raw-{{ s.anchor }}"><summary>{{ s.rows | length }} fields of the {{ s.name }} result{% if s.has_se %}, with standard errors{% endif %}</summary>
<table>
<tr><th>field</th><th>value</th>{% if s.has_se %}<th>standard error</th>{% endif %}{% if s.sources %}<th>source</th>{% endif %}</tr>
{% for r in s.rows %}<tr><td><code>{{ r.name }}</code></td><td class="num">{{ r.value }}</td>
{% if s.has_se %}<td class="num">{{ r.se }}</td>{% endif %}{% if s.sources %}<td>{{ r.source }}</td>{% endif %}</tr>
{% endfor %}</table>
</details>
{% endfor %}
</body>
</html>
"""

_VCLASS = {"reproduced": "ok", "round trip": "muted", "not reproduced": "bad", "other protocol": "muted", "": ""}


def render_html(doc: dict, results: dict[str, Result], figures, exported=(), base=None) -> str:
    """The report page (a string) for a results document, its rebuilt results and figures.

    ``base`` is the report's folder: every path shown is made relative to it.
    """
    env = jinja2.Environment(autoescape=True, undefined=jinja2.StrictUndefined)
    tmpl = env.from_string(_TEMPLATE)
    v = study_verdict(doc, results)
    stages = []
    for name, res in results.items():
        rows = []
        sources = getattr(res, "sources", None) if isinstance(getattr(res, "sources", None), dict) else None
        flat = flatten(res)
        for fname, value, err in flat:
            src = ""
            if sources and fname in sources:
                s = sources[fname]
                src = getattr(s, "source", "") or f"assumed: {getattr(s, 'assumed', '')}"
            rows.append({"name": fname, "value": _show(value, base), "se": fmt(err),
                         "source": relativize(src, base)})
        rec = (doc.get("stages") or {}).get(name) or {}
        timings = rec.get("timings")
        if isinstance(timings, dict):
            rows += [{"name": f"timings.{k}", "value": _show(v, base), "se": "", "source": ""}
                     for k, v, _ in flatten(timings)]
        figs = []
        for f in figures:
            if f.stage != name:
                continue
            if f.svg:
                mime, data = "image/svg+xml", f.svg.encode("utf-8")
            else:
                mime, data = "image/png", f.png
            figs.append({"name": f.name, "title": relativize(f.title, base), "error": f.error,
                         "mime": mime, "b64": base64.b64encode(data).decode("ascii") if data else "",
                         "width_px": f.width_px})
        grid = None
        if callable(getattr(res, "table", None)):
            trows = res.table()
            cols = list(dict.fromkeys(k for r in trows for k in r))
            grid = {"columns": cols, "rows": [[_show(r.get(c), base) for c in cols] for r in trows]}
        short = [] if grid else _short_rows(res, flat, base)
        sec = ((doc.get("config") or {}).get("identify") or {}).get(name.partition(".")[2]) \
            if name.startswith("identify.") else None
        unused = isinstance(sec, dict) and sec.get("use_in_design") is False
        if unused:
            for f in figs:
                f["title"] = "Not used in this design (use_in_design: false). " + f["title"]
        stages.append({"name": name, "anchor": name.replace(".", "-"), "grid": grid,
                       "unused": unused, "records": [] if grid else _records(res, base),
                       "kind": getattr(type(res), "kind", "result"), "rows": rows,
                       "short": short, "short_se": any(r["se"] for r in short),
                       "has_se": any(r["se"] for r in rows), "sources": bool(sources),
                       "warnings": [relativize(w.text, base) for w in v.warnings
                                    if w.stage == name and w.rank != RANKS[-1]],
                       "figures": figs})
    prov = doc.get("provenance", {})
    title = ((doc.get("config") or {}).get("report") or {}).get("title") or \
        f"rsea-design study: {doc.get('study', '')}"
    known = set(results)
    errs = [{"name": f.name, "error": relativize(f.error, base)} for f in figures
            if f.error and f.stage not in known]
    return tmpl.render(title=title, description=relativize(doc.get("description", ""), base),
                       prov={"toolkit_version": prov.get("toolkit_version", ""),
                             "study_file": relativize(str(prov.get("study_file", "")), base),
                             "config_hash": prov.get("config_hash", ""),
                             "inputs": {relativize(k, base): v for k, v in (prov.get("inputs") or {}).items()}},
                       stage_names=list(results), exported=list(exported),
                       sheet=design_sheet(doc, results, base, v), figure_errors=errs, v=v,
                       vindex=VERDICTS.index(v.verdict), ranks=RANKS, ostatus=_STATUS,
                       oword={"pass": "passed", "care": "with care", "stop": "do not flash"},
                       paper=paper_rows(results), t2=table2(results), stages=stages, vclass=_VCLASS,
                       cite_jmd=citation("JMD11"), cite_tmech=citation("TMECH12"))

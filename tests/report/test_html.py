"""Report framework: figure discovery by annotation, tables with standard errors, paper values."""

import dataclasses
import re


import rsea_design.report as report
from rsea_design.params import CrseaParams, RseaParams, load_params
from rsea_design.report.html import flatten, fmt, lookup, paper_rows, render_html
from rsea_design.report.paper_values import PAPER_VALUES, by_key
from rsea_design.results import Result


@dataclasses.dataclass(frozen=True)
class _Fit(Result):
    kind = "test_fit"
    k_Nm_per_rad: float
    stderr: dict[str, float]
    trace: tuple[float, ...] = ()


def fig_rsea_line(p: RseaParams):
    """Friction of an RSEA parameter set."""
    import matplotlib.pyplot as plt

    fig, ax = plt.subplots()
    ax.plot([0, 1], [p.friction_a1_Nm, p.friction_a1_Nm + p.friction_a3_Nm_s_per_rad])
    return fig


def fig_crsea_only(p: CrseaParams):
    """Never called for an RSEA set."""
    raise AssertionError("called with the wrong result type")


def fig_broken(p: RseaParams):
    """Raises: reported, not fatal."""
    raise ValueError("no data to draw")


def test_figures_matched_by_annotation(monkeypatch, tmp_path):
    monkeypatch.setattr(report, "figure_functions",
                        lambda: [("test", fig_rsea_line), ("test", fig_crsea_only), ("test", fig_broken)])
    figs = report.collect_figures({"actuator": load_params("bae2011_rsea")}, out_dir=tmp_path)
    names = {f.name: f for f in figs}
    assert set(names) == {"actuator-rsea_line", "actuator-broken"}
    good = names["actuator-rsea_line"]
    assert good.png.startswith(b"\x89PNG") and good.svg.lstrip().startswith("<?xml")
    assert sorted(p.name for p in good.paths) == ["actuator-rsea_line.png", "actuator-rsea_line.svg"]
    assert "ValueError: no data to draw" in names["actuator-broken"].error


def test_flatten_pairs_standard_errors_and_summarizes_arrays():
    rows = {r[0]: r for r in flatten(_Fit(12.0, {"k_Nm_per_rad": 0.05}, tuple(range(100))))}
    assert rows["k_Nm_per_rad"][1:] == (12.0, 0.05)
    assert rows["trace"][1] == "100 values, 0 to 99"
    assert "stderr" not in rows


def test_fmt_and_lookup():
    assert fmt(4.255e-4) == "4.2550e-04" and fmt(0.2508) == "0.2508" and fmt(float("nan")) == "NaN"
    p = load_params("kong2012_crsea")
    assert lookup({"actuator": p}, "actuator:n_worm") == 10.0
    assert lookup({"actuator": p}, "actuator:nope") is None and lookup({}, "synthesis:pid.KP") is None


def test_paper_values_match_seed_papers():
    # values restated from shared/reference/seed-papers.md ([JMD11] Tables 1, 2; [TMECH12] text)
    v = by_key()
    assert (v["jmd11.a1"].value, v["jmd11.a2"].value, v["jmd11.a3"].value) == (1.509, 0.9572, 0.1414)
    assert v["jmd11.t2.varying.swing"].value == 0.0984 and v["tmech12.ie"].value == 4.255e-4
    assert len({p.key for p in PAPER_VALUES}) == len(PAPER_VALUES)
    assert all(p.paper in ("JMD11", "TMECH12") and p.where for p in PAPER_VALUES)


def test_paper_rows_only_for_the_studied_actuator():
    rows = paper_rows({"actuator": load_params("kong2012_crsea")})
    assert rows == []  # no TMECH12 quantity is in a params-only study, no JMD11 row for a cRSEA
    rows = paper_rows({"actuator": load_params("bae2011_rsea")})
    assert [r["label"] for r in rows] == ["stance threshold (fraction of body weight)"]
    assert rows[0]["ours"] == "0.05" and rows[0]["diff"] == "+0.0 %"


def test_html_is_self_contained():
    doc = {"study": "x", "provenance": {"toolkit_version": "0", "config_hash": "h", "study_file": "s",
                                        "inputs": {}}, "config": {}, "stages": {}}
    html = render_html(doc, {"actuator": load_params("bae2011_rsea")}, [])
    assert not re.search(r"""(src|href)=["'](https?:|//)""", html)
    assert "<script" not in html
    assert "[JMD11] Table 1 (bias term a1)" in html  # parameter provenance shown


def fig_unannotated(res, params, mu=0.2):
    """Draws any result of its module's stage; takes the parameter set by name."""
    import matplotlib.pyplot as plt

    fig, ax = plt.subplots()
    ax.set_title(f"{type(res).kind} {params.name} {mu}")
    return fig


def fig_needs_frfs(res, frfs):
    """Dropped when the study has no measured FRFs."""
    raise AssertionError("called without FRFs")


def test_unannotated_figures_get_each_stage_result_and_named_extras(monkeypatch):
    monkeypatch.setattr(report, "figure_functions",
                        lambda: [("actuator", fig_unannotated), ("actuator", fig_needs_frfs)])
    res = {"actuator": load_params("bae2011_rsea"), "actuator.other": load_params("kong2012_crsea")}
    figs = report.collect_figures(res, formats=())
    assert [f.name for f in figs] == ["actuator-unannotated", "actuator-other-unannotated"]
    assert all(f.error is None and f.png for f in figs)

"""The report reads as a design review: sheet first, contents, verdicts, no absolute paths,
figures without pyplot and into a given axes."""

from __future__ import annotations

import dataclasses
import re
import subprocess
import sys

import numpy as np
import pytest

from rsea_design.params import load_params
from rsea_design.report import caption
from rsea_design.report.html import flatten, paper_rows, relativize, render_html
from rsea_design.report.jmd11 import effect_verdict, table2
from rsea_design.report.paper_values import by_key, verdict
from rsea_design.results import Result


@dataclasses.dataclass(frozen=True)
class _Fit(Result):
    kind = "test_fit_method"
    a1_Nm: float
    method: str
    stderr_method: dict
    stderr_statistical: dict
    source: str = ""


def test_flatten_leaves_a_text_field_without_a_dict_stderr():
    # the friction fit's `method` row showed "{}" as its standard error (from stderr_method = {})
    rows = {r[0]: r for r in flatten(_Fit(1.5, "regression", {}, {}))}
    assert rows["method"][1:] == ("regression", None)


def test_paper_verdicts_are_computed_from_the_numbers():
    v = by_key()
    # hardware RMS errors [JMD11 Table 2] against a bench simulation: never a "-91.6 %" win
    assert verdict(v["jmd11.t2.fixed.swing"], 0.01076)[0] == "other protocol"
    # [JMD11 Table 1] a1 = 1.509 N m is the bench's truth: a round trip, within 5 %
    assert verdict(v["jmd11.a1"], 1.50899)[0] == "round trip"
    assert verdict(v["jmd11.a1"], 1.7)[0] == "not reproduced"
    # the paper's Q on the bench's uncertainty is another protocol whatever its margin (issue 25)
    assert verdict(v["tmech12.paper_q_margin"], 11.94)[0] == "other protocol"
    # the design's constraint is the paper's 15 dB: a round trip when met
    assert verdict(v["tmech12.margin"], 14.99999999)[0] == "round trip"
    # -3 dB of the paper's own Q(s) = 2500/(s^2 + 70.5 s + 2500): 50.15 rad/s, within 5 % of 50
    assert verdict(v["tmech12.paper_q_bw"], 50.15)[0] == "reproduced"
    assert verdict(v["tmech12.q_cutoff"], 81.7)[0] == "other protocol"
    assert verdict(v["tmech12.q_cutoff"], None)[0] == "not reproduced"


@dataclasses.dataclass(frozen=True)
class _Errors(Result):
    kind = "test_errors"
    rms_error_Nm: dict
    phi: float = 1.0


@dataclasses.dataclass(frozen=True)
class _Smc(Result):
    """The SMC fields that table2() reads."""

    kind = "test_smc"
    fixed: _Errors
    rms_error_Nm: dict
    sgn: _Errors = _Errors({"swing": 0.02, "stance": 0.01})
    phi_swing: float = 1.0
    phi_stance: float = 1.0
    chatter_limit_Nm: float = 0.005


def test_table2_optimizer_rows_are_another_protocol_and_the_effect_verdict_has_a_tolerance():
    same = {"swing": 0.010755, "stance": 0.006868}
    rows = {r["key"]: r for r in table2({"smc": _Smc(_Errors(same), same)})}
    eff = rows["jmd11.t2.change.optimizer"]
    assert (eff["ours_swing"], eff["ours_stance"]) == ("+0.0 %", "+0.0 %")
    assert eff["paper_swing"] == "-23.3 %" and eff["verdict"] == "other protocol"
    assert rows["jmd11.t2.fixed"]["verdict"] == "other protocol" and "treadmill" in rows["jmd11.t2.fixed"]["reason"]
    # the paper's protocol: an effect within 5 points of the paper's (-23.3 %, -9.1 %) is
    # reproduced, none is not
    assert effect_verdict((-23.3, -9.1), (-22.0, -8.0))[0] == "reproduced"
    assert effect_verdict((-23.3, -9.1), (0.0, 0.0))[0] == "not reproduced"
    assert effect_verdict((-23.3, -9.1), (-30.1, -0.9))[0] == "not reproduced"


def test_relativize_rewrites_absolute_paths_only():
    assert relativize("/a/b/data/x.csv (amplitude 0.2)", "/a/b/reports/r") == "../../data/x.csv (amplitude 0.2)"
    assert relativize("K_I 1/s and 1/(I_E s^2), |W^-1/Q|", "/a") == "K_I 1/s and 1/(I_E s^2), |W^-1/Q|"


def test_page_starts_with_the_design_sheet_then_contents_and_has_no_absolute_path(tmp_path):
    p = load_params("bae2011_rsea")
    doc = {"study": "x", "provenance": {"toolkit_version": "0", "config_hash": "h" * 64,
                                        "study_file": "s.yaml", "inputs": {}},
           "config": {}, "stages": {"actuator": {"warnings": [f"file {tmp_path}/data/f.csv is short"],
                                                 "timings": {"wall_s": 0.5}}}}
    html = render_html(doc, {"actuator": p}, [], base=tmp_path / "out")
    body = html[html.index("<body>"):]
    assert body.index('id="design"') < body.index('id="contents"') < body.index('id="actuator"')
    assert "../data/f.csv is short" in html and str(tmp_path) not in html
    for anchor in re.findall(r'href="#([^"]+)"', html):
        assert f'id="{anchor}"' in html, anchor
    # raw fields only in the collapsed appendix
    assert html.count("<details") >= 1 and "timings.wall_s" in html
    assert not re.search(r"&lt;\d+ values&gt;", html)


def test_paper_rows_have_a_verdict():
    rows = paper_rows({"actuator": load_params("bae2011_rsea")})
    assert rows[0]["verdict"] == "round trip" and rows[0]["reason"]


def test_caption_is_a_sentence_without_rst():
    from rsea_design.report.figures_synthesis import fig_tracking

    c = caption(fig_tracking)
    assert c.endswith(".") and "``" not in c and ":func:" not in c and "TMECH12 Fig. 12" in c


def test_figure_modules_switch_no_backend_and_draw_into_a_given_axes():
    # importing the figure modules must leave the backend alone (inline figures in notebooks)
    code = ("import matplotlib; matplotlib.use('svg'); import rsea_design.report.figures_smc, "
            "rsea_design.report.figures_synthesis, rsea_design.report.figures_identify; "
            "print(matplotlib.get_backend())")
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, check=True)
    assert out.stdout.strip() == "svg"
    from matplotlib.figure import Figure

    from rsea_design.report.figures_uncertainty import fig_uncertainty_weight
    from rsea_design.uncertainty import fit_weight

    w = np.logspace(0, 2, 20)
    W = fit_weight((w, 0.01 * w), order=1)
    fig = Figure()
    ax = fig.subplots()
    assert fig_uncertainty_weight(W, ax=ax) is fig and ax.lines


@pytest.mark.filterwarnings("ignore::UserWarning")
def test_table2_figure_is_not_in_the_report():
    from rsea_design.report import figure_functions

    names = [fn.__name__ for _, fn in figure_functions()]
    assert "fig_table2" not in names and "fig_walking_traces" in names

"""The two demo reports as an engineer reads them (issue 27): they open on their verdict, their
figures are legible at display size in headless Chromium at 800 px (no text below 9 pt as
shown, no sideways scroll, legends inside or below their axes), and no section is empty.

Slow (runs both shipped studies, about 5 minutes on 2 cores); the browser checks skip without
Debian's chromium.
"""

import re
from pathlib import Path

import pytest
from markupsafe import escape
from matplotlib.backends.backend_agg import FigureCanvasAgg

from rsea_design.report import figure_functions
from rsea_design.report.browser import check_report, find_chromium, shown_font_pt
from rsea_design.report.mplfig import MIN_FONT_PT
from rsea_design.report.verdict import VERDICTS
from rsea_design.study.runner import load_results, run_study

ROOT = Path(__file__).resolve().parents[2]
STUDIES = ("kong2012_crsea", "bae2011_rsea_smc")

pytestmark = pytest.mark.slow


@pytest.fixture(scope="module")
def demo(tmp_path_factory):
    out = {}
    for name in STUDIES:
        d = tmp_path_factory.mktemp(name)
        run = run_study(ROOT / "studies" / f"{name}.yaml", d, quiet=True)
        out[name] = (run, run.report_path.read_text(encoding="utf-8"))
    return out


def _sections(page: str) -> dict[str, str]:
    """Stage anchor -> the HTML of its section (up to the next h2), before the appendix."""
    body = page[:page.index('<h2 id="appendix">')]
    parts = re.split(r'<h2 id="([\w-]+)">', body)
    return {parts[i]: parts[i + 1] for i in range(1, len(parts) - 1, 2)}


@pytest.mark.parametrize("name", STUDIES)
def test_report_opens_on_its_verdict(demo, name):
    run, page = demo[name]
    assert run.verdict in VERDICTS
    first = page.index("<h2")
    assert page[first:].startswith('<h2 style="margin-top:.4em">Verdict: ' + run.verdict)
    for r in run.reasons:
        assert str(escape(r)) in page
    # the CLI's line, results.json and StudyRun agree (one function)
    doc, _ = load_results(run.out_dir)
    assert doc["verdict"]["verdict"] == run.verdict and tuple(doc["verdict"]["reasons"]) == run.reasons
    # the order-2 candidate's peak-cap warning (kong) is in the appendix, not among the warnings
    head = page[:page.index('id="contents"')]
    if name == "kong2012_crsea":
        assert run.verdict == "flash with care"          # lowered margin targets, 195/200 stable
        assert "order 2:" not in head and "order 2:" in page[page.index('id="discarded"'):]


@pytest.mark.parametrize("name", STUDIES)
def test_no_section_is_empty_and_every_nan_has_its_reason(demo, name):
    run, page = demo[name]
    sections = _sections(page)
    for stage in run.results:
        body = sections[stage.replace(".", "-")]
        assert "<img " in body or "<table" in body, f"{stage}: an empty section"
        # a bare NaN cell: a value without its reason
        assert not re.search(r'<td class="num">NaN</td>', body), stage
    if name == "kong2012_crsea":
        assert "<img " in sections["identify-frf"] and "frf_bode" in sections["identify-frf"]
        assert "a data set not used in this design" in page and "use_in_design: false" in page
        # the meaning column from the field docs: W's margin_db is its safety margin
        unc = sections["uncertainty"]
        assert "Safety margin put on top of the envelope" in unc
    else:
        ev = sections["smc-evaluation"]
        assert ev.count("<tr>") >= 3 and "held_out" in ev      # a row per walk


@pytest.mark.parametrize("name", STUDIES)
def test_figures_legible_and_page_fits_800px(demo, name, tmp_path):
    if find_chromium() is None:
        pytest.skip("headless Chromium not installed (Debian package 'chromium')")
    run, page = demo[name]
    r = check_report(run.report_path, width_px=800)
    assert r.broken_images == [] and r.errors == []
    assert r.client_width_px == 800 and r.scroll_width_px <= r.client_width_px   # no sideways scroll
    sizes = shown_font_pt(page, r)
    assert len(sizes) == len(r.images) and sizes, "every figure is an SVG with text"
    small = {k: round(v, 2) for k, v in sizes.items() if v < MIN_FONT_PT - 0.05}
    assert small == {}, f"text below {MIN_FONT_PT} pt as shown at 800 px: {small}"


def test_legends_inside_or_below_their_axes(demo):
    """Every legend of every report figure lies within its axes' width (inside, or below)."""
    from rsea_design.report import _plan_calls

    checked = 0
    for name in STUDIES:
        results = demo[name][0].results
        for stage, fn in figure_functions():
            for _, args, kw in _plan_calls(stage, fn, results):
                fig = fn(*args, **kw)
                if fig is None:
                    continue
                rend = FigureCanvasAgg(fig).get_renderer()
                fig.draw(rend)
                for ax in fig.axes:
                    leg = ax.get_legend()
                    if leg is None:
                        continue
                    lb, ab = leg.get_window_extent(rend), ax.get_window_extent(rend)
                    assert lb.x0 >= ab.x0 - 2 and lb.x1 <= ab.x1 + 2 or lb.y1 <= ab.y0, \
                        (fn.__name__, lb, ab)
                    checked += 1
    assert checked > 10

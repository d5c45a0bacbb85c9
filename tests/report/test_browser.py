"""The HTML report in headless Chromium: every figure loaded, no console errors, screenshot.

Needs Debian's `chromium` (/usr/bin/chromium); skipped with the reason when it is missing.
"""

import base64
import io

import numpy as np
import pytest
import yaml

from rsea_design.io import write_frf
from rsea_design.report.browser import check_report, find_chromium, shown_font_pt
from rsea_design.report.mplfig import MIN_FONT_PT
from rsea_design.study.runner import run_study

pytestmark = [
    pytest.mark.browser,
    pytest.mark.skipif(find_chromium() is None,
                       reason="headless Chromium not installed (/usr/bin/chromium; Debian package "
                              "'chromium'): the report's browser check cannot run"),
]


def _png_b64():
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    fig, ax = plt.subplots(figsize=(2, 1))
    ax.plot([0, 1], [0, 1])
    buf = io.BytesIO()
    fig.savefig(buf, format="png")
    plt.close(fig)
    return base64.b64encode(buf.getvalue()).decode()


def test_checker_sees_broken_images_and_console_errors(tmp_path):
    # the checker itself must be able to fail: a broken image and a console error
    page = tmp_path / "bad.html"
    page.write_text(f"""<!DOCTYPE html><html><head><meta charset="utf-8"></head><body>
<img alt="good" src="data:image/png;base64,{_png_b64()}">
<img alt="broken" src="data:image/png;base64,AAAA">
<a href="#here">ok</a><a href="#nowhere">dangling</a><h2 id="here">x</h2>
<p>read from /home/someone/data/f.csv, ratio 1/(I_E s^2)</p>
<script>console.error("boom");</script></body></html>""", encoding="utf-8")
    r = check_report(page)
    assert [im["alt"] for im in r.broken_images] == ["broken"]
    assert any("boom" in e for e in r.errors)
    # the checker sees a dangling anchor and an absolute path (and not a ratio)
    assert r.broken_links == ["nowhere"]
    assert r.abs_paths == ["/home/someone/data/f.csv"]


def test_checker_measures_page_width_and_shown_font_size(tmp_path):
    # a 360 pt wide SVG with 9 pt text shown at 240 px (its own width: 480 px): 9 * 240/480 = 4.5 pt
    svg = ('<svg xmlns="http://www.w3.org/2000/svg" width="360pt" height="100pt" viewBox="0 0 360 100">'
           '<g transform="translate(10 50) scale(0.09 -0.09)"><path d="M0 0 L100 0 L100 100 Z"/></g></svg>')
    b64 = base64.b64encode(svg.encode()).decode()
    page = tmp_path / "wide.html"
    page.write_text(f"""<!DOCTYPE html><html><head><meta charset="utf-8"></head><body style="margin:0">
<img src="data:image/svg+xml;base64,{b64}" alt="small" width="240">
<div style="width: 1200px">wide</div></body></html>""", encoding="utf-8")
    r = check_report(page, width_px=800)
    assert r.client_width_px == 800 and r.scroll_width_px == 1200     # it scrolls sideways
    assert shown_font_pt(page.read_text(), r) == {"small": pytest.approx(4.5, abs=0.01)}


def test_study_report_in_chromium(tmp_path):
    from rsea_design.report import collect_figures
    from rsea_design.study.runner import load_results
    from rsea_design.uncertainty.synthetic import tmech12_closed_loop_frfs

    d = tmp_path / "s"
    d.mkdir()
    for i, f in enumerate(tmech12_closed_loop_frfs(np.logspace(0, 2.7, 40))):
        write_frf(d / f"g{i}.csv", f)
    study = d / "study.yaml"
    study.write_text(yaml.safe_dump({
        "name": "browser", "actuator": {"params": "kong2012_crsea"},
        "uncertainty": {"frfs": [f"g{i}.csv" for i in range(5)], "order": 2},
        "synthesis": {"q_filter": {"order": 2, "margin_db": 15}, "compare_paper_q": True},
        "report": {}}), encoding="utf-8")
    out = d / "out"
    run = run_study(study, out, quiet=True)
    html = run.report_path.read_text()
    n_fig = len([f for f in collect_figures(load_results(out)[1], formats=()) if not f.error])
    assert html.count("<img ") == n_fig
    shot = out / "report_screenshot.png"
    r = check_report(run.report_path, screenshot=shot)
    assert len(r.images) == n_fig
    assert r.broken_images == [], r.broken_images
    assert r.errors == [] and r.console == [], (r.errors, r.console)
    # the table of contents resolves; no path of this machine in the page (tmp_path is absolute)
    assert len(r.links) >= 5 and r.broken_links == [], r.broken_links
    assert r.abs_paths == [] and str(tmp_path) not in html, r.abs_paths
    assert shot.is_file() and shot.stat().st_size > 10_000
    # a full-page shot: as tall as the page (PNG header: width, height at bytes 16..24)
    head = shot.read_bytes()[16:24]
    w, h = int.from_bytes(head[:4], "big"), int.from_bytes(head[4:], "big")
    assert w == 1280 and h >= r.height_px > 900
    # at 800 px: no sideways scroll, no figure text below 9 pt as shown (the report's style)
    r8 = check_report(run.report_path, width_px=800)
    assert r8.client_width_px == 800 and r8.scroll_width_px <= 800
    sizes = shown_font_pt(html, r8)
    assert len(sizes) == n_fig and min(sizes.values()) >= MIN_FONT_PT - 0.05, sizes

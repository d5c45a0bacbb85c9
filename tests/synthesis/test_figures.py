"""Figures of the synthesis stage draw from a result, one smoke check each.

The study's comparison stage (``synthesis.paper_q``) is drawn only overlaid on our Q (margin and
impedance figures), so a report shows one set of figures; a design whose Q is the paper's is
drawn like any other.
"""

from __future__ import annotations

import pytest

from rsea_design.synthesis.qfilter import design_torque_controller


@pytest.fixture(scope="module")
def paper(synth_weight):
    return design_torque_controller(synth_weight, None, use_paper_q=True)


@pytest.fixture(scope="module")
def ours(synth_weight):
    return design_torque_controller(synth_weight, None, order=2, n_starts=1)


def _drawn(f):
    return f is not None and f.axes and any(ax.lines for ax in f.axes)


def test_figures_of_an_optimized_q(ours, paper, synth_frfs, tmp_path):
    from rsea_design.report import figures_synthesis as fs

    figs = [fs.fig_margin(ours, synth_frfs, paper_q=paper), fs.fig_impedance(ours, paper_q=paper),
            fs.fig_tracking(ours, synth_frfs[:3]), fs.fig_nyquist_wq(ours, synth_frfs[:2]),
            fs.fig_discrete_bode(ours)]
    for i, f in enumerate(figs):
        assert _drawn(f), i
        f.savefig(tmp_path / f"f{i}.png", dpi=50)


def test_the_comparison_stage_is_drawn_only_in_the_overlays(paper, synth_frfs):
    from rsea_design.report import figures_synthesis as fs

    # called on the synthesis.paper_q stage (the report passes it as paper_q too): not drawn
    for f in (fs.fig_margin(paper, synth_frfs, paper_q=paper), fs.fig_impedance(paper, paper_q=paper),
              fs.fig_tracking(paper, synth_frfs[:3], paper_q=paper),
              fs.fig_nyquist_wq(paper, synth_frfs[:2], paper_q=paper),
              fs.fig_discrete_bode(paper, paper_q=paper)):
        assert f is None
    # a design whose Q is the paper's (q_filter.source: paper, no comparison stage): drawn
    for f in (fs.fig_margin(paper, synth_frfs), fs.fig_tracking(paper, synth_frfs[:3]),
              fs.fig_nyquist_wq(paper, synth_frfs[:2]), fs.fig_discrete_bode(paper)):
        assert _drawn(f)

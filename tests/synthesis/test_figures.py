"""Figures of the synthesis stage draw from a result (Agg), one smoke check each."""

from __future__ import annotations

import pytest

from rsea_design.synthesis.qfilter import design_torque_controller


@pytest.fixture(scope="module")
def ctl(synth_weight):
    return design_torque_controller(synth_weight, None, use_paper_q=True)


def test_figures(ctl, synth_frfs, tmp_path):
    import matplotlib.pyplot as plt

    from rsea_design.report import figures_synthesis as fs

    figs = [fs.fig_margin(ctl, synth_frfs), fs.fig_impedance(ctl), fs.fig_tracking(ctl, synth_frfs[:3]),
            fs.fig_nyquist_wq(ctl, synth_frfs[:2]), fs.fig_discrete_bode(ctl)]
    for i, f in enumerate(figs):
        assert f.axes and any(ax.lines for ax in f.axes)
        f.savefig(tmp_path / f"f{i}.png", dpi=50)
        plt.close(f)

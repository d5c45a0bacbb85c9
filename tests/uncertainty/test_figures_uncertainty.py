"""The uncertainty figure draws what the result holds [TMECH12 Fig. 10a]."""

from __future__ import annotations

import numpy as np
import pytest

from rsea_design.report.figures_uncertainty import fig_uncertainty_order_scan, fig_uncertainty_weight
from rsea_design.uncertainty import fit_weight
from rsea_design.uncertainty.synthetic import tmech12_closed_loop_frfs

pytestmark = pytest.mark.filterwarnings("ignore::rsea_design.uncertainty.UncertaintyWarning")


def test_fig_uncertainty_weight_draws_experiments_envelope_and_w(tmp_path):
    W = fit_weight(tmech12_closed_loop_frfs(), order="auto")
    fig = fig_uncertainty_weight(W)
    lines = fig.axes[0].lines
    labels = [ln.get_label() for ln in lines]
    # the 5 experiments, the envelope at every measured line (marked: fitted at full weight or
    # weighted down), |W| and the 0 dB line
    assert sum(lab.endswith("N m") for lab in labels) == 5
    marks = [ln for ln in lines if ln.get_label().startswith(("envelope at", "lines weighted down"))]
    x = np.concatenate([ln.get_xdata() for ln in marks])
    y = np.concatenate([ln.get_ydata() for ln in marks])
    order = np.argsort(x)
    np.testing.assert_allclose(x[order], W.w)
    np.testing.assert_allclose(y[order], 20 * np.log10(W.envelope))
    w_line = [ln for ln in lines if ln.get_label().startswith("|W")][0]
    np.testing.assert_allclose(w_line.get_ydata(), 20 * np.log10(W.magnitude(w_line.get_xdata())))
    fig.savefig(tmp_path / "w.png")
    fig2 = fig_uncertainty_order_scan(W)
    assert len(fig2.axes[0].lines) == 2

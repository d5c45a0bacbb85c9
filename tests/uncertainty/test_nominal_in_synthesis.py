"""One envelope for the fit and the synthesis (issue 24): a W fitted with ``nominal: mean`` is
checked against |G_i/mean - 1|, the envelope it was fitted to, not against |G_i - 1|.

The FRFs are constructed so that the two envelopes differ by about 40 dB: G_i = 0.5 (1 + d_i(s))
with small d_i, so |G_i - 1| is about 0.5 (-6 dB) and |G_i/mean - 1| about |d_i| (-40 dB and up).
The expected margins are computed here with numpy from the FRFs, independently of the package.
"""

from __future__ import annotations

import json

import numpy as np
import pytest

from rsea_design.errors import SynthesisError
from rsea_design.io import Frf
from rsea_design.synthesis import design_torque_controller, synthesize_q
from rsea_design.uncertainty import (fit_weight, load_weight, nominal_from_key, nominal_key,
                                     uncertainty_envelope, weight_nominal)

W_LINES = np.logspace(0, np.log10(600.0), 25)


def _frfs() -> list[Frf]:
    s = 1j * W_LINES
    out = []
    for i, a in enumerate((0.01, 0.02, 0.03)):
        d = a * (1 + s / 30.0) / (1 + s / 300.0) * (1 if i % 2 else -1)
        out.append(Frf(W_LINES, 0.5 * (1 + d), source=f"synthetic {i}"))
    return out


def _qmag(ctl, w):
    s = 1j * np.asarray(w)
    return np.abs(np.polyval(ctl.q_num, s) / np.polyval(ctl.q_den, s))


def test_nominal_key_round_trip():
    for nominal in (1, 2.5, "mean", ([1.0, 2.0], [1.0, 3.0, 4.0])):
        back = nominal_from_key(nominal_key(nominal))
        assert nominal_key(back) == nominal_key(nominal)
    assert nominal_from_key(nominal_key(Frf(W_LINES, np.ones(25) + 0j, source="nom.csv"))) is None


def test_mean_weight_is_checked_against_its_own_envelope(tmp_path):
    frfs = _frfs()
    W = fit_weight(frfs, nominal="mean", order=1)
    assert W.nominal_key == "mean" and weight_nominal(W) == "mean"
    # the weight JSON keeps the nominal (what `rsea-design synthesize --weight` reads)
    path = tmp_path / "W.json"
    path.write_text(json.dumps(W.to_dict()))
    W2 = load_weight(path)
    assert W2.nominal_key == "mean"
    g = np.vstack([np.asarray(f.response) for f in frfs])
    env_mean = np.max(np.abs(g / g.mean(axis=0) - 1), axis=0)      # numpy, from the FRFs
    env_one = np.max(np.abs(g - 1), axis=0)
    assert np.min(20 * np.log10(env_one / env_mean)) > 6      # the two envelopes differ
    for weight in (W, W2):
        ctl = design_torque_controller(weight, frfs, order=2, margin_db=6.0, use_paper_q=True)
        want = -20 * np.log10(np.max(env_mean * _qmag(ctl, W_LINES)))
        assert ctl.verification.margin_frf_db == pytest.approx(want, abs=1e-9)
        assert ctl.weight_nominal_key == "mean"
        wrong = -20 * np.log10(np.max(env_one * _qmag(ctl, W_LINES)))
        assert abs(ctl.verification.margin_frf_db - wrong) > 6
    # the envelope function the synthesis uses is the uncertainty stage's
    env = uncertainty_envelope(frfs, nominal="mean", warn=False)
    np.testing.assert_allclose(env.envelope, env_mean, rtol=1e-12)


def test_a_weight_without_a_recorded_nominal_is_taken_against_one():
    frfs = _frfs()
    ctl = design_torque_controller(([0.6, 0.0], [1e-3, 1.0]), frfs, order=2, margin_db=0.0,
                                   use_paper_q=True)
    env_one = np.max(np.abs(np.vstack([np.asarray(f.response) for f in frfs]) - 1), axis=0)
    want = -20 * np.log10(np.max(env_one * _qmag(ctl, W_LINES)))
    assert ctl.verification.margin_frf_db == pytest.approx(want, abs=1e-9)


@pytest.mark.filterwarnings("ignore::rsea_design.synthesis.qsolve.QBoundWarning")
def test_the_synthesis_constrains_q_by_the_weights_own_envelope():
    # not only the check afterwards: the Q problem takes max_i |G_i/mean - 1| too. Against
    # |G_i - 1| (-5.8 dB at the lowest line) no unit-DC-gain Q meets 15 dB; against the mean's
    # envelope (about -40 dB there) the optimum sits on the 15 dB constraint at a measured line,
    # to IPOPT's feasibility tolerance (1e-6 in log |.|^2, 4.3e-6 dB): 1e-4 dB here
    frfs = _frfs()
    with pytest.raises(SynthesisError, match="no Q can meet a 15 dB margin"):
        synthesize_q(None, frfs, order=2, margin_db=15.0, n_starts=2)
    W = fit_weight(frfs, nominal="mean", order=1)
    ctl = design_torque_controller(W, frfs, order=2, margin_db=15.0, constrain="frf", n_starts=2,
                                   warn_loop=False)
    g = np.vstack([np.asarray(f.response) for f in frfs])
    env_mean = np.max(np.abs(g / g.mean(axis=0) - 1), axis=0)      # numpy, from the FRFs
    assert -20 * np.log10(np.max(env_mean * _qmag(ctl, W_LINES))) == pytest.approx(15.0, abs=1e-4)
    assert ctl.verification.margin_frf_db == pytest.approx(15.0, abs=1e-4)

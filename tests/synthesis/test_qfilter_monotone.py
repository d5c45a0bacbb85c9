"""Q synthesis is monotone in the order, and a bound active at the optimum is reported (issue 17).

A Q of order n-1 times a far real pole is a Q of order n whose |Q| is nowhere larger, so it
meets every constraint the lower one meets: each order starts from (and keeps, when nothing
beats it) the embedded lower-order optimum, so the -3 dB bandwidth never falls with the order.
"""

from __future__ import annotations

import warnings

import numpy as np
import pytest

from rsea_design.errors import ConfigError
from rsea_design.synthesis import qparam, qsolve as QF
from rsea_design.synthesis.qproblem import bandwidth_3db
from rsea_design.synthesis.qfilter import verify_q

W_GRID = np.logspace(-2, 4, 3000)
#: what the far pole of the embedding may cost in bandwidth (relative; see below)
TOL = 5e-4


def _design(num, den, order, objective):
    stats = QF.SolveStats(solver="test", solve_time_s=0.0, n_starts=1, n_success=1, status="given",
                          objective=objective, grid_points=0)
    return QF.QDesign(num=tuple(num), den=tuple(den), order=order, margin_target_db=15.0, stats=stats)


@pytest.mark.parametrize("num, den, order", [
    ([2500.0], [1.0, 70.5, 2500.0], 2),                                            # [TMECH12] Q
    (list(np.polymul([30.0], [3600.0])), list(np.polymul([1.0, 30.0], [1.0, 60.0, 3600.0])), 3),
])
def test_embedding_is_the_lower_q_times_a_far_pole(num, den, order):
    lower = _design(num, den, order, bandwidth_3db(num, den))
    w_ref = 40.0
    x, num_e, den_e, = qparam.embed_lower(lower, order + 1, w_ref)
    # the decision vector reproduces the embedded Q (unit DC gain, one more pole)
    n2, d2 = qparam.q_from_x(np.asarray(x), order + 1, w_ref)
    np.testing.assert_allclose(np.polyval(n2, 1j * W_GRID) / np.polyval(d2, 1j * W_GRID),
                               np.polyval(num_e, 1j * W_GRID) / np.polyval(den_e, 1j * W_GRID), rtol=1e-9)
    assert len(den_e) == len(den) + 1
    q_low = np.abs(np.polyval(num, 1j * W_GRID) / np.polyval(den, 1j * W_GRID))
    q_emb = np.abs(np.polyval(num_e, 1j * W_GRID) / np.polyval(den_e, 1j * W_GRID))
    assert np.all(q_emb <= q_low * (1 + 1e-12))          # every |W Q| and peak bound still holds
    # a pole p at 90x the others (or the real pole w1) moves the -3 dB bandwidth by under
    # 5e-4: |1/(1 + j w/p)| = 1 - (w/p)^2/2 >= 1 - 1e-4 for w <= p/70, and |Q| falls at least
    # 0.5 in log-log slope at -3 dB (order 3 below: p = 2700, w_b = 38.4 rad/s)
    assert bandwidth_3db(num_e, den_e) == pytest.approx(bandwidth_3db(num, den), rel=TOL)


def test_order_keeps_the_lower_optimum_when_no_start_converges(synth_weight):
    num, den = [2500.0], [1.0, 70.5, 2500.0]
    margin = verify_q(num, den, synth_weight).margin_w_db - 0.5   # the paper's Q is feasible
    lower = _design(num, den, 2, bandwidth_3db(num, den))
    with pytest.warns(QF.QBoundWarning, match="none of 2 starts converged .* the order-2 optimum is kept"):
        q = QF.synthesize_q(synth_weight, order=3, margin_db=margin, lower=lower, n_starts=2,
                            solver_options={"ipopt.max_iter": 1}, max_refinements=0)
    assert q.order == 3 and len(q.den) == 4
    assert bandwidth_3db(q.num, q.den) >= bandwidth_3db(num, den) * (1 - TOL)
    assert verify_q(q.num, q.den, synth_weight).margin_w_db >= margin - 1e-9
    with pytest.raises(ConfigError, match="lower: an order-2 Q given for order 4"):
        QF.synthesize_q(synth_weight, order=4, margin_db=margin, lower=lower)


def _chain(weight, frfs, margin):
    out, lower = [], None
    for n in (2, 3, 4):
        with warnings.catch_warnings(record=True) as caught:
            warnings.simplefilter("always")
            q = QF.synthesize_q(weight, frfs, order=n, margin_db=margin, lower=lower)
        lower = q
        ver = verify_q(q.num, q.den, weight, frfs)
        out.append((q, ver, [str(c.message) for c in caught if c.category is QF.QBoundWarning]))
    return out


@pytest.mark.slow
def test_monotone_in_the_order_on_the_bench_frfs(bench_frfs):
    from rsea_design.uncertainty import fit_weight

    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        weight = fit_weight(bench_frfs, order="auto")
    res = _chain(weight, bench_frfs, 15.0)
    bws = [v.q_bandwidth_rad_s for _, v, _ in res]
    print("\nbench FRFs, 15 dB: -3 dB bandwidth by order 2/3/4:", [round(b, 2) for b in bws])
    assert all(b2 >= b1 * (1 - TOL) for b1, b2 in zip(bws, bws[1:]))
    for q, v, warned in res:
        assert v.margin_db >= 15.0 - 1e-3
    # measured on the shipped logs of the nominal 4 kHz bench (issue 16) at 15 dB, with the
    # weight fit of issue 16's fix (auto order 5, mean excess 3.45 dB): 138.07 / 191.23 /
    # 220.82 rad/s (within 3 %; order 3 is the kong study's design, whose bandwidth the
    # findings table reports: 191.2 rad/s); with the fit of issue 28 (no notch between the
    # lines, issue 22: auto order 5, 3.76 dB) 141.27 / 193.63 / 222.13 rad/s
    assert bws[0] == pytest.approx(138.07, rel=0.03) and bws[1] == pytest.approx(191.23, rel=0.03)
    assert bws[2] == pytest.approx(217.6, rel=0.03)
    # the +1 dB peak cap binds at the bench's order-2 optimum: reported and warned
    q2, v2, warned2 = res[0]
    assert v2.q_peak_db == pytest.approx(1.0, abs=0.01)
    assert any("peak cap on |Q| is active" in d for d in q2.diagnostics)
    assert any("peak cap" in m for m in warned2)


@pytest.mark.slow
def test_monotone_in_the_order_on_synthetic_frfs(synth_weight):
    # before: order 4 sat on a -3 dB shelf that dipped below -3 dB between the passband
    # points, a -3 dB bandwidth of 39.6 rad/s against 48.3 at orders 2 and 3
    res = _chain(synth_weight, None, 15.0)
    bws = [v.q_bandwidth_rad_s for _, v, _ in res]
    print("\nsynthetic W, 15 dB: -3 dB bandwidth by order 2/3/4:", [round(b, 3) for b in bws])
    assert all(b2 >= b1 * (1 - TOL) for b1, b2 in zip(bws, bws[1:]))
    for q, v, _ in res:
        assert v.margin_w_db >= 15.0 - 1e-3
        assert v.q_bandwidth_rad_s >= q.stats.objective * (1 - 1e-6)   # no dip below w_b

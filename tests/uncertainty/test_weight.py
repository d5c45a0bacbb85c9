"""W(s) fits: zero violations, open-LHP roots, tightness, margin, auto order, JSON round trip."""

from __future__ import annotations

import json
import warnings

import numpy as np
import pytest

from rsea_design.errors import InputError, UncertaintyError
from rsea_design.uncertainty import (ORDERS, UncertaintyWeight, fit_weight, fit_weights, load_weight,
                                     uncertainty_envelope)
from rsea_design.uncertainty.synthetic import tmech12_closed_loop_frfs

from .conftest import bench_frfs, dkpy_excess_db, excess_db

pytestmark = pytest.mark.filterwarnings("ignore::rsea_design.uncertainty.UncertaintyWarning")


@pytest.fixture(scope="module")
def bench_fits():
    return fit_weights(list(bench_frfs()), orders=ORDERS)


@pytest.fixture(scope="module")
def synthetic_fits():
    return fit_weights(tmech12_closed_loop_frfs(), orders=ORDERS)


def _check_weight(W: UncertaintyWeight):
    # violation recomputed with python-control from the returned coefficients (independent
    # of the fit's own statistics): no measured point above |W|, to rounding (1e-9 dB)
    ex = excess_db(W.num, W.den, W.w, W.envelope)
    assert ex.min() >= -1e-9
    assert W.max_violation_db <= 0.0
    assert W.max_violation_db == pytest.approx(-ex.min(), abs=1e-9)
    assert W.mean_excess_db == pytest.approx(ex.mean(), abs=1e-9)
    assert W.max_excess_db == pytest.approx(ex.max(), abs=1e-9)
    # stable and minimum phase: the roots of the returned polynomials in the open LHP
    assert len(W.den) - 1 == W.order
    assert np.all(np.roots(W.den).real < 0)
    zeros = np.roots(np.trim_zeros(np.asarray(W.num), "f"))
    assert np.all(zeros.real < 0)
    assert np.all(np.array([z.real for z in W.zeros + W.poles]) < 0)


@pytest.mark.parametrize("data", ["bench", "synthetic"])
def test_zero_violations_and_open_lhp_roots_at_every_order(data, bench_fits, synthetic_fits):
    fits = bench_fits if data == "bench" else synthetic_fits
    assert sorted(fits) == list(ORDERS)
    for W in fits.values():
        _check_weight(W)


def test_no_peak_between_the_measured_points(bench_fits):
    # |W| is kept under 2 x the envelope's maximum at every frequency (+6 dB, an SOS
    # constraint) and within the fit's level + 3 dB of the larger neighbour between points:
    # checked on a grid 10x denser than the measured one and 1 decade beyond it
    for W in bench_fits.values():
        w = np.asarray(W.w)
        dense = np.logspace(np.log10(w[0]) - 1, np.log10(w[-1]) + 1, 10 * len(w))
        peak = np.max(W.envelope) * 2 * 10 ** ((W.rescale_db + 0.05) / 20)
        assert W.magnitude(dense).max() <= peak


def test_higher_order_is_never_looser(bench_fits, synthetic_fits):
    # each order starts from the one below (its solution is feasible one order up) and keeps
    # the better one in the fit's objective: the *weighted* mean excess at the points and, at
    # 3 log-spaced points inside each interval, over the log-interpolated envelope (the three
    # together weigh 1/3 each of the smaller weight of the interval's ends); 1e-6 dB
    frac = np.array([0.25, 0.5, 0.75])
    for fits in (bench_fits, synthetic_fits):
        means = []
        for n in ORDERS:
            W = fits[n]
            w, env, rho = (np.asarray(v) for v in (W.w, W.envelope, W.weights))
            lw, le = np.log(w), np.log(env)
            wi = np.exp((lw[:-1, None] + frac * np.diff(lw)[:, None]).ravel())
            ei = np.exp((le[:-1, None] + frac * np.diff(le)[:, None]).ravel())
            rhoi = np.repeat(np.minimum(rho[:-1], rho[1:]), 3) / 3
            total = np.sum(rho * excess_db(W.num, W.den, w, env)) + np.sum(rhoi * excess_db(W.num, W.den, wi, ei))
            means.append(float(total / (rho.sum() + rhoi.sum())))
        assert all(b <= a + 1e-6 for a, b in zip(means, means[1:]))


def test_wide_band_0p1_to_1e4_rad_s():
    # frequency normalization: an envelope over 5 decades and 53 dB that is exactly
    # |W0(jw)|, W0 = 0.02 (s + 0.5)(s + 30)(s + 2000) / ((s + 5)(s + 300)(s + 20000)), order 3:
    # zero violations at every order, and at order 3 a mean excess under 0.5 dB (measured 0.13)
    # and no larger than dkpy 0.1.9's on the same envelope (measured 0.55)
    w = np.logspace(-1, 4, 100)
    s = 1j * w
    env = np.abs(0.02 * (s + 0.5) * (s + 30) * (s + 2000) / ((s + 5) * (s + 300) * (s + 20000)))
    fits = fit_weights((w, env), orders=(1, 2, 3))
    for W in fits.values():
        _check_weight(W)
    assert fits[3].mean_excess_db < 0.5
    assert fits[3].mean_excess_db <= dkpy_excess_db(w, env, 3).mean()


def test_a_sharp_rise_near_the_top_of_the_band():
    # issue 16's failure mode: an envelope that rises from a floor to a peak near the top of
    # the band (the bench's rises 36 dB between 200 and 252 rad/s). Here exactly |W0(jw)| of
    # order 4, 77 dB range, W0 = (s/3 + 1)(s^2/80^2 + 0.2 s/80 + 1)/((s^2/250^2 + 0.06 s/250 + 1)
    # (s/400 + 1)^2), normalized to max 1, on the bench's 24 points 2-400 rad/s. The map is
    # centred where the envelope crosses -38.5 dB (133 rad/s); centred at sqrt(w_min w_max)
    # = 28 rad/s the fits measured 8.55 / 1.21 / 0.09 dB at orders 2 / 3 / 4, centred at the
    # crossing 3.63 / 0.05 / 0.02 dB: bars 5 / 0.5 / 0.3 dB; dkpy 0.1.9's fit on the same
    # envelope measured 10.77 / 7.98 / 5.24 dB
    from rsea_design.uncertainty import reference_frequency

    w = np.logspace(np.log10(2.0), np.log10(400.0), 24)
    s = 1j * w
    env = np.abs((s / 3 + 1) * (s ** 2 / 80 ** 2 + 0.2 * s / 80 + 1)
                 / ((s ** 2 / 250 ** 2 + 0.06 * s / 250 + 1) * (s / 400 + 1) ** 2))
    env = env / env.max()
    assert 120 < reference_frequency(w, env) < 150
    fits = fit_weights((w, env), orders=(2, 3, 4))
    for W in fits.values():
        _check_weight(W)
    assert fits[2].mean_excess_db < 5.0
    assert fits[3].mean_excess_db < 0.5
    assert fits[4].mean_excess_db < 0.3
    for n in (2, 3, 4):
        assert fits[n].mean_excess_db <= dkpy_excess_db(w, env, n).mean()


def test_tightness_on_an_envelope_that_is_a_rational_magnitude():
    # the envelope is exactly |W0(jw)| of a stable minimum-phase W0 of order 2:
    # W0 = 0.05 (s + 2)(s + 50) / ((s + 20)(s + 400)); an order-2 fit can reproduce it,
    # so the mean excess must be small (0.3 dB: the bisection stops at 0.05 dB, the
    # solver's accuracy over a 45 dB range)
    w = np.logspace(-1, 3.5, 80)
    s = 1j * w
    env = np.abs(0.05 * (s + 2) * (s + 50) / ((s + 20) * (s + 400)))
    W = fit_weight((w, env), order=2, weighting="uniform")
    _check_weight(W)
    assert W.mean_excess_db < 0.3
    assert W.max_excess_db < 1.0


def test_margin_is_on_top_of_the_envelope(bench_fits):
    W0 = bench_fits[3]
    W = fit_weight(list(bench_frfs()), order=3, margin_db=6.0)
    ex = excess_db(W.num, W.den, W.w, W.envelope)
    assert ex.min() >= 6.0 - 1e-9              # every point at least 6 dB under |W|
    assert W.max_violation_db <= -6.0 + 1e-12
    assert W.margin_db == 6.0
    # same shape, gain 6 dB up (the fit is scale-equivariant; 1e-6 dB)
    assert W.mean_excess_db == pytest.approx(W0.mean_excess_db + 6.0, abs=1e-6)


def test_auto_order_is_the_lowest_within_half_a_db_of_order_six(bench_fits):
    W = fit_weight(list(bench_frfs()), order="auto")
    scan = np.asarray(W.order_scan)
    assert scan[:, 0].tolist() == [1, 2, 3, 4, 5, 6]
    within = scan[scan[:, 1] <= scan[-1, 1] + 0.5, 0]
    assert W.order == int(within.min())
    # the scan's numbers are those of the fixed-order fits (same chain)
    np.testing.assert_allclose(scan[:, 1], [bench_fits[n].mean_excess_db for n in ORDERS], atol=1e-9)


def test_ours_is_at_least_as_tight_as_dkpy_on_the_bench(bench_fits):
    # [issue 4] on the bench's closed-loop FRFs, mean excess at orders 2, 3, 4 no larger
    # than dkpy 0.1.9's fit_uncertainty_weight on the same envelope (the reference tool)
    W2 = bench_fits[2]
    rows = []
    for n in (2, 3, 4):
        W = bench_fits[n]
        ex_d = dkpy_excess_db(W.w, W.envelope, n)
        rows.append((n, W.mean_excess_db, W.max_excess_db, ex_d.mean(), ex_d.max(), -ex_d.min()))
    print("\norder  ours mean/max [dB]  dkpy mean/max [dB]  dkpy violation [dB]")
    for n, om, ox, dm, dx, dv in rows:
        print(f"{n:5d}  {om:7.3f} {ox:7.3f}    {dm:7.3f} {dx:7.3f}    {dv:10.2e}")
    for n, om, _, dm, _, _ in rows:
        assert om <= dm, f"order {n}: ours {om:.3f} dB, dkpy {dm:.3f} dB"
    assert W2.envelope == bench_fits[4].envelope


def test_bad_arguments():
    w = np.logspace(0, 2, 10)
    env = 0.01 * w
    for order in (0, 7, 2.5, "three", True):
        with pytest.raises(UncertaintyError, match="order: found .*expected an integer 1 to 6 or 'auto'"):
            fit_weight((w, env), order=order)
    with pytest.raises(UncertaintyError, match="margin_db: found -1.0; expected a finite number >= 0"):
        fit_weight((w, env), order=1, margin_db=-1)
    with pytest.raises(UncertaintyError, match="weighting: found 'heavy'"):
        fit_weight((w, env), order=1, weighting="heavy")
    with pytest.raises(UncertaintyError, match="weighting: 3 weights for 10 frequencies"):
        fit_weight((w, env), order=1, weighting=[1.0, 2.0, 3.0])
    with pytest.raises(UncertaintyError, match="expected a list of Frf"):
        fit_weight("frf.csv", order=1)
    with pytest.raises(UncertaintyError, match="orders: found"):
        fit_weights((w, env), orders=(0, 2))


def test_json_round_trip_and_load_weight(tmp_path, bench_fits):
    W = bench_fits[3]
    assert UncertaintyWeight.from_json(W.to_json()) == W
    path = tmp_path / "W.json"
    path.write_text(W.to_json())
    assert load_weight(path) == W
    tf = load_weight(path).tf()
    np.testing.assert_allclose(np.abs(np.asarray(tf(1j * np.asarray(W.w)))).ravel(),
                               W.magnitude(W.w), rtol=1e-12)
    # a reduced file with only the contract keys is enough
    data = json.loads(W.to_json())
    keep = {k: data[k] for k in ("num", "den", "order", "max_violation_db", "mean_excess_db",
                                 "max_excess_db", "w", "envelope")}
    path.write_text(json.dumps(keep))
    assert load_weight(path).num == W.num


def test_load_weight_errors(tmp_path):
    p = tmp_path / "W.json"
    with pytest.raises(InputError, match="W.json: cannot read"):
        load_weight(p)
    p.write_text("{not json")
    with pytest.raises(InputError, match=r"W.json: not JSON \(line 1"):
        load_weight(p)
    p.write_text('{"num": [1]}')
    with pytest.raises(InputError, match=r"missing key\(s\) den"):
        load_weight(p)
    # a hand-written weight: only num and den, no statistics
    p.write_text('{"num": [1, 2], "den": [1, 20]}')
    W = load_weight(p)
    assert W.order == 1 and np.isnan(W.mean_excess_db) and W.w == ()
    p.write_text('{"num": "x", "den": [1, 1], "order": 1, "max_violation_db": 0, "mean_excess_db": 0,'
                 ' "max_excess_db": 0, "w": [1], "envelope": [1]}')
    with pytest.raises(InputError, match="malformed weight"):
        load_weight(p)


def test_envelope_object_and_tuple_inputs_agree():
    frfs = tmech12_closed_loop_frfs()
    env = uncertainty_envelope(frfs)
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        a = fit_weight(env, order=1)
        b = fit_weight((env.w_rad_s, env.envelope), order=1)
    assert a.num == pytest.approx(b.num, rel=1e-9)


@pytest.mark.parametrize("seed", [1, 2, 3])
def test_random_envelopes_never_crash_and_never_violate(seed):
    # seeded random walks in dB on random log grids from 0.1 to 1e4 rad/s: every fit is
    # valid (zero violations from python-control's evaluation, roots in the open LHP)
    rng = np.random.default_rng(seed)
    w = np.unique(np.exp(rng.uniform(np.log(0.1), np.log(1e4), int(rng.integers(5, 40)))))
    db = np.cumsum(rng.normal(0, 3, w.size))
    db = db - db.max() + rng.uniform(-20, 10)
    db[0] = min(db[0], -3.0)
    for W in fit_weights((w, 10 ** (db / 20)), orders=(1, 2, 3)).values():
        _check_weight(W)

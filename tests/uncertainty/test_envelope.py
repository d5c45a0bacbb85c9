"""Envelope of |G_i/G_nom - 1|: formula, nominals, grids and every bad-input path."""

from __future__ import annotations

import warnings

import control
import numpy as np
import pytest

from rsea_design.errors import UncertaintyError
from rsea_design.io import Frf
from rsea_design.uncertainty import (FrequencyGridWarning, SingleExperimentWarning, fit_weight,
                                     interp_log_frequency, uncertainty_envelope)
from rsea_design.uncertainty.envelope import read_nominal
from rsea_design.uncertainty.synthetic import g_ro, tmech12_closed_loop_frfs

pytestmark = pytest.mark.filterwarnings("ignore::rsea_design.uncertainty.SingleExperimentWarning")

W = np.logspace(0, np.log10(500), 60)


def test_envelope_is_the_closed_form_of_g_ro_minus_one():
    # [TMECH12]: G_RO - 1 = (1/(N_S N_W) - 1/(N_S A)) s / (K_D s^2 + (K_P + 1/(N_S A)) s + K_I)
    # (closed form, exact up to rounding: rtol 1e-12)
    frfs = [Frf(W, g_ro(W, a), source=f"A={a}") for a in (7.0, 8.0, 9.0)]
    env = uncertainty_envelope(frfs)
    s = 1j * W
    expect = np.max([np.abs((1 / 60 - 1 / (6 * a)) * s / (0.251 * s ** 2 + (5 + 1 / (6 * a)) * s + 25.1))
                     for a in (7.0, 8.0, 9.0)], axis=0)
    np.testing.assert_allclose(env.envelope, expect, rtol=1e-12)
    assert env.sources == ("A=7.0", "A=8.0", "A=9.0")
    assert env.nominal == "constant 1"


def test_transfer_function_nominal_and_num_den_agree():
    # nominal = G_RO(A = 8) itself: the A = 8 experiment has zero uncertainty; the other one
    # |G_RO(7)/G_RO(8) - 1| (closed form; rtol 1e-12)
    a_nom = 8.0
    num = [0.251, 5 + 1 / 60, 25.1]
    den = [0.251, 5 + 1 / (6 * a_nom), 25.1]
    frfs = [Frf(W, g_ro(W, 7.0), source="A7"), Frf(W, g_ro(W, 8.0), source="A8")]
    e_tf = uncertainty_envelope(frfs, nominal=control.TransferFunction(num, den))
    e_nd = uncertainty_envelope(frfs, nominal=(num, den))
    np.testing.assert_allclose(e_tf.envelope, e_nd.envelope, rtol=1e-12)
    np.testing.assert_allclose(e_tf.pointwise[1], 0.0, atol=1e-12)
    np.testing.assert_allclose(e_tf.envelope, np.abs(g_ro(W, 7.0) / g_ro(W, 8.0) - 1), rtol=1e-12)


def test_mean_nominal_is_the_complex_mean():
    g = [1.0 + 0.1j, 1.2 - 0.1j, 0.8 + 0.0j]
    frfs = [Frf(np.array([1.0, 2.0]), np.array([x, x])) for x in g]
    env = uncertainty_envelope(frfs, nominal="mean")
    m = np.mean(g)
    # by hand: max_i |g_i/m - 1| (exact)
    assert env.envelope[0] == pytest.approx(max(abs(x / m - 1) for x in g), rel=1e-12)
    assert env.nominal == "mean of the experiments"


def test_measured_nominal_frf():
    frfs = tmech12_closed_loop_frfs(W)
    env = uncertainty_envelope(frfs[:2], nominal=frfs[2])
    np.testing.assert_allclose(env.pointwise[0], np.abs(frfs[0].response / frfs[2].response - 1),
                               rtol=1e-12)


def test_different_grids_are_interpolated_in_log_frequency_with_a_warning():
    # G_RO is smooth: on 60 log-spaced points, linear interpolation of log|G| and phase in
    # log w is accurate to ~1e-3 relative (second-order error, spacing 0.045 decade)
    w1 = np.logspace(0, 2.5, 60)
    w2 = np.logspace(-0.2, 2.7, 45)
    f1 = Frf(w1, g_ro(w1, 7.0), source="fine")
    f2 = Frf(w2, g_ro(w2, 8.0), source="coarse")
    with pytest.warns(FrequencyGridWarning, match="interpolated .*log frequency.* fine"):
        env = uncertainty_envelope([f1, f2])
    assert "different frequency grids" in env.diagnostics[0]
    np.testing.assert_allclose(env.w_rad_s, w1)       # the grid with most points in common
    truth = np.maximum(np.abs(g_ro(w1, 7.0) - 1), np.abs(g_ro(w1, 8.0) - 1))
    np.testing.assert_allclose(env.envelope, truth, rtol=2e-3)
    with pytest.warns(FrequencyGridWarning):
        weight = fit_weight([f1, f2], order=2)
    assert any("different frequency grids" in d for d in weight.diagnostics)


def test_interpolation_keeps_the_magnitude_where_re_im_would_not():
    # half a turn of phase between two points of equal magnitude: re/im interpolation would
    # give |.| = 0 midway; magnitude/phase interpolation keeps 1
    g = interp_log_frequency(np.array([1.0, 4.0]), np.array([1.0, -1.0 + 1e-9j]), np.array([2.0]))
    assert abs(g[0]) == pytest.approx(1.0, rel=1e-9)


def test_disjoint_grids_are_an_error():
    f1 = Frf(np.array([1.0, 2.0]), np.ones(2, complex), source="low")
    f2 = Frf(np.array([10.0, 20.0]), np.ones(2, complex), source="high")
    with pytest.raises(UncertaintyError, match="share no frequency range.*low: 1-2.*high: 10-20"):
        uncertainty_envelope([f1, f2])


def test_single_frf_is_allowed_with_a_warning():
    f = tmech12_closed_loop_frfs(W)[0]
    with pytest.warns(SingleExperimentWarning, match="single FRF.*no spread"):
        weight = fit_weight([f], order=2)
    assert weight.max_violation_db <= 0.0
    assert any("single FRF" in d for d in weight.diagnostics)


@pytest.mark.parametrize("w, match", [
    (np.array([1.0, np.nan, 3.0]), r"bad\.csv: frequency w\[1\] is nan"),
    (np.array([0.0, 1.0, 3.0]), r"bad\.csv: frequency w\[0\] = 0 rad/s; expected positive"),
    (np.array([-1.0, 1.0, 3.0]), r"bad\.csv: frequency w\[0\] = -1 rad/s"),
    (np.array([1.0, 3.0, 2.0]), r"bad\.csv: frequencies not strictly increasing at w\[1\] = 3"),
    (np.array([1.0, 1.0, 2.0]), r"bad\.csv: frequencies not strictly increasing"),
])
def test_bad_frequencies_name_the_frf(w, match):
    good = Frf(np.array([1.0, 2.0, 3.0]), np.ones(3, complex) * 1.1, source="good.csv")
    bad = Frf(w, np.ones(3, complex) * 0.9, source="bad.csv")
    with pytest.raises(UncertaintyError, match=match):
        uncertainty_envelope([good, bad])
    with pytest.raises(UncertaintyError, match=match):
        fit_weight([good, bad], order=1)


def test_other_bad_inputs():
    w = np.array([1.0, 2.0, 3.0])
    with pytest.raises(UncertaintyError, match="no FRF given"):
        uncertainty_envelope([])
    with pytest.raises(UncertaintyError, match=r"x\.csv: response at w = 2 rad/s is \(nan"):
        uncertainty_envelope([Frf(w, np.array([1, np.nan, 1], complex), source="x.csv")])
    with pytest.raises(UncertaintyError, match="3 frequencies but 2 response"):
        uncertainty_envelope([Frf(w, np.ones(2, complex), source="y.csv")])
    with pytest.raises(UncertaintyError, match="equal the nominal .* at every frequency"):
        uncertainty_envelope([Frf(w, np.ones(3, complex))])
    with pytest.raises(UncertaintyError, match="nominal: found 'median'"):
        uncertainty_envelope([Frf(w, np.ones(3, complex))], nominal="median")
    with pytest.raises(UncertaintyError, match="nominal FRF n.csv: covers 1 to 2 rad/s"):
        uncertainty_envelope([Frf(w, np.ones(3, complex))],
                             nominal=Frf(w[:2], np.ones(2, complex), source="n.csv"))
    with pytest.raises(UncertaintyError, match="pole or zero on the measured frequencies"):
        uncertainty_envelope([Frf(w, np.ones(3, complex))], nominal=([1.0], [1.0, 0.0, 4.0]))


def test_envelope_at_or_above_0_db_at_the_lowest_frequency_is_refused():
    # |G/1 - 1| = 1 at the lowest frequency: Q(0) = 1 then gives |Q W| >= 1 at DC
    w = np.array([1.0, 10.0, 100.0])
    f = Frf(w, np.array([2.0, 1.1, 1.5 + 0j]), source="dc.csv")
    with pytest.raises(UncertaintyError, match=r"0\.00 dB at the lowest frequency 1 rad/s.*"
                                               r"\|Q\(jw\) W\(jw\)\| < 1 with Q\(0\) = 1"):
        fit_weight([f, f], order=1)


def test_read_nominal(tmp_path):
    (tmp_path / "g.json").write_text('{"num": [1, 2], "den": [1, 3]}')
    (tmp_path / "g.yaml").write_text("num: [2]\nden: [1, 4]\ndescription: lag\n")
    assert read_nominal(str(tmp_path / "g.json")) == ([1.0, 2.0], [1.0, 3.0])
    assert read_nominal(str(tmp_path / "g.yaml")) == ([2.0], [1.0, 4.0])
    (tmp_path / "bad.json").write_text('{"numerator": [1]}')
    with pytest.raises(UncertaintyError, match=r"bad\.json: expected keys 'num' and 'den'.*numerator"):
        read_nominal(str(tmp_path / "bad.json"))
    (tmp_path / "bad2.yaml").write_text("num: [a]\nden: [1]\n")
    with pytest.raises(UncertaintyError, match=r"bad2\.yaml: 'num' is \['a'\]"):
        read_nominal(str(tmp_path / "bad2.yaml"))
    with pytest.raises(UncertaintyError, match="neither 1, 'mean', a number nor an existing file"):
        read_nominal(str(tmp_path / "missing.csv"))


def test_no_warning_on_equal_grids():
    with warnings.catch_warnings():
        warnings.simplefilter("error")
        env = uncertainty_envelope(tmech12_closed_loop_frfs(W))
    assert env.diagnostics == ()

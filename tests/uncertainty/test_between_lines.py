"""Between the measured lines (issue 22): the envelope is interpolated linearly in log-magnitude
against log-frequency (``interp_envelope``, the one rule); W has no lightly damped notch there;
the synthesis reports the worst point between the lines and refuses a W that dips below the
interpolated envelope by more than ``weight_dip_tolerance_db`` (default 3 dB).

Data: the README example, the shipped sine-dwell logs data/logs/closed_loop_frf_*.csv, order 3
(on 00336f1 its W had a zero pair at 94.8 rad/s with damping 8.6e-5, 40 dB below the
interpolated envelope). The checks recompute the envelope and |W| with numpy and
python-control, not with the package's functions.
"""

from __future__ import annotations

import functools
from pathlib import Path

import control
import numpy as np
import pytest

from rsea_design.errors import SynthesisError
from rsea_design.identify import frf_from_file_or_log
from rsea_design.synthesis import design_torque_controller, pid_from_poles
from rsea_design.uncertainty import fit_weight, interp_envelope

ROOT = Path(__file__).resolve().parents[2]
PAPER_Q = ([2500.0], [1.0, 70.5, 2500.0])


@functools.lru_cache(maxsize=None)
def readme_frfs():
    return tuple(frf_from_file_or_log(p) for p in sorted((ROOT / "data/logs").glob("closed_loop_frf_*.csv")))


def _envelope(frfs):
    g = np.vstack([np.asarray(f.response) for f in frfs])
    return np.asarray(frfs[0].w_rad_s), np.max(np.abs(g - 1), axis=0)


def _between(w, k=50):
    lw = np.log(w)
    frac = np.arange(1, k + 1) / (k + 1)
    return np.exp((lw[:-1, None] + frac[None, :] * np.diff(lw)[:, None]).ravel())


def test_interpolation_rule_is_log_log_linear():
    w, env = np.array([10.0, 1000.0]), np.array([1e-3, 1e-1])
    # halfway in log frequency: the geometric mean of the magnitudes (-40 dB), ends held outside
    np.testing.assert_allclose(interp_envelope(w, env, np.array([1.0, 100.0, 1e4])),
                               [1e-3, 1e-2, 1e-1], rtol=1e-12)


def test_readme_weight_has_no_notch_between_the_lines():
    frfs = readme_frfs()
    W = fit_weight(list(frfs), order=3)
    for z in W.zeros:
        if abs(z.imag) > 0:
            assert -z.real / abs(z) >= 0.05 - 1e-12        # the damping floor
    w, env = _envelope(frfs)
    wb = _between(w)
    env_b = np.exp(np.interp(np.log(wb), np.log(w), np.log(env)))   # numpy, log-log linear
    mag = np.abs(np.asarray(control.TransferFunction(list(W.num), list(W.den))(1j * wb))).ravel()
    dip = 20 * np.log10(env_b / mag)
    assert dip.max() <= 1.0 + 0.05      # FIT_DIP_DB = 1 dB at the fit's points, a little slack between
    assert W.max_violation_db <= 0.0


def test_synthesis_reports_the_worst_point_between_the_lines():
    frfs = list(readme_frfs())
    W = fit_weight(frfs, order=3)
    ctl = design_torque_controller(W, frfs, pid_from_poles(10.0, 10.0, kp=5.0), use_paper_q=True)
    v = ctl.verification
    w, env = _envelope(frfs)
    wb = _between(w, 16)                 # qfilter.BETWEEN_LINES_POINTS = 16 per interval
    env_b = np.exp(np.interp(np.log(wb), np.log(w), np.log(env)))
    mag = np.abs(np.asarray(control.TransferFunction(list(W.num), list(W.den))(1j * wb))).ravel()
    q = np.abs(np.polyval(PAPER_Q[0], 1j * wb) / np.polyval(PAPER_Q[1], 1j * wb))
    prod = np.maximum(env_b, mag) * q
    assert v.margin_between_lines_db == pytest.approx(-20 * np.log10(prod.max()), abs=1e-6)
    assert v.margin_between_lines_at_rad_s == pytest.approx(wb[np.argmax(prod)], rel=1e-9)
    assert v.weight_dip_db == pytest.approx(np.max(20 * np.log10(env_b / mag)), abs=1e-6)
    assert v.weight_dip_db <= 3.0
    from rsea_design.cli.synthesize_view import controller_keys

    d = controller_keys(ctl)
    assert d["margin_between_lines_db"] == pytest.approx(v.margin_between_lines_db)
    assert d["weight_dip_db"] == pytest.approx(v.weight_dip_db)


def test_a_weight_with_a_notch_between_the_lines_is_refused():
    frfs = list(readme_frfs())
    w, env = _envelope(frfs)
    i = int(np.argmin(np.abs(w - 90.0)))
    w0 = float(np.sqrt(w[i] * w[i + 1]))            # a notch halfway between two lines
    notch = control.tf([1.0, 2e-4 * w0, w0 ** 2], [1.0, 2 * 0.7 * w0, w0 ** 2])
    base = control.tf([1.0, 0.0], [1.0 / 300.0, 1.0])
    shape = np.abs(np.asarray((notch * base)(1j * w))).ravel()
    k = float(np.max(env / shape)) * 1.01          # overbounds every measured line
    W = (k * notch * base)
    num, den = list(W.num[0][0]), list(W.den[0][0])
    with pytest.raises(SynthesisError, match="weight_dip_tolerance_db"):
        design_torque_controller((num, den), frfs, use_paper_q=True)
    ctl = design_torque_controller((num, den), frfs, use_paper_q=True, weight_dip_tolerance_db=60.0)
    assert ctl.verification.weight_dip_db > 20.0
    assert abs(ctl.verification.weight_dip_at_rad_s / w0 - 1) < 0.05

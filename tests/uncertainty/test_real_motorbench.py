"""Real data: motor-bench multisine, period-by-period FRFs relative to their mean (SOURCE.md)."""

from __future__ import annotations

import numpy as np
import pytest

from rsea_design.uncertainty import fit_weights, uncertainty_envelope

from .conftest import dkpy_excess_db, excess_db, motorbench_period_frfs

pytestmark = [pytest.mark.filterwarnings("ignore::rsea_design.uncertainty.UncertaintyWarning")]


def test_first_period_is_a_transient_and_the_rest_match_source_md():
    all19 = motorbench_period_frfs(skip_periods=0)
    # 20 periods, the last dropped (its last sample is 0): 19 FRFs at 240 lines 11..250 Hz
    assert len(all19) == 19
    np.testing.assert_allclose(all19[0].w_rad_s, 2 * np.pi * np.arange(11, 251), rtol=1e-12)
    env = uncertainty_envelope(list(all19), nominal="mean")
    per_period = np.median(np.asarray(env.pointwise), axis=1)
    # period 0 deviates from the mean about 10x more than any other (start-up transient):
    # measured 0.43 against at most 0.07; it is skipped below
    assert per_period[0] > 5 * per_period[1:].max()
    frfs = motorbench_period_frfs()
    assert len(frfs) == 18

    def scatter(fr):
        H = np.array([f.response for f in fr])
        f_hz = fr[0].w_rad_s / (2 * np.pi)
        low = (f_hz >= 11) & (f_hz < 30)
        return np.median(np.std(np.abs(H), axis=0)[low] / np.abs(H.mean(axis=0))[low])

    # SOURCE.md: "period-to-period scatter of |H| about 1.7 % (motor side)": all 19 periods,
    # 11-30 Hz, give 1.6 % (bounds 1.2 % to 2.2 %); without period 0 it falls below half that
    assert 0.012 < scatter(all19) < 0.022
    assert scatter(frfs) < 0.5 * scatter(all19)
    env = uncertainty_envelope(list(frfs), nominal="mean")
    assert env.envelope[0] < 1.0


@pytest.mark.slow
def test_zero_violations_orders_2_to_6_and_dkpy_comparison():
    fits = fit_weights(list(motorbench_period_frfs()), nominal="mean", orders=(2, 3, 4, 5, 6))
    print("\norder  ours mean/max [dB]  dkpy mean/max [dB]  dkpy violation [dB]  fit time [s]")
    for n, W in fits.items():
        ex = excess_db(W.num, W.den, W.w, W.envelope)
        assert ex.min() >= -1e-9 and W.max_violation_db <= 0
        assert np.all(np.roots(W.den).real < 0)
        assert np.all(np.roots(np.trim_zeros(np.asarray(W.num), "f")).real < 0)
        if n <= 4:
            ex_d = dkpy_excess_db(W.w, W.envelope, n)
            print(f"{n:5d}  {W.mean_excess_db:7.3f} {W.max_excess_db:7.3f}    {ex_d.mean():7.3f} "
                  f"{ex_d.max():7.3f}    {-ex_d.min():10.2e}       {W.fit_time_s:6.2f}")
            # [issue 4]: no looser than dkpy 0.1.9 on the same envelope
            assert W.mean_excess_db <= ex_d.mean()

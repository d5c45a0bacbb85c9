"""``rsea-design uncertainty LOG --periods``: the period-to-period envelope of a periodic log
(the motor bench's multisine, data/real/frf/motorbench_flexible_coupling), and every
diagnostic on stderr (issue 17)."""

from __future__ import annotations

import json
from pathlib import Path

import numpy as np
import pytest

from rsea_design.cli import main
from rsea_design.io import Frf
from rsea_design.uncertainty import fit_weight, uncertainty_envelope
from rsea_design.uncertainty.weight import MEAN_EXCESS_BOUND_DB

from .conftest import MOTORBENCH

pytestmark = [pytest.mark.filterwarnings("ignore::rsea_design.uncertainty.UncertaintyWarning")]


@pytest.fixture(scope="module")
def motorbench_log(tmp_path_factory):
    out = tmp_path_factory.mktemp("mbu") / "mb.csv"
    assert main(["import", "motorbench", str(MOTORBENCH), "--out", str(out)]) == 0
    return out


def test_periods_give_the_period_to_period_envelope(motorbench_log, capsys):
    from rsea_design.identify.frf import period_frfs

    frfs = period_frfs(str(motorbench_log))
    # 20 periods, the last dropped (drop_last_period: true), the first skipped: 18 (SOURCE.md)
    assert len(frfs) == 18 and [f.metadata["period"] for f in frfs[:2]] == ["1", "2"]
    env = uncertainty_envelope(frfs, nominal="mean")
    f_hz = np.asarray(env.w_rad_s) / (2 * np.pi)
    H = np.array([f.response for f in frfs])
    low = (f_hz >= 11) & (f_hz < 30)
    scatter = np.median(np.std(np.abs(H), axis=0)[low] / np.abs(H.mean(axis=0))[low])
    # SOURCE.md: period-to-period scatter of |H| about 1.7 % (all 19 periods, motor side); the
    # transient first period skipped, it falls below 1 % (tests/uncertainty/test_real_motorbench)
    assert 0.001 < scatter < 0.01
    capsys.readouterr()
    assert main(["uncertainty", str(motorbench_log), "--periods", "--order", "2", "--json"]) == 0
    cap = capsys.readouterr()
    data = json.loads(cap.out)
    assert data["nominal"] == "mean of the experiments" and len(data["sources"]) == 18
    assert data["max_violation_db"] <= 0 and data["mean_excess_db"] < MEAN_EXCESS_BOUND_DB
    np.testing.assert_allclose(data["envelope"], env.envelope, rtol=1e-9)
    # a single periodic log with no --nominal is split the same way, and says so on stderr
    assert main(["uncertainty", str(motorbench_log), "--order", "2", "--json"]) == 0
    cap = capsys.readouterr()
    assert "is a periodic log: one FRF per period" in cap.err
    assert json.loads(cap.out)["envelope"] == data["envelope"]


def test_a_single_frf_against_its_own_mean_is_refused(motorbench_log, capsys):
    # before: "mean excess 101.052 dB", exit 0 (the envelope of one FRF against itself is 0)
    assert main(["uncertainty", str(motorbench_log), "--nominal", "mean", "--order", "2"]) == 2
    err = capsys.readouterr().err
    assert err.count("\n") == 1 and "a single FRF against the mean of the FRFs (itself)" in err
    assert "--periods" in err


def test_mean_excess_beyond_the_bound_and_diagnostics_go_to_stderr(tmp_path, capsys):
    from rsea_design.io import write_frf

    # an envelope with a few points near zero: any stable W that bounds the rest lies ~60 dB
    # above them, so the mean excess exceeds the 20 dB bound
    w = np.logspace(0, 3, 40)
    g1 = 1 + 0.1 * (1j * w / 100) / (1 + 1j * w / 300)
    g2 = g1.copy()
    g2[::2] = g1[::2] * (1 + 1e-6)           # every other point: no spread at all
    g2[1::2] = g1[1::2] * 1.2
    paths = [str(write_frf(tmp_path / f"g{i}.csv", Frf(w, g, None, {}, f"g{i}")))
             for i, g in enumerate((g1, g2))]
    W = fit_weight([Frf(w, g1), Frf(w, g2)], nominal="mean", order=2)
    assert W.mean_excess_db > MEAN_EXCESS_BOUND_DB
    assert any("above 20 dB" in d for d in W.diagnostics)
    for extra in ([], ["--json"]):
        assert main(["uncertainty", *paths, "--nominal", "mean", "--order", "2", *extra]) == 0
        err = capsys.readouterr().err
        assert "warning: W of order 2: mean excess" in err and "no useful weight" in err


def test_periods_refuses_a_log_that_is_not_periodic(tmp_path, capsys):
    from rsea_design.io import Log, write_log

    t = np.arange(2000) * 1e-3
    p = write_log(tmp_path / "chirp.csv", Log({"t": t, "tau_m": np.sin(t * t * 50),
                                               "theta_m": np.cos(t * t * 50)}, {}, "chirp.csv"))
    assert main(["uncertainty", str(p), "--periods"]) == 2
    err = capsys.readouterr().err
    assert err.count("\n") == 1 and "--periods needs a periodic log (metadata period_samples" in err
    assert Path(p).exists()

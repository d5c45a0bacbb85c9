"""Designs for the export tests, built with the synthesis API (numbers from [TMECH12]).

Torque loop: Q(s) = 2500 / (s^2 + 70.5 s + 2500) [TMECH12], pole-zero matched at 1 ms by
``rsea_design.synthesis.discretize.c2d_matched``; the PID by the paper's pole placement
(poles at -10, -10 rad/s, ``pid_from_poles``). The paper's K_P = 5 (K_D = 0.251, K_I = 25.1)
gives a discrete loop that is unstable at 1 kHz (|z| = 1.136, see test_refusals), so the
designs that must export use K_P = 2 (K_D = 0.1008, K_I = 10.08) with the same poles.
SMC: [JMD11] plant numbers (Table 1 friction, 5 % of 650 N) with layer, lambda and K values
that the paper does not print (assumed: see rsea_design.export.examples.paper_smc_results).
"""

from __future__ import annotations

import shutil

import pytest

from rsea_design.export.examples import (PAPER_Q_DEN, PAPER_Q_NUM, PAPER_W_DEN, PAPER_W_NUM,
                                         paper_smc_results)


def synthesis_results(kp: float | None = 2.0, margin_db: float = 15.0, ts: float = 1e-3) -> dict:
    """A study-like results dict whose synthesis result comes from the synthesis API."""
    from rsea_design.synthesis.discretize import c2d_matched, discretize_pid
    from rsea_design.synthesis.pid import pid_from_poles
    from rsea_design.synthesis.closed_loop import PidGains

    num, den = c2d_matched(list(PAPER_Q_NUM), list(PAPER_Q_DEN), ts)
    gains = (PidGains(KP=5.0, KI=25.1, KD=0.251) if kp is None
             else pid_from_poles(10.0, 10.0, kp=kp))
    dpid = discretize_pid(gains, ts)
    return {
        "format": "rsea-design-results/1",
        "study": "export-test",
        "provenance": {"toolkit_version": "0.1.0", "config_hash": "0123abcd"},
        "config": {"actuator": {"params": "kong2012_crsea"},
                   "synthesis": {"q_filter": {"margin_db": 15.0}}},
        "stages": {"synthesis": {"stage": "synthesis", "result": {
            "Q": {"num": list(PAPER_Q_NUM), "den": list(PAPER_Q_DEN)},
            "pid": gains.to_dict(), "margin_db": margin_db,
            # W(s) = 0.2 s/(s + 50), assumed (examples.PAPER_W_NUM/DEN): the paper's Q has
            # 19.53 dB against it, so a stored margin up to that is consistent
            "weight": {"num": list(PAPER_W_NUM), "den": list(PAPER_W_DEN)},
            "discrete": {"ts": ts, "method": "matched", "Q_num": num, "Q_den": den,
                         "pid": dpid.to_dict()}}}},
    }


@pytest.fixture(scope="session")
def torque_results() -> dict:
    return synthesis_results()


@pytest.fixture(scope="session")
def smc_results() -> dict:
    return paper_smc_results()


@pytest.fixture(scope="session")
def gcc() -> str:
    cc = shutil.which("gcc") or shutil.which("cc")
    if cc is None:
        pytest.skip("no C compiler on this machine")
    return cc

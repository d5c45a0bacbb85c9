"""Hand-written results from the papers' numbers (for examples, doctests and tests).

:func:`paper_results` is a synthesis result in the contract shape of
``rsea-design synthesize --json`` with the design of [TMECH12]:
Q(s) = 2500 / (s^2 + 70.5 s + 2500) and K_P = 5, K_D = 0.251, K_I = 25.1,
discretized at 1 ms by pole-zero matching (closed form below, the MATLAB
``c2d(..., 'matched')`` rule) and the backward-Euler PID. Its margin (15 dB)
is the paper's "at least 15 dB"; the export verifies it against an assumed W(s)
(:data:`PAPER_W_NUM`, :data:`PAPER_W_DEN`), on which the paper's Q has 19.53 dB.

:func:`paper_smc_results` is an SMC result with the [JMD11] plant numbers
(Table 1 friction, 5 % of 650 N) and layer and gain values that the paper does
not print (assumed, marked below).
"""

from __future__ import annotations

import math

from .adapter import load_design

#: [TMECH12]: Q(s) = 2500 / (s^2 + 70.5 s + 2500), K_P, K_I, K_D, 1 ms (assumed sample time)
PAPER_Q_NUM = (2500.0,)
PAPER_Q_DEN = (1.0, 70.5, 2500.0)
PAPER_PID = {"KP": 5.0, "KI": 25.1, "KD": 0.251}
PAPER_TS_S = 1e-3
#: an uncertainty weight W(s) = 0.2 s / (s + 50) (assumed: [TMECH12] plots |W| but prints no
#: formula): -14 dB at high frequency; the paper's Q meets it by min |W^-1/Q| = 19.53 dB at
#: 40.7 rad/s (numpy on 200001 log-spaced points from 1e-2 to 1e4 rad/s: 19.5315 dB), so the
#: paper's "at least 15 dB" holds against it
PAPER_W_NUM = (0.2, 0.0)
PAPER_W_DEN = (1.0, 50.0)


def matched_second_order(wn2: float, c1: float, ts: float) -> tuple[list[float], list[float]]:
    """Matched c2d of wn2 / (s^2 + c1 s + wn2): poles exp(sT), one zero at z = -1, DC gain 1.

    >>> num, den = matched_second_order(2500.0, 70.5, 1e-3)
    >>> round(sum(num) / sum(den), 12)
    1.0
    """
    disc = c1 * c1 / 4.0 - wn2
    sigma = -c1 / 2.0
    if disc < 0:
        beta = math.sqrt(-disc)
        a1 = -2.0 * math.exp(sigma * ts) * math.cos(beta * ts)
    else:
        r = math.sqrt(disc)
        a1 = -(math.exp((sigma + r) * ts) + math.exp((sigma - r) * ts))
    a2 = math.exp(2.0 * sigma * ts)
    k = (1.0 + a1 + a2) / 2.0
    return [k, k], [1.0, a1, a2]


def pole_placement_pid(kp: float, p1: float = 10.0, p2: float = 10.0, n_spur: float = 6.0,
                       n_worm: float = 10.0) -> dict[str, float]:
    """[TMECH12]'s rule: (K_P + 1/(N_S N_W))/K_D = p1 + p2, K_I/K_D = p1 p2.

    >>> g = pole_placement_pid(5.0)
    >>> round(g["KD"], 4), round(g["KI"], 2)
    (0.2508, 25.08)
    """
    kd = (kp + 1.0 / (n_spur * n_worm)) / (p1 + p2)
    return {"KP": float(kp), "KI": kd * p1 * p2, "KD": kd}


def paper_results(margin_db: float = 15.0, study: str = "tmech12-paper",
                  kp: float | None = None) -> dict:
    """A study-like results dict holding the [TMECH12] torque-loop design (see module doc).

    ``kp`` given: the PID by the paper's pole-placement rule (poles at -10, -10 rad/s)
    with that K_P instead of the paper's K_P = 5. (At 1 kHz with the bench firmware's
    filters, the paper's K_P = 5 loop is unstable in discrete time; K_P = 2 is stable.)
    """
    num, den = matched_second_order(PAPER_Q_DEN[2], PAPER_Q_DEN[1], PAPER_TS_S)
    ts = PAPER_TS_S
    pid = dict(PAPER_PID) if kp is None else pole_placement_pid(kp)
    return {
        "study": study,
        "provenance": {"toolkit_version": "0.1.0", "config_hash": "paper-tmech12"},
        "config": {"actuator": {"params": "kong2012_crsea"},
                   "synthesis": {"q_filter": {"margin_db": 15.0}}},
        "stages": {"synthesis": {"stage": "synthesis", "result": {
            "Q": {"num": list(PAPER_Q_NUM), "den": list(PAPER_Q_DEN)},
            "pid": pid,
            "margin_db": margin_db,
            "weight": {"num": list(PAPER_W_NUM), "den": list(PAPER_W_DEN)},
            "discrete": {"ts": ts, "method": "matched", "Q_num": num, "Q_den": den,
                         "pid": {"ts_s": ts, "KP": pid["KP"], "KI_Ts": pid["KI"] * ts,
                                 "KD_over_Ts": pid["KD"] / ts}},
        }}},
    }


def paper_smc_results(study: str = "jmd11-paper") -> dict:
    """A study-like results dict holding an SMC design on the [JMD11] RSEA.

    Assumed (not printed in [JMD11]): Phi_SW = 3 rad/s, Phi_ST = 12 rad/s, a 0.1 s
    smoothstep transition, lambda = 40 1/s, K = 300 rad/s^2 (of the order the
    Slotine-Li bound gives for +-20 % parameter ranges on the walking trajectory).
    """
    return {
        "study": study,
        "provenance": {"toolkit_version": "0.1.0", "config_hash": "paper-jmd11"},
        "config": {"actuator": {"params": "bae2011_rsea"}},
        "stages": {"smc": {"stage": "smc", "result": {
            "phi_swing": 3.0, "phi_stance": 12.0, "transition_s": 0.1, "shape": "smoothstep",
            "lambda_per_s": 40.0, "K_rad_per_s2": 300.0,
            "stance_grf_fraction": 0.05, "body_weight_N": 650.0,
        }}},
    }


def paper_design(kp: float | None = None):
    """:func:`paper_results` read by :func:`~rsea_design.export.load_design`."""
    return load_design(paper_results(kp=kp))


def paper_smc_design():
    """:func:`paper_smc_results` read by :func:`~rsea_design.export.load_design`."""
    return load_design(paper_smc_results())

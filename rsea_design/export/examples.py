"""Hand-written results from the papers' numbers (for examples, doctests and tests).

:func:`paper_results` is a study results document whose synthesis record is a
:class:`~rsea_design.synthesis.qfilter.TorqueController` with the design of [TMECH12]:
Q(s) = 2500 / (s^2 + 70.5 s + 2500) and K_P = 5, K_D = 0.251, K_I = 25.1,
discretized at 1 ms by the synthesis (pole-zero matching, the MATLAB
``c2d(..., 'matched')`` rule, whose closed form is :func:`matched_second_order`) and the
backward-Euler PID with the filters of the 1 kHz firmware (``default_rig("crsea_1khz")``:
300 rad/s; at 1 kHz the paper's PID is unstable on the ideal worm, which the export's
refusal examples show; the shipped bench runs at 4 kHz, ``default_rig("crsea")``). Its required margin (15 dB)
is the paper's "at least 15 dB"; it is verified against an assumed W(s)
(:data:`PAPER_W_NUM`, :data:`PAPER_W_DEN`), on which the paper's Q has 19.53 dB.

:func:`paper_smc_results` holds an SMC result with the [JMD11] plant numbers
(Table 1 friction, 5 % of 650 N) and layer and gain values that the paper does
not print (assumed, marked below).
"""

from __future__ import annotations

import math

from ..bench.rig import default_rig
from ..params import load_params
from ..document import make_record
from ..smc.config import ControllerSection
from ..smc.design import FixedLayer, SgnResult, SmcDesign
from ..synthesis.closed_loop import PidGains
from ..synthesis.qfilter import TorqueController, design_torque_controller
from .adapter import RESULTS_FORMAT, load_design

#: [TMECH12]: Q(s) = 2500 / (s^2 + 70.5 s + 2500), K_P, K_I, K_D, 1 ms (the earlier assumed
#: sample time, default_rig("crsea_1khz"), whose filters the examples use)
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


def results_doc(study: str, config_hash: str, **stages) -> dict:
    """A results.json document holding the given stage results."""
    return {"format": RESULTS_FORMAT, "study": study,
            "provenance": {"toolkit_version": "0.1.0", "config_hash": config_hash},
            "stages": {name.replace("__", "."): make_record(name.replace("__", "."), "", r)
                       for name, r in stages.items()}}


def paper_controller(kp: float | None = None, ts: float = PAPER_TS_S,
                     margin_db: float = 15.0) -> TorqueController:
    """The [TMECH12] torque controller: the paper's Q(s) and PID, verified against the assumed
    W(s), discretized by the synthesis (:func:`~rsea_design.synthesis.qfilter.design_torque_controller`
    with the 1 kHz firmware's filters, ``default_rig("crsea_1khz")``), for ``kong2012_crsea``."""
    g = dict(PAPER_PID) if kp is None else pole_placement_pid(kp)
    fw = default_rig("crsea_1khz")
    return design_torque_controller((PAPER_W_NUM, PAPER_W_DEN), None,
                                    PidGains(KP=g["KP"], KI=g["KI"], KD=g["KD"]),
                                    use_paper_q=True, margin_db=margin_db, ts=ts,
                                    params=load_params("kong2012_crsea"),
                                    derivative_cutoff_rad_s=fw.derivative_filter_cutoff_rad_s,
                                    accel_filter_cutoff_rad_s=fw.accel_filter_cutoff_rad_s,
                                    accel_filter_damping=fw.accel_filter_damping,
                                    warn_loop=False)    # an example to check, refusals included


def paper_results(margin_db: float = 15.0, study: str = "tmech12-paper",
                  kp: float | None = None) -> dict:
    """A study results dict holding the [TMECH12] torque-loop design (see module doc).

    ``kp`` given: the PID by the paper's pole-placement rule (poles at -10, -10 rad/s)
    with that K_P instead of the paper's K_P = 5. (At 1 kHz with the bench firmware's
    filters, the paper's K_P = 5 loop is unstable in discrete time; K_P = 2 is stable.)
    ``margin_db``: the required margin (the result's ``margin_target_db``).
    """
    tc = paper_controller(kp, margin_db=margin_db)
    return results_doc(study, "paper-tmech12", actuator=tc.params, synthesis=tc)


def paper_smc_design_result() -> SmcDesign:
    """An SMC design on the [JMD11] RSEA (``bae2011_rsea``).

    Assumed (not printed in [JMD11]): Phi_SW = 3 rad/s, Phi_ST = 12 rad/s, a 0.1 s
    smoothstep transition, lambda = 40 1/s, K = 300 rad/s^2 (of the order the
    Slotine-Li bound gives for +-20 % parameter ranges on the walking trajectory); the
    filters, the tanh width and the +-20 % inertia box are the SMC stage's defaults
    (``smc.controller``), the 15 N m limit the RSEA bench's; the metrics are placeholders
    of a design never simulated (0: nothing measured is claimed by them).
    """
    p = load_params("bae2011_rsea")
    ctl = ControllerSection()
    ts = p.sample_time_s
    r_i = ctl.uncertainty.inertia
    zero = {"swing": 0.0, "stance": 0.0}
    return SmcDesign(
        phi_swing=3.0, phi_stance=12.0, transition_s=0.1, rms_error_Nm=zero, chatter_Nm=zero,
        input_chatter_Nm=zero, cost=0.0, cost_form="weighted", chatter_limit_Nm=0.005,
        fixed=FixedLayer(phi=3.0, rms_error_Nm=zero, chatter_Nm=zero, cost=0.0),
        sgn=SgnResult(rms_error_Nm=zero, chatter_Nm=zero, input_chatter_Nm=zero), pareto=(),
        dense_grid_best_cost=0.0, n_candidates=0, lambda_per_s=40.0, K_rad_s2=300.0,
        eta_rad_s2=ctl.eta_rad_s2, sample_time_s=ts, stance_grf_fraction=0.05,
        body_weight_N=650.0, params=p.name, gait_file="", n_strides=0, duration_s=0.0,
        desired_method="profile", trace={},
        model=(p.friction_a1_Nm, p.friction_a2_Nm, p.friction_a3_Nm_s_per_rad, p.inertia_kg_m2,
               p.spring_k_Nm_per_rad),
        inertia_hat_kg_m2=p.inertia_kg_m2 * math.sqrt((1.0 - r_i) * (1.0 + r_i)),
        speed_filter_a=math.exp(-2 * math.pi * ctl.speed_filter_hz * ts),
        knee_accel_filter_a=math.exp(-2 * math.pi * ctl.knee_accel_filter_hz * ts),
        sign_width_rad_s=ctl.sign_width_rad_s, shape="smoothstep", torque_limit_Nm=15.0,
        param_set=p)


def paper_smc_results(study: str = "jmd11-paper") -> dict:
    """A study results dict holding :func:`paper_smc_design_result`."""
    sd = paper_smc_design_result()
    return results_doc(study, "paper-jmd11", actuator=sd.param_set, smc=sd)


def paper_design(kp: float | None = None):
    """:func:`paper_results` read by :func:`~rsea_design.export.load_design`."""
    return load_design(paper_results(kp=kp))

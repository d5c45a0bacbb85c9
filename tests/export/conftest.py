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

import dataclasses
import shutil

import pytest

from rsea_design.export.examples import paper_controller, paper_smc_results, results_doc


def synthesis_results(kp: float | None = 2.0, margin_db: float = 15.0, ts: float = 1e-3) -> dict:
    """A study results dict whose synthesis record is a TorqueController made by the synthesis
    API (the paper's Q(s), W(s) = 0.2 s/(s + 50) assumed: examples.PAPER_W_NUM/DEN, on which
    the paper's Q has 19.53 dB), with the actuator record of kong2012_crsea."""
    tc = paper_controller(kp, ts=ts)
    # the stored margin (a synthesis on FRF points may state less than the 19.53 dB on W)
    tc = dataclasses.replace(tc, margin_db=margin_db)
    return results_doc("export-test", "0123abcd", actuator=tc.params, synthesis=tc)


def plant_record(mu: float, mu_range, source: str = "identified: from the effective inertia (test)"):
    """A study's plant stage record (the verification plant's worm friction and its range)."""
    from rsea_design.analysis.plant import WormPlant
    from rsea_design.document import make_record

    nan = float("nan")
    return make_record("plant", "", WormPlant(
        worm_friction_mu=mu, worm_friction_mu_low=nan, worm_friction_mu_high=nan,
        worm_amplification=nan, effective_inertia_kg_m2=nan, stderr_effective_inertia_kg_m2=nan,
        ideal_effective_inertia_kg_m2=nan, identified=True, source=source,
        mu_range=tuple(mu_range), mu_range_source="test"))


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

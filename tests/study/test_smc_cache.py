"""Changing one SMC setting re-runs only the SMC stage (and what follows), never identification.

The runner's own record of which stages ran (StudyRun.ran / .cached) is the counter.
"""

from pathlib import Path

import yaml

import pytest

from rsea_design.study.runner import run_study

ROOT = Path(__file__).resolve().parents[2]


def _study(d, chatter_limit=0.003, method="regression", log=None):
    data = {
        "name": "smc-cache", "actuator": {"type": "rsea", "params": "bae2011_rsea"},
        "identify": {"friction": {"log": str(log or ROOT / "data/logs/friction.csv"), "method": method}},
        "smc": {
            "gait": {"file": str(ROOT / "data/real/gait/gaitprint/healthy_young.csv"),
                     "duration_s": 4.0, "skip_s": 0.5},
            "cost": {"form": "constrained", "chatter_limit_Nm": chatter_limit},
            # a tiny search: this test is about caching, not about the optimum
            "optimizer": {"grid_phi": 2, "grid_transition": 1, "max_evaluations": 2,
                          "verify_grid_phi": 2, "verify_grid_transition": 1, "pareto_points": 2}},
        "report": {"formats": ["png"]}}
    p = d / "study.yaml"
    p.write_text(yaml.safe_dump(data, sort_keys=False), encoding="utf-8")
    return p


def test_one_smc_setting_reruns_only_smc(tmp_path):
    out = tmp_path / "out"
    first = run_study(_study(tmp_path), out, quiet=True)
    assert first.ran == ["actuator", "identify.friction", "smc", "smc.evaluation"]
    again = run_study(_study(tmp_path), out, quiet=True)
    assert again.ran == [] and again.cached == ["actuator", "identify.friction", "smc",
                                                "smc.evaluation"]
    changed = run_study(_study(tmp_path, chatter_limit=0.004), out, quiet=True)
    # the evaluation of the design depends on it: it reruns with it
    assert changed.ran == ["smc", "smc.evaluation"]
    assert changed.cached == ["actuator", "identify.friction"]
    assert changed.results["smc"].chatter_limit_Nm == 0.004
    # the SMC model used the identified friction ([JMD11] Table 1 is the bench's truth)
    fit = changed.results["identify.friction"]
    assert abs(fit.a1_Nm - 1.509) < 0.03 * 1.509


@pytest.mark.slow
def test_same_identified_result_does_not_rerun_smc(tmp_path):
    # the friction log gets a new comment line: its hash changes, so identification re-runs,
    # but the fit is the same, so the SMC (keyed by the fit's hash) stays cached
    log = tmp_path / "friction.csv"
    log.write_text((ROOT / "data/logs/friction.csv").read_text())
    out = tmp_path / "out"
    run_study(_study(tmp_path, log=log), out, quiet=True)
    log.write_text("# note: copied for a test\n" + log.read_text())
    r = run_study(_study(tmp_path, log=log), out, quiet=True)
    # the SMC and its evaluation on the walk are both keyed by the fit, not the log's bytes
    assert r.ran == ["identify.friction"] and r.cached == ["actuator", "smc", "smc.evaluation"]

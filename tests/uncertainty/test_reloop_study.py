"""The study's synthesis designs against the FRFs and W of the loop it will flash
(study.stages._designed_loop): unchanged when the designed PID is the measurement's, re-looped
and W fitted again when it is not, a stated measurement controller used and a disagreeing record
named."""

from __future__ import annotations

import warnings
from pathlib import Path

import pytest

from rsea_design.study import stages as S
from rsea_design.study.schema import validate_study

ROOT = Path(__file__).resolve().parents[2]
LOGS = [str(ROOT / "data/logs" / f"closed_loop_frf_{a}Nm.csv") for a in ("0.2", "0.6")]


def _study(pid, measured_with=None):
    frf = {"logs": LOGS}
    if measured_with is not None:
        frf["measured_with"] = measured_with
    raw = {"name": "reloop", "actuator": {"type": "crsea", "params": "kong2012_crsea"},
           "identify": {"frf": frf}, "uncertainty": {"nominal": 1, "order": 2},
           "synthesis": {"pid": {"method": "fixed", "kp": pid[0], "ki_per_s": pid[1], "kd_s": pid[2]},
                         "q_filter": {"order": 2, "margin_db": 15.0, "starts": 1},
                         "discretization": {"sample_time_s": 0.00025}}}
    cfg = validate_study(raw, ROOT / "studies" / "reloop.yaml")
    up = S.run_stages(cfg, ROOT / "studies" / "reloop.yaml", ["actuator", "identify.frf", "uncertainty"])
    with warnings.catch_warnings(record=True) as caught:
        warnings.simplefilter("always")
        ctl = S.run_stages(cfg, ROOT / "studies" / "reloop.yaml", ["synthesis"], up)["synthesis"]
    return up["uncertainty"], ctl, [str(w.message) for w in caught]


@pytest.mark.slow
def test_the_measurement_pid_keeps_w_and_the_frfs():
    # the shipped logs record K_P 5, K_I 25.1, K_D 0.251 (the parameter set's): designing that
    # very PID re-loops nothing, and the synthesis's W is the uncertainty stage's, coefficient
    # for coefficient
    unc, ctl, warns = _study((5.0, 25.1, 0.251))
    assert tuple(ctl.weight_num) == tuple(unc.num) and tuple(ctl.weight_den) == tuple(unc.den)
    assert not any("re-looped" in d for d in ctl.diagnostics)
    assert not any("FRF controller" in w for w in warns)


@pytest.mark.slow
def test_another_pid_is_designed_on_its_own_loop_and_a_disagreeing_statement_is_named():
    unc, ctl, warns = _study((3.0, 15.0, 0.2), measured_with={"kp": 5.0, "ki_per_s": 25.1,
                                                               "kd_s": 0.2})
    notes = [d for d in ctl.diagnostics if "re-looped" in d]
    assert len(notes) >= 2 and "W(s) fitted again" in ctl.diagnostics[-1]
    assert tuple(ctl.weight_num) != tuple(unc.num)
    # the logs record K_D 0.251, the study states 0.2: named, and the statement used
    assert any(w.startswith("FRF controller mismatch") and "kd_s 0.251 -> 0.2" in w for w in warns)
    assert ctl.margin_db >= 15.0 - 0.01

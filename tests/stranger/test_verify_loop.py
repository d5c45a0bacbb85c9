"""``export --verify`` checks the loop as well as the arithmetic (issue 22).

Thresholds (rsea_design/export/verify.py): the command at the torque limit more than 5 % of a
closed-loop run is refused (the study's SMC evaluation uses the same 5 %); a loop whose output
still moves more than max(0.02 N m, 4 encoder quanta of torque) peak-to-peak 0.5 s after the input
stopped is refused (a limit cycle); a knee-fixed run whose RMS error is above 2 x the linear
sampled loop's prediction (and above 0.02 N m) is a warning.
"""

from __future__ import annotations

import dataclasses
import json

import pytest

from rsea_design.cli import main
from rsea_design.errors import ExportError
from rsea_design.export import export_design, load_design, verify_design
from rsea_design.export.examples import paper_design, paper_results
from rsea_design.export.verify import (SATURATION_REFUSE_FRACTION, TRACKING_WARN_RATIO,
                                       settle_check, sine_trajectory, walking_trajectory)


def _short(design, s: float = 3.0):
    """The built-in sine and walk, shortened (the C runs them, and the loop checks judge them)."""
    return [sine_trajectory(design, s), walking_trajectory(design, s)]


@pytest.fixture(scope="module")
def report():
    d = paper_design(kp=2.0)
    runs = _short(d)
    return verify_design(d, "double", runs, loop_runs=runs)


def test_a_stable_design_passes_the_loop_checks(report):
    assert report.passed and report.loop_passed and not report.loop_refusals
    names = [c.name for c in report.loop]
    assert names == ["sine", "walking"]
    sine, walk = report.loop
    assert sine.saturated_fraction == 0.0 and walk.saturated_fraction < SATURATION_REFUSE_FRACTION
    # the knee-fixed sine tracks as the linear sampled loop predicts (measured 4.4e-4 against
    # 3.1e-4 N m: quantization and friction of the model make up the rest)
    assert sine.knee_fixed and not walk.knee_fixed
    assert sine.error_ratio < TRACKING_WARN_RATIO and not sine.warnings
    assert report.settle.settles and report.settle.tail_peak_to_peak_Nm < report.settle.threshold_Nm
    assert "settles" in report.table() and "closed loop on the actuator model" in report.table()


def test_a_design_at_its_limit_the_whole_walk_is_refused(tmp_path):
    doc = paper_results(kp=2.0)
    # the motor limit of the set cut to 0.005 N m: the feed-forward alone (1/(N_S N_W) = 1/60 of
    # the 1 N m walk) needs more, so the command sits at the limit
    d = load_design(doc)
    low = dataclasses.replace(d, torque_limit_Nm=0.005)
    runs = _short(low)
    rep = verify_design(low, "double", runs, loop_runs=runs)
    assert all(t.passed for t in rep.trajectories)           # the arithmetic is right ...
    assert not rep.loop_passed and not rep.passed             # ... the loop is not
    walk = {c.name: c for c in rep.loop}["walking"]
    assert walk.saturated_fraction > 0.5 and not walk.passed
    assert any("torque limit" in r and "'walking'" in r for r in rep.loop_refusals)
    assert rep.failure().startswith("--verify: the command sits at the torque limit")


def test_settle_check_sees_a_limit_cycle():
    # the paper's K_P = 5 at 1 kHz: unstable sampled loop on the ideal worm (|z| = 1.136,
    # tests/export/test_refusals.py); export refuses it before --verify, the settle run sees it too
    st = settle_check(paper_design())
    assert not st.settles and st.tail_peak_to_peak_Nm > 4 * st.threshold_Nm   # 0.148 vs 0.028
    assert st.tail_peak_hz > 50.0                                              # 124 Hz


@pytest.mark.slow
def test_cli_json_keeps_its_keys_and_adds_the_loop(tmp_path, capsys):
    res = tmp_path / "results.json"
    res.write_text(json.dumps(paper_results(kp=2.0)))
    assert main(["export", str(res), "--header", str(tmp_path / "g.h"), "--precision", "double",
                 "--verify", "--json"]) == 0
    out = json.loads(capsys.readouterr().out)
    v = out["verify"]
    for key in ("precision", "compiler", "flags", "trajectories", "passed"):
        assert key in v
    assert v["loop_passed"] is True and [c["name"] for c in v["loop"]] == ["sine", "walking"]
    assert set(v["settle"]) >= {"tail_peak_to_peak_Nm", "threshold_Nm", "settles", "overshoot"}


@pytest.mark.slow
def test_export_refuses_a_saturated_design(tmp_path):
    d = dataclasses.replace(load_design(paper_results(kp=2.0)), torque_limit_Nm=0.005)
    runs = _short(d, 2.0)
    with pytest.raises(ExportError, match=r"--verify: the command sits at the torque limit"):
        export_design(d, tmp_path / "g.h", None, "double", True, runs)
    assert not (tmp_path / "g.h").exists()


def test_report_round_trips_through_json(report):
    again = type(report).from_dict(json.loads(json.dumps(report.to_dict())))
    assert again == report and again.settle == report.settle and again.loop == report.loop

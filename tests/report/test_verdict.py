"""The one verdict of a study (rsea_design.report.verdict): each check's rule on results made to
pass or fail it, the warnings ranked, and the verdict in results.json, StudyRun, the report and
the CLI's last line of a small study."""

import json
import math
from types import SimpleNamespace as NS

import numpy as np
import pytest
import yaml

from rsea_design.analysis.margins import DEFAULT_TARGETS, LoopMargins, MarginTargets
from rsea_design.io import write_frf
from rsea_design.report.verdict import (MONTE_CARLO_CARE_FRACTION, RANKS, Verdict,
                                        study_verdict)


def _margins(gain, phase, delay, peak):
    return LoopMargins(gain, math.nan, phase, math.nan, delay, peak, math.nan)


def _check(stable=True, margins=None, targets=None):
    return NS(nominal_stable=stable, all_stable=stable, nominal_max_pole_abs=0.99 if stable else 1.02,
              nominal_mu=0.0, stable_mu_min=0.0, stable_mu_max=0.1,
              worst_margins=margins or _margins(10.0, 45.0, 2.0, 4.0),
              margin_targets=targets or MarginTargets())


def _ctl(margin=15.0, target=15.0, frf=16.0, order=3):
    return NS(margin_db=margin, margin_target_db=target, order=order,
              verification=NS(margin_frf_db=frf))


def _mc(ok, n=200):
    return NS(n_samples=n, n_stable=ok, ranges={"mu": [0.0, 0.1]})


def _export(notes=()):
    return NS(check=NS(notes=tuple(notes)))


def _doc(**stage_warnings):
    return {"stages": {k.replace("__", "."): {"warnings": list(v)} for k, v in stage_warnings.items()}}


def _good():
    return {"synthesis": _ctl(), "discrete_check": _check(), "analysis": _mc(200), "export": _export()}


def test_every_check_passed_is_ready_to_flash():
    v = study_verdict(_doc(), _good())
    assert v.verdict == "ready to flash" and v.reasons == ()
    assert {c.outcome for c in v.checks} == {"pass"}
    assert v.line() == "verdict: ready to flash"
    assert Verdict.from_json(v.to_json()) == v          # written in results.json as it is


def test_each_failing_check_stops_the_design():
    cases = {
        "sampled loop": {"discrete_check": _check(stable=False)},
        # short of the study's own targets (here: the defaults)
        "sampled-loop margins": {"discrete_check": _check(margins=_margins(5.0, 45.0, 2.0, 4.0))},
        "robust margin": {"synthesis": _ctl(margin=14.0)},
        "Monte Carlo": {"analysis": _mc(100)},
    }
    for name, change in cases.items():
        v = study_verdict(_doc(), {**_good(), **change})
        assert v.verdict == "do not flash", name
        assert [c.name for c in v.checks if c.outcome == "stop"] == [name]
        assert len(v.reasons) == 1 and v.line().startswith("verdict: do not flash: ")
    # the reasons: every check that did not pass, worst first
    drive = "DriveWarning: drive of 'x': assumed, not stated: sample_time_s = 0.001 (why)"
    v = study_verdict(_doc(actuator=[drive]), {**_good(), "synthesis": _ctl(margin=14.0)})
    assert v.verdict == "do not flash" and len(v.reasons) == 2 and "robust" in v.reasons[0]
    refused = study_verdict({**_doc(), "export_refused": "ExportError: unstable"}, _good())
    assert refused.verdict == "do not flash" and "export refused" in refused.reasons[0]
    # the robust margin pointwise from the FRFs counts too
    assert study_verdict(_doc(), {**_good(), "synthesis": _ctl(frf=12.0)}).verdict == "do not flash"


def test_care_for_lowered_targets_a_few_unstable_samples_an_assumed_drive():
    # the kong study's lowered targets: met, but short of the toolkit's defaults
    low = MarginTargets(0.1, 2.0, 3.0, 25.0)
    v = study_verdict(_doc(), {**_good(),
                               "discrete_check": _check(margins=_margins(2.16, 3.8, 0.12, 24.1), targets=low)})
    assert v.verdict == "flash with care"
    assert "short of the defaults" in v.reasons[0]
    assert f"(>= {DEFAULT_TARGETS['gain_margin_db']:g})" in v.reasons[0]
    # Monte Carlo: all but a few stable is care; below the care fraction, stop
    n_care = math.ceil(200 * MONTE_CARLO_CARE_FRACTION)
    assert study_verdict(_doc(), {**_good(), "analysis": _mc(n_care)}).verdict == "flash with care"
    assert study_verdict(_doc(), {**_good(), "analysis": _mc(n_care - 1)}).verdict == "do not flash"
    drive = "DriveWarning: drive of 'x': assumed, not stated: sample_time_s = 0.001, delay_samples = 1 (why)"
    v = study_verdict(_doc(actuator=[drive]), _good())
    assert v.verdict == "flash with care" and "sample_time_s, delay_samples" in v.reasons[0]
    # every care reason is listed, one a check
    both = study_verdict(_doc(actuator=[drive]), {**_good(), "analysis": _mc(199)})
    assert len(both.reasons) == 2


def test_saturation_of_the_design_walk_stops_of_a_held_out_walk_asks_for_care():
    def ev(*fractions):
        trials = [NS(role=r, saturated_fraction=f) for r, f in zip(("design", "held_out"), fractions)]
        return NS(trials=trials, saturation_warn_fraction=0.05,
                  saturated=lambda: [t for t in trials if t.saturated_fraction > 0.05])
    base = {"smc": NS(), "export": _export()}
    assert study_verdict(_doc(), {**base, "smc.evaluation": ev(0.0, 0.01)}).verdict == "ready to flash"
    assert study_verdict(_doc(), {**base, "smc.evaluation": ev(0.0, 0.2)}).verdict == "flash with care"
    assert study_verdict(_doc(), {**base, "smc.evaluation": ev(0.2, 0.0)}).verdict == "do not flash"
    # no controller at all: nothing to flash
    assert study_verdict(_doc(), {}).verdict == "do not flash"


def test_warnings_ranked_verdict_first_discarded_candidates_last():
    doc = _doc(plant=["PlantWarning: effective inertia 0.256 % above I_E; the checks use this mu"],
               synthesis=["QBoundWarning: order 2: the peak cap on |Q| is active",
                          "QBoundWarning: order 3: the peak cap on |Q| is active"],
               analysis=["DesignWarning: Monte Carlo: 195/200 samples stable"])
    v = study_verdict(doc, {**_good(), "analysis": _mc(195)})
    ranks = [(w.stage, w.rank) for w in v.warnings]
    assert ranks == [("analysis", RANKS[0]), ("synthesis", RANKS[1]), ("plant", RANKS[2]),
                     ("synthesis", RANKS[3])]
    assert "order 2" in v.warnings[-1].text       # the order not chosen (3): a discarded candidate
    # all stable: the same Monte Carlo warning no longer changes the verdict
    v = study_verdict(_doc(analysis=["DesignWarning: Monte Carlo: ..."]), _good())
    assert v.warnings[0].rank == RANKS[1]


@pytest.mark.slow       # a synthesis, about 50 s on 2 cores
def test_a_study_has_its_verdict_in_results_json_studyrun_report_and_cli(tmp_path, capsys):
    from rsea_design.cli import main
    from rsea_design.uncertainty.synthetic import tmech12_closed_loop_frfs

    for i, f in enumerate(tmech12_closed_loop_frfs(np.logspace(0, 2.7, 30))):
        write_frf(tmp_path / f"g{i}.csv", f)
    study = tmp_path / "study.yaml"
    study.write_text(yaml.safe_dump({
        "name": "verdict", "actuator": {"params": "kong2012_crsea"},
        "uncertainty": {"frfs": [f"g{i}.csv" for i in range(5)], "order": 2},
        "synthesis": {"q_filter": {"order": 2, "margin_db": 15}}, "report": {"figures": False}}),
        encoding="utf-8")
    out = tmp_path / "out"
    assert main(["run", str(study), "--out", str(out), "--quiet"]) == 0
    last = capsys.readouterr().out.strip().splitlines()[-1]
    doc = json.loads((out / "results.json").read_text())
    v = Verdict.from_dict(doc["verdict"])
    assert last == v.line() and v.verdict in last
    html = (out / "report.html").read_text()
    # the report opens on it: the verdict is the first section after the title
    assert html.index('id="verdict"') < html.index('id="design"') < html.index('id="contents"')
    assert f"Verdict: {v.verdict}" in html
    from rsea_design.study.runner import run_study

    run = run_study(study, out, quiet=True)
    assert (run.verdict, run.reasons, run.warnings) == (v.verdict, v.reasons, v.warnings)

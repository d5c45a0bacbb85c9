"""Margins of the sampled loop that will run (issue 22): closed forms, the exact fractional
delay, the export's refusal, the Python API's DesignWarning, the study and ``synthesize`` on
the same drive."""

from __future__ import annotations

import dataclasses
import json
import math
import warnings
from pathlib import Path

import control
import pytest
import yaml

from rsea_design.analysis.discrete import bench_rig, discrete_check, discrete_loop
from rsea_design.analysis.margins import MarginTargets, loop_margins, shortfall_lines
from rsea_design.cli import main
from rsea_design.controller.linear import max_pole_modulus
from rsea_design.errors import DesignWarning, DriveWarning, ExportError
from rsea_design.export import check_design
from rsea_design.export.examples import paper_design
from rsea_design.params import load_params
from rsea_design.study.runner import load_results, run_study
from rsea_design.study.schema import PidSection, load_study
from rsea_design.study.stages import run_actuator, study_params
from rsea_design.synthesis.qfilter import design_torque_controller

P = load_params("kong2012_crsea")
W_JSON = Path(__file__).resolve().parents[1] / "io" / "data" / "W.json"
W1 = ([0.005, 0.0], [0.002, 1.0])          # a first-order weight (the paper's Q is only verified)


@pytest.mark.parametrize("a, n", [(0.5, 1), (0.3, 2), (0.8, 1), (0.1, 3)])
def test_margins_of_a_sampled_integrator_with_delay_closed_form(a, n):
    # L(z) = a z^-n / (z - 1), T = 1 ms: |L| = a / (2 sin(w T/2)), angle L = -pi/2 - wT/2 - n wT,
    # so w_c T = 2 asin(a/2), PM = pi/2 - (n + 1/2) w_c T, delay margin PM / (w_c T) samples,
    # phase crossover w_p T = (pi/2)/(n + 1/2), GM = 2 sin(w_p T / 2) / a
    ts = 1e-3
    loop = control.tf([a], [1.0, -1.0] + [0.0] * n, ts)
    m = loop_margins(loop)
    wc = 2 * math.asin(a / 2)
    pm = math.pi / 2 - (n + 0.5) * wc
    wp = (math.pi / 2) / (n + 0.5)
    assert m.phase_margin_deg == pytest.approx(math.degrees(pm), abs=1e-6)
    assert m.gain_crossover_rad_s == pytest.approx(wc / ts, rel=1e-8)
    assert m.delay_margin_samples == pytest.approx(pm / wc, rel=1e-7)
    assert m.gain_margin_db == pytest.approx(20 * math.log10(2 * math.sin(wp / 2) / a), abs=1e-6)
    # python-control's stability_margins on the same discrete loop agrees (an independent tool)
    gm, pm_c, _, _, wgc, _ = control.stability_margins(loop)
    assert m.phase_margin_deg == pytest.approx(pm_c, abs=1e-6)
    assert m.gain_margin_db == pytest.approx(20 * math.log10(gm), abs=1e-6)
    assert m.gain_crossover_rad_s == pytest.approx(wgc, rel=1e-6)


def test_delay_margin_is_the_extra_delay_that_destabilizes_the_exact_sampled_loop():
    # the paper's PID on the kong bench's drive with one sample of delay stated and c_I = 0.5:
    # the frequency-domain delay margin d predicts instability of the exact loop (ZOH with a
    # fractional input delay) between (1 - 5 %) d and (1 + 5 %) d of extra delay
    pid = (0.5, 5.0, 0.01)
    drive = P.with_drive("test", delay_samples=1.0).drive
    rig = bench_rig(2.5e-4, drive=drive)
    from rsea_design.analysis.discrete import loop_margins_at
    m = loop_margins_at(P, rig, pid, mu=0.0, ie_scale=0.5)
    d = m.delay_margin_samples
    assert 0.1 < d < 20
    for extra, stable in ((0.95 * d, True), (1.05 * d, False)):
        r = dataclasses.replace(rig, delay_samples=1.0 + extra)
        assert (max_pole_modulus(discrete_loop(P, r, pid, mu=0.0, ie_scale=0.5)) < 1) is stable


def test_discrete_check_reports_margins_and_shortfalls_with_remedies():
    rig = bench_rig(2.5e-4, drive=P.drive)
    chk = discrete_check(P, rig, (5.0, 25.08, 0.2508), mu_range=(0.0, 0.1), n_mu=3,
                         targets=MarginTargets())
    assert chk.nominal_stable and not chk.meets_margin_targets
    # the paper's PID on the bench's drive: delay margin 0.12 samples, GM 2.1 dB, PM 3.7 deg,
    # peak sensitivity 24 dB (these numbers are this check's, recorded in the study's comment)
    assert chk.worst_margins.delay_margin_samples == pytest.approx(0.12, abs=0.02)
    assert chk.worst_margins.gain_margin_db == pytest.approx(2.1, abs=0.2)
    assert len(chk.margin_shortfalls) == 4
    assert "delay margin 0.12" in chk.margin_shortfalls[0]
    assert "drive.delay_samples" in chk.margin_shortfalls[0]
    lowered = MarginTargets(0.1, 2.0, 3.0, 25.0)      # the shipped kong study's
    assert discrete_check(P, rig, (5.0, 25.08, 0.2508), mu_range=(0.0, 0.1), n_mu=3,
                          targets=lowered).meets_margin_targets
    assert type(chk).from_json(chk.to_json()) == chk


def test_export_refuses_a_loop_below_the_recorded_targets_in_one_line():
    # K_P = 2 by pole placement at 1 kHz (stable on the ideal worm, delay margin 0.17 samples)
    # on a drive with half a sample of delay and a 50 us current loop
    d = dataclasses.replace(paper_design(kp=2.0), plant_nonidealities_source="test",
                            plant_current_lag_s=5e-5, plant_delay_samples=0.05,
                            target_delay_margin_samples=1.0, target_gain_margin_db=6.0,
                            target_phase_margin_deg=30.0, target_peak_sensitivity_db=6.0)
    with pytest.raises(ExportError) as err:
        check_design(d)
    msg = str(err.value)
    assert "\n" not in msg and "target" in msg and "margin" in msg
    assert "delay 0.05 samples" in msg         # the drive it was checked on
    # the same design with the targets it meets passes, and reports its margins
    ok = check_design(dataclasses.replace(d, target_delay_margin_samples=0.0, target_gain_margin_db=0.0,
                                          target_phase_margin_deg=0.0, target_peak_sensitivity_db=40.0))
    assert ok.margins is not None and math.isfinite(ok.margins.delay_margin_samples)


def test_design_torque_controller_warns_at_the_callers_line():
    # the tutorial's call at 1 kHz: the paper's PID on kong2012_crsea's drive is unstable
    # (|z| = 1.2 to 1.3, issue 22) and the API says so where the user called it
    with warnings.catch_warnings(record=True) as caught:
        warnings.simplefilter("always")
        design_torque_controller(W1, None, None, use_paper_q=True, ts=1e-3)
    hits = [w for w in caught if issubclass(w.category, DesignWarning)]
    assert hits and "UNSTABLE" in str(hits[0].message)
    assert hits[0].filename == __file__
    # warn_loop=False (the study checks its own plant) is silent
    with warnings.catch_warnings(record=True) as caught:
        warnings.simplefilter("always")
        design_torque_controller(W1, None, None, use_paper_q=True, ts=1e-3, warn_loop=False)
    assert not [w for w in caught if issubclass(w.category, DesignWarning)]


def test_margin_lines_name_value_target_and_remedy():
    from rsea_design.analysis.margins import LoopMargins
    line = shortfall_lines(LoopMargins(8.0, 1.0, 45.0, 1.0, 0.4, 4.0, 1.0), MarginTargets(), "here")
    assert line == [line[0]] and line[0].startswith("delay margin 0.4 samples at here is below the "
                                                    "target 1 samples")


def _study(tmp_path: Path, extra: dict) -> Path:
    s = {"name": "drive_study", "actuator": {"type": "crsea", "params": "kong2012_crsea"},
         "synthesis": {"uncertainty": str(W_JSON), "pid": {"method": "poles", "kp": 2.0},
                       "q_filter": {"source": "paper"}, "compare_paper_q": False,
                       "discretization": {"sample_time_s": 2.5e-4}}}
    for k, v in extra.items():
        s[k] = {**s.get(k, {}), **v}
    p = tmp_path / "s.yaml"
    p.write_text(yaml.safe_dump(s), encoding="utf-8")
    return p


def test_study_key_states_the_drive_for_one_run(tmp_path):
    cfg = load_study(_study(tmp_path, {"actuator": {"drive": {"delay_samples": 1, "current_lag_s": 2e-4}}}))
    p = study_params(cfg.actuator)
    assert (p.drive.delay_samples, p.drive.current_lag_s) == (1.0, 2e-4)
    assert p.drive.provenance["delay_samples"] == "stated: study key actuator.drive.delay_samples"
    with pytest.warns(DriveWarning, match="assumed, not stated"):
        run_actuator(cfg.actuator)
    with pytest.raises(ValueError, match="inertia_compensation"):
        PidSection(method="poles", inertia_compensation="optimize")
    assert PidSection(inertia_compensation=0.5).inertia_compensation == 0.5
    with pytest.raises(ValueError):
        PidSection(inertia_compensation=1.5)


def test_synthesize_and_the_study_give_the_same_design_on_the_same_drive(tmp_path, capsys):
    # the same inputs (W, the paper's Q, K_P = 2 by pole placement, c_I = 0.5) on the same drive
    # (one sample of delay, 0.2 ms, stated for the run): the same PID, Q(z), c_I, sampled-loop
    # grid (11 points) and margins, exactly (one code path)
    path = _study(tmp_path, {"actuator": {"drive": {"delay_samples": 1, "current_lag_s": 2e-4}}})
    raw = yaml.safe_load(path.read_text())
    raw["synthesis"]["pid"]["inertia_compensation"] = 0.5
    path.write_text(yaml.safe_dump(raw))
    run_study(path, tmp_path / "out", quiet=True)
    _, res = load_results(tmp_path / "out")
    st_chk = res["discrete_check"]
    st_ctl = res["synthesis"]
    assert main(["synthesize", "--uncertainty", str(W_JSON), "--paper-q", "--kp", "2",
                 "--ts", "0.00025", "--inertia-compensation", "0.5", "--delay-samples", "1",
                 "--current-lag", "2e-4", "--json"]) in (0, None)
    cli = json.loads(capsys.readouterr().out)
    assert cli["pid"] == {"KP": st_ctl.pid.KP, "KI": st_ctl.pid.KI, "KD": st_ctl.pid.KD}
    assert cli["inertia_compensation"] == st_ctl.discrete.inertia_compensation == 0.5
    # the CLI's Q_sos: the firmware's five numbers; the result's q_sos: SciPy's six (a0 = 1)
    assert [[*s[:3], 1.0, *s[3:]] for s in cli["discrete"]["Q_sos"]] == \
        [list(s) for s in st_ctl.discrete.q_sos]
    assert cli["discrete_check"]["mu_grid"] == list(st_chk.mu_grid)
    assert cli["discrete_check"]["max_pole_abs"] == list(st_chk.max_pole_abs)
    assert cli["discrete_check"]["delay_samples"] == st_chk.delay_samples == 1.0
    assert cli["margins"]["worst"] == st_chk.worst_margins.to_dict()
    assert cli["drive"]["delay_samples"] == 1.0

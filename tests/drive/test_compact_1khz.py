"""Issue 22's new user: a 1 kHz compact RSEA (worm 30, spur 4, k = 25 N m/rad, I_E = 6.2e-5
kg m^2; tests/drive/data/compact1khz.yaml) whose drive applies the command one sample late.

With nothing stated about the drive, the conservative default (one sample, 0.2 ms) is what the
loop is checked and designed on; the PID the issue's user got for a zero-delay drive is refused
on it by name; ``pid: optimize`` designs a loop that is stable on it with the target delay
margin, the same with the delay stated as measured."""

from __future__ import annotations

from pathlib import Path

import pytest
import yaml

from rsea_design.analysis.discrete import bench_rig, discrete_check
from rsea_design.params import load_params
from rsea_design.study.schema import DiscretizationSection, PidSection
from rsea_design.study.stages import design_pid_and_ci, firmware_filters, margin_targets

SET = Path(__file__).resolve().parent / "data" / "compact1khz.yaml"
MU = (0.0, 0.1)            # the ideal worm and 0.1 up (the plant stage's default span)


def _check(p, pid, c_i, n_mu=11):
    wd, wa = firmware_filters(DiscretizationSection(), p.drive.sample_time_s, p.drive)
    rig = bench_rig(p.drive.sample_time_s, wd, wa, drive=p.drive)
    return discrete_check(p, rig, pid, mu_range=MU, n_mu=n_mu, ie_scale=c_i, nominal_mu=0.0,
                          targets=margin_targets(None))


def test_nothing_stated_is_one_sample_of_delay():
    p = load_params(SET)
    assert p.drive.sample_time_s == 1e-3
    assert p.drive.delay_samples == 1.0 and p.drive.is_assumed("delay_samples")
    assert p.drive.current_lag_s == 2e-4 and p.drive.is_assumed("current_lag_s")


def test_the_issues_pid_is_refused_on_the_default_drive_naming_the_delay():
    # issue 22: `pid: optimize` on the toolkit's own zero-delay drive gave K_P 0.479, K_I 10.9,
    # K_D 0.0111 with c_I = 1, which limit-cycled on the user's one-sample drive
    p = load_params(SET)
    chk = _check(p, (0.479, 10.9, 0.0111), 1.0, n_mu=3)
    assert not chk.meets_margin_targets
    assert chk.delay_samples == 1.0
    text = " ".join(chk.margin_shortfalls)
    if chk.nominal_stable:
        assert "delay margin" in text and "drive.delay_samples" in text


@pytest.mark.slow
def test_optimize_designs_for_the_delay_stated_or_assumed(tmp_path):
    """c_I = 0 (what ``inertia_compensation: optimize`` chose on this drive: c_I = 1 leaves no
    gain margin with a sample of delay) keeps the test to one optimization per drive."""
    p = load_params(SET)
    sec = PidSection(method="optimize", inertia_compensation=0.0)
    pid, c_i = design_pid_and_ci(sec, p, None, 0.0, None, MU)
    chk = _check(p, pid, c_i)
    assert chk.nominal_stable and chk.all_stable
    assert chk.worst_margins.delay_margin_samples >= 1.0          # the default target
    assert chk.meets_margin_targets, chk.margin_shortfalls
    # the delay stated (measured) in the parameter set: the same drive values, the same design
    raw = yaml.safe_load(SET.read_text(encoding="utf-8"))
    raw["drive"] = {"delay_samples": {"value": 1, "unit": "samples", "measured": "scope: ADC to PWM"},
                    "current_lag_s": {"value": 2e-4, "unit": "s", "datasheet": "amplifier 800 Hz"}}
    stated = tmp_path / "stated.yaml"
    stated.write_text(yaml.safe_dump(raw), encoding="utf-8")
    q = load_params(stated)
    assert not q.drive.is_assumed("delay_samples")
    assert design_pid_and_ci(sec, q, None, 0.0, None, MU) == (pid, c_i)

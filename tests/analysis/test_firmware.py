"""The sampled-loop check, the Monte Carlo and ``pid: optimize`` run the design's own firmware.

Its derivative filter, acceleration filter F(z) and inertia-cancellation gain c_I (what the C
header runs), on the shipped bench's current lag, delay and motor: not the 4 kHz bench
firmware's 3000 rad/s filters whatever the design's sample time (issue 14).
"""

from __future__ import annotations

import argparse
import json
import math
from pathlib import Path

import numpy as np
import pytest

from rsea_design.analysis import loop_design, sample_jobs, sampled_loop_check, worm_plant
from rsea_design.analysis.discrete import bench_rig, discrete_check, firmware_rig
from rsea_design.bench import default_rig
from rsea_design.cli import main
from rsea_design.cli.cmd_synthesize import discretization_options
from rsea_design.errors import ConfigError, SynthesisError
from rsea_design.params import load_params
from rsea_design.study.schema import DiscretizationSection
from rsea_design.study.stages import firmware_filters
from rsea_design.synthesis.closed_loop import PidGains
from rsea_design.synthesis.pid import optimize_pid
from rsea_design.synthesis.qfilter import design_torque_controller

P = load_params("kong2012_crsea")
W = ([0.005, 0.0], [0.002, 1.0])          # a first-order weight: the paper's Q is only verified
PID = PidGains(KP=2.0, KI=10.0, KD=0.05)
W_JSON = Path(__file__).resolve().parents[1] / "io" / "data" / "W.json"


def _ctl(ts, wd=3000.0, wa=3000.0, c_i=1.0):
    return design_torque_controller(W, None, PID, use_paper_q=True, ts=ts, params=P,
                                    derivative_cutoff_rad_s=wd, accel_filter_cutoff_rad_s=wa,
                                    inertia_compensation=c_i)


def test_default_filters_are_the_bench_firmwares_with_the_acceleration_filter_below_pi_over_4t():
    # 4 kHz: the bench firmware's 3000 rad/s both (default_rig('crsea')); 1 kHz: pi/(4T) =
    # 785.398 rad/s for the acceleration filter (closed form), the derivative filter unchanged
    rig = default_rig("crsea")
    assert firmware_filters(DiscretizationSection(), 2.5e-4) == (
        rig.derivative_filter_cutoff_rad_s, rig.accel_filter_cutoff_rad_s) == (3000.0, 3000.0)
    wd, wa = firmware_filters(DiscretizationSection(), 1e-3)
    assert wd == 3000.0 and wa == pytest.approx(math.pi / 4e-3, rel=1e-15)
    sec = DiscretizationSection(derivative_filter_cutoff_rad_s=800.0, accel_filter_cutoff_rad_s=2000.0)
    assert firmware_filters(sec, 1e-3) == (800.0, 2000.0)         # given: used as given


def test_firmware_rig_runs_the_numbers_the_header_holds():
    # the controller the check builds from firmware_rig has the design's own discrete
    # coefficients (derivative filter a_d and d_b, F(z), c_I): equal to 1e-15 relative
    ctl = _ctl(1e-3, wd=1200.0, wa=400.0, c_i=0.8)
    fw = ctl.discrete
    d = loop_design(P, firmware_rig(fw), ctl.pid, ie_scale=fw.inertia_compensation)
    assert d.sample_time_s == fw.ts_s == 1e-3
    assert d.pid_d_a == pytest.approx(fw.pid.d_alpha, rel=1e-15)
    assert d.pid_d_b == pytest.approx(fw.pid.d_b, rel=1e-15)
    assert d.accel_sos == pytest.approx(fw.accel_sos, rel=1e-15, abs=1e-18)
    assert d.inertia_compensation == 0.8


def test_sampled_loop_check_uses_the_designs_filters_not_the_4khz_benchs():
    plant = worm_plant(P)                                   # kong2012_crsea: mu = 0
    a = _ctl(1e-3, wa=3000.0)
    b = _ctl(1e-3, wa=300.0)
    ca, cb = (sampled_loop_check(P, c, plant, mu_range=(0.0, 0.0), n_mu=1) for c in (a, b))
    assert (ca.accel_filter_cutoff_rad_s, cb.accel_filter_cutoff_rad_s) == (3000.0, 300.0)
    # the same check by hand on the bench running b's firmware: equal to the last bit
    ref = discrete_check(P, bench_rig(1e-3, 3000.0, 300.0), b.pid,
                         (list(b.discrete.q_num), list(b.discrete.q_den)),
                         mu_range=(0.0, 0.0), n_mu=1, nominal_mu=0.0)
    assert cb.nominal_max_pole_abs == ref.nominal_max_pole_abs
    assert ca.nominal_max_pole_abs != cb.nominal_max_pole_abs
    # c_I travels as the check's ie_scale
    c = _ctl(1e-3, c_i=0.7)
    assert sampled_loop_check(P, c, plant, mu_range=(0.0, 0.0), n_mu=1).ie_scale == 0.7


def test_monte_carlo_jobs_carry_the_firmware():
    fw = _ctl(1e-3, wd=1500.0, wa=500.0, c_i=0.9).discrete
    jobs = sample_jobs(PID, None, 2, firmware=fw)
    assert {(j["sample_time_s"], j["derivative_filter_cutoff_rad_s"],
             j["accel_filter_cutoff_rad_s"], j["inertia_compensation"]) for j in jobs} == {
        (1e-3, 1500.0, 500.0, 0.9)}
    with pytest.raises(ConfigError, match="differs from the firmware's"):
        sample_jobs(PID, None, 2, sample_time_s=2.5e-4, firmware=fw)
    # without a design: the bench firmware, as before
    assert "accel_filter_cutoff_rad_s" not in sample_jobs(PID, None, 1)[0]


def test_bench_rig_refuses_a_missing_acceleration_filter():
    with pytest.raises(ConfigError, match="acceleration filter cut-off: found 0"):
        bench_rig(1e-3, 3000.0, 0.0)
    assert bench_rig(1e-3, 0.0).derivative_filter_cutoff_rad_s == math.inf    # a_d = 0: none


def test_synthesize_filter_flags_build_the_discretization_section(capsys):
    ns = argparse.Namespace(method="tustin", derivative_filter=2000.0, accel_filter=None)
    assert DiscretizationSection(**discretization_options(ns)) == DiscretizationSection(
        method="tustin", derivative_filter_cutoff_rad_s=2000.0)
    # a bad value is refused by the command, naming the flag and the key (exit 2, one line)
    assert main(["synthesize", "--uncertainty", str(W_JSON), "--accel-filter", "-1"]) == 2
    err = capsys.readouterr().err
    assert "--derivative-filter/--accel-filter" in err and "accel_filter_cutoff_rad_s" in err


@pytest.mark.slow      # 14 s under load: a whole synthesize run and its 31-point check
def test_synthesize_filter_flags_are_the_discretization_keys(capsys):
    # every CLI option has a YAML key: --accel-filter is synthesis.discretization's
    assert main(["synthesize", "--uncertainty", str(W_JSON), "--paper-q", "--ts", "0.001",
                 "--accel-filter", "500", "--derivative-filter", "2000", "--json"]) == 0
    out = json.loads(capsys.readouterr().out)
    assert out["firmware"]["accel_filter_cutoff_rad_s"] == 500.0
    assert out["discrete"]["derivative_filter_cutoff_rad_s"] == 2000.0
    assert main(["synthesize", "--uncertainty", str(W_JSON), "--paper-q",
                 "--accel-filter", "-1"]) == 2
    assert "accel_filter_cutoff_rad_s" in capsys.readouterr().err


@pytest.mark.slow      # 11 s: two PID optimizations with their sampled-loop back-off
def test_optimize_pid_keeps_the_loop_stable_over_the_plants_mu_range():
    """``pid: optimize`` designs against the plant's range too, which the export checks.

    Measured on kong2012_crsea at 1 kHz with a 300 rad/s acceleration filter: verified at mu = 0
    alone the optimum sits at the 314 rad/s cap (K_P 14.4, K_I 3227, K_D 0.0327) and is unstable
    at mu = 0.05 and 0.1 (|z| 1.005, 1.031); with the range ends (0, 0.1) it backs off to
    w_n 219 rad/s, stable at 0, 0.05 and 0.1 (|z| 0.934, 0.977, 0.999).
    """
    rig = bench_rig(1e-3, 3000.0, 300.0)
    t = np.arange(1000) * 1e-3

    def worst(pid):
        return max(discrete_check(P, rig, pid, mu_range=(m, m), n_mu=1, nominal_mu=m)
                   .nominal_max_pole_abs for m in (0.0, 0.05, 0.1))

    alone = optimize_pid(np.sin(2 * np.pi * t), t, P, rig=rig, verify_mu=0.0)
    ranged = optimize_pid(np.sin(2 * np.pi * t), t, P, rig=rig, verify_mu=0.0, also_mu=(0.0, 0.1))
    assert worst(alone.pid) > 1.0                  # the negative case: the check is needed
    assert worst(ranged.pid) < 1.0
    assert ranged.natural_frequency_rad_s < alone.natural_frequency_rad_s


@pytest.mark.slow      # 15 s: the optimizer's whole back-off, twice
def test_at_1khz_no_pid_is_stable_with_the_4khz_acceleration_filter_and_one_is_below_pi_over_4t():
    """The measurement behind the default cap of the acceleration filter (issue 14).

    kong2012_crsea at 1 kHz on the ideal worm (mu = 0, J = I_E: the inertia term cancels it
    all): with the bench firmware's 3000 rad/s acceleration filter (0.95 pi/T) optimize_pid
    finds no stable loop from 314 rad/s down to 1 rad/s, also with K_D floors up to 2 s; with
    the stage's default pi/(4T) = 785 rad/s it finds one (|z| < 1 with the gains x0.8, x1.25).
    """
    t = np.arange(1000) * 1e-3
    with pytest.raises(SynthesisError, match="acceleration-filter cut-off .3000 rad/s"):
        optimize_pid(np.sin(2 * np.pi * t), t, P, rig=bench_rig(1e-3, 3000.0, 3000.0), verify_mu=0.0)
    wd, wa = firmware_filters(DiscretizationSection(), 1e-3)
    d = optimize_pid(np.sin(2 * np.pi * t), t, P, rig=bench_rig(1e-3, wd, wa), verify_mu=0.0)
    assert d.discrete_max_pole_abs < 1.0

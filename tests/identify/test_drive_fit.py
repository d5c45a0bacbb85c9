"""The drive's delay and current-loop lag from closed-loop FRFs (rsea_design.analysis.drive_fit).

Truths: an independent simulator (tests/identify/closed_loop_sim.py: exact piecewise
integration, no code shared with the bench or the fitted model) and the bench itself. Tolerance
of a recovered value: 3 of its own standard errors (99.7 % of a normal estimate; the noise is
seeded, so the test is deterministic). The bench's plant integrator (semi-implicit Euler at
h = T / plant_substeps) adds a phase lead of about one substep, which no drive value explains:
there the effective delay is checked within 3 standard errors + h.
"""

from __future__ import annotations

import dataclasses
import sys
from pathlib import Path

import numpy as np
import pytest

from rsea_design.analysis.discrete import worm_plant_inertia
from rsea_design.analysis.drive_fit import compare_drive, fit_drive
from rsea_design.identify.frf import frf_controller, sine_dwell_frf
from rsea_design.params import load_params

sys.path.insert(0, str(Path(__file__).parent))
from closed_loop_sim import frf_log  # noqa: E402

P = load_params("kong2012_crsea")
MU = 0.2
A, J = worm_plant_inertia(P, MU)
PID = (1.0, 10.0, 0.05)       # stable at 1 kHz with up to 1.5 samples of delay at mu = 0.2
TS = 1e-3


def _fit(delay, lag, runs=((0, 0.2),)):
    frfs = [sine_dwell_frf(frf_log(P, J, A, PID, TS, delay, lag, amplitude_Nm=a, noise_Nm=2e-4,
                                   seed=s)) for s, a in runs]
    return fit_drive(frfs, frf_controller(frfs[0]), P, mu=MU, torque_limit_Nm=2.29)


def _within(fit, delay, lag):
    assert abs(fit.delay_samples - delay) <= 3 * fit.stderr_delay_samples + 1e-6, fit
    assert abs(fit.current_lag_s - lag) <= 3 * fit.stderr_current_lag_s + 1e-9, fit


def test_one_sample_of_delay_is_recovered_from_an_independent_simulation():
    fit = _fit(1.0, 2e-4)
    _within(fit, 1.0, 2e-4)
    assert fit.stderr_delay_samples < 0.05          # and it is measured, not merely bounded
    assert fit.lines_saturated > 0 and fit.n_lines >= 15
    # the stated zero delay of the bench disagrees by name; the truth does not
    assert compare_drive(fit, 0.0, 5e-5)[0].startswith("drive delay disagrees with the FRFs")
    assert compare_drive(fit, 1.0, 2e-4) == []
    # a drive at 4 kHz states its delay in its own samples: 4 of 0.25 ms are the 1 ms found
    assert compare_drive(fit, 4.0, 2e-4, stated_sample_time_s=2.5e-4) == []


@pytest.mark.slow
@pytest.mark.parametrize("delay,lag", [(0.0, 3e-4), (1.5, 1e-4)])
def test_no_delay_and_a_fractional_one_are_recovered(delay, lag):
    fit = _fit(delay, lag, runs=((0, 0.2), (1, 0.4)))
    _within(fit, delay, lag)


@pytest.mark.slow
@pytest.mark.parametrize("delay", [1, 0])
def test_the_bench_effective_delay_is_recovered(delay):
    from rsea_design.bench import default_rig, run_experiment

    p = P.replace(pid_kp=PID[0], pid_ki=PID[1], pid_kd=PID[2])
    rig = dataclasses.replace(default_rig("crsea_1khz"), delay_samples=delay, current_lag_s=2e-4)
    frfs = [sine_dwell_frf(run_experiment("closed_loop_frf", p, rig, seed=0, amplitude_Nm=0.4))]
    fit = fit_drive(frfs, frf_controller(frfs[0]), p, mu=rig.worm_mu_true,
                    torque_limit_Nm=rig.torque_limit_Nm)
    truth = delay * TS + 2e-4
    assert abs(fit.sum_delay_s - truth) <= 3 * fit.stderr_sum_delay_s + rig.substep_s, fit


@pytest.mark.slow
def test_the_plant_stage_reports_the_estimate_beside_the_drive_and_names_a_disagreement():
    # the plant stage (study.stages.run_plant) on FRFs of the independent simulator at mu = 0.2
    # with one sample of delay: a drive that states none is named; one that states the truth
    # is not. The FRFs' controller comes from their metadata (the simulator records it)
    from rsea_design.study import stages as S
    from rsea_design.study.schema import validate_study

    root = Path(__file__).resolve().parents[2]
    frfs = [sine_dwell_frf(frf_log(P, J, A, PID, TS, 1.0, 2e-4, noise_Nm=2e-4, seed=0))]
    cfg = validate_study({"name": "p", "actuator": {"type": "crsea", "params": "kong2012_crsea"},
                          "identify": {"frf": {"logs": [str(root / "data/logs/closed_loop_frf_0.2Nm.csv")]}}},
                         root / "studies" / "p.yaml")
    fset = S.FrfSet(tuple(S.FrfData.from_frf(f) for f in frfs))
    for drive, named in (({"delay_samples": 0.0, "current_lag_s": 5e-5}, True),
                         ({"delay_samples": 1.0, "current_lag_s": 2e-4}, False)):
        params = P.replace(worm_friction_mu=MU, sample_time_s=TS).with_drive("test", **drive)
        with pytest.warns(Warning) if named else _no_warning():
            plant = S.REGISTRY["plant"].call(cfg, {"actuator": params, "identify.frf": fset},
                                             S.StageEnv(root / "studies" / "p.yaml"))
        assert plant.drive_fit is not None and plant.drive_delay_samples == drive["delay_samples"]
        assert plant.drive_provenance["delay_samples"] == "stated: test"
        _within(plant.drive_fit, 1.0, 2e-4)
        assert bool(plant.drive_warnings) == named
        if named:
            assert plant.drive_warnings[0].startswith("drive delay disagrees with the FRFs")


def _no_warning():
    import contextlib
    return contextlib.nullcontext()


def test_the_shipped_4khz_logs_measure_only_the_sum_and_say_so():
    # the shipped closed-loop logs (the bench at 4 kHz: 50 us lag, no delay) reach 400 rad/s,
    # where a sample of delay is 0.1 rad of phase: delay and lag are one parameter there. The
    # fit says so in its notes (which the plant stage's result carries), with the standard
    # errors it has: each above half a sample, |correlation| above 0.9 (measured: -0.997,
    # 1.3 and 1.3 samples; the sum 0 +- 0.1 samples)
    from rsea_design.identify.frf import frf_from_file_or_log

    root = Path(__file__).resolve().parents[2]
    frfs = [frf_from_file_or_log(p) for p in sorted((root / "data/logs").glob("closed_loop_frf_*.csv"))]
    fit = fit_drive(frfs, frf_controller(frfs[0]), P, mu=0.0, torque_limit_Nm=2.29)
    assert fit.stderr_delay_samples > 0.5 and fit.stderr_current_lag_s / fit.sample_time_s > 0.5
    assert abs(fit.correlation) > 0.9
    assert fit.stderr_sum_delay_s / fit.sample_time_s < 0.5      # the sum is measured
    note = next(n for n in fit.notes if n.startswith("delay and lag not separated"))
    assert f"correlation {fit.correlation:.3f}" in note and "only their sum" in note
    assert any("at the bound of the fit" in n for n in fit.notes)

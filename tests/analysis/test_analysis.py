"""Discrete closed-loop check and Monte Carlo on the bench."""

from __future__ import annotations

import dataclasses
import glob
from pathlib import Path

import numpy as np
import pytest

from rsea_design.analysis import (DEFAULT_RANGES, RobustnessReport, discrete_check, discrete_loop,
                                  monte_carlo, run_sample, sample_jobs)
from rsea_design.bench import default_rig
from rsea_design.errors import ConfigError
from rsea_design.executor import run_jobs
from rsea_design.params import CrseaParams, load_params
from rsea_design.synthesis.discretize import c2d

ROOT = Path(__file__).resolve().parents[2]
P = load_params("kong2012_crsea")
RIG = default_rig("crsea")                   # the shipped bench: 4 kHz, ideal worm (mu = 0)
RIG_1K = default_rig("crsea_1khz")           # the earlier 1 kHz bench (true mu = 0.2)
PID = (5.0, 25.08, 0.2508)
QZ = c2d([2500.0], [1.0, 70.5, 2500.0], RIG.sample_time_s)
QZ_1K = c2d([2500.0], [1.0, 70.5, 2500.0], 1e-3)


def test_linear_discrete_loop_matches_bench_frf():
    # independent: the nonlinear sampled bench, sine-dwell log at 0.2 N m estimated by the
    # identify helper; below saturation (<= 200 rad/s) the linear model agrees within 0.3 dB, 3 deg
    from rsea_design.identify.frf import sine_dwell_frf
    from rsea_design.io import read_log

    paths = glob.glob(str(ROOT / "data" / "logs" / "closed_loop_frf_0.2Nm.csv"))
    if not paths:
        pytest.skip("bench FRF log not shipped")
    f = sine_dwell_frf(read_log(paths[0]))
    sys = discrete_loop(P, RIG, (5.0, 25.1, 0.251))
    keep = f.w_rad_s <= 201
    h = np.array([complex(sys(np.exp(1j * w * RIG.sample_time_s))) for w in f.w_rad_s[keep]])
    m = f.response[keep]
    assert np.max(np.abs(20 * np.log10(np.abs(h / m)))) < 0.3
    assert np.max(np.abs(np.angle(h / m, deg=True))) < 3.0


def test_discrete_check_nominal_and_mu_range_at_1kHz():
    chk = discrete_check(P, RIG_1K, PID, QZ_1K, mu_range=(0.0, 0.3), n_mu=16)
    assert chk.nominal_stable and chk.nominal_max_pole_abs < 1
    # bench README (linear analysis and simulation): at mu = 0 the paper's PID at 1 kHz has a
    # closed-loop pole at |z| = 1.19; tolerance 0.02 (their model vs ours)
    assert chk.max_pole_abs[0] == pytest.approx(1.19, abs=0.02)
    assert not chk.all_stable
    # stable from mu ~ 0.17 upward on this rig (README: unstable below ~0.15)
    assert 0.14 <= chk.stable_mu_min <= 0.22 and chk.stable_mu_max == pytest.approx(0.3)
    assert type(chk).from_json(chk.to_json()) == chk
    # one sample of transport delay destabilizes it (README)
    rig1 = dataclasses.replace(RIG_1K, delay_samples=1)
    assert not discrete_check(P, rig1, PID, QZ_1K, n_mu=1, mu_range=(0.2, 0.2)).nominal_stable


def test_discrete_check_nominal_and_mu_range_on_the_shipped_rig():
    # benchmarks/search_crsea_rig.py: at 4 kHz the paper's PID is stable on the ideal worm
    # (max |z| 0.9975 for the PID alone; the paper's Q does not move the slowest pole), and stays so
    # with worm friction up to mu = 0.3
    chk = discrete_check(P, RIG, PID, QZ, mu_range=(0.0, 0.3), n_mu=16)
    assert chk.nominal_mu == 0.0 and chk.nominal_stable
    assert chk.nominal_max_pole_abs == pytest.approx(0.9975, abs=5e-4)
    assert chk.all_stable and chk.stable_mu_min == 0.0 and chk.stable_mu_max == pytest.approx(0.3)
    # one sample of transport delay destabilizes it here too
    rig1 = dataclasses.replace(RIG, delay_samples=1)
    assert not discrete_check(P, rig1, PID, QZ, n_mu=1, mu_range=(0.0, 0.0)).nominal_stable


def test_sample_jobs_reproducible_and_validated():
    a = sample_jobs(PID, QZ, 5, seed=3)
    b = sample_jobs(PID, QZ, 5, seed=3)
    assert a == b and a != sample_jobs(PID, QZ, 5, seed=4)
    for j in a:
        for k, (lo, hi) in DEFAULT_RANGES.items():
            assert lo <= j[k] <= hi
    with pytest.raises(ConfigError, match="did you mean 'mu'"):
        sample_jobs(PID, QZ, 5, ranges={"muu": (0, 1)})
    with pytest.raises(ConfigError, match="expected low <= high"):
        sample_jobs(PID, QZ, 5, ranges={"mu": (0.3, 0.2)})
    with pytest.raises(ConfigError, match="n_samples"):
        sample_jobs(PID, QZ, 0)


def test_unstable_sample_is_reported_unstable():
    # ideal worm, I_E overestimated by 20 % and a 0.12 ms current loop: the inertia cancellation
    # exceeds the plant's inertia and the linear sampled loop is unstable on this rig (|z| 1.03,
    # analysis.montecarlo.DEFAULT_RANGES); the sample must say so
    ranges = {"mu": (0.0, 0.0), "ie_scale": (1.2, 1.2), "current_lag_s": (1.2e-4, 1.2e-4)}
    job = sample_jobs(PID, QZ, 1, ranges=ranges, sine_s=1.0, walking_s=1.0)[0]
    out = run_sample(job)
    assert out["stable"] == 0.0 and out["linear_max_pole_abs"] > 1


def test_monte_carlo_small_fast():
    r = monte_carlo(PID, QZ, n_samples=6, seed=1, sine_s=1.0, walking_s=2.0)
    assert r.n_samples == 6 and r.fraction_stable == 1.0
    # the sine error is small against its RMS (0.707 N m): below 5 % on this bench
    assert r.worst_sine_rms_error_Nm < 0.05 * r.sine_rms_desired_Nm
    assert RobustnessReport.from_json(r.to_json()) == r


@pytest.mark.slow
def test_monte_carlo_200_samples_stable_fraction():
    # >= 200 seeded samples (issue 5). On the earlier 1 kHz bench with worm friction every
    # sample was stable; on the shipped 4 kHz ideal-worm bench an I_E overestimated by more than
    # about 10 % over-cancels the plant's whole inertia (docs findings notes): measured 191/200
    # stable with the default ranges (I_E error +-20 %), recorded so that a change shows
    r = monte_carlo(PID, QZ, n_samples=200, seed=0, max_workers=2)
    assert r.n_samples == 200 and r.n_stable == 191
    unstable = [s for s in r.samples if not s["stable"]]
    assert len(unstable) == 9
    assert all(s["ie_scale"] > 1.0 for s in unstable)   # every unstable one over-estimates I_E
    stable = [s for s in r.samples if s["stable"]]
    assert all(np.isfinite(s["walking_rms_error_Nm"]) for s in stable)


@pytest.mark.slow
def test_monte_carlo_dask_equals_local():
    pytest.importorskip("distributed")
    a = monte_carlo(PID, QZ, n_samples=4, seed=5, sine_s=1.0, walking_s=1.0, executor="local")
    b = monte_carlo(PID, QZ, n_samples=4, seed=5, sine_s=1.0, walking_s=1.0, executor="dask",
                    max_workers=2)
    assert a.samples == b.samples


def test_monte_carlo_batched_pool_and_dask_equal_one_by_one():
    # issue 28: how samples are grouped and dispatched changes no sample: the jobs one by one
    # in this process, in batches of 1, 2 and the default on the kept pool of 2 workers, and
    # on a dask cluster (threads of this process, batches of 2), bit for bit
    jobs = sample_jobs(PID, QZ, 5, seed=9, sine_s=0.5, walking_s=0.5)
    inline = [run_sample(j) for j in jobs]
    for batch in (1, 2, None):
        assert run_jobs(run_sample, jobs, max_workers=2, batch=batch) == inline
    pytest.importorskip("distributed")
    assert run_jobs(run_sample, jobs, executor="dask", max_workers=2, processes=False,
                    batch=2) == inline
    a = monte_carlo(PID, QZ, n_samples=5, seed=9, sine_s=0.5, walking_s=0.5, max_workers=1)
    b = monte_carlo(PID, QZ, n_samples=5, seed=9, sine_s=0.5, walking_s=0.5, max_workers=2)
    assert a.samples == b.samples == tuple({k: float(v) for k, v in r.items()} for r in inline)


def test_jobs_carry_the_parameter_set_not_its_file(tmp_path):
    # issue 14: a parameter set is loaded once; the workers rebuild it from the job's content,
    # so a set that exists only in memory (no file, a name no loader knows) runs, and gives
    # the same samples as the shipped set it copies
    p = load_params("kong2012_crsea")
    lab = dataclasses.replace(p, name="lab_crsea_in_memory")
    job = sample_jobs(PID, QZ, 1, params=lab)[0]
    assert CrseaParams.from_dict(job["params"]) == lab
    a = monte_carlo(PID, QZ, n_samples=2, seed=2, sine_s=0.5, walking_s=0.5, params=lab)
    b = monte_carlo(PID, QZ, n_samples=2, seed=2, sine_s=0.5, walking_s=0.5)
    assert a.to_dict()["samples"] == b.to_dict()["samples"]
    with pytest.raises(ConfigError, match="not a compact RSEA"):
        sample_jobs(PID, QZ, 1, params=load_params("bae2011_rsea"))

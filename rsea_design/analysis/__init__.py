"""Analysis stage: discrete closed-loop checks and Monte Carlo robustness on the bench."""

from .discrete import DiscreteCheck, discrete_check, discrete_loop
from .montecarlo import DEFAULT_RANGES, RobustnessReport, monte_carlo, run_sample, sample_jobs

__all__ = ["DEFAULT_RANGES", "DiscreteCheck", "RobustnessReport", "discrete_check", "discrete_loop",
           "monte_carlo", "run_sample", "sample_jobs"]

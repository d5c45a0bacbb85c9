"""Analysis stage: the verification plant, discrete closed-loop checks, Monte Carlo on the bench."""

from .discrete import DiscreteCheck, discrete_check, discrete_loop, loop_design, sampled_loop_check
from .montecarlo import DEFAULT_RANGES, RobustnessReport, monte_carlo, run_sample, sample_jobs
from .plant import PlantWarning, WormPlant, worm_plant

__all__ = ["PlantWarning", "DEFAULT_RANGES", "DiscreteCheck", "RobustnessReport", "WormPlant", "discrete_check", "sampled_loop_check",
           "discrete_loop", "loop_design", "monte_carlo", "run_sample", "sample_jobs", "worm_plant"]

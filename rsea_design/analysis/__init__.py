"""Analysis stage: the verification plant, discrete closed-loop checks, Monte Carlo on the bench."""

from .. import lazy_names

__all__, __getattr__, __dir__ = lazy_names(globals(), {
    "DiscreteCheck discrete_check discrete_loop loop_design sampled_loop_check": "discrete",
    "DEFAULT_RANGES RobustnessReport monte_carlo run_sample sample_jobs": "montecarlo",
    "PlantWarning WormPlant worm_plant": "plant"})

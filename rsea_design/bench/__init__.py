"""The virtual test bench: a nonlinear, sampled simulation of each actuator on a rig.

:mod:`.rig` holds the settings and CasADi building blocks, :mod:`.sim` the
compiled closed-loop simulation (:func:`simulate_torque_loop`), :mod:`.experiments`
the papers' experiments (:func:`run_experiment`), :mod:`.logs` the shipped logs and
:mod:`.person` a person strapped to the cRSEA (:func:`rsea_design.bench.person.simulate_person_walk`).
The names load their module on first use: the CLI's parser lists the experiments only.
"""

from .. import lazy_names

#: the experiments of :func:`~.experiments.run_experiment` (the CLI's choices)
EXPERIMENTS = ("friction", "inertia", "spring", "closed_loop_frf", "walking")

__all__, __getattr__, __dir__ = lazy_names(globals(), {
    "FRF_AMPLITUDES_NM run_experiment": "experiments", "simulate_torque_loop": "sim",
    "RIG_NAMES RigSpec default_rig delay_line lag_step plant_params plant_sample plant_substep "
    "quantizer saturation": "rig"})
__all__ = ["EXPERIMENTS", *__all__]

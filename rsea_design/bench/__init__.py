"""The virtual test bench: a nonlinear, sampled simulation of each actuator on a rig.

:mod:`.rig` holds the settings and CasADi building blocks, :mod:`.sim` the
compiled closed-loop simulation (:func:`simulate_torque_loop`), :mod:`.experiments`
the papers' experiments (:func:`run_experiment`), :mod:`.logs` the shipped logs and
:mod:`.person` a person strapped to the cRSEA (:func:`rsea_design.bench.person.simulate_person_walk`).

The names below load their module (NumPy, CasADi, SciPy) on first use, so that building the
command line's parser, which lists the experiments, imports none of it.
"""

from .. import lazy_names

#: the experiments of :func:`~rsea_design.bench.experiments.run_experiment` (the CLI's choices)
EXPERIMENTS = ("friction", "inertia", "spring", "closed_loop_frf", "walking")

_NAMES = {"experiments": ("FRF_AMPLITUDES_NM", "run_experiment"),
          "rig": ("RIG_NAMES", "RigSpec", "default_rig", "delay_line", "lag_step", "plant_params",
                  "plant_sample", "plant_substep", "quantizer", "saturation"),
          "sim": ("simulate_torque_loop",)}

__all__ = ["EXPERIMENTS", *sorted(n for names in _NAMES.values() for n in names)]

__getattr__, __dir__ = lazy_names(__name__, {n: m for m, names in _NAMES.items() for n in names})

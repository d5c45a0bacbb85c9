"""Sliding-mode torque control of the RSEA [JMD11] with gait-phase boundary layers.

Modules: :mod:`.config` (the ``smc`` study section, ``StudyConfig.smc``), :mod:`.control` (control laws, layer
schedule, gain bound), :mod:`.gait` (walk, phase detection, desired torque),
:mod:`.simulate` (compiled closed loop), :mod:`.metrics` (per-phase error and chattering),
:mod:`.design` (optimization, :class:`SmcDesign`), :mod:`.protocol` ([JMD11]'s own Table 2
protocol, Fig. 6 sine test and 1.5 km/h walk, beside the optimizer's).
"""

from .config import SmcConfig
from .design import FixedLayer, ParetoPoint, SgnResult, SmcDesign, design_smc, evaluate_layers, prepare

__all__ = ["SmcConfig", "FixedLayer", "ParetoPoint", "SgnResult", "SmcDesign",
           "design_smc", "evaluate_layers", "prepare"]

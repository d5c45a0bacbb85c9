"""The firmware controller: each law written once as a CasADi Function, and its Python reference.

- :class:`TorqueLoopDesign`, :class:`SlidingModeDesign`: every number of a controller, one type each;
- :mod:`.torque_law` (PID + Q(z) [TMECH12]) and :mod:`.smc_law` (gait-phase sliding mode
  [JMD11]): the laws, simulated, evaluated and code-generated to C from the same Function;
- :func:`controller_init`, :func:`controller_step`: the step, those Functions sample by sample;
- :class:`Trajectory`, :func:`run_reference`: a run over sampled measurements.
"""

from .. import lazy_names

__all__, __getattr__, __dir__ = lazy_names(globals(), {
    "DESIGN_TYPES ControllerDesign SlidingModeDesign TorqueLoopDesign": "design",
    "ControllerState Trajectory controller_init controller_step run_reference smc_step "
    "torque_loop_step": "step"})

"""The SMC design on its walks: the design walk and the held-out one, and how long the motor
is saturated.

:func:`rsea_design.smc.design_smc` optimizes the gait-phase layers on one walk. A study
then evaluates the optimized layers, on the same bench, on every walk of its
``smc.gait`` section (``file``: the design walk, ``held_out_file``: a walk the
optimizer never saw) and reports, per walk, the RMS error and chattering per phase and
the fraction of the trial the commanded motor torque sits at the rig's limit
(``torque_limit_Nm``). A motor saturated for more than :data:`SATURATION_WARN_FRACTION`
of a trial is a design the sliding-mode law does not deliver (the gain bound and the
layers assume an unsaturated input).
"""

from __future__ import annotations

import dataclasses

import numpy as np

from ..results import Result
from ..smc.design import PHASES, prepare
from ..smc.protocol import Jmd11Protocol, run_protocol

#: the fraction of a trial above which a saturated motor is a warning (and export refuses)
SATURATION_WARN_FRACTION = 0.05

#: |u| at or above this fraction of the limit counts as saturated (the clip is exact)
_AT_LIMIT = 1.0 - 1e-9


@dataclasses.dataclass(frozen=True)
class SmcTrial(Result):
    """The optimized layers on one walk."""

    kind = "smc_trial"
    role: str                               # "design" or "held_out"
    gait_file: str
    phi_swing: float
    phi_stance: float
    transition_s: float
    rms_error_Nm: dict[str, float]
    chatter_Nm: dict[str, float]
    torque_limit_Nm: float
    #: fraction of the evaluated samples with |u| at the limit, overall and per phase
    saturated_fraction: float
    saturated_fraction_by_phase: dict[str, float]


@dataclasses.dataclass(frozen=True)
class SmcEvaluation(Result):
    """The SMC design on the study's walks (see the module docstring)."""

    kind = "smc_evaluation"
    #: the optimized layers on each walk of the study: the design walk and the held-out one
    trials: tuple[SmcTrial, ...]
    #: a walk with the motor at its limit longer than this fraction warns (and export refuses)
    saturation_warn_fraction: float
    #: [JMD11]'s protocol on the design walk (``smc.protocol``; :mod:`rsea_design.smc.protocol`)
    protocol: Jmd11Protocol | None = None

    def saturated(self) -> list[SmcTrial]:
        """The trials whose motor is saturated more than the warning fraction."""
        return [t for t in self.trials if t.saturated_fraction > self.saturation_warn_fraction]


def saturation_fractions(u: np.ndarray, limit: float, stance: np.ndarray,
                         valid: np.ndarray) -> tuple[float, dict[str, float]]:
    """Fraction of the ``valid`` samples with ``|u| >= limit``, overall and per phase.

    >>> u = np.array([0.0, 15.0, -15.0, 3.0])
    >>> f, by = saturation_fractions(u, 15.0, np.array([1, 1, 0, 0]), np.ones(4, bool))
    >>> f, by["stance"], by["swing"]
    (0.5, 0.5, 0.5)
    """
    at = np.abs(np.asarray(u, dtype=float)) >= _AT_LIMIT * float(limit)
    valid = np.asarray(valid, dtype=bool)
    st = np.asarray(stance) > 0.5

    def frac(mask):
        m = valid & mask
        return float(np.mean(at[m])) if np.any(m) else 0.0
    return frac(np.ones_like(valid)), {"stance": frac(st), "swing": frac(~st)}


def evaluate_smc(design, cfg, params, walks: list[tuple[str, str]]) -> SmcEvaluation:
    """The optimized layers of ``design`` on each ``(role, gait file)`` of ``walks``.

    ``cfg``: the ``SmcConfig`` the design was made with; ``params``: its parameter set
    (the object, or its name or path); ``walks``: the gait files (resolved paths).
    """
    trials, protocol = [], None
    for role, gait in walks:
        prep = prepare(cfg, params, gait)
        if role == "design" and cfg.protocol is not None:
            protocol = run_protocol(prep, (design.phi_swing, design.phi_stance, design.transition_s),
                                    params)
        layers = np.array([[design.phi_swing, design.phi_stance, design.transition_s]])
        y = prep.simulate(layers)
        got = prep.metrics_of(y, input_chatter=False)      # the trial simulated once
        m = {k: {p: float(got[k][p][0]) for p in PHASES} for k in ("rms_error_Nm", "chatter_Nm")}
        y = y[0]
        limit = float(prep.setup.torque_limit_Nm)
        frac, by = saturation_fractions(y[1], limit, prep.walk.stance, prep.valid)
        trials.append(SmcTrial(role=role, gait_file=str(prep.gait_file),
                               phi_swing=float(design.phi_swing), phi_stance=float(design.phi_stance),
                               transition_s=float(design.transition_s),
                               rms_error_Nm=dict(m["rms_error_Nm"]), chatter_Nm=dict(m["chatter_Nm"]),
                               torque_limit_Nm=limit, saturated_fraction=frac,
                               saturated_fraction_by_phase=by))
    return SmcEvaluation(trials=tuple(trials), saturation_warn_fraction=SATURATION_WARN_FRACTION,
                         protocol=protocol)

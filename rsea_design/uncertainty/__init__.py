"""Uncertainty stage: envelope of |G_i/G_nom - 1| and a convex, stable, minimum-phase W(s) overbound.

>>> import numpy as np
>>> from rsea_design.uncertainty import fit_weight
>>> w = np.logspace(0, 3, 30)
>>> W = fit_weight((w, 0.01 * w / np.sqrt(1 + (w / 200) ** 2)), order=1)
>>> W.max_violation_db <= 0.0
True
"""

from .. import lazy_names

__all__, __getattr__, __dir__ = lazy_names(globals(), {
    "FrequencyGridWarning SingleExperimentWarning UncertaintyEnvelope UncertaintyWarning "
    "ZeroUncertaintyWarning interp_envelope interp_log_frequency nominal_from_key nominal_key "
    "uncertainty_envelope": "envelope",
    "DEFAULT_SOLVER_OPTIONS ORDERS UncertaintyWeight WeightFitWarning fit_weight fit_weights "
    "frequency_weights load_weight reference_frequency weight_nominal": "weight"})

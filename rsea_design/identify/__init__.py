"""Identification: friction, inertia, spring constant and FRFs from logs.

Each estimator returns a frozen :class:`~rsea_design.results.Result` with the
estimate, its standard error, fit diagnostics and the data to draw the fit.
"""

from .frf import (frf_from_file_or_log, h1_frf, mean_periodic_frf, periodic_frf,
                  sine_dwell_frf)

__all__ = ["frf_from_file_or_log", "h1_frf", "mean_periodic_frf", "periodic_frf",
           "sine_dwell_frf"]

"""Design studies: YAML schema, stage runner, result cache and sweeps.

The package wires the stages together (it imports all of them); ``run_jobs`` (the job
executor, :mod:`rsea_design.executor`) is re-exported here for convenience.
"""

from __future__ import annotations

from ..executor import EXECUTORS, run_jobs
from .runner import run_study
from .schema import load_study

__all__ = ["EXECUTORS", "run_jobs", "run_study", "load_study"]

"""Design studies: YAML schema, stage runner, result cache, executors and sweeps.

``run_jobs`` (executors) is imported eagerly; the rest on first use, so that a
worker process that only needs the executor does not import the whole toolkit.
"""

from __future__ import annotations

from ..executor import EXECUTORS, run_jobs

__all__ = ["EXECUTORS", "run_jobs", "run_study", "load_study"]


def __getattr__(name):
    if name == "run_study":
        from .runner import run_study

        return run_study
    if name == "load_study":
        from .schema import load_study

        return load_study
    raise AttributeError(f"module {__name__!r} has no attribute {name!r}")

"""Errors raised by rsea-design, all in one place.

Every error a user can cause subclasses :class:`RseaError` and a builtin
(mostly :class:`ValueError`), so callers may catch either. The CLI turns an
``RseaError`` into one line on stderr and exit code 2; anything else is a bug
and keeps its traceback.

Messages name the file, the field or column, what was found and what was
expected, e.g. ``"log.csv: column 'tau_m', line 12: found 'abc', expected a
number"``.
"""

from __future__ import annotations

import difflib


class RseaError(Exception):
    """Base class of every user-facing error of the toolkit."""


class InputError(RseaError, ValueError):
    """A file or array handed to the toolkit is malformed (format, columns, values)."""


class ConfigError(RseaError, ValueError):
    """A study config or parameter set is invalid (unknown key, wrong type, range)."""


class IdentificationError(RseaError, ValueError):
    """A log cannot identify the requested model (missing excitation, too few samples)."""


class UncertaintyError(RseaError, ValueError):
    """No uncertainty weight can be fitted to the given frequency responses."""


class SynthesisError(RseaError, ValueError):
    """A controller cannot be synthesized (infeasible margin, unstable loop)."""


class SimulationError(RseaError, RuntimeError):
    """A bench or closed-loop simulation failed (diverged, invalid set-up)."""


class ExportError(RseaError, ValueError):
    """A design is refused for export (unstable, margin too small, NaN/inf)."""


class OutputError(RseaError, OSError):
    """An output file cannot be written (folder not writable, a file in the way, disk full)."""


def yaml_problem(err: Exception) -> str:
    """A one-line description of a PyYAML error: ``line L, column C: problem``.

    >>> import yaml
    >>> try:
    ...     yaml.safe_load("a: b: c")
    ... except yaml.YAMLError as e:
    ...     print(yaml_problem(e))
    line 1, column 5: mapping values are not allowed here
    """
    mark = getattr(err, "problem_mark", None)
    problem = getattr(err, "problem", None) or " ".join(str(err).split())
    where = f"line {mark.line + 1}, column {mark.column + 1}: " if mark is not None else ""
    return where + problem


def close_matches(word: str, candidates, n: int = 3) -> list[str]:
    """Return up to ``n`` close matches of ``word`` among ``candidates``.

    >>> close_matches("tau_mm", ["tau_m", "theta_m", "t"])
    ['tau_m', 'theta_m']
    """
    return difflib.get_close_matches(word, list(candidates), n=n, cutoff=0.6)


def did_you_mean(word: str, candidates) -> str:
    """``" (did you mean 'x'?)"`` when a close match exists, else ``""``."""
    m = close_matches(word, candidates, n=1)
    return f" (did you mean '{m[0]}'?)" if m else ""


class DesignWarning(UserWarning):
    """A design that runs but that a user must look at: an unstable sampled loop, a Monte Carlo
    below 100 % stable, a saturated motor, a margin short of its target, an optimizer at a
    bound, FRFs without a pointwise check. Stage warnings, the report's summary, stderr."""


class DriveWarning(UserWarning):
    """A drive value nobody stated: the loop is designed and checked on a conservative
    assumption (one sample of delay, a 0.2 ms current loop, ...; :mod:`rsea_design.drive`)."""

"""Diagnostics as data: what a stage warns is collected where it runs, not through Python's
process-global warnings filters (shared by threads, so a ``catch_warnings`` in one thread
records, loses or raises another thread's warnings).

Library code warns with :func:`warn`. Inside :func:`collect` (the study runner around each
stage, a sweep point, a command that prints a result's diagnostics itself) the warning is
appended to that block's list, in this thread (or asyncio task) only: the collector is a
:class:`contextvars.ContextVar`, which a new thread does not inherit. Outside any collector
(the Python API called from a script or a notebook) it is an ordinary ``warnings.warn``
pointing at the caller's line.

>>> with collect() as notes:
...     warn("a margin short of its target", UserWarning)
>>> notes
[Diagnostic(category='UserWarning', message='a margin short of its target')]
>>> str(notes[0])
'UserWarning: a margin short of its target'
"""

from __future__ import annotations

import contextlib
import contextvars
import dataclasses
import sys
import warnings
from collections.abc import Iterator


@dataclasses.dataclass(frozen=True)
class Diagnostic:
    """One collected warning: its category's name and its text."""

    category: str
    message: str

    def __str__(self) -> str:
        return f"{self.category}: {self.message}"


_SINK: contextvars.ContextVar[list[Diagnostic] | None] = contextvars.ContextVar(
    "rsea_design_diagnostics", default=None)


def warn(message: str | Warning, category: type[Warning] = UserWarning,
         stacklevel: int = 1) -> None:
    """Warn: into the innermost :func:`collect` of this thread, else ``warnings.warn``.

    ``stacklevel`` counts as for ``warnings.warn`` from the caller (1: the caller's line).
    """
    if isinstance(message, Warning):
        category, message = type(message), str(message)
    sink = _SINK.get()
    if sink is not None:
        sink.append(Diagnostic(category.__name__, str(message)))
        return
    warnings.warn(message, category, stacklevel=stacklevel + 1)


@contextlib.contextmanager
def collect() -> Iterator[list[Diagnostic]]:
    """Collect the :func:`warn` calls of this block (this thread only) into the yielded list."""
    sink: list[Diagnostic] = []
    token = _SINK.set(sink)
    try:
        yield sink
    finally:
        _SINK.reset(token)


def show_collected(message, category, filename, lineno, file=None, line=None) -> None:
    """A ``warnings.showwarning`` for the console script (the process's edge, never the
    library): a third-party warning shown while a collector is active is collected with the
    stage's own; otherwise it is one line on stderr, without the source line."""
    sink = _SINK.get()
    if sink is not None:
        sink.append(Diagnostic(category.__name__, str(message)))
        return
    print(f"warning: {category.__name__}: {message}", file=file or sys.stderr)

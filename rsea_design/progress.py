"""One progress hook for every long step (Monte Carlo, report drawing, friction fit, Q starts, SMC).

A step opens a :func:`task` and calls ``update``; how it shows depends on the mode:

==========  ========================================================================
``"auto"``  (the default) on a terminal or in a notebook only: a tqdm bar (``tqdm.auto``: a
            widget in a notebook) when tqdm is installed, plain lines without it; nothing
            when the output is not a terminal (CI logs, a pipe, a file: ask with ``"lines"``)
``"bar"``   a tqdm bar whenever tqdm is installed (plain lines without it)
``"lines"`` plain lines on stderr: a line at each tenth of the work (or every
            :data:`LINE_EVERY_S` seconds when the total is unknown) and one at the end,
            once the step has run :data:`DELAY_S` seconds (a quick step stays silent)
``"off"``   nothing
==========  ========================================================================

The mode is set for a block with :func:`using` (``rsea-design run --quiet`` is
``using("off")``, ``--progress`` is ``using("lines")``), for the session with
:func:`set_mode`, or by the environment variable ``RSEA_DESIGN_PROGRESS``. Jobs that
:func:`rsea_design.study.run_jobs` runs in worker processes report nothing themselves
(only the finished jobs are counted), so bars of parallel workers never interleave.
tqdm is optional: the toolkit does not depend on it.

>>> import io
>>> out = io.StringIO()
>>> with using("lines", stream=out, delay_s=0):
...     with task("demo", total=4, unit="start") as t:
...         for _ in range(4):
...             t.update()
>>> print(out.getvalue().splitlines()[-1].split(" (")[0])
rsea-design: demo: 4/4 starts
"""

from __future__ import annotations

import contextlib
import os
import sys
import threading
import time
from typing import IO, Iterator

from .errors import ConfigError

#: the accepted modes
MODES = ("auto", "bar", "lines", "off")
#: the environment variable read for the default mode
ENV = "RSEA_DESIGN_PROGRESS"
#: with an unknown total, a plain line at most this often [s]
LINE_EVERY_S = 5.0
#: a step shows nothing until it has run this long [s] (a quick step stays silent)
DELAY_S = 2.0

_local = threading.local()
_session: list[str | None] = [None]


def _check(mode: str) -> str:
    if mode not in MODES:
        raise ConfigError(f"progress mode: found {mode!r}, expected one of {', '.join(MODES)}")
    return mode


def set_mode(mode: str | None) -> None:
    """The mode for the rest of the session (None: back to ``RSEA_DESIGN_PROGRESS`` or auto)."""
    _session[0] = None if mode is None else _check(mode)


def mode() -> str:
    """The mode in force here: the innermost :func:`using`, else :func:`set_mode`, else the
    environment variable, else ``"auto"``."""
    stack = getattr(_local, "stack", None)
    if stack:
        return stack[-1][0]
    if _session[0] is not None:
        return _session[0]
    env = os.environ.get(ENV, "").strip().lower()
    return env if env in MODES else "auto"


def _stream() -> IO[str]:
    stack = getattr(_local, "stack", None)
    if stack and stack[-1][1] is not None:
        return stack[-1][1]
    return sys.stderr


def _delay() -> float:
    stack = getattr(_local, "stack", None)
    if stack and stack[-1][2] is not None:
        return stack[-1][2]
    return DELAY_S


@contextlib.contextmanager
def using(mode: str, stream: IO[str] | None = None,
          delay_s: float | None = None) -> Iterator[None]:
    """Progress in ``mode`` inside the block, written to ``stream`` (default: stderr, or the
    enclosing block's), shown for steps longer than ``delay_s`` (default :data:`DELAY_S`, or
    the enclosing block's)."""
    _check(mode)
    if not hasattr(_local, "stack"):
        _local.stack = []
    if _local.stack:
        stream = _local.stack[-1][1] if stream is None else stream
        delay_s = _local.stack[-1][2] if delay_s is None else delay_s
    _local.stack.append((mode, stream, delay_s))
    try:
        yield
    finally:
        _local.stack.pop()


def _in_notebook() -> bool:
    shell = getattr(sys.modules.get("IPython"), "get_ipython", lambda: None)()
    return shell is not None and hasattr(shell, "kernel")


def _tqdm():
    try:
        from tqdm.auto import tqdm
    except ImportError:
        return None
    return tqdm


def _use_bar(m: str, stream) -> bool:
    if m == "bar":
        return _tqdm() is not None
    if m != "auto" or _tqdm() is None:
        return False
    return _interactive(stream)


def _interactive(stream) -> bool:
    return bool(getattr(stream, "isatty", lambda: False)()) or _in_notebook()


def _shows(m: str, stream) -> bool:
    """Whether anything is shown: not ``"off"``, and ``"auto"`` only on a terminal or notebook."""
    return m != "off" and (m != "auto" or _interactive(stream))


def line(text: str) -> None:
    """One plain line (nothing when the mode is ``"off"``, or ``"auto"`` off a terminal; above
    the bars when bars are on)."""
    m, stream = mode(), _stream()
    if not _shows(m, stream):
        return
    if _use_bar(m, stream):
        _tqdm().write(text, file=stream)
    else:
        print(text, file=stream, flush=True)


class Task:
    """A step in progress: ``update(n)`` after each piece of work, ``close()`` at the end.

    Use :func:`task` to make one (also a context manager, closed on leaving the block).
    """

    def __init__(self, label: str, total: int | None = None, unit: str = "step"):
        self.label, self.total, self.unit = label, (None if total is None else int(total)), unit
        self.done = 0
        self.closed = False
        self._mode, self._stream = mode(), _stream()
        if not _shows(self._mode, self._stream):
            self._mode = "off"
        self._delay = float(_delay())
        self._t0 = self._last_t = time.perf_counter()
        self._last_tenth = 0
        self._shown = False
        self._bar = None
        if self._mode != "off" and _use_bar(self._mode, self._stream):
            self._bar = _tqdm()(total=self.total, desc=label, unit=unit, file=self._stream,
                                leave=True, dynamic_ncols=True, delay=self._delay)

    def _units(self) -> str:
        return self.unit if self.unit.endswith("s") else f"{self.unit}s"

    def _line(self, final: bool = False) -> None:
        el = time.perf_counter() - self._t0
        if not self._shown and el < self._delay:
            return
        self._shown = True
        if self.total:
            what = f"{self.done}/{self.total} {self._units()} ({int(100 * self.done / self.total)} %, {el:.1f} s)"
        else:
            what = f"{self.done} {self._units()} ({el:.1f} s)"
        print(f"rsea-design: {self.label}: {what}{' done' if final and not self.total else ''}",
              file=self._stream, flush=True)
        self._last_t = time.perf_counter()

    def update(self, n: int = 1) -> None:
        """``n`` more pieces of work done."""
        if self.closed:
            return
        self.done += int(n)
        if self._mode == "off":
            return
        if self._bar is not None:
            self._bar.update(int(n))
            return
        if self.total:
            tenth = min(10, 10 * self.done // self.total)
            if tenth > self._last_tenth:
                self._last_tenth = tenth
                self._line()
        elif time.perf_counter() - self._last_t >= LINE_EVERY_S:
            self._line()

    def set_total(self, total: int) -> None:
        """The total became known (or changed)."""
        self.total = int(total)
        if self._bar is not None:
            self._bar.total = self.total
            self._bar.refresh()

    def jobs_callback(self):
        """A ``progress(done, total)`` callback for :func:`rsea_design.study.run_jobs`."""
        def cb(done: int, total: int) -> None:
            if self.total != total:
                self.set_total(total)
            self.update(done - self.done)
        return cb

    def close(self) -> None:
        """The step is over (a last line with the count and time, unless it was just written)."""
        if self.closed:
            return
        self.closed = True
        if self._mode == "off":
            return
        if self._bar is not None:
            self._bar.close()
        elif not (self.total and self._last_tenth == 10 and self._shown):
            self._line(final=True)

    def __enter__(self) -> "Task":
        return self

    def __exit__(self, *exc) -> None:
        self.close()


def task(label: str, total: int | None = None, unit: str = "step") -> Task:
    """A :class:`Task` labelled ``label`` of ``total`` pieces (None: unknown) named ``unit``."""
    return Task(label, total, unit)


def iterate(iterable, label: str, total: int | None = None, unit: str = "step"):
    """The items of ``iterable``, one :meth:`Task.update` after each has been worked on.

    >>> import io
    >>> out = io.StringIO()
    >>> with using("lines", stream=out, delay_s=0):
    ...     sum(x for x in iterate([1, 2, 3], "sum", unit="item"))
    6
    >>> out.getvalue().count("3/3 items")
    1
    """
    items = iterable
    if total is None and hasattr(iterable, "__len__"):
        total = len(iterable)
    with Task(label, total, unit) as t:
        for x in items:
            yield x
            t.update()


def silent_call(fn, job):
    """``fn(job)`` with progress off (how worker processes run jobs)."""
    with using("off"):
        return fn(job)


__all__ = ["DELAY_S", "ENV", "LINE_EVERY_S", "MODES", "Task", "iterate", "line", "mode", "set_mode", "silent_call",
           "task", "using"]

"""The ``rsea-design`` console script: Ctrl-C at any moment exits 130 without a traceback.

The command line's own modules and, through its handlers, the stages take a second or
more to import; a ``KeyboardInterrupt`` raised while they load (or while a command runs,
or while the process exits) ends the process with ``rsea-design: interrupted`` on stderr
and exit code 130, as an interrupt inside a command does (:func:`rsea_design.cli.main`).
This module is imported before anything heavy: ``rsea_design/__init__.py`` loads only
:mod:`rsea_design.errors`, and the import of :mod:`rsea_design.cli` below is guarded.

A SIGINT is honoured even when the parent process set it to be ignored (a non-interactive
shell does so for a command started with ``&``: issue 23's probe sent SIGINT to such a run's
process group and it went on for two minutes). A design run is stopped by whoever sends it
SIGINT; a terminal's Ctrl-C does not reach a background job of an interactive shell anyway
(job control puts it in its own process group).
"""

from __future__ import annotations

import signal
import sys
import warnings

from .diagnostics import show_collected

#: exit code of a command stopped by SIGINT (128 + 2, as the shell reports it)
INTERRUPTED = 130

if signal.getsignal(signal.SIGINT) == signal.SIG_IGN:
    signal.signal(signal.SIGINT, signal.default_int_handler)

def _interrupted(err: BaseException) -> bool:
    """Whether ``err`` is, or was caused by, a Ctrl-C: a C extension whose initialization the
    interrupt broke raises ImportError("initialization failed") from the KeyboardInterrupt
    (pybind11's modules, e.g. scipy.optimize's HiGHS: seen once in CI at a random moment)."""
    seen = 0
    while err is not None and seen < 20:
        if isinstance(err, KeyboardInterrupt):
            return True
        err = err.__cause__ or err.__context__
        seen += 1
    return False


try:
    from .cli import main as _cli_main
except BaseException as _err:       # noqa: BLE001 - only an interrupt is kept, see below
    if not _interrupted(_err):
        raise
    _cli_main = None


def _after_interrupt() -> int:
    print("rsea-design: interrupted", file=sys.stderr)
    return INTERRUPTED


def _quiet_exit() -> None:
    """From here on the process only exits: a further Ctrl-C is ignored, so that it cannot
    raise inside the interpreter's clean-up (atexit handlers, worker shutdown)."""
    if signal.getsignal(signal.SIGINT) is signal.default_int_handler:
        signal.signal(signal.SIGINT, signal.SIG_IGN)


def main(argv: list[str] | None = None) -> int:
    """Entry point of the console script; returns the exit code."""
    # the process's edge: a third-party warning goes with the running stage's diagnostics,
    # or is one line on stderr (no source line); library code leaves the warnings module alone
    warnings.showwarning = show_collected
    try:
        try:
            if _cli_main is None:       # interrupted while the command line was imported
                return _after_interrupt()
            return _cli_main(argv)
        except BaseException as err:    # noqa: BLE001 - only an interrupt is handled here
            if _interrupted(err):
                return _after_interrupt()
            raise
        finally:
            _quiet_exit()
    except KeyboardInterrupt:           # a second Ctrl-C while the first was reported
        _quiet_exit()
        return INTERRUPTED

"""Calls into CasADi/IPOPT that a Ctrl-C stops.

CasADi catches the ``KeyboardInterrupt`` that Ctrl-C raises during a solve: IPOPT
stops and the call *returns* (status ``NonIpopt_Exception_Thrown`` or
``User_Requested_Stop``), so the caller would go on with the next start and cache a
design from the starts that were not interrupted. :func:`call_solver` runs one solve
with a SIGINT handler that remembers the signal (and still lets CasADi stop IPOPT
at once), then raises ``KeyboardInterrupt`` itself: the command stops (exit 130)
and nothing of that stage is cached.

Every IPOPT solve of the toolkit goes through it::

    sol = call_solver(solver, x0=x0, lbx=lbx, ubx=ubx)     # a casadi.Function (nlpsol)
    sol = call_solver(opti.solve)                           # an Opti

This module imports nothing of the toolkit.

>>> call_solver(lambda a, b=0: a + b, 1, b=2)
3
"""

from __future__ import annotations

import signal
import threading
from typing import Callable


def call_solver(fn: Callable, *args, **kwargs):
    """``fn(*args, **kwargs)``, raising ``KeyboardInterrupt`` when SIGINT came during it.

    In a thread other than the main one (no signal handler can be set there) this is
    a plain call.
    """
    if threading.current_thread() is not threading.main_thread():
        return fn(*args, **kwargs)
    previous = signal.getsignal(signal.SIGINT)
    if previous is signal.SIG_IGN or previous is None:
        return fn(*args, **kwargs)
    hit = []

    def handler(signum, frame):
        hit.append(signum)
        if callable(previous) and previous is not signal.default_int_handler:
            previous(signum, frame)
        raise KeyboardInterrupt

    signal.signal(signal.SIGINT, handler)
    try:
        try:
            out = fn(*args, **kwargs)
        except Exception:
            if hit:                  # Opti.solve turns the stopped solve into a RuntimeError
                raise KeyboardInterrupt from None
            raise
    finally:
        signal.signal(signal.SIGINT, previous)
    if hit:
        raise KeyboardInterrupt
    return out

"""Fixtures of the stranger's plant tests: the C compiler, the two actuators, a firmware builder.

The two actuators (``plant.KONG``, ``plant.NEW``) take from the parameter sets only what a user
would measure and state (gears, spring, I_E); friction, worm efficiency, cogging and ripple are
the stranger's own (plant.py defaults), not the bench's.
"""

from __future__ import annotations

import sys
from pathlib import Path

import pytest

from rsea_design.export import render_files

HERE = Path(__file__).resolve().parent
if str(HERE) not in sys.path:
    sys.path.insert(0, str(HERE))

from firmware import Firmware, compiler  # noqa: E402



@pytest.fixture(scope="session")
def cc() -> str:
    c = compiler()
    if c is None:
        pytest.skip("no C compiler on this machine")
    return c


@pytest.fixture(scope="session")
def build(tmp_path_factory, cc):
    """``build(design, precision="double") -> Firmware``: the design's exported C, compiled."""
    def make(design, precision: str = "double") -> Firmware:
        return Firmware(render_files(design, precision), tmp_path_factory.mktemp("fw"), cc)
    return make

"""Fixtures of the stranger's plant tests: the C compiler, the two actuators, a firmware builder.

The stranger's mechanics of each actuator (``plant.StrangerActuator``) take from the parameter
set only what a user would measure and state (gears, spring, I_E); friction, worm efficiency,
cogging and ripple are the stranger's own (plant.py defaults), not the bench's.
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
from plant import StrangerActuator  # noqa: E402

#: [TMECH12]'s cRSEA (kong2012_crsea: N_W 10, N_S 6, k 12 N m/rad, I_E 4.255e-4 kg m^2)
KONG = StrangerActuator(n_worm=10.0, n_spur=6.0, spring_k_Nm_per_rad=12.0, inertia_kg_m2=4.255e-4)
#: issue 22's new cRSEA (worm 30, spur 4, k = 25 N m/rad, I_E = 6.2e-5 kg m^2)
NEW = StrangerActuator(n_worm=30.0, n_spur=4.0, spring_k_Nm_per_rad=25.0, inertia_kg_m2=6.2e-5)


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

"""A float export is not refused by its own rounding (issue 26: `torque_limit_Nm: found 0.6 N m,
above the motor stall torque 0.6 N m`): 0.6 as a float is 0.60000002, above the double 0.6."""

from __future__ import annotations

import dataclasses

import numpy as np
import pytest

from rsea_design.errors import ExportError
from rsea_design.export.bounds import check_bounds
from rsea_design.export.examples import paper_design
from rsea_design.export.render import as_exported


def _design(limit: float):
    d = paper_design()
    return dataclasses.replace(d, params=d.params.replace(motor_stall_torque_Nm=0.6),
                               torque_limit_Nm=limit)


def test_a_limit_exactly_at_the_stall_torque_exports_in_float_and_double():
    assert float(np.float32(0.6)) > 0.6            # why it was refused
    for precision in ("float", "double"):
        check_bounds(as_exported(_design(0.6), precision))


def test_a_limit_above_the_stall_torque_is_still_refused():
    # the next float above 0.6f is 0.6 + 6e-8: one float step over the limit is a real excess
    above = float(np.nextafter(np.float32(0.6), np.float32(1.0)))
    for precision in ("float", "double"):
        with pytest.raises(ExportError, match=r"torque_limit_Nm: found 0.6 N m, above the motor stall torque"):
            check_bounds(as_exported(_design(above), precision))

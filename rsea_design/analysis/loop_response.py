"""The frequency response of the firmware's torque law, from a controller's numbers.

A :class:`~rsea_design.identify.frf.LoopController` (the controller a closed-loop FRF was
measured with, or a design's) becomes the firmware's
:class:`~rsea_design.controller.ControllerDesign` by the bench's one rule
(:func:`rsea_design.analysis.discrete.loop_design`: backward-Euler integral, first-order
filtered derivative, Tustin acceleration biquad), and its two parts are evaluated at
``z = exp(j w T)`` from that design's coefficients (the difference equations of
:mod:`rsea_design.controller.design`)::

    C(z) = K_P + (i_b0 + i_b1 z^-1)/(1 - z^-1) + d_b (1 - z^-1)/(1 - d_a z^-1)    (on e)
    H(z) = c_I I_E F(z) (1 - z^-1)^2 / T^2                                        (on theta_M)

with ``u = r/(N_S N_W) + C e + H theta_M``. The re-looped FRFs
(:mod:`rsea_design.synthesis.reloop`) and the drive fit (:mod:`.drive_fit`) use them.
"""

from __future__ import annotations

import dataclasses

import numpy as np

from ..controller.design import ControllerDesign
from ..identify.frf import LoopController
from .discrete import bench_rig, loop_design

__all__ = ["firmware_of", "law_response"]


def firmware_of(c: LoopController, params) -> ControllerDesign:
    """The firmware design of ``c`` on the actuator ``params`` (its gears, spring; I_E as ``c``'s)."""
    rig = bench_rig(c.sample_time_s, c.derivative_filter_cutoff_rad_s, c.accel_filter_cutoff_rad_s,
                    c.accel_filter_damping)
    d = loop_design(params, rig, (c.kp, c.ki_per_s, c.kd_s), c.inertia_compensation)
    return dataclasses.replace(d, extended_inertia_kg_m2=float(c.extended_inertia_kg_m2))


def law_response(d: ControllerDesign, w_rad_s) -> tuple[np.ndarray, np.ndarray]:
    """(C, H) of the firmware design ``d`` at ``w_rad_s`` (module docstring).

    >>> from rsea_design.export.examples import paper_design
    >>> c, h = law_response(paper_design(), [1e-3])
    >>> round(float(abs(c[0]) * 1e-3), 3), bool(abs(h[0]) < 1e-9)   # K_I/w; H ~ w^2 I_E
    (25.1, True)
    """
    ts = d.sample_time_s
    zi = np.exp(-1j * np.asarray(w_rad_s, dtype=float) * ts)
    c = (d.pid_kp + (d.pid_i_b0 + d.pid_i_b1 * zi) / (1 - zi)
         + d.pid_d_b * (1 - zi) / (1 - d.pid_d_a * zi))
    b0, b1, b2, a1, a2 = d.accel_sos
    f = (b0 + b1 * zi + b2 * zi**2) / (1 + a1 * zi + a2 * zi**2)
    h = d.inertia_compensation * d.extended_inertia_kg_m2 * f * (1 - zi) ** 2 / ts**2
    return c, h

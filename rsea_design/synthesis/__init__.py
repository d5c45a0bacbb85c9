"""Synthesis: PID gains, Q(s) under the small-gain constraint, joint design, discretization.

======================================  ===============================================
:func:`design_torque_controller`        PID + Q(s), verified and discretized: a
                                        :class:`TorqueController`
:func:`synthesize_q`, :func:`verify_q`  Q(s) by optimization under |Q W| < 1 with a margin,
                                        and its check on a dense grid
:func:`pid_from_poles`,                 the PID of [TMECH12] by pole placement, and by
:func:`optimize_pid`                    optimization on the sampled loop
:func:`joint_design`                    PID and Q together on the measured FRFs
:func:`c2d_matched`, :func:`to_sos`     pole-zero matching as MATLAB's ``c2d(.., 'matched')``;
                                        biquads for the firmware
:func:`g_ro`, :func:`g_ho`,             the closed-loop algebra of the torque loop
:func:`paper_q`
======================================  ===============================================

>>> from rsea_design.synthesis import paper_q, pid_from_poles
>>> round(pid_from_poles(10.0, 10.0, kp=5.0).KD, 4)
0.2508
"""

from .closed_loop import PidGains, g_do_star, g_ho, g_ho_star, g_ro, paper_q, pid_response
from ..controller.sos import to_sos
from .discretize import DiscretePid, c2d, c2d_matched, discretize_pid
from .joint import JointDesign, joint_design
from .pid import PidDesign, optimize_pid, pid_from_poles, pid_poles
from .qfilter import (DiscreteController, QVerification, TorqueController, design_torque_controller,
                      discretize_controller, verify_q)
from .qsolve import QDesign, synthesize_q
from .synthetic import synthetic_frfs

__all__ = ["PidGains", "g_do_star", "g_ho", "g_ho_star", "g_ro", "paper_q", "pid_response",
           "DiscretePid", "c2d", "c2d_matched", "discretize_pid", "to_sos",
           "JointDesign", "joint_design", "PidDesign", "optimize_pid", "pid_from_poles",
           "pid_poles", "DiscreteController", "QDesign", "QVerification", "TorqueController",
           "design_torque_controller", "discretize_controller", "synthesize_q", "verify_q",
           "synthetic_frfs"]

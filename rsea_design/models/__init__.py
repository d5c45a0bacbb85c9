"""Actuator models as CasADi expressions: friction laws, worm gear, RSEA [JMD11], cRSEA [TMECH12]."""

from . import crsea, friction, rsea, worm
from .friction import resistive_torque, stick_slip_velocity_step, stribeck_torque, zero_input_speed
from .worm import worm_amplification

__all__ = ["crsea", "friction", "rsea", "worm", "resistive_torque", "stick_slip_velocity_step",
           "stribeck_torque", "zero_input_speed", "worm_amplification"]

"""
The minimum time from a moving start under the torque limits alone, on its own.

Without the velocity limits psi and phi2 are independent double integrators
(relay.py), so the time is the larger of their two minimum times
(minimum_time.double_integrator_time). The package folds this into its plan
(moving_start.plan_from_state's T_unconstrained); the tests check that
number with this function and both against the linear program
(lp_transcription).
"""

from twolink_reach_ros.core.minimum_time import double_integrator_time
from twolink_reach_ros.core.moving_start import _dimensionless, check_start_velocity
from twolink_reach_ros.core.params import Arm
from twolink_reach_ros.core.relay import check_configuration


def minimum_time_unconstrained(parameters: Arm, start: tuple[float, float],
                               start_velocity: tuple[float, float],
                               target: tuple[float, float]) -> float:
    """
    Return the minimum time (s) under the torque limits (2.4) alone.

    Only the time is returned: the faster coordinate may arrive first and
    rest or be slowed to arrive together, both take this long.
    """
    start = check_configuration('start', start)
    target = check_configuration('target', target)
    velocity = check_start_velocity(parameters, start_velocity)
    u0, z0, du, dz = _dimensionless(parameters, start, velocity, target)
    t_psi = double_integrator_time(u0, parameters.M, du)          # psi'' = M1
    t_z = double_integrator_time(z0, 1.0, dz)                     # I2 phi2'' = M2
    return float(max(t_psi, t_z)) * parameters.time_scale

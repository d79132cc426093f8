"""
Time-optimal rest-to-rest motions under the velocity limits (2.11) (no ROS).

The minimum time T_v from rest to rest under the torque limits (2.10) and
the velocity limits (2.11), with its motion: :mod:`minimum_time`'s planner
from a start at rest (T_v >= T*, the paper's time without velocity limits,
(3.3), (3.6)). Where T_v = T* and the paper's relay (3.1)-(3.9) keeps the
limits with fewer switchings, the relay is the motion (the paper's minimum
number of switchings); there the plan's ``critical`` ends in '/relay'.

What is exact: on a face of the reachable set T_v equals a closed-form lower
bound and is attained (optimal by construction); on an arc it rests on the
derived extremal family, checked against a linear program in the tests
(:mod:`minimum_time`). The switching count is the fewest among the
candidates tried, not a proven minimum.
"""

from __future__ import annotations

import math
from typing import Any, TYPE_CHECKING

from twolink_reach_ros.core import tolerances
from twolink_reach_ros.core.minimum_time import plan
from twolink_reach_ros.core.motion import TimeOptimalPlan
from twolink_reach_ros.core.moving_start import check_end
from twolink_reach_ros.core.relay import (check_configuration, decoupled_squares, plan_relay,
                                          region_of, RelayPlan)

if TYPE_CHECKING:
    from twolink_reach_ros.core.params import Arm


def plan_velocity_limited(parameters: Arm, start: Any, target: Any) -> TimeOptimalPlan:
    """
    Plan the minimum-time motion from ``start`` to ``target`` (rad, at rest).

    Returns a :class:`TimeOptimalPlan`. Both torque limits (2.4) and both
    velocity limits (2.5) hold at every instant; see the module docstring.
    """
    start = check_configuration('start', start)
    target = check_configuration('target', target)
    p = parameters
    m = p.M
    d1 = target[0] - start[0]                      # phi_i^T of (2.6)
    d2 = target[1] - start[1]
    psi, s_psi, s_2 = decoupled_squares(p, d1, d2)
    t_star = 2.0 * math.sqrt(max(s_psi, s_2))      # (3.3), (3.6)
    region = region_of(s_psi, s_2)
    if t_star == 0.0:
        return TimeOptimalPlan(p, start, (0.0, 0.0), target, 0.0, True, 'rest', region=region)
    dz = p.I2 * d2                                 # int u = psi, int z = I2 phi2
    b, c = p.I2 * p.a2, p.J * p.a1
    T, critical, bounds, rates = plan(m, b, c, 0.0, 0.0, psi, dz)
    check_end(bounds, rates, (0.0, 0.0, psi, dz), 1.0 + abs(psi) + abs(dz) + (b + c) * T,
              (start, (0.0, 0.0), target))
    T_star = t_star * p.time_scale
    count = _switching_count(rates, m)
    if abs(T - t_star) <= tolerances.SEGMENT * t_star and count > 2:
        # T_v = T*: the relay of section 3 may do with fewer switchings (4.1)
        relay = _relay_if_admissible(p, start, target, count)
        if relay is not None:
            return TimeOptimalPlan(p, start, (0.0, 0.0), target, T_star, True,
                                   critical + '/relay', region=region, motion=relay.motion,
                                   switching=(relay.switching_times, relay.torque_values))
    planned = bounds[-1] * p.time_scale
    attainable = abs(planned - T_star) <= tolerances.ATTAINABLE * T_star
    return TimeOptimalPlan(p, start, (0.0, 0.0), target, T_star, attainable, critical, bounds,
                           rates, region)


def _switching_count(rates: list[tuple[float, float]], m: float) -> int:
    """Return the number of torque changes of the dimensionless controls (Motion.switching)."""
    count = 0
    for i in range(1, len(rates)):
        count += abs(rates[i][0] - rates[i - 1][0]) > tolerances.SWITCH * m
        count += abs(rates[i][1] - rates[i - 1][1]) > tolerances.SWITCH
    return count


def _relay_if_admissible(p: Arm, start: tuple[float, float], target: tuple[float, float],
                         count: int) -> RelayPlan | None:
    """Return the relay (3.1)-(3.9) if it keeps (2.11) with fewer than ``count`` switchings."""
    for gamma in (0, 1):
        relay = plan_relay(p, start, target, gamma)
        w1, w2 = relay.peak_velocity()
        switchings = len(relay.switching_times['M1']) + len(relay.switching_times['M2'])
        slack = 1.0 + tolerances.VELOCITY
        if (w1 <= p.max_velocity1 * slack and w2 <= p.max_velocity2 * slack
                and switchings < count):
            return relay
    return None

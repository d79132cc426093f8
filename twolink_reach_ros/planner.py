"""
One goal, the whole answer: the paper's verdict and the velocity-limited plan.

Pure (no ROS). :func:`plan_goal` is what the CLI and the reach_server call:
the verdict of section 4 (is the target in R(M*)?) together with the true
minimum time under the torque and velocity limits (:mod:`velocity_limited`),
and the plan to execute: the paper's relay inside R(M*), the
velocity-limited plan outside it.
"""

import math

import numpy as np

from twolink_reach_ros.domain import boundary, verdict
from twolink_reach_ros.velocity_limited import plan_velocity_limited

#: What the server does with a target outside R(M*).
OUTSIDE_DOMAIN_MODES = ('velocity_limited', 'reject')


class GoalPlan:
    """
    The answer for one target.

    ``verdict``: the :class:`domain.Verdict` of the paper's relay;
    ``velocity_limited``: the :class:`velocity_limited.VelocityLimitedPlan`
    (planned when first asked for: inside R(M*) the relay is already
    time-optimal within the limits, T_v = T*, and the record needs no more);
    ``plan``: 'relay' in R(M*), else 'velocity_limited' (the controls that
    reach the target in ``time_optimal_T`` within every limit);
    ``executed``: the plan to execute, or None (outside R(M*) with
    ``outside_domain='reject'``).
    """

    __slots__ = ('verdict', '_velocity_limited', 'plan', 'executed')

    @property
    def velocity_limited(self):
        if self._velocity_limited is None:
            relay = self.verdict.plan
            self._velocity_limited = plan_velocity_limited(relay.parameters, relay.start,
                                                           relay.target)
        return self._velocity_limited

    def record(self):
        """Return the JSON-ready fields: the paper's verdict and the issue-4 fields."""
        result = self.verdict
        if self.plan == 'relay':
            # the relay keeps the limits and nothing is faster than T*
            chosen, time_optimal, attainable = result.plan, result.T, True
        else:
            chosen = self.velocity_limited
            time_optimal, attainable = chosen.T, chosen.min_time_attainable
        record = result.to_dict()
        record.update({
            'start': list(result.plan.start),
            'target': list(result.plan.target),
            'time_optimal_T': time_optimal,
            'min_time_attainable': attainable,
            'plan': self.plan,
            'switching_count': len(chosen.switching_times['M1']) +
            len(chosen.switching_times['M2']),
        })
        return record


def plan_goal(parameters, start, target, gamma=0, outside_domain='velocity_limited'):
    """Plan one goal (rad, at rest to at rest); return a GoalPlan."""
    if outside_domain not in OUTSIDE_DOMAIN_MODES:
        raise ValueError(f'outside_domain must be one of {OUTSIDE_DOMAIN_MODES}, '
                         f'got {outside_domain!r}')
    answer = GoalPlan()
    answer.verdict = verdict(parameters, start, target, gamma)
    answer._velocity_limited = None
    if answer.verdict.reachable:
        answer.plan = 'relay'
        answer.executed = answer.verdict.plan
    else:
        answer.plan = 'velocity_limited'
        answer.executed = (answer.velocity_limited if outside_domain == 'velocity_limited'
                           else None)
    return answer


def attainable_boundary(parameters, count=144, iterations=40):
    """
    Boundary of the set where T* is attainable within the velocity limits (rad).

    The problem is homogeneous: scaling a motion's time by sqrt(s) moves it
    to s times the target with velocities times sqrt(s), torques unchanged.
    So the set is star-shaped around the start and contains R(M*); its radius
    in each of ``count`` directions is found by bisection on
    ``min_time_attainable``. Returns the angles and the points (count x 2).
    """
    angles, inner, _, _ = boundary(parameters, count)
    points = np.empty((len(angles), 2))
    for i, angle in enumerate(angles):
        direction = np.array([math.cos(angle), math.sin(angle)])
        low = float(np.hypot(*inner[i]))        # R(M*) lies inside
        high = 2.0 * low

        def attainable(radius):
            target = radius * direction
            return plan_velocity_limited(parameters, (0.0, 0.0), target).min_time_attainable
        while attainable(high):
            low, high = high, 2.0 * high
        for _ in range(iterations):
            middle = 0.5 * (low + high)
            if attainable(middle):
                low = middle
            else:
                high = middle
        points[i] = low * direction
    return angles, points


def time_ratio_grid(parameters, xs, ys):
    """T_v / T* on the grid ``xs`` x ``ys`` of displacements (rad); 1 at the origin."""
    ratio = np.ones((len(ys), len(xs)))
    for row, y in enumerate(ys):
        for column, x in enumerate(xs):
            if x or y:
                plan = plan_velocity_limited(parameters, (0.0, 0.0), (x, y))
                ratio[row, column] = plan.T / plan.T_star
    return ratio

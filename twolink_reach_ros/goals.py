"""
Pure helpers of the reach_server: goal checking and verdict records (no ROS).

Kept beside the node so that they can be tested without spinning anything.
"""

import math

from twolink_reach_ros.planner import plan_goal
from twolink_reach_ros.relay import TargetError


class GoalError(ValueError):
    """A goal message that cannot be planned; the text goes into the verdict."""


def goal_target(names, positions, joint_names):
    """
    Return the target (rad, in ``joint_names`` order) of a goal JointState.

    Both joints are required, by name, in either order; nothing else.
    """
    names = list(names)
    positions = list(positions)
    if len(names) != len(positions):
        raise GoalError(f'goal has {len(names)} names but {len(positions)} positions')
    if len(set(names)) != len(names):
        raise GoalError(f'goal names are duplicated: {names}')
    unknown = [n for n in names if n not in joint_names]
    if unknown:
        raise GoalError(f'goal names unknown joint(s) {unknown}; the joints are {joint_names}')
    missing = [n for n in joint_names if n not in names]
    if missing:
        raise GoalError(f'goal lacks joint(s) {missing}; both of {joint_names} are required')
    target = tuple(float(positions[names.index(n)]) for n in joint_names)
    for name, value in zip(joint_names, target):
        if not math.isfinite(value):
            raise GoalError(f'goal position of {name} is not finite: {value}')
    return target


def error_record(goal_id, error, start=None, target=None):
    """Return the verdict record of a goal that could not be planned."""
    return {
        'goal_id': goal_id, 'accepted': False, 'error': error,
        'reachable': None, 'region': None, 'T': None, 'switching_times': None,
        'peak_velocity': None, 'violated': [], 'trajectory': False,
        'time_optimal_T': None, 'min_time_attainable': None, 'plan': None,
        'switching_count': None,
        'start': list(start) if start is not None else None,
        'target': list(target) if target is not None else None,
    }


def plan_record(parameters, goal_id, start, target, outside_domain='velocity_limited'):
    """Plan a goal; return (record, plan or None) — the plan when it is to be executed."""
    try:
        answer = plan_goal(parameters, start, target, outside_domain=outside_domain)
    except TargetError as error:
        return error_record(goal_id, str(error), start, target), None
    record = answer.record()
    record.update({'goal_id': goal_id, 'accepted': True, 'error': None,
                   'trajectory': answer.executed is not None})
    return record, answer.executed


def limit_points(record, plan, sample_period, max_points):
    """
    Refuse to execute a plan whose trajectory would have too many points.

    Returns (record, plan) unchanged, or the record marked not accepted, with
    the reason, and no plan (the verdict fields stay for the user).
    """
    if plan is None:
        return record, plan
    points = plan.T / sample_period + len(plan.times)
    if points <= max_points:
        return record, plan
    record = dict(record, accepted=False, trajectory=False,
                  error=f'the motion takes {plan.T:.6g} s: {points:.3g} trajectory points at '
                        f'sample_period {sample_period:g} s exceed max_trajectory_points '
                        f'{max_points:g}')
    return record, None

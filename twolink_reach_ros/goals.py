"""
Pure helpers of the reach_server: goal checking and verdict records (no ROS).

Kept beside the node so that they can be tested without spinning anything.
"""

import math

from twolink_reach_ros.planner import plan_goal
from twolink_reach_ros.records import VerdictRecord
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


def error_record(goal_id, error, start=None, target=None, convention='absolute'):
    """Return the verdict record of a goal that could not be planned."""
    return VerdictRecord(goal_id=goal_id, accepted=False, error=error,
                         joint2_angle=convention,
                         start=list(start) if start is not None else None,
                         target=list(target) if target is not None else None)


def plan_record(parameters, goal_id, start, target, outside_domain='velocity_limited'):
    """Plan a goal; return (record, Motion or None): the motion when it is to be executed."""
    try:
        answer = plan_goal(parameters, start, target, outside_domain=outside_domain)
    except TargetError as error:
        return error_record(goal_id, str(error), start, target), None
    motion = answer.executed
    record = answer.record(goal_id=goal_id, trajectory=motion is not None)
    return record, motion


def limit_points(record, motion, sample_period, max_points):
    """
    Refuse to execute a motion whose trajectory would have too many points.

    Returns (record, motion) unchanged, or the record marked not accepted,
    with the reason, and no motion (the verdict fields stay for the user).
    """
    if motion is None:
        return record, motion
    points = (motion.T / sample_period if sample_period > 0.0 else 0.0) + len(motion.times)
    if points <= max_points:
        return record, motion
    record = record.replace(
        accepted=False, trajectory=False,
        error=f'the motion takes {motion.T:.6g} s: {points:.3g} trajectory points at '
              f'sample_period {sample_period:g} s exceed max_trajectory_points {max_points:g}')
    return record, None

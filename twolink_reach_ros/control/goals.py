"""Pure helpers of the nodes: joint names of JointState messages, error verdicts (no ROS)."""

import math
from typing import Iterable, Sequence

from twolink_reach_ros.core.records import VerdictRecord


def short_id(goal_id: object, length: int = 40) -> str:
    """Return a goal id shortened for a log line (ids can be any length)."""
    text = str(goal_id)
    return text if len(text) <= length else f'{text[:length - 12]}...({len(text)} chars)'


class GoalError(ValueError):
    """A goal message that cannot be planned; the text goes into the verdict."""


def goal_target(names: Iterable[str], positions: Iterable[float],
                joint_names: Sequence[str]) -> tuple[float, ...]:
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


def error_record(goal_id: str | None, error: str, start: Sequence[float] | None = None,
                 target: Sequence[float] | None = None,
                 convention: str = 'absolute') -> VerdictRecord:
    """Return the verdict record of a goal that could not be planned."""
    return VerdictRecord(goal_id=goal_id, accepted=False, error=error,
                         joint2_angle=convention,
                         start=list(start) if start is not None else None,
                         target=list(target) if target is not None else None)

"""
The summary of a recorder's file: one typed, frozen record (pure: no ROS).

:meth:`RunSummary.of` sums up what the one reader
(:func:`twolink_reach_ros.recording.run_file.read_run`) found in a run file
or an outside file: the goal, the verdict and its times, the outcome and
what ended the run, the motion window, the final error and the peak
velocities measured from the joint states of the window against the limits.
``replay --summary`` prints it (``--json``: :meth:`RunSummary.to_dict`,
the keys docs/recordings.md lists), the run pictures write it beside their
map, and the tests read it. A field of the verdict, status or result whose
JSON value is not of the schema's type reads as None.
"""

from dataclasses import dataclass, fields
from typing import Optional

from twolink_reach_ros.core.conventions import to_paper
from twolink_reach_ros.core.records import ResultRecord, StatusRecord, VerdictRecord
from twolink_reach_ros.recording.cdr import json_target
from twolink_reach_ros.recording.mcap_io import json_field
from twolink_reach_ros.recording.router import TERMINAL_STATES
from twolink_reach_ros.recording.run_file import JointStateSample, RunFile

#: A peak within limit * (1 + tolerance) is within the limit.
VELOCITY_TOLERANCE = 1e-3


@dataclass(frozen=True)
class MotionWindow:
    """The motion window of a run in the arm's clock [ns]; None where unknown."""

    start_stamp_ns: Optional[int]
    end_stamp_ns: Optional[int]


@dataclass(frozen=True)
class RunSummary:
    """
    What ``replay --summary`` says of a file, field by field (the JSON keys, in order).

    ``kind`` is 'run' or 'outside'; ``goal_received`` False when the goal
    message never reached the recorder (its verdict or another message opened
    the run), None for older files; ``target`` the verdict's (rad, joint
    order), else the goal's positions; the times of docs/glossary.md: ``T``
    (under the torque limits alone: T* from rest, T_unconstrained from a
    moving start), ``T_v`` (with the velocity limits), ``planned_T`` (the
    executed plan), ``measured_duration`` (the result's); ``status`` the
    first end status, else the last status; ``outcome`` the result's, else
    the end status's; ``ended_by`` 'result' (the server's word), 'status'
    (the simulator's end status, when no result came), 'verdict', or the
    reason the recorder gave up; ``joint_states`` how many lie in the window;
    ``messages_lost`` (topic -> count) those DDS reported lost that may be
    the run's (the file's metadata: the recorder's count);
    the final errors from the "done" status; ``peak_velocity`` the links'
    absolute velocities [rad/s] measured from those joint states, against
    ``limits`` (max_velocity1/2 from the metadata); ``topics`` the count of
    each topic; ``duration`` the log time the file spans [s]; ``run`` the
    ``twolink_run`` or ``twolink_outside`` record.
    """

    file: str
    kind: str
    goal_id: Optional[str]
    goal_received: Optional[bool]
    target: Optional[tuple[float, ...]]
    verdict: Optional[VerdictRecord]
    accepted: Optional[bool]
    reachable: Optional[bool]
    region: Optional[str]
    T: Optional[float]
    T_v: Optional[float]
    planned_T: Optional[float]
    measured_duration: Optional[float]
    status: Optional[StatusRecord]
    done: bool
    outcome: Optional[str]
    ended_by: Optional[str]
    preempted: bool
    result: Optional[ResultRecord]
    motion: MotionWindow
    joint_states: int
    messages_lost: dict[str, int]
    final_position_error: Optional[tuple[float, ...]]
    final_velocity_error: Optional[tuple[float, ...]]
    peak_velocity: Optional[tuple[float, float]]
    limits: Optional[tuple[float, float]]
    velocity_ratio: Optional[tuple[float, float]]
    within_limits: Optional[bool]
    topics: dict[str, int]
    duration: float
    parameters: dict[str, object]
    run: dict[str, object]
    outside_reasons: dict[str, object]

    @classmethod
    def of(cls, run: RunFile, file: str, tolerance: float = VELOCITY_TOLERANCE) -> 'RunSummary':
        """Return the summary of a file as :func:`read_run` read it (``file``: its name)."""
        names = list(run.joint_names)
        verdict = run.verdict
        said: dict[str, object] = verdict.to_dict() if verdict is not None else {}
        statuses = run.statuses
        done = next((s for s in statuses if s.state == 'done'), None)
        final = next((s for s in statuses if s.state in TERMINAL_STATES), None)
        result = run.result
        target = json_target(said.get('target'))
        goal = run.goal
        if target is None and goal is not None:
            by_name = dict(zip(goal.names, goal.positions))
            target = (tuple(float(by_name[n]) for n in names)
                      if all(n in by_name for n in names)
                      else tuple(float(x) for x in goal.positions))
        peaks = _peak_velocities(run.joint_states, names, run.joint2_angle)
        limits = _pair(run.parameters.get('max_velocity1'), run.parameters.get('max_velocity2'))
        ratio = within = None
        if peaks is not None and limits is not None:
            ratio = (peaks[0] / limits[0], peaks[1] / limits[1])
            within = all(p <= a * (1.0 + tolerance) for p, a in zip(peaks, limits))
        outcome = run.outcome
        return cls(
            file=file,
            kind=run.kind,
            goal_id=run.goal_id,
            goal_received=run.goal_received,
            target=target,
            verdict=verdict,
            accepted=_flag(said.get('accepted')),
            reachable=_flag(said.get('reachable')),
            region=_text(said.get('region')),
            T=_number(said.get('T')),
            T_v=_number(said.get('time_optimal_T')),
            planned_T=_number(said.get('planned_T')),
            measured_duration=_number(result.duration) if result is not None else None,
            status=final or (statuses[-1] if statuses else None),
            done=done is not None,
            outcome=outcome,
            ended_by=_ended_by(run, result),
            preempted=outcome == 'preempted',
            result=result,
            motion=MotionWindow(_integer(run.start_ns), _integer(run.end_ns)),
            joint_states=len(run.joint_states),
            messages_lost={str(topic): int(count) for topic, count in
                           json_field(run.record, 'messages_lost').items()},
            final_position_error=_numbers(done.final_position_error) if done else None,
            final_velocity_error=_numbers(done.final_velocity_error) if done else None,
            peak_velocity=peaks,
            limits=limits,
            velocity_ratio=ratio,
            within_limits=within,
            topics={topic: info.count for topic, info in run.topics.items()},
            duration=run.log_span,
            parameters=dict(run.parameters),
            run=dict(run.record),
            outside_reasons=dict(run.outside_reasons),
        )

    def to_dict(self) -> dict[str, object]:
        """Return every field by name as JSON has it (records as their JSON objects)."""
        return {f.name: _json(getattr(self, f.name)) for f in fields(self)}


def _json(value: object) -> object:
    if isinstance(value, (VerdictRecord, StatusRecord, ResultRecord)):
        return value.to_dict()
    if isinstance(value, MotionWindow):
        return {'start_stamp_ns': value.start_stamp_ns, 'end_stamp_ns': value.end_stamp_ns}
    if isinstance(value, tuple):
        return [_json(v) for v in value]
    return value


def _peak_velocities(states: tuple[JointStateSample, ...], names: list[str],
                     convention: str) -> Optional[tuple[float, float]]:
    """
    Peak |absolute angular velocity| per link of joint states (finite differences if none).

    The velocity limits bound the links' absolute velocities (the paper's
    phi1', phi2'), so a relative joint 2 is turned into phi2' first.
    """
    peaks = [0.0, 0.0]
    previous: Optional[tuple[float, list[float]]] = None
    measured = False
    for state in states:
        velocity = state.ordered('velocity', names)
        if velocity is not None:
            values = [abs(v) for v in to_paper(velocity, convention)]
        else:
            ordered = state.ordered('position', names)
            if ordered is None:
                continue
            position = list(to_paper(ordered, convention))
            stamp = state.stamp_ns * 1e-9
            differences = None
            if previous is not None and stamp > previous[0]:
                differences = [abs(p - q) / (stamp - previous[0])
                               for p, q in zip(position, previous[1])]
            previous = (stamp, position)
            if differences is None:
                continue
            values = differences
        measured = True
        peaks = [max(p, v) for p, v in zip(peaks, values)]
    return (peaks[0], peaks[1]) if measured else None


def _ended_by(run: RunFile, result: Optional[ResultRecord]) -> Optional[str]:
    """Say what ended a run: the server's result, else the simulator's status, the verdict..."""
    if result is not None:
        return 'result'
    if run.end in TERMINAL_STATES:
        return 'status'
    return run.end


def _number(value: object) -> Optional[float]:
    return value if isinstance(value, (int, float)) and not isinstance(value, bool) else None


def _integer(value: object) -> Optional[int]:
    return value if isinstance(value, int) and not isinstance(value, bool) else None


def _flag(value: object) -> Optional[bool]:
    return value if isinstance(value, bool) else None


def _text(value: object) -> Optional[str]:
    return value if isinstance(value, str) else None


def _numbers(value: object) -> Optional[tuple[float, ...]]:
    """Return a JSON list of numbers as a tuple, else None."""
    if not isinstance(value, (list, tuple)):
        return None
    numbers = tuple(n for n in (_number(v) for v in value) if n is not None)
    return numbers if len(numbers) == len(value) else None


def _pair(first: object, second: object) -> Optional[tuple[float, float]]:
    a, b = _number(first), _number(second)
    return None if a is None or b is None else (a, b)

"""
The one reader of the recorder's files: a run file (or an outside file) as typed records.

:func:`read_run` reads a file with the ``mcap`` reader, routes its messages
through the same :mod:`router` as the recorder did (patiently: nothing times
out before the end of the file), reading the routing fields from the bytes
as the recorder does (:mod:`cdr`), and returns a frozen :class:`RunFile`:
the goal message, the verdict, the trajectories (with the start of each in
the arm's clock), the statuses, the result and the joint states of the
motion window, with the file's parameters and metadata. ``replay
--summary``, the run pictures (:mod:`twolink_reach_ros.viz.run_plot`) and
the tests read files through it.

The start of each trajectory in the arm's clock follows the router's rule
for the window, first match wins: its header stamp when set (a preempting
trajectory, a correction at a switch instant); the next "moving" status of
its goal that came after it; for the first trajectory, the first "moving"
or the window's start; the arm's clock when it was received (the joint
states' stamps by log time). A run whose window start nothing gives (an arm
without statuses and results, a trajectory not stamped) takes its motion
from that estimated start of its first trajectory.
"""

from dataclasses import dataclass, replace
from functools import lru_cache
from pathlib import Path
from typing import Any, Iterable, Optional, Sequence, TYPE_CHECKING, TypeVar

from mcap.reader import make_reader

from twolink_reach_ros.control.topics import (GOAL_TOPIC, JOINT_STATES_TOPIC, RESULT_TOPIC,
                                              role_of, STATUS_TOPIC, TRAJECTORY_TOPIC,
                                              VERDICT_TOPIC)
from twolink_reach_ros.core.records import Record, ResultRecord, StatusRecord, VerdictRecord
from twolink_reach_ros.core.units import NS
from twolink_reach_ros.recording import cdr, mcap_io, router

if TYPE_CHECKING:                       # for the annotations only: rosbags loads when used
    from rosbags.typesys.store import Typestore

#: A record class (VerdictRecord, ...) read from a file's messages.
AnyRecord = TypeVar('AnyRecord', bound=Record)


@dataclass(frozen=True)
class Recorded:
    """
    One message of a file: its topic role, channel topic, log time [ns] and CDR bytes.

    ``role`` is None for a topic that is no topic of a run (:func:`role_of`).
    """

    role: Optional[str]
    topic: str
    log_time_ns: int
    data: bytes


@dataclass(frozen=True)
class GoalMessage:
    """The goal message of a run: its id (header.frame_id), joint names and positions [rad]."""

    frame_id: str
    names: tuple[str, ...]
    positions: tuple[float, ...]
    log_time_ns: int


@dataclass(frozen=True)
class JointStateSample:
    """A recorded joint state: stamp [ns, the arm's clock], names, and its arrays (SI)."""

    stamp_ns: int
    names: tuple[str, ...]
    position: tuple[float, ...]
    velocity: tuple[float, ...]
    effort: tuple[float, ...]
    log_time_ns: int

    def ordered(self, field: str, names: Sequence[str]) -> Optional[tuple[float, ...]]:
        """Return ``field`` ('position', ...) in the order of ``names``; None when absent."""
        values: tuple[float, ...] = getattr(self, field)
        if len(values) < len(names):
            return None
        if all(name in self.names for name in names):
            return tuple(float(values[self.names.index(name)]) for name in names)
        return tuple(float(v) for v in values[:len(names)])


@dataclass(frozen=True)
class TrajectoryMessage:
    """
    A recorded trajectory: goal id, header stamp [ns], joint names and its points.

    ``time`` is each point's time_from_start [s]; ``positions``,
    ``velocities``, ``accelerations`` and ``effort`` one tuple per point (an
    empty tuple where the point has none); ``start_ns`` when it starts in
    the arm's clock (the module docstring says how it is found), or None.
    """

    goal_id: str
    stamp_ns: int
    joint_names: tuple[str, ...]
    time: tuple[float, ...]
    positions: tuple[tuple[float, ...], ...]
    velocities: tuple[tuple[float, ...], ...]
    accelerations: tuple[tuple[float, ...], ...]
    effort: tuple[tuple[float, ...], ...]
    log_time_ns: int
    start_ns: Optional[int] = None


@dataclass(frozen=True)
class RunFile:
    """
    What a recorder's file holds, routed as the recorder routed it.

    ``kind`` is 'run' or 'outside' (the session's messages of no run: the
    event fields are then empty and ``joint_states`` holds them all).
    ``goal_received`` is False when the run's goal message never reached the
    recorder (its verdict or another message opened the run), None for a
    file written before the recorder noted it. ``start_ns`` and ``end_ns``
    are the motion window in the arm's clock (None when unknown); ``end``
    what ended the run (the file's record, else the router's);
    ``joint2_angle`` the convention of its joint states and records;
    ``parameters`` as :func:`mcap_io.read_parameters` reads them, ``record``
    the file's ``twolink_run`` (``twolink_outside``) record, and
    ``outside_reasons`` the JSON of its reasons (an outside file's).
    """

    path: Path
    kind: str
    goal_id: Optional[str]
    goal_received: Optional[bool]
    goal: Optional[GoalMessage]
    verdict: Optional[VerdictRecord]
    trajectories: tuple[TrajectoryMessage, ...]
    statuses: tuple[StatusRecord, ...]
    result: Optional[ResultRecord]
    joint_states: tuple[JointStateSample, ...]
    start_ns: Optional[int]
    end_ns: Optional[int]
    end: Optional[str]
    outcome: Optional[str]
    parameters: dict[str, Any]
    joint_names: tuple[str, ...]
    joint2_angle: str
    record: dict[str, str]
    topics: dict[str, mcap_io.TopicSummary]
    log_span: float
    messages: int
    outside_reasons: dict[str, Any]


def _messages(path: Path) -> list[Recorded]:
    """Return every message of a file in log-time order (Recorded), with the mcap reader."""
    found = []
    with open(path, 'rb') as stream:
        for _, channel, message in make_reader(stream).iter_messages(log_time_order=True):
            found.append(Recorded(role_of(channel.topic), channel.topic, message.log_time,
                                  bytes(message.data)))
    return found


def _route(messages: Iterable[Recorded],
           goal_id: Optional[str]) -> tuple[Optional[router.Run], list[Recorded]]:
    """Route a file's messages; return (the run of ``goal_id``, else the first, its items)."""
    routing: router.Router[Recorded] = router.Router(router.PATIENT)
    runs: list[router.Run] = []
    written: dict[int, list[Recorded]] = {}         # run number -> its messages

    def take(actions: Iterable[router.Action[Recorded]]) -> None:
        for action in actions:
            if isinstance(action, router.Open):
                runs.append(action.run)
                written[action.run.number] = []
            elif isinstance(action, router.Write):
                written.setdefault(action.run.number, []).append(action.item)
    last = 0
    for message in messages:
        if message.role is None:
            continue
        event = cdr.event_of(message.role, message.data, message.log_time_ns, message)
        if event is not None:
            take(routing.handle(event))
            last = message.log_time_ns
    take(routing.finish(last))
    if not runs:
        return None, []
    run = next((r for r in runs if goal_id and r.label == goal_id), runs[0])
    return run, sorted(written.get(run.number, []), key=lambda m: m.log_time_ns)


def _records(record_class: type[AnyRecord], messages: Iterable[Recorded]) -> list[AnyRecord]:
    records = []
    for message in messages:
        try:
            record = record_class.from_json(cdr.string(message.data))
        except cdr.CdrError:
            record = None
        if record is not None:
            records.append(record)
    return records


def _joint_states(messages: Iterable[Recorded]) -> tuple[JointStateSample, ...]:
    samples = []
    for message in messages:
        try:
            stamp, _, names, position, velocity, effort = cdr.joint_state(message.data, True)
        except cdr.CdrError:
            continue
        samples.append(JointStateSample(stamp, tuple(names), tuple(position), tuple(velocity),
                                        tuple(effort), message.log_time_ns))
    return tuple(sorted(samples, key=lambda s: s.stamp_ns))


@lru_cache(maxsize=1)
def _typestore() -> 'Typestore':
    """Return rosbags' Jazzy types (a trajectory is decoded whole, with its points)."""
    from rosbags.typesys import get_typestore, Stores
    return get_typestore(Stores.ROS2_JAZZY)


def _trajectory(message: Recorded) -> TrajectoryMessage:
    # (Any: a message of rosbags' classes, made from the type definitions at run time)
    decoded: Any = _typestore().deserialize_cdr(message.data,
                                                'trajectory_msgs/msg/JointTrajectory')
    points = decoded.points

    def rows(name: str) -> tuple[tuple[float, ...], ...]:
        return tuple(tuple(float(x) for x in getattr(p, name)) for p in points)
    stamp = decoded.header.stamp
    return TrajectoryMessage(
        goal_id=str(decoded.header.frame_id), stamp_ns=int(stamp.sec) * NS + int(stamp.nanosec),
        joint_names=tuple(decoded.joint_names),
        time=tuple(int(p.time_from_start.sec) + int(p.time_from_start.nanosec) / NS
                   for p in points),
        positions=rows('positions'), velocities=rows('velocities'),
        accelerations=rows('accelerations'), effort=rows('effort'),
        log_time_ns=message.log_time_ns)


def _arm_clock_at(log_time_ns: int, states: Sequence[JointStateSample]) -> Optional[int]:
    """Return the arm's clock (ns) at a log time, from the joint states' stamps, or None."""
    before = [s for s in states if s.log_time_ns <= log_time_ns]
    if before:
        latest = max(before, key=lambda s: s.log_time_ns)
        return latest.stamp_ns + (log_time_ns - latest.log_time_ns)
    if states:
        first = min(states, key=lambda s: s.log_time_ns)
        return first.stamp_ns - (first.log_time_ns - log_time_ns)
    return None


def _starts(trajectories: Iterable[TrajectoryMessage],
            statuses_with_times: Iterable[tuple[int, StatusRecord]],
            window_start: Optional[int],
            states: Sequence[JointStateSample]) -> tuple[TrajectoryMessage, ...]:
    """
    Give each trajectory its start in the arm's clock (see the module docstring).

    ``statuses_with_times``: (log time, status) of the run's statuses.
    """
    moving = [(log_time, s) for log_time, s in statuses_with_times
              if s.state == 'moving' and isinstance(s.stamp_ns, int)]
    used: set[int] = set()
    result = []
    for number, trajectory in enumerate(trajectories):
        start: Optional[int] = trajectory.stamp_ns or None
        if start is None:
            for k, (log_time, status) in enumerate(moving):
                if k not in used and log_time >= trajectory.log_time_ns and \
                        status.goal_id == trajectory.goal_id:
                    used.add(k)
                    start = status.stamp_ns
                    break
        if start is None and number == 0:
            start = window_start
        if start is None:
            start = _arm_clock_at(trajectory.log_time_ns, states)
        result.append(replace(trajectory, start_ns=start))
    return tuple(result)


def read_run(path: mcap_io.PathLike) -> RunFile:
    """
    Return the :class:`RunFile` of a recorder's file.

    Raises :class:`mcap_io.McapFileError` (one line) for a file that is not a
    readable, complete MCAP file.
    """
    run_path = Path(path)

    def action() -> RunFile:
        return _read(run_path)
    return mcap_io.wrap_errors(run_path, action)


def _read(path: Path) -> RunFile:
    metadata = mcap_io.read_metadata(path)
    parameters = mcap_io.read_parameters(path)
    topics = mcap_io.read_topics(path)
    messages = _messages(path)
    span = (messages[-1].log_time_ns - messages[0].log_time_ns) / NS if messages else 0.0
    names = tuple(parameters.get('joint_names') or ('joint1', 'joint2'))
    if mcap_io.OUTSIDE_RECORD in metadata:
        record = metadata[mcap_io.OUTSIDE_RECORD]
        return RunFile(
            path=path, kind='outside', goal_id=None, goal_received=None, goal=None,
            verdict=None, trajectories=(), statuses=(), result=None,
            joint_states=_joint_states([m for m in messages
                                        if m.role == JOINT_STATES_TOPIC]),
            start_ns=None, end_ns=None, end=record.get('end'), outcome=None,
            parameters=parameters, joint_names=names,
            joint2_angle=parameters.get('joint2_angle') or 'absolute', record=record,
            topics=topics, log_span=span, messages=len(messages),
            outside_reasons=mcap_io.json_field(record, 'reasons'))
    record = metadata.get(mcap_io.RUN_RECORD, {})
    run, mine = _route(messages, record.get('goal_id'))
    by_role: dict[Optional[str], list[Recorded]] = {}
    for message in mine:
        by_role.setdefault(message.role, []).append(message)
    verdicts = _records(VerdictRecord, by_role.get(VERDICT_TOPIC, []))
    status_messages = by_role.get(STATUS_TOPIC, [])
    statuses = _records(StatusRecord, status_messages)
    results = _records(ResultRecord, by_role.get(RESULT_TOPIC, []))
    goal = None
    for message in by_role.get(GOAL_TOPIC, []):
        try:
            _, frame_id, goal_names, positions = cdr.joint_state(message.data)
        except cdr.CdrError:
            continue
        goal = GoalMessage(frame_id, tuple(goal_names), tuple(positions), message.log_time_ns)
        break
    states = _joint_states(by_role.get(JOINT_STATES_TOPIC, []))
    every_state = _joint_states([m for m in messages if m.role == JOINT_STATES_TOPIC])
    decoded = []
    for message in by_role.get(TRAJECTORY_TOPIC, []):
        try:
            decoded.append(_trajectory(message))
        except Exception:  # noqa: B902 - rosbags' decoding errors: an unreadable trajectory
            continue
    timed = []
    for message in status_messages:
        parsed = _records(StatusRecord, [message])
        if parsed:
            timed.append((message.log_time_ns, parsed[0]))
    start_ns = run.start_ns if run else None
    end_ns = run.end_ns if run else None
    trajectories = _starts(decoded, timed, start_ns, every_state)
    if start_ns is None and trajectories and trajectories[0].start_ns is not None:
        # no status, stamp or result says when the motion started (an arm without
        # them): from the first trajectory's receipt in the arm's clock, as it was
        start_ns = trajectories[0].start_ns
        states = tuple(s for s in every_state
                       if s.stamp_ns >= start_ns and (end_ns is None or s.stamp_ns <= end_ns))
    verdict = verdicts[0] if verdicts else None
    convention = (parameters.get('joint2_angle')
                  or (verdict.joint2_angle if verdict is not None else None) or 'absolute')
    received = record.get('goal_received')
    return RunFile(
        path=path, kind='run',
        goal_id=record.get('goal_id') or (run.label if run is not None else None),
        goal_received=(received == 'true') if received in ('true', 'false') else None,
        goal=goal, verdict=verdict,
        trajectories=trajectories,
        statuses=tuple(statuses), result=results[0] if results else None,
        joint_states=states, start_ns=start_ns, end_ns=end_ns,
        end=record.get('end') or (run.end if run else None),
        outcome=(run.outcome if run else None) or record.get('outcome') or None,
        parameters=parameters, joint_names=names, joint2_angle=convention, record=record,
        topics=topics, log_span=span, messages=len(messages), outside_reasons={})

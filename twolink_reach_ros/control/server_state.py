"""
What the reach_server's core knows and what it asks the node to do (no ROS).

The records that :mod:`server_core` (goals, stops, completion) and
:mod:`stream` (streamed targets) share: the latest measured state of the
arm, the motion being executed and the state of a live stream; and the
actions the core returns for the node to carry out in order (publish a
verdict, a trajectory or a result; log a line); and the one rule of when a
trajectory is sent in time for its stamp (:func:`sent_in_time`).
"""

from dataclasses import dataclass, field
from typing import TypeAlias, Union

from twolink_reach_ros.control.goals import error_record, short_id
from twolink_reach_ros.core.conventions import from_paper
from twolink_reach_ros.core.motion import PlannedMotion
from twolink_reach_ros.core.records import ResultRecord, VerdictRecord
from twolink_reach_ros.core.tolerances import TRANSPORT_SHARE

#: Two joint values (rad, rad/s): the paper's phi, or the message convention's q.
Pair: TypeAlias = tuple[float, float]


@dataclass(frozen=True)
class PublishVerdict:
    """A verdict to publish on ``twolink/verdict``."""

    record: VerdictRecord


@dataclass(frozen=True)
class PublishTrajectory:
    """A trajectory to send: ``motion`` (paper's phi, from its start) stamped ``stamp_ns``."""

    goal_id: str
    motion: PlannedMotion
    stamp_ns: int           # 0: starts on receipt


@dataclass(frozen=True)
class PublishResult:
    """A result to publish on ``twolink/result``."""

    record: ResultRecord


@dataclass(frozen=True)
class Log:
    """A line for the node's logger."""

    level: str              # 'info', 'warning' or 'error'
    text: str


#: What the core asks the node to do.
Action: TypeAlias = Union[PublishVerdict, PublishTrajectory, PublishResult, Log]


@dataclass
class Measurement:
    """The latest joint state of the arm, as the core keeps it."""

    position: Pair          # paper's phi (rad)
    velocity: Pair          # rad/s
    stamp_ns: int           # the arm's clock
    wall: float             # when it arrived (s, monotonic)
    joint_position: tuple[float, ...]   # as measured, in the message convention
    joint_velocity: tuple[float, ...]


@dataclass
class Stream:
    """What the server knows of a live stream of targets, besides its motion."""

    anonymous: bool                 # its id was made up (target-N)
    sent_wall: float                # when its latest trajectory was planned (s, monotonic)
    # (target phi, joint target) waiting for target_period
    pending: tuple[Pair, list[float]] | None = None
    refusal: str | None = None      # the reason of the latest refused target, in a row
    plan_seconds: list[float] = field(default_factory=list)   # wall time of each plan (s)
    late_plans: int = 0             # plans done after their switch instant, dropped


@dataclass
class Active:
    """The motion being executed: a goal's, a stop's or a stream's."""

    goal_id: str
    target: Pair                    # paper's phi
    motion: PlannedMotion
    start_ns: int                   # the arm's clock; estimated until ``start_known``
    start_known: bool
    first_start_ns: int
    planned_T: float
    corrections: int = 0
    kind: str = 'goal'              # or 'stop' or 'stream'
    joint_target: list[float] | None = None     # the target as given, message convention
    stream: Stream | None = None    # set when kind is 'stream'
    # the arm's clock when its trajectory was sent (the first estimate of its start), and
    # whether the arm was found at rest at the plan's start by then plus T (ServerCore)
    sent_ns: int = 0
    not_started: bool = False


def verdict_actions(record: VerdictRecord) -> list[Action]:
    """Return the actions that publish a verdict: a refused goal is logged once, here."""
    if record.error:
        return [Log('warning', f'goal {short_id(record.goal_id)}: {record.error}'),
                PublishVerdict(record)]
    return [PublishVerdict(record)]


def why_not(record: VerdictRecord) -> str:
    """Return why a planned goal gets no trajectory."""
    if record.error:
        return str(record.error)
    if record.plan == 'full_model':
        return ('a plan of the full model (com_offset) and outside_domain is reject, which '
                "executes the paper's relay only: verdict only")
    return 'outside R(M*) and outside_domain is reject: verdict only'


def result_action(goal_id: str, outcome: str, reason: str | None,
                  convention: str) -> PublishResult:
    """Return the action that publishes a result with no motion of its own."""
    return PublishResult(ResultRecord(goal_id=goal_id, outcome=outcome, reason=reason,
                                      joint2_angle=convention))


def error_verdict(goal_id: str, error: str, convention: str, start: Pair | None = None,
                  target: Pair | None = None) -> VerdictRecord:
    """Return the verdict of a goal that cannot be planned (``start``, ``target``: phi)."""
    def convert(values: Pair | None) -> list[float] | None:
        return None if values is None else list(from_paper(values, convention))
    return error_record(goal_id, error, start=convert(start), target=convert(target),
                        convention=convention)


def sent_in_time(done_ns: int, switch_ns: int, lead_ns: int) -> bool:
    """
    Tell whether a trajectory sent at ``done_ns`` reaches the arm before its stamp ``switch_ns``.

    It must leave ``TRANSPORT_SHARE`` of the lead (arm's clock, ns) for its
    way: one that comes after its stamp is executed from inside (the arm
    leaves the plan), one that comes after its end is dropped (as JTC does).
    """
    return done_ns + int(round(TRANSPORT_SHARE * lead_ns)) <= switch_ns

"""
What goes into the router: its events and settings (pure: no ROS, no files).

The events (a message received, time passing), the router's settings and
its named times; the actions that come out are :mod:`run_record`'s.
:mod:`router` says how they are used.
"""

from dataclasses import dataclass, replace
from typing import Any, ClassVar, Generic, Optional, TypeVar, Union

from twolink_reach_ros.core.units import NS

#: A timeout that never expires (``replay --summary`` reads a whole file so).
NEVER = float('inf')
#: The statuses that end a motion.
TERMINAL_STATES = ('done', 'preempted', 'aborted')
#: The result outcomes of the server, and the status that matches each.
OUTCOME_OF_STATE = {'done': 'succeeded', 'preempted': 'preempted', 'aborted': 'aborted'}
#: The reason of a late message outside (:func:`late_for_closed_run`).
LATE = 'late: its run had closed'
#: How many runs closed without some message the router remembers, for their late ones.
LATE_MEMORY = 10_000
#: After the recorder stalled (stopped, starved), how long DDS may take to deliver again
#: what its reader missed meanwhile: a reliable writer offers it at its next heartbeat,
#: Fast DDS's default period being 3 s. No wait (verdict_timeout) counts during it.
REPAIR_NS = 3_000_000_000


@dataclass(frozen=True)
class Settings:
    """The router's timing, in nanoseconds of receive time, and its buffer bound."""

    verdict_timeout_ns: float = 3_000_000_000
    close_delay_ns: float = 500_000_000
    max_run_ns: float = 600_000_000_000
    hold_ns: float = 500_000_000
    outside_hold_ns: float = 500_000_000
    max_buffered: int = 50_000


#: For reading a whole file: nothing times out, the buffer is unbounded.
PATIENT = Settings(verdict_timeout_ns=NEVER, close_delay_ns=NEVER, max_run_ns=NEVER,
                   hold_ns=NEVER, outside_hold_ns=NEVER, max_buffered=10**12)


# -- events ---------------------------------------------------------------------

#: What a caller hands in with each message and gets back in its Write or Outside,
#: never looked into (the recorder's Received, the file reader's Recorded): a
#: Router[Item] is fed events of Item and acts with them.
Item = TypeVar('Item')
#: The same in the frozen events and actions (read-only: an event of any item is
#: an event of object, which is what the rules take). An event made without item
#: carries None (the router's tests do so), whatever Item is: hence the
#: ``type: ignore[assignment]`` of each default.
Item_co = TypeVar('Item_co', covariant=True)


@dataclass(frozen=True)
class Goal(Generic[Item_co]):
    """A goal message: ``frame_id`` its id ('' when the server names it), its positions."""

    now_ns: int
    frame_id: str
    item: Item_co = None    # type: ignore[assignment]  # see Item_co
    target: Optional[tuple[float, ...]] = None      # message order; None when unread
    kind: ClassVar[str] = 'goal'


@dataclass(frozen=True)
class Verdict(Generic[Item_co]):
    """
    A verdict: its goal id (None when unreadable); ``trajectory``: one follows.

    ``target``: the goal's target as the verdict gives it (joint order), ()
    when it gives one that is no list of numbers, None when it gives none;
    ``stream``: a verdict of a streamed target; ``stop``: the verdict of a
    stop of the stop service (its plan is "stop").
    """

    now_ns: int
    goal_id: Optional[str]
    trajectory: bool = True
    item: Item_co = None    # type: ignore[assignment]  # see Item_co
    target: Optional[tuple[float, ...]] = None
    stream: bool = False
    stop: bool = False
    kind: ClassVar[str] = 'verdict'


@dataclass(frozen=True)
class Target(Generic[Item_co]):
    """A streamed target (twolink/target): its stream id (header.frame_id)."""

    now_ns: int
    goal_id: Optional[str]
    item: Item_co = None    # type: ignore[assignment]  # see Item_co
    kind: ClassVar[str] = 'target'


@dataclass(frozen=True)
class Trajectory(Generic[Item_co]):
    """A trajectory: its goal id (header.frame_id) and header.stamp (0: starts on receipt)."""

    now_ns: int
    goal_id: Optional[str]
    stamp_ns: int = 0
    item: Item_co = None    # type: ignore[assignment]  # see Item_co
    kind: ClassVar[str] = 'trajectory'


@dataclass(frozen=True)
class Status(Generic[Item_co]):
    """A simulator status: goal id, state, stamp_ns (None when missing)."""

    now_ns: int
    goal_id: Optional[str]
    state: str
    stamp_ns: Optional[int] = None
    item: Item_co = None    # type: ignore[assignment]  # see Item_co
    kind: ClassVar[str] = 'status'


@dataclass(frozen=True)
class Result(Generic[Item_co]):
    """
    A server result: goal id, outcome, start_stamp_ns and end_stamp_ns (None when unknown).

    ``corrections``: the correction trajectories the server sent after the first.
    """

    now_ns: int
    goal_id: Optional[str]
    outcome: str
    start_stamp_ns: Optional[int] = None
    end_stamp_ns: Optional[int] = None
    item: Item_co = None    # type: ignore[assignment]  # see Item_co
    corrections: int = 0
    kind: ClassVar[str] = 'result'


@dataclass(frozen=True)
class Stream(Generic[Item_co]):
    """A stamped stream message (joint state, clock, markers); stamp None when unreadable."""

    now_ns: int
    topic: str
    stamp_ns: Optional[int]
    item: Item_co = None    # type: ignore[assignment]  # see Item_co
    kind: ClassVar[str] = 'stream'


@dataclass(frozen=True)
class Tick:
    """Time passes (timeouts, held messages)."""

    now_ns: int
    kind: ClassVar[str] = 'tick'


#: The messages that name their goal id (found by it).
EventMessage = Union[Verdict[Item_co], Target[Item_co], Trajectory[Item_co], Status[Item_co],
                     Result[Item_co]]
Event = Union[Goal[Item_co], EventMessage[Item_co], Stream[Item_co], Tick]


def with_times(settings: Settings, **seconds: float) -> Settings:
    """Return ``settings`` with some durations given in seconds (``close_delay=0.5``)."""
    changes: dict[str, Any] = {f'{name}_ns': value * NS for name, value in seconds.items()}
    return replace(settings, **changes)

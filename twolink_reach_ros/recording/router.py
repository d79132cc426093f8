"""
Which recorded message belongs to which goal's run (pure: no ROS, no files).

The recorder and every reader of its files (:mod:`run_file`, so ``replay``
and the run pictures) feed messages through a :class:`Router`, so a file is
cut and read by the same rules. Events go in, each with ``now_ns`` (when it
was received: the recorder's wall clock, or a file's log time) and an
opaque ``item`` (what to write: a ``Router[Item]`` is fed events of Item and
hands each item back in a Write or an Outside); actions come out::

    router = Router(Settings(close_delay_ns=500_000_000))
    for action in router.handle(Goal(now_ns, 'g1', item)):
        ...     # Open(run), Write(run, item, now_ns, flush, kind), Close(run, reason),
                # Outside(item, kind, reason, goal_id)

:meth:`Router.finish` ends everything, :meth:`Router.release` writes at once
the stream messages held for a run (its file closes a chunk). Every item
handed in comes out once, in a Write or an Outside; every run opened is
closed. Stamps are integer nanoseconds of the arm's clock.

Nothing on the wire ties one goal's messages together, so the router infers
the runs (docs/design.md says why and what the wire gives it). Each rule is
a function of this module with a test of the same name in
test/test_router.py, and docs/recordings.md says them in words:

- a message joins a run: :func:`join_oldest_lacking`,
  :func:`join_run_lacking_its_goal`, :func:`match_goal_without_id`,
  :func:`merge_late_goal`, :func:`join_live_stream`, or is a closed run's
  late one: :func:`late_for_closed_run`;
- or it waits, then corrects a run or opens one: :func:`wait_for_younger_run`,
  :func:`wait_behind_correction`, :func:`correct_youngest`;
- a stream message goes by its stamp: :func:`decide_stream`, a boundary's
  to the older motion: :func:`contested`;
- a run ends and closes: :func:`end_windows`, :func:`complete_or_overdue`,
  :func:`streams_passed`, or is given up: :func:`waited_for_verdict`,
  :func:`give_up`.

A :class:`Run` is the state of one run; only its own methods change it.
"""

from bisect import bisect_right
from collections import Counter, deque
from dataclasses import dataclass, replace
from itertools import accumulate
import re
from typing import (Any, ClassVar, Final, Generic, Iterable, Literal, Optional, Sequence,
                    TypeVar, Union)

from twolink_reach_ros.core.units import NS

#: The id the server gives a goal without one (``goal-N``).
SERVER_NAMED = re.compile(r'goal-[0-9]+')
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


# -- actions --------------------------------------------------------------------

@dataclass(frozen=True)
class Open:
    """Create the run's file (``run.label`` names it)."""

    run: 'Run'


@dataclass(frozen=True)
class Write(Generic[Item_co]):
    """Write ``item`` (received at ``now_ns``) into the run's file; ``flush``: close the chunk."""

    run: 'Run'
    item: Item_co
    now_ns: int
    flush: bool
    kind: str


@dataclass(frozen=True)
class Close:
    """Close the run's file; ``reason`` is what ended the run."""

    run: 'Run'
    reason: str


@dataclass(frozen=True)
class Outside(Generic[Item_co]):
    """``item`` belongs to no run (``reason`` says why; ``goal_id`` of an event message)."""

    item: Item_co
    kind: str
    reason: str
    goal_id: Optional[str] = None


Action = Union[Open, Write[Item_co], Close, Outside[Item_co]]


# -- a run ------------------------------------------------------------------------

class Run:
    """
    What the router knows of one goal's run: read its attributes, only its methods change them.

    The motion window, in the arm's clock, is [``start_ns``, ``end_ns``].
    """

    __slots__ = ('number', 'frame_id', 'goal_id', 'opened_ns', 'floor_ns', 'goal_target',
                 'goal_received', 'stream', 'stop', 'target', 'verdict', 'verdict_ns', 'motion',
                 'trajectories', 'trajectory_ns', 'moving', 'moving_ns', 'movings', 'terminal',
                 'terminal_ns', 'terminals', 'result', 'result_start_ns', 'result_end_ns',
                 'corrections', 'superseded_ns',
                 'ended_ns', 'end', 'is_open', 'closed', 'early', 'late')

    def __init__(self, number: int, frame_id: str, opened_ns: int, floor_ns: Optional[int],
                 goal_received: bool = True,
                 goal_target: Optional[tuple[float, ...]] = None) -> None:
        # who it is
        self.number = number                # in opening order
        self.frame_id = frame_id
        self.goal_id: Optional[str] = frame_id or None      # None: its verdict names it
        self.opened_ns = opened_ns          # receive time of its first message
        self.floor_ns = floor_ns            # its motion starts later (Router._floor)
        self.goal_target = goal_target      # the positions of its goal message
        # what it got
        self.goal_received = goal_received
        self.stream = False                 # a streamed target's run
        self.stop = False                   # a stop's run (its verdict's plan is "stop")
        self.target: Optional[tuple[float, ...]] = None     # the target its verdict gives
        self.verdict = False
        self.verdict_ns = 0                 # when its verdict came
        self.motion: Optional[bool] = None  # from the verdict: a trajectory follows (or not)
        self.trajectories = 0
        self.trajectory_ns: Optional[int] = None
        self.moving = False
        self.moving_ns: Optional[int] = None
        self.movings = 0                    # "moving" statuses (a correction's too)
        self.terminal: Optional[str] = None         # 'done', 'preempted' or 'aborted'
        self.terminal_ns: Optional[int] = None
        self.terminals = 0                  # end statuses
        self.result: Optional[str] = None           # the result's outcome
        self.result_start_ns: Optional[int] = None
        self.result_end_ns: Optional[int] = None
        self.corrections = 0                # the result's count of correction trajectories
        # how it ends
        self.superseded_ns: Optional[int] = None    # start of a younger run's motion
        self.ended_ns: Optional[int] = None         # receive time when the run ended
        self.end: Optional[str] = None              # what ended it
        # its file
        self.is_open = False                # Open emitted
        self.closed = False
        # writes before Open, of the items of its Router (a Router[Item] hands them out
        # as Write[Item]; a Run holds writes of any item type)
        self.early: list[Write[Any]] = []
        # what a closed run of its id lacked, when its first message may be that run's
        # late one: its file opens only once it gets a message of another kind
        self.late: Optional[frozenset[str]] = None

    @property
    def label(self) -> str:
        """Return the run's goal id, or its frame_id, or ``unnamed-N``."""
        return self.goal_id or self.frame_id or f'unnamed-{self.number}'

    @property
    def start_ns(self) -> Optional[int]:
        """Start of the motion window: "moving", else the trajectory's stamp, else the result's."""
        for value in (self.moving_ns, self.trajectory_ns, self.result_start_ns):
            if value is not None:
                return value
        return None

    @property
    def own_end_ns(self) -> Optional[int]:
        """
        End of the motion by its own word: its end status, else its result (None: not known).

        A result that counts corrections ends it at the result's end at the
        earliest: their end statuses may come after it.
        """
        own = self.terminal_ns if self.terminal_ns is not None else self.result_end_ns
        if self.corrections and self.result_end_ns is not None and own is not None:
            own = max(own, self.result_end_ns)
        return own

    @property
    def end_ns(self) -> Optional[int]:
        """
        End of the motion window: its own end (:attr:`own_end_ns`), or a younger start.

        A younger start alone is an upper bound: the motion may have ended
        before it (:func:`contested`).
        """
        own = self.own_end_ns
        superseded = self.superseded_ns
        if own is None or superseded is None:
            return superseded if own is None else own
        return min(own, superseded)

    @property
    def outcome(self) -> Optional[str]:
        """Return the result's outcome, else the one of the terminal status, else None."""
        return self.result or OUTCOME_OF_STATE.get(self.terminal or '')

    @property
    def untouched(self) -> bool:
        """Tell whether nothing but the goal arrived yet (the verdict timeout applies)."""
        return not (self.verdict or self.trajectories or self.moving or self.terminal
                    or self.result is not None)

    def may_move(self) -> bool:
        """Tell whether a run without a known start may still have a motion."""
        return (self.motion is not False and self.terminal != 'aborted'
                and (self.ended_ns is None or self.trajectories > 0))

    def owes(self, kind: str) -> bool:
        """
        Tell whether its result counts more of ``kind`` than came ('trajectory', 'moving', 'end').

        A correction's messages may come after the result that counts them
        (a stalled recorder gets each topic at its own pace).
        """
        if not self.corrections or self.result is None or self.stream:
            return False
        came = {'trajectory': self.trajectories, 'moving': self.movings,
                'end': self.terminals}[kind]
        return came < 1 + self.corrections

    def owes_any(self) -> bool:
        """Tell whether a correction's trajectory or status its result counts has not come."""
        return any(self.owes(kind) for kind in ('trajectory', 'moving', 'end'))

    def may_go_on(self) -> bool:
        """Tell whether a run that has moved can take a correction: no result, no other end."""
        return (self.result is None and not self.closed
                and (self.ended_ns is None or self.end == 'done'))

    def may_be_corrected(self, stamp_ns: Optional[int]) -> bool:
        """
        Tell whether a correction stamped ``stamp_ns`` may join it (no younger run took it).

        One that may go on, or one superseded before its result came, when
        the correction is stamped within its window (before the younger
        run's start): the arm's clock passed that start before the
        correction's messages came (a stalled recorder gets each topic at its
        own pace). A new goal of the same id starts at that start or later,
        or at once (stamp 0), and opens a run of its own.
        """
        if self.may_go_on():
            return True
        start, superseded = self.start_ns, self.superseded_ns
        return (self.result is None and not self.closed and self.end == 'superseded'
                and bool(stamp_ns) and start is not None and superseded is not None
                and start <= (stamp_ns or 0) < superseded)

    # what it gets

    def take(self, event: EventMessage[object]) -> None:
        """Take the message it lacked (:func:`join_oldest_lacking` found it)."""
        if isinstance(event, Verdict):
            self.verdict = True
            self.verdict_ns = event.now_ns
            self.motion = event.trajectory
            self.target = event.target
            self.stream = event.stream
            self.stop = event.stop
        elif isinstance(event, Trajectory):
            self._take_trajectory(event.stamp_ns)
        elif isinstance(event, Status):
            if event.state == 'moving':
                if not self.moving:                 # (else a correction's, after the result)
                    self.moving_ns = event.stamp_ns
                self.moving = True
                self.movings += 1
            elif event.state in TERMINAL_STATES:
                if self.terminal_ns is None or event.stamp_ns is None or (
                        event.stamp_ns > self.terminal_ns):
                    self.terminal = event.state
                    self.terminal_ns = event.stamp_ns
                self.terminals += 1
                if self.end == 'superseded':        # its own word on how it ended
                    self.end = event.state
        elif isinstance(event, Result):
            self.take_result(event)

    def take_another(self, event: EventMessage[object]) -> None:
        """Take one more of a kind it has: a stream's, or a correction (its window goes on)."""
        if isinstance(event, Target):
            self.goal_received = True       # a stream's targets stand for its goal
        elif isinstance(event, Trajectory):
            self.resume()
            self._take_trajectory(event.stamp_ns)
        elif isinstance(event, Status):
            if event.state == 'moving':
                self.resume()
                self.moving = True
                self.movings += 1
            elif event.state in TERMINAL_STATES:
                self.terminals += 1
        elif isinstance(event, Result):
            self.take_result(event)

    def _take_trajectory(self, stamp_ns: int) -> None:
        if not self.trajectories and stamp_ns:
            self.trajectory_ns = stamp_ns
        self.trajectories += 1

    def take_result(self, event: Result[object]) -> None:
        """Take its result: the outcome and, for a motion, the window it gives."""
        self.result = event.outcome
        if self.motion is not False:
            self.result_start_ns = event.start_stamp_ns
            self.result_end_ns = event.end_stamp_ns
            self.corrections = event.corrections
        if self.end == 'superseded':
            self.end = self.result

    def take_goal(self) -> None:
        """Take its goal message (another message opened the run)."""
        self.goal_received = True

    def resume(self) -> None:
        """Go on after "done": a correction comes (its window goes on to the next end)."""
        if self.ended_ns is not None:
            self.terminal = self.terminal_ns = self.ended_ns = self.end = None

    def name(self, goal_id: str) -> None:
        """Take the id its verdict gives (a goal without id)."""
        self.goal_id = goal_id

    def lacked(self) -> frozenset[str]:
        """Return the kinds of message (:func:`kind_of`) it lacks: a late one may still come."""
        lacks = set()
        if not (self.goal_received or self.stop or self.stream):
            lacks.add('goal')
        if not self.verdict:
            lacks.add('verdict')
        if self.result is None:
            lacks.add('result')
        if self.motion is not False:
            lacks.update(kind for kind, has in (
                ('trajectory', self.trajectories), ('moving', self.moving),
                ('end', self.terminal is not None)) if not has or self.owes(kind))
        return frozenset(lacks)

    def suspect_late(self, lacks: frozenset[str]) -> None:
        """Hold its file: its messages may be the late ones (``lacks``) of a closed run."""
        self.late = lacks

    def confirm(self) -> None:
        """Take it for a run of its own: a message came that no closed run lacked."""
        self.late = None

    # how it ends

    def supersede(self, start_ns: int) -> None:
        """End this window at ``start_ns`` at the latest: a younger motion starts there."""
        if self.superseded_ns is None or start_ns < self.superseded_ns:
            self.superseded_ns = start_ns

    def end_at(self, now_ns: int, reason: str) -> None:
        """Mark the run ended at receive time ``now_ns``, for ``reason``."""
        self.ended_ns, self.end = now_ns, reason

    # its file

    def hold(self, write: Write[Any]) -> None:
        """Keep a write for when its file opens."""
        self.early.append(write)

    def open_file(self) -> list[Write[Any]]:
        """Open its file: return the writes held for it."""
        self.is_open = True
        early, self.early = self.early, []
        return early

    def give_up_early(self) -> list[Write[Any]]:
        """Return the writes held for its file, which never opens (merged into another run)."""
        early, self.early = self.early, []
        return early

    def leave(self) -> None:
        """Leave: closed, or merged into another run, it is passed over from now on."""
        self.closed = True

    def __repr__(self) -> str:
        return (f'Run(#{self.number} {self.label!r} window=[{self.start_ns}, {self.end_ns}] '
                f'end={self.end!r})')


# -- the rules: which run a message joins ---------------------------------------------

def join_oldest_lacking(runs: Sequence[Run], event: EventMessage[object]) -> Optional[Run]:
    """
    Return the oldest of the open runs of the event's id that lacks what it brings.

    A verdict goes to a run without one; a trajectory, "moving" or end
    status to a run whose verdict does not say that no trajectory follows,
    and that has no trajectory, no "moving" and no end status, no end
    status, or whose result counts a correction's that has not come
    (:meth:`Run.owes`); another status to a run not ended; a result to a run
    without one that may move, but a ``rejected`` one (a refused goal's)
    first to a run that may not. A target lacks nowhere
    (:func:`join_live_stream`).
    """
    if isinstance(event, Verdict):
        return next((r for r in runs if not r.verdict), None)
    if isinstance(event, Trajectory):
        return next((r for r in runs if r.motion is not False and not r.trajectories
                     or r.owes('trajectory')), None)
    if isinstance(event, Status):
        if event.state == 'moving':
            return next((r for r in runs if r.motion is not False and not r.moving
                         and r.terminal is None or r.owes('moving')), None)
        if event.state in TERMINAL_STATES:
            return next((r for r in runs if r.terminal is None and r.motion is not False
                         or r.owes('end')), None)
        return next((r for r in runs if r.ended_ns is None), None)
    if isinstance(event, Result):
        run = None
        if event.outcome == 'rejected':
            run = next((r for r in runs if r.result is None and r.motion is False), None)
        return run or next((r for r in runs if r.result is None and r.motion is not False),
                           None)
    return None


def join_live_stream(runs: Sequence[Run], event: EventMessage[object]) -> Optional[Run]:
    """
    Return the youngest run of a streamed target that takes the event, or None.

    A target goes to the youngest run of its id without a result, a stream's
    later verdict (a refused target, accepted again) to the youngest stream
    run without a result, a trajectory (each new target's, without hold) to
    the youngest stream run that may go on.
    """
    if isinstance(event, Target):
        return next((r for r in reversed(runs) if r.result is None and not r.closed), None)
    if isinstance(event, Verdict):
        return next((r for r in reversed(runs) if r.stream and r.result is None), None)
    if isinstance(event, Trajectory):
        return next((r for r in reversed(runs) if r.stream and r.may_go_on()), None)
    return None


def correct_youngest(runs: Sequence[Run], event: EventMessage[object]) -> Optional[Run]:
    """
    Return the run an event message takes once it waited in vain for a younger run.

    A trajectory or "moving" corrects the youngest run that has one and may
    go on (a run that ended at "done" goes on too, and one superseded before
    its result came: :meth:`Run.may_be_corrected`); a result goes to the
    oldest run without one, a run without motion included; one more end
    status (a stream's trajectories in flight, each refused) stays in the
    youngest run that has one. Nothing else is a correction.
    """
    if isinstance(event, Trajectory):
        return next((r for r in reversed(runs)
                     if r.trajectories and r.may_be_corrected(event.stamp_ns)), None)
    if isinstance(event, Status):
        if event.state == 'moving':
            return next((r for r in reversed(runs)
                         if r.moving and r.may_be_corrected(event.stamp_ns)), None)
        if event.state in TERMINAL_STATES:
            return next((r for r in reversed(runs) if r.terminal is not None), None)
    elif isinstance(event, Result):
        return next((r for r in runs if r.result is None), None)
    return None


def wait_for_younger_run(event: EventMessage[object], named: bool) -> bool:
    """
    Tell whether an event message no run takes waits ``hold_ns`` (else it opens a run).

    A target waits for the verdict that opens its stream's run; another
    message (not a verdict, which is never a correction) waits when an open
    run has its id (``named``): a younger goal of that id may be on its way.
    """
    return isinstance(event, Target) or (not isinstance(event, Verdict) and named)


def wait_behind_correction(event: EventMessage[object], waiting: Counter[str]) -> bool:
    """
    Tell whether a result or end status waits behind a message of its id that waits.

    ``waiting``: goal id -> messages waiting. The end of a corrected motion
    comes after its correction.
    """
    return ends_a_run(event) and bool(waiting[event.goal_id or ''])


def join_run_lacking_its_goal(runs: Iterable[Run], goal: Goal[object]) -> Optional[Run]:
    """
    Return the run a goal message joins, or None (it opens a run of its own).

    ``runs``: the open runs of its id, or for a goal without id the runs
    still without their goal. A goal joins the oldest that lacks it and
    whose verdict, if any came, gives its positions as the target (the
    topics are not ordered against each other, and DDS may deliver a goal
    again after its verdict and result); a goal without id only a run of a
    server-named id (``goal-N``) whose verdict gives its positions.
    """
    if goal.frame_id:
        lacking: Iterable[Run] = (r for r in runs if not r.goal_received)
    else:
        lacking = (r for r in runs if SERVER_NAMED.fullmatch(r.goal_id or '')
                   and same_target(r.target, goal.target))
    return next((r for r in lacking if r.target is None or goal.target is None
                 or same_target(r.target, goal.target)), None)


def kind_of(event: Union[Goal[object], EventMessage[object], Stream[object]]) -> str:
    """Return what a message is to a run: goal, verdict, trajectory, moving, end, result..."""
    if isinstance(event, Status):
        return ('moving' if event.state == 'moving'
                else 'end' if event.state in TERMINAL_STATES else 'status')
    return event.kind


def late_for_closed_run(closed: Sequence[tuple[frozenset[str], Optional[tuple[float, ...]]]],
                        event: Union[Goal[object], EventMessage[object]]) -> Optional[int]:
    """
    Return which closed run of its id a message that no open run takes may be late for.

    ``closed``: (what it lacked, the target its verdict gave) of each run
    of the id that closed without some message (:meth:`Run.lacked`), oldest
    first. A message is late for the oldest that lacked its kind (a goal:
    and whose verdict gives its positions, if both are known): a stopped or
    starved recorder gets one topic seconds after the others, after the run
    closed. Returns its index, or None: the message opens a run as usual.
    """
    kind = kind_of(event)
    target = event.target if isinstance(event, Goal) else None
    for index, (lacks, verdict_target) in enumerate(closed):
        if kind in lacks and (verdict_target is None or target is None
                              or same_target(verdict_target, target)):
            return index
    return None


def match_goal_without_id(runs: Iterable[Run], verdict: Verdict[object]) -> Optional[Run]:
    """
    Return the run of a goal without id whose positions the verdict gives, or None.

    ``runs``: the runs without id and without a verdict, oldest first. A
    verdict that no run of its id lacks names that run, else the oldest.
    """
    return next((r for r in runs if same_target(verdict.target, r.goal_target)), None)


def merge_late_goal(run: Run, match: Run, goal_id: str, hold_ns: float) -> bool:
    """
    Tell whether the goal without id of ``match`` is the late goal of ``run``.

    ``run`` (of the server-named id ``goal_id``) opened without its goal,
    ``hold_ns`` around ``match``'s goal: its goal came after its motion's
    statuses, and ``match`` merges into it.
    """
    return (not run.goal_received and bool(SERVER_NAMED.fullmatch(goal_id))
            and abs(match.opened_ns - run.opened_ns) <= hold_ns)


def same_target(verdict_target: Optional[Sequence[float]],
                goal_target: Optional[Sequence[float]]) -> bool:
    """Tell whether a verdict's target (joint order) is a goal's positions (message order)."""
    return (verdict_target is not None and goal_target is not None
            and sorted(verdict_target) == sorted(goal_target))


def ends_a_run(event: EventMessage[object]) -> bool:
    """Tell whether an event message can end a run (a result, an end status)."""
    return isinstance(event, Result) or (isinstance(event, Status)
                                         and event.state in TERMINAL_STATES)


# -- the rules: stream messages, ends and closes ----------------------------------------

#: Where a stream message goes: written now, or outside, or waiting (young: not
#: ``hold_ns`` old; parked: a run whose start is not known may take it, it waits for a
#: change; resting: no run takes it but one may still open, ``outside_hold_ns``).
WRITE: Final = 'write'
OUTSIDE: Final = 'outside'
YOUNG: Final = 'young'
PARKED: Final = 'parked'
RESTING: Final = 'resting'
Decision = Literal['write', 'outside', 'young', 'parked', 'resting']


def contested(found: Run, start: int, end: float, stamp: int, claims: '_Claims') -> bool:
    """
    Tell whether a stamp on an edge of ``found``'s window may still be an older run's.

    ``start``, ``end``: the window as looked up (``end``: the bound of an
    open end, NEVER when it has none). A stamp where one motion ends and the
    next starts is the older's: the arm's state there is where the older
    motion brought it (its end status reports that state), the younger has
    not acted yet; so windows include both ends and the oldest that holds a
    stamp takes it. The stamp is not ``found``'s yet at its start while an
    older run whose start is not known may still move up to it
    (``claims``), nor at its end when only a younger start gives that end
    (superseded, or an open end bounded there): an upper bound, the motion
    may have ended before, and the stamp is then the younger's.
    """
    return ((stamp == start and claims.holds(stamp, before=found.number))
            or (stamp == end and found.own_end_ns is None))


def decide_stream(found: Optional[Run], open_ended: bool, stamp: int, age: float,
                  final: bool, claims: '_Claims', settings: Settings,
                  repairing: bool = False, disputed: bool = False) -> Decision:
    """
    Say where a stream message goes (see WRITE and the others).

    ``found``: the oldest run whose window holds its ``stamp`` (ends
    included), ``open_ended`` when that window's end is not known yet;
    ``age``: how long ago it was received; ``final``: nothing more comes.
    It is written at once into a window with a known end, after ``hold_ns``
    into an open-ended one (the status that ends the window earlier can be
    on its way), but not while DDS may still deliver again what it lost in a
    stall of the recorder (``repairing``, :meth:`Router.stalled`: that
    status may be among it), nor while an older run may still own it
    (``disputed``, :func:`contested`). A message no window holds waits while
    a run whose start is not known may take it (``claims``), else
    ``outside_hold_ns``, then it is outside. Arrival order and log time
    never decide where it goes.
    """
    aged = final or age >= settings.hold_ns
    if found is not None and (final or not disputed) and (
            not open_ended or (aged and (final or not repairing))):
        return WRITE
    if not aged:
        return YOUNG
    if found is None and (final or not claims.holds(stamp)):
        if not final and age < settings.outside_hold_ns:
            return RESTING
        return OUTSIDE
    return PARKED


def end_windows(runs: Sequence[Run], starts: Sequence[Optional[int]],
                latest_ns: Optional[int], now_ns: int) -> None:
    """
    End the windows that a younger motion ends, and end the runs that ended (at ``now_ns``).

    ``starts``: each run's window start. The arm moves one motion at a
    time: the next younger start ends a window, unless a run between them
    may still move (a preempting trajectory stamped t_s ends the preempted
    window at t_s). A run ends at its end status or result, at its verdict
    when no trajectory follows, when a younger run's motion starts before it
    started one ("superseded"), or when the arm's clock (``latest_ns``)
    reaches that younger start.
    """
    # the younger runs that can end an older one's window, nearest last: a run that
    # neither started nor may move (a refused goal) is passed over, so a burst of
    # refusals costs no scan at all
    younger: list[int] = []
    for i in range(len(runs) - 1, -1, -1):         # youngest first
        run = runs[i]
        start = starts[i]
        for j in reversed(younger):
            other = starts[j]
            if other is None:                   # it may still move: nothing known yet
                break
            if start is None or other > start:
                if run.superseded_ns is None or other < run.superseded_ns:
                    run.supersede(other)        # kept: the younger run may close first
                break
        if run.ended_ns is None:
            reason = None
            if run.terminal is not None:
                reason = run.terminal
            elif run.result is not None:
                reason = run.result
            elif run.motion is False:
                reason = 'verdict'
            elif run.superseded_ns is not None and (
                    (start is None and not run.trajectories)
                    or (latest_ns is not None and latest_ns >= run.superseded_ns)):
                reason = 'superseded'
            if reason is not None:
                run.end_at(now_ns, reason)
        if start is not None or run.may_move():
            younger.append(i)


def waited_for_verdict(run: Run, now_ns: int, answered: tuple[int, int],
                       server_ns: int) -> float:
    """
    Return how long a run has waited for its verdict, as the verdict timeout counts it.

    From its first message; but while the server still answers older goals
    (``answered``: the number of the youngest run answered and when; the
    server answers in order, and a burst is answered over seconds) only
    since the server's latest answer or message (``server_ns``).
    """
    age = now_ns - run.opened_ns
    if answered[0] >= run.number:
        return age
    return min(age, now_ns - max(answered[1], server_ns))


def give_up(run: Run, now_ns: int, waited: float, settings: Settings) -> Optional[str]:
    """
    Return why a run closes now whatever it lacks, or None.

    'no-verdict': nothing but its goal came in ``verdict_timeout_ns``
    (``waited``, :func:`waited_for_verdict`); 'late': nothing but what a
    closed run of its id lacked came in that time (:func:`late_for_closed_run`);
    'max-duration': it has been open for ``max_run_ns``.
    """
    if run.late is not None and waited >= settings.verdict_timeout_ns:
        return 'late'
    if run.ended_ns is None and run.untouched and waited >= settings.verdict_timeout_ns:
        return 'no-verdict'
    if now_ns - run.opened_ns >= settings.max_run_ns:
        return 'max-duration'
    return None


def complete_or_overdue(run: Run, now_ns: int, waited: float, status_number: int,
                        server_ns: int, status_ns: int, settings: Settings,
                        repaired: float = NEVER) -> bool:
    """
    Tell whether an ended run has all it gets, or waited long enough for the rest.

    All: its goal message (a stop and a stream have none), its verdict,
    its result and, once it was "moving", its end status unless a younger
    run got a status (``status_number``: the arm sends its statuses in
    order, so this one's end is lost). A goal's writer (the user's client)
    retransmits on its own heartbeat, seconds behind the server's messages
    when the recorder was stalled. The server answers every
    goal with both, a refused one too, and behind a burst each writer is
    held back by its slowest reader: a verdict can come after the statuses
    of its motion, a "done" after its result. Long enough:
    ``verdict_timeout_ns`` since it ended, since its verdict and since the
    latest message of whoever still owes one: ``waited`` for a verdict (the
    server may still be answering older goals), the server's latest message
    (``server_ns``) for a result, the arm's latest status (``status_ns``)
    for an end status; and ``repaired``, the time since what DDS lost
    during a stall of the recorder came again (:meth:`Router.stalled`).
    """
    status_due = run.moving and run.terminal is None and status_number <= run.number
    goal_due = not (run.goal_received or run.stop or run.stream)
    correction_due = run.owes_any()
    if (run.verdict and run.result is not None and not status_due and not goal_due
            and not correction_due):
        return True
    ended_ns = run.ended_ns if run.ended_ns is not None else now_ns
    since: float = now_ns - max(ended_ns, run.verdict_ns)
    if not run.verdict:
        since = min(since, waited)
    if run.result is None:
        since = min(since, now_ns - server_ns)
    if status_due:
        since = min(since, now_ns - status_ns)
    if correction_due:
        since = min(since, now_ns - max(server_ns, status_ns))
    return min(since, repaired) >= settings.verdict_timeout_ns


def streams_passed(topics: dict[str, tuple[int, int]], end_ns: Optional[int], now_ns: int,
                   close_delay_ns: float) -> bool:
    """
    Tell whether every stream topic has delivered a stamp past ``end_ns``.

    ``topics``: topic -> (its latest stamp, when it came). Each topic comes
    in order, so then nothing stamped up to the end is still on its way. A
    topic silent for ``close_delay_ns`` is not waited for (a foreign arm may
    stop publishing at rest, a simulator may die).
    """
    if end_ns is None:
        return True
    silent = now_ns - close_delay_ns
    return all(latest > end_ns or received <= silent for latest, received in topics.values())


# -- the router -------------------------------------------------------------------------

class Router(Generic[Item]):
    """Route events to runs by the rules of this module (see its docstring)."""

    def __init__(self, settings: Settings = Settings()) -> None:
        self.settings = settings
        self._runs: list[Run] = []          # in goal order; the closed ones leave at next look
        self._closed_since = 0              # runs closed since self._runs was last compacted
        self._by_id: dict[Optional[str], list[Run]] = {}    # goal id (None: not yet) -> runs
        self._goalless: list[Run] = []      # runs opened without their goal (some got it since)
        self.count = 0
        self.latest_stamp_ns: Optional[int] = None      # the arm's clock as far as received
        self._clock: deque[tuple[int, int]] = deque()   # (receive time, latest stamp), hold_ns
        self._topics: dict[str, tuple[int, int]] = {}   # topic -> (last stamp, its receive time)
        self.outside: Counter[tuple[str, str]] = Counter()  # (kind, reason) -> outside any run
        # stream events not yet decided, younger than hold
        self._stream: deque[Stream[Item]] = deque()
        self._parked: deque[Stream[Item]] = deque()   # older ones that only a change can decide
        self._resting: deque[Stream[Item]] = deque()  # older ones no run takes, for outside_hold
        self._waiting: deque[EventMessage[Item]] = deque()  # event messages waiting for their run
        self._waiting_ids: Counter[str] = Counter()     # goal id -> its event messages waiting
        self._lookup = _Windows([])         # the motion windows, to find a stamp's run
        self._claims = _Claims([])          # where runs whose start is unknown may move
        self._next_superseded: Optional[int] = None     # earliest window end by a younger start
        self._dirty = True                  # runs changed: refresh the windows and decide
        self._answered = (0, 0)             # (number, receive time) of the latest run answered
        self._server_ns = 0                 # when the server's latest message came
        self._status_ns = 0                 # when the arm's latest status came
        self._status_number = 0             # the youngest run that got a status
        self._repaired_ns = 0               # waits count from here (after a stall: stalled)
        self._repairing = False             # until then: open-ended windows take nothing
        # goal id -> (what it lacked, its verdict's target) of runs closed lacking something
        self._closed_lacking: dict[str, list[tuple[frozenset[str],
                                                   Optional[tuple[float, ...]]]]] = {}
        self._closed_order: deque[str] = deque()    # their ids, oldest first (LATE_MEMORY)

    @property
    def runs(self) -> list[Run]:
        """The runs not yet closed, in goal order."""
        if self._closed_since:
            self._runs = [r for r in self._runs if not r.closed]
            self._closed_since = 0
        return self._runs

    # -- the interface ----------------------------------------------------------

    def handle(self, event: Event[Item], advance: bool = True) -> list[Action[Item]]:
        """
        Take one event; return the actions it causes, in order.

        ``advance=False`` places the event but lets time pass (timeouts,
        held messages, closing) only at the next event or tick that
        advances: a caller with a batch of messages received together (the
        recorder, behind a burst) advances once per batch, not once per
        message over every open run.
        """
        out: list[Action[Item]] = []
        if isinstance(event, Stream):
            self._on_stream(event, out)
        elif isinstance(event, Goal):
            self._on_goal(event, out)
        elif not isinstance(event, Tick):
            self._on_message(event, out)
        if advance:
            self._advance(event.now_ns, out)
        return out

    def tick(self, now_ns: int) -> list[Action[Item]]:
        """Let time pass: the same as ``handle(Tick(now_ns))``."""
        return self.handle(Tick(now_ns))

    def finish(self, now_ns: int) -> list[Action[Item]]:
        """End and close every run, writing what their windows hold; return the actions."""
        out: list[Action[Item]] = []
        while self._waiting:                # corrections first: they reopen their runs
            self._give_up(self._unwait(), out)
            self._retry_waiting(out)
        self._refresh(now_ns)
        for run in self.runs:
            if run.ended_ns is None:
                run.end_at(now_ns, 'shutdown')
        self._drain(now_ns, out, final=True)
        for run in list(self.runs):
            self._close(run, run.end or 'shutdown', out)
        return out

    def release(self, run: Run, now_ns: int) -> list[Action[Item]]:
        """
        Write now the stream messages held for ``run``'s window; return the actions.

        For the recorder, as the run's file closes a chunk at its period: a
        message held ``hold_ns`` would otherwise wait for the next chunk, a
        whole period more. Only a window still open at its end holds
        messages back, and only while the windows are up to date (nothing
        placed since time last passed: an end status may have come) are they
        written; only the run's own messages are.
        """
        out: list[Action[Item]] = []
        if run.closed or not self._stream or self._dirty or not self._lookup.open_ended(run):
            return out
        self._stream = self._write_held(run, self._stream, out, settled=True)
        return out

    def configure(self, settings: Settings) -> None:
        """Take new settings (they apply at once, also to runs already ended)."""
        self.settings = settings
        self._dirty = True

    def stalled(self, now_ns: int) -> None:
        """
        Note that the recorder took nothing until ``now_ns`` (it was stopped or starved).

        What DDS lost for it meanwhile (a transport's buffer overflowed)
        comes again within REPAIR_NS: the waits for a run's missing messages
        count from then on, so that a run does not close without them, and
        until then no open-ended window takes a stream message (the status
        that ends it may be among what comes again).
        """
        self._repaired_ns = max(self._repaired_ns, now_ns + REPAIR_NS)
        self._repairing = True

    def stream_passed(self, end_ns: Optional[int], now_ns: int) -> bool:
        """Tell whether every stream topic has delivered a stamp past ``end_ns``."""
        return streams_passed(self._topics, end_ns, now_ns, self.settings.close_delay_ns)

    # -- goals and event messages -------------------------------------------------

    def _on_goal(self, event: Goal[Item], out: list[Action[Item]]) -> None:
        frame_id = event.frame_id
        if frame_id:
            candidates = self._by_id.get(frame_id, [])
        else:
            self._goalless = [r for r in self._goalless if not (r.goal_received or r.closed)]
            candidates = self._goalless
        run = join_run_lacking_its_goal(candidates, event)
        if run is not None:                 # its verdict (or another message) came first
            run.take_goal()
        else:
            self.count += 1
            run = Run(self.count, frame_id, event.now_ns, self._floor(event.now_ns),
                      goal_target=event.target)
            self._add(run)
            if frame_id:
                self._suspect_late(run, event)
            if run.goal_id is not None and run.late is None:
                self._open(run, out)
        self._write(run, event, out, flush=True)
        self._dirty = True
        self._retry_waiting(out)

    def _on_message(self, event: EventMessage[Item], out: list[Action[Item]]) -> None:
        if isinstance(event, (Verdict, Trajectory, Result)):
            self._server_ns = max(self._server_ns, event.now_ns)
        elif isinstance(event, Status):
            self._status_ns = max(self._status_ns, event.now_ns)
        goal_id = event.goal_id
        if not goal_id:
            self._outside(event, 'no goal id', out)
        elif wait_behind_correction(event, self._waiting_ids):
            self._wait(event)
        elif not self._place(event, out):
            if wait_for_younger_run(event, self._named(goal_id)):
                self._wait(event)
            else:
                self._open_for(event, goal_id, out)

    def _place(self, event: EventMessage[Item], out: list[Action[Item]],
               correction: bool = False) -> bool:
        """
        Give an event message to its run; False when it has none yet.

        ``correction``: it waited for a younger run of its id, which did not come.
        """
        runs = self._by_id.get(event.goal_id, [])
        if isinstance(event, Verdict):
            return self._place_verdict(event, runs, out)
        run = join_oldest_lacking(runs, event)
        if run is not None:
            run.take(event)
        else:
            run = join_live_stream(runs, event)
            if run is None and correction:
                run = correct_youngest(runs, event)
            if run is None:
                return False
            run.take_another(event)
        if isinstance(event, Status):
            self._status_number = max(self._status_number, run.number)
        self._write(run, event, out, flush=not isinstance(event, Trajectory))
        self._dirty = True
        return True

    def _place_verdict(self, event: Verdict[Item], runs: list[Run],
                       out: list[Action[Item]]) -> bool:
        goal_id = event.goal_id or ''
        if event.stream:                # a refusal, or accepted again: the live run's
            live = join_live_stream(runs, event)
            if live is not None:
                self._write(live, event, out, flush=True)
                return True
        run = join_oldest_lacking(runs, event)
        anonymous = [r for r in self._by_id.get(None, ()) if not r.verdict]
        match = match_goal_without_id(anonymous, event)
        if run is None:
            run = match or (anonymous[0] if anonymous else None)
            if run is None:
                return False
            self._name(run, goal_id)
            self._open(run, out)
        elif match is not None and merge_late_goal(run, match, goal_id, self.settings.hold_ns):
            self._merge(match, run, out)
        run.take(event)
        if run.number > self._answered[0]:
            self._answered = (run.number, event.now_ns)
        self._write(run, event, out, flush=True)
        self._dirty = True
        self._retry_waiting(out)
        return True

    def _merge(self, anonymous: Run, run: Run, out: list[Action[Item]]) -> None:
        """Move the goal of a run without id (never opened) into ``run``, which lacked it."""
        run.take_goal()
        for write in anonymous.give_up_early():
            self._emit(run, replace(write, run=run), out)
        self._remove(anonymous)
        self._dirty = True

    def _named(self, goal_id: str) -> bool:
        """Tell whether an open run has this goal id, or awaits one (a goal without id)."""
        return bool(self._by_id.get(goal_id) or self._by_id.get(None))

    def _add(self, run: Run) -> None:
        """Take a new run, the youngest."""
        self._runs.append(run)
        self._by_id.setdefault(run.goal_id, []).append(run)
        if not run.goal_received:
            self._goalless.append(run)

    def _name(self, run: Run, goal_id: str) -> None:
        """Give a run without id its verdict's id; it keeps its place in goal order."""
        self._by_id[None].remove(run)
        run.name(goal_id)
        same = self._by_id.setdefault(goal_id, [])
        numbers = [r.number for r in same]
        same.insert(bisect_right(numbers, run.number), run)

    def _remove(self, run: Run) -> None:
        """Let a run leave (closed, or merged into another)."""
        run.leave()
        self._closed_since += 1
        same = self._by_id[run.goal_id]
        same.remove(run)
        if not same:
            del self._by_id[run.goal_id]

    def _wait(self, event: EventMessage[Item]) -> None:
        self._waiting.append(event)
        self._waiting_ids[event.goal_id or ''] += 1

    def _unwait(self) -> EventMessage[Item]:
        event = self._waiting.popleft()
        self._waiting_ids[event.goal_id or ''] -= 1
        return event

    def _open_for(self, event: EventMessage[Item], goal_id: str, out: list[Action[Item]]) -> None:
        """Open a run for an event message of an id that no run takes."""
        self.count += 1
        run = Run(self.count, goal_id, event.now_ns, self._floor(event.now_ns),
                  goal_received=False)
        self._add(run)
        self._suspect_late(run, event)
        if run.late is None:
            self._open(run, out)
        if not self._place(event, out, correction=True):     # cannot fail on a new run
            self._outside(event, 'unplaceable', out)
        self._dirty = True

    def _suspect_late(self, run: Run, event: Union[Goal[Item], EventMessage[Item]]) -> None:
        """Hold a new run's file when its first message may be a closed run's late one."""
        closed = self._closed_lacking.get(run.goal_id or '')
        if closed:
            index = late_for_closed_run(closed, event)
            if index is not None:
                run.suspect_late(closed[index][0])

    def _remember_lacking(self, run: Run) -> None:
        """Remember a closed run that lacked some message, for its late ones."""
        lacks = run.lacked()
        if not lacks or not run.goal_id:
            return
        self._closed_lacking.setdefault(run.goal_id, []).append((lacks, run.target))
        self._closed_order.append(run.goal_id)
        if len(self._closed_order) > LATE_MEMORY:
            oldest = self._closed_order.popleft()
            if oldest in self._closed_lacking:      # (unless its late messages came)
                self._forget(oldest, 0)

    def _forget(self, goal_id: str, index: int) -> None:
        closed = self._closed_lacking[goal_id]
        del closed[index]
        if not closed:
            del self._closed_lacking[goal_id]

    def _give_up(self, event: EventMessage[Item], out: list[Action[Item]]) -> None:
        """Place an event message that waited in vain: a correction, or a run of its own."""
        if self._place(event, out, correction=True):
            return
        if isinstance(event, Target):       # a held target after its stream ended
            self._outside(event, 'no run of its stream', out)
        else:
            self._open_for(event, event.goal_id or '', out)

    def _retry_waiting(self, out: list[Action[Item]]) -> None:
        """Place what waits and now can, in the order received for each goal id."""
        if not self._waiting:
            return
        waiting, self._waiting = self._waiting, deque()
        self._waiting_ids = Counter()
        blocked = set()
        for event in waiting:
            goal_id = event.goal_id
            if (ends_a_run(event) and goal_id in blocked) or not self._place(event, out):
                blocked.add(goal_id)
                self._wait(event)

    # -- stream messages ---------------------------------------------------------

    def _on_stream(self, event: Stream[Item], out: list[Action[Item]]) -> None:
        stamp = event.stamp_ns
        if stamp is None:
            self._outside(event, 'no stamp', out)
            return
        # the arm's clock: the last stamp of each topic (a restarted simulator starts again)
        self._topics[event.topic] = (stamp, event.now_ns)
        latest = max(last for last, _ in self._topics.values())
        if latest != self.latest_stamp_ns:
            self.latest_stamp_ns = latest
            self._clock.append((event.now_ns, latest))
            if self._next_superseded is not None and self._next_superseded <= latest:
                self._dirty = True          # the arm's clock reached a younger motion
        if not self._dirty:
            # written at once when a window with a known end holds it
            run, open_ended = self._lookup.find(stamp)
            if run is not None and not open_ended and not self._contested(run, stamp):
                self._write(run, event, out, flush=False)
                return
        self._stream.append(event)

    def _floor(self, now_ns: int) -> Optional[int]:
        """
        Return the arm's clock as received ``hold_ns`` before ``now_ns``.

        A goal received now (``hold_ns`` late at most) starts its motion later.
        """
        before = now_ns - self.settings.hold_ns
        clock = self._clock
        while len(clock) > 1 and clock[1][0] <= before:
            clock.popleft()
        return clock[0][1] if clock and clock[0][0] <= before else None

    def _window_of(self, event: Stream[Item]) -> tuple[Optional[Run], bool]:
        """Return the run whose window holds a stream message's stamp and if it is open-ended."""
        return self._lookup.find(event.stamp_ns or 0)

    def _contested(self, run: Run, stamp: int) -> bool:
        """Tell whether an older run may still own a stamp that ``run``'s window holds."""
        start, end = self._lookup.edges(run)
        return (stamp == start or stamp == end) and contested(run, start, end, stamp,
                                                              self._claims)

    def _decide(self, event: Stream[Item], now_ns: int, out: list[Action[Item]],
                final: bool) -> Optional[Decision]:
        """Write a stream message or put it outside; else return where it waits."""
        stamp = event.stamp_ns or 0
        run, open_ended = self._lookup.find(stamp)
        disputed = run is not None and self._contested(run, stamp)
        where = decide_stream(run, open_ended, stamp, now_ns - event.now_ns, final,
                              self._claims, self.settings, now_ns < self._repaired_ns,
                              disputed)
        if where == WRITE and run is not None:
            self._write(run, event, out, flush=False)
        elif where == OUTSIDE:
            self._outside(event, 'no run', out)
        else:
            return where
        return None

    def _drain(self, now_ns: int, out: list[Action[Item]], changed: bool = True,
               final: bool = False) -> None:
        """
        Decide the buffered stream messages that can be decided now.

        After a change every one is looked at again; otherwise only those that
        have just waited ``hold_ns``, or ``outside_hold_ns`` when no run takes
        them (the parked ones wait for a change).
        """
        queues = {YOUNG: self._stream, PARKED: self._parked, RESTING: self._resting}
        if changed or final:
            waiting = [self._parked, self._resting, self._stream]
            self._parked, self._resting, self._stream = deque(), deque(), deque()
            queues = {YOUNG: self._stream, PARKED: self._parked, RESTING: self._resting}
            for events in waiting:
                for event in events:
                    where = self._decide(event, now_ns, out, final)
                    if where is not None:
                        queues[where].append(event)
            if len(self._resting) > 1:      # in receive order again: they leave by age
                self._resting = deque(sorted(self._resting, key=lambda e: e.now_ns))
                queues[RESTING] = self._resting
        else:
            for name, wait in ((YOUNG, self.settings.hold_ns),
                               (RESTING, self.settings.outside_hold_ns)):
                queue = queues[name]
                while queue and now_ns - queue[0].now_ns >= wait:
                    event = queue.popleft()
                    where = self._decide(event, now_ns, out, final)
                    if where is not None:
                        queues[where].append(event)
        excess = (len(self._parked) + len(self._resting) + len(self._stream)
                  - self.settings.max_buffered)
        while excess > 0:
            oldest = self._parked or self._resting or self._stream
            self._outside(oldest.popleft(), 'buffer full', out)
            excess -= 1

    # -- time ------------------------------------------------------------------

    def _refresh(self, now_ns: int) -> None:
        """Bring the windows up to date and end the runs that ended."""
        runs = self.runs
        starts = [run.start_ns for run in runs]
        end_windows(runs, starts, self.latest_stamp_ns, now_ns)
        # an open-ended window reaches no further than the nearest younger start known,
        # even past a run whose start is not (the arm moves one motion at a time): it
        # stays open-ended, but a younger motion's stream messages are not its own
        bounds: list[Optional[int]] = [None] * len(runs)
        nearest: Optional[int] = None
        for i in range(len(runs) - 1, -1, -1):
            bounds[i] = nearest
            start = starts[i]
            if start is not None and (nearest is None or start < nearest):
                nearest = start
        self._lookup = _Windows([(r, s, r.end_ns, b) for r, s, b in zip(runs, starts, bounds)
                                 if s is not None])
        # a start from the trajectory's stamp alone is provisional: "moving" may move it
        self._claims = _Claims([(r.number, r.floor_ns, r.superseded_ns) for r in runs
                                if r.moving_ns is None and r.result_start_ns is None
                                and r.may_move()])
        self._next_superseded = min((r.superseded_ns for r in runs if r.ended_ns is None
                                     and r.superseded_ns is not None), default=None)
        self._dirty = False

    def _advance(self, now_ns: int, out: list[Action[Item]]) -> None:
        settings = self.settings
        # event messages first: a correction given up now reopens the window that the
        # stream messages of the same age are decided by
        while self._waiting and now_ns - self._waiting[0].now_ns >= settings.hold_ns:
            self._give_up(self._unwait(), out)
            self._retry_waiting(out)        # the ones of its id that waited behind it
        if self._repairing and now_ns >= self._repaired_ns:
            self._repairing = False         # the parked stream messages are decided again
            self._dirty = True
        changed = self._dirty
        if changed:
            self._refresh(now_ns)
        self._drain(now_ns, out, changed=changed)
        answered, server_ns = self._answered, self._server_ns
        repaired = now_ns - self._repaired_ns           # negative: DDS may still repair
        for run in list(self.runs):
            waited = min(waited_for_verdict(run, now_ns, answered, server_ns), repaired)
            reason = give_up(run, now_ns, waited, settings)
            if reason is not None:
                if run.ended_ns is None:
                    run.end_at(now_ns, reason)
                self._close(run, reason, out)
            elif (run.ended_ns is not None
                  and now_ns - run.ended_ns >= settings.close_delay_ns
                  and streams_passed(self._topics, run.end_ns, now_ns, settings.close_delay_ns)
                  and complete_or_overdue(run, now_ns, waited, self._status_number,
                                          self._server_ns, self._status_ns, settings,
                                          repaired)):
                self._close(run, run.end or '', out)
        if self._dirty:                     # runs were closed
            self._refresh(now_ns)
            self._drain(now_ns, out)

    # -- output ------------------------------------------------------------------

    def _open(self, run: Run, out: list[Action[Item]]) -> None:
        if not run.is_open:
            early = run.open_file()
            out.append(Open(run))
            out.extend(early)

    def _write(self, run: Run, event: Union[Goal[Item], EventMessage[Item], Stream[Item]],
               out: list[Action[Item]], flush: bool) -> None:
        if run.late is not None and kind_of(event) not in run.late | {'stream'}:
            run.confirm()                   # a run of its own (a goal id sent again)
            if run.goal_id is not None:
                self._open(run, out)
        self._emit(run, Write(run, event.item, event.now_ns, flush, event.kind), out)

    @staticmethod
    def _emit(run: Run, write: Write[Item], out: list[Action[Item]]) -> None:
        if run.is_open:
            out.append(write)
        else:
            run.hold(write)

    def _close(self, run: Run, reason: str, out: list[Action[Item]]) -> None:
        """Write what the run's window holds, then close it."""
        if run.closed:
            return
        if run.late is not None:        # only late messages of a closed run: outside
            self._drop_late(run, out)
            return
        if run in self._lookup:
            self._parked = self._write_held(run, self._parked, out)
            self._resting = self._write_held(run, self._resting, out)
            self._stream = self._write_held(run, self._stream, out)
        self._open(run, out)
        self._remove(run)               # its window is passed over from now on
        self._dirty = True
        out.append(Close(run, reason))
        self._remember_lacking(run)

    def _drop_late(self, run: Run, out: list[Action[Item]]) -> None:
        """
        Put the messages of a run that only held a closed run's late ones outside.

        The stream messages its window still holds back are decided again
        without it (the runs change).
        """
        for write in run.give_up_early():
            self._put_outside(write.item, write.kind, LATE,
                              None if write.kind == 'stream' else run.goal_id, out)
        closed = self._closed_lacking.get(run.goal_id or '')
        if closed and run.late is not None:
            index = next((i for i, (lacks, _) in enumerate(closed) if lacks == run.late), None)
            if index is not None:
                self._forget(run.goal_id or '', index)
        self._remove(run)
        self._dirty = True

    def _write_held(self, run: Run, held: deque[Stream[Item]], out: list[Action[Item]],
                    settled: bool = False) -> deque[Stream[Item]]:
        """
        Write the stream messages of ``held`` that the run's window holds; return the rest.

        ``settled``: only those no older run may still own (:func:`contested`);
        a closing run takes them all, the older run having not shown it ended earlier.
        """
        keep: deque[Stream[Item]] = deque()
        for event in held:
            if self._window_of(event)[0] is run and not (
                    settled and self._contested(run, event.stamp_ns or 0)):
                self._write(run, event, out, flush=False)
            else:
                keep.append(event)
        return keep

    def _outside(self, event: Union[EventMessage[Item], Stream[Item]], reason: str,
                 out: list[Action[Item]]) -> None:
        self._put_outside(event.item, event.kind, reason,
                          None if isinstance(event, Stream) else event.goal_id, out)

    def _put_outside(self, item: Item, kind: str, reason: str, goal_id: Optional[str],
                     out: list[Action[Item]]) -> None:
        self.outside[(kind, reason)] += 1
        out.append(Outside(item, kind, reason, goal_id))


class _Windows:
    """
    The motion windows of the open runs, to find the one that holds a stamp.

    ``windows``: (run, start, end or None, bound of an open end or None),
    oldest run first. Sorted by start, with the latest end so far: a lookup
    looks only at the windows that start before the stamp and may still
    reach it, a few of them when the motions come one after another. A
    closed run's window is passed over.
    """

    def __init__(self, windows: Sequence[tuple[Run, int, Optional[int], Optional[int]]]
                 ) -> None:
        order = sorted(range(len(windows)), key=lambda i: windows[i][1])
        self.starts = [windows[i][1] for i in order]
        self.ends = [(NEVER if bound is None else bound) if end is None else end
                     for _, _, end, bound in (windows[i] for i in order)]
        self.reach = list(accumulate(self.ends, max))
        self.entries = [(i, windows[i][0], windows[i][2] is None) for i in order]
        # run -> (start, end or bound or NEVER, open-ended)
        self.runs = {id(windows[i][0]): (start, end, windows[i][2] is None)
                     for i, start, end in zip(order, self.starts, self.ends)}

    def __contains__(self, run: Run) -> bool:
        return id(run) in self.runs

    def open_ended(self, run: Run) -> bool:
        """Tell whether the run has a window whose end is not known yet."""
        return id(run) in self.runs and self.runs[id(run)][2]

    def edges(self, run: Run) -> tuple[int, float]:
        """Return the start and end of the run's window (the bound of an open end, or NEVER)."""
        start, end, _ = self.runs[id(run)]
        return start, end

    def find(self, stamp: int) -> tuple[Optional[Run], bool]:
        """Return the oldest open run whose window holds ``stamp`` and if it is open-ended."""
        best = None
        ends, reach, entries = self.ends, self.reach, self.entries
        for k in range(bisect_right(self.starts, stamp) - 1, -1, -1):
            if reach[k] < stamp:
                break
            if ends[k] >= stamp and not entries[k][1].closed and (
                    best is None or entries[k][0] < best[0]):
                best = entries[k]
        return (None, False) if best is None else (best[1], best[2])


class _Claims:
    """
    Where the runs whose motion start is not known yet may still move.

    ``spans``: (run number, floor or None, superseded or None) of each such
    run, in run order: it may take a stamp from its floor to the younger
    start that ends it, both included. Kept as the union of the spans, for
    a lookup by bisection, and as given, for the claims of the runs older
    than one.
    """

    def __init__(self, spans: Sequence[tuple[int, Optional[int], Optional[int]]]) -> None:
        self.spans = spans
        merged: list[list[float]] = []
        for low, high in sorted((-NEVER if f is None else f, NEVER if s is None else s)
                                for _, f, s in spans):
            if low > high:
                continue
            if merged and low <= merged[-1][1]:
                merged[-1][1] = max(merged[-1][1], high)
            else:
                merged.append([low, high])
        self.lows = [low for low, _ in merged]
        self.highs = [high for _, high in merged]

    def holds(self, stamp: int, before: Optional[int] = None) -> bool:
        """Tell whether some span holds ``stamp`` (``before``: of a run older than that number)."""
        if before is not None:
            for number, low, high in self.spans:
                if number >= before:
                    break
                if (low is None or low <= stamp) and (high is None or stamp <= high):
                    return True
            return False
        k = bisect_right(self.lows, stamp) - 1
        return k >= 0 and stamp <= self.highs[k]


def with_times(settings: Settings, **seconds: float) -> Settings:
    """Return ``settings`` with some durations given in seconds (``close_delay=0.5``)."""
    changes: dict[str, Any] = {f'{name}_ns': value * NS for name, value in seconds.items()}
    return replace(settings, **changes)

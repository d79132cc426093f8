"""
What the router knows of one goal's run, and what it does with runs (pure: no ROS, no files).

A :class:`Run` is the state of one run; only its own methods change it.
The actions (open, write, close a run's file, or an item outside every
run) are what the router hands back. :mod:`router` says how runs are found
and ended.
"""

from dataclasses import dataclass
from typing import Any, Generic, Optional, Union

from twolink_reach_ros.recording.router_records import (
    EventMessage, Item_co, OUTCOME_OF_STATE, Result, Status, Target, TERMINAL_STATES,
    Trajectory, Verdict)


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
    def end_ns(self) -> Optional[int]:
        """
        End of the motion window: its end status, else its result, or a younger start.

        A result that counts corrections ends it at the result's end at the
        earliest: their end statuses may come after it.
        """
        own = self.terminal_ns if self.terminal_ns is not None else self.result_end_ns
        if self.corrections and self.result_end_ns is not None and own is not None:
            own = max(own, self.result_end_ns)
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

"""
The router as it was before its restructuring (commit 724db7a): a test-only copy.

test/test_router_before.py routes the same events through it and through
twolink_reach_ros/recording/router.py and compares every action; its
:func:`event_of` is cdr.event_of of that commit, which built these events.
The rest of this docstring is the module's as it was.

The runs of a recording: which message belongs to which goal's run (pure: no ROS, no files).

The recorder and ``replay --summary`` both feed messages through a
:class:`Router`, so a file is cut and read by the same rules. Events go in,
each with ``now_ns`` (when it was received, integer ns: the recorder's wall
clock, or a file's log time) and an opaque ``item`` (what to write); actions
come out::

    router = Router(Settings(close_delay_ns=500_000_000))
    for action in router.handle(Goal(now_ns, 'g1', item)):
        ...     # Open(run), Write(run, item, now_ns, flush), Close(run, reason),
                # Outside(item, kind, reason)

Events: :class:`Goal`, :class:`Verdict`, :class:`Trajectory`,
:class:`Status`, :class:`Result` (the event messages, found by goal id),
:class:`Stream` (joint states, clock, markers: found by their stamp) and
:class:`Tick` (time passes); :meth:`Router.finish` ends everything, and
:meth:`Router.release` writes the stream messages held for a run at once
(its file is closing a chunk). Every
item handed in comes out exactly once, in a Write or an Outside; every run
opened is closed. Stamps are integer nanoseconds of the arm's clock.

The rules:

1. Whichever message first names a goal id that no open run has opens a
   run of that id (numbered in opening order): a goal, a verdict (it carries
   the target and the start), a trajectory, a status or a result. So the
   recorder keeps a run whose goal message it missed (DDS discovery is not
   symmetric: a goal sent before the recorder knew its sender is lost to the
   recorder alone), and a stop (``stop-N``, no goal message) is a run of its
   own. A goal message joins the oldest open run of its id that lacks one
   and whose verdict, if any came, gives the goal's positions as its target
   (the topics are not ordered against each other, and a goal resent by DDS
   can come after its verdict and result); otherwise it starts a run of its
   own. A run whose
   goal never came says so (``goal_received`` false). A goal without id
   (header.frame_id empty) waits for the id its verdict gives (the server
   makes ``goal-N``), or joins a run of such an id that lacks its goal and
   whose verdict gives the goal's positions as its target.
2. A verdict, trajectory, status or result belongs to the OLDEST open run of
   its goal id that lacks it: a verdict to one without a verdict (else to
   the oldest run without an id and without a verdict), a trajectory to one
   without a trajectory, a "moving" to one without "moving" and without an
   end status, a "done", "preempted" or "aborted" to one without such a
   status, a result to one without a result (never to a run whose verdict
   said that no trajectory follows, see below, unless the result is
   ``rejected``, which only such a run gets). A verdict that no run lacks
   opens a run at once (a verdict is never a correction: its goal joins the
   run). Another event message of an id that open runs have, none of which
   lacks it, waits ``hold_ns`` for its run to appear (a younger goal of that
   id may be on its way), and a later result or end status of that id waits
   behind it (the end of a corrected motion comes after its correction);
   then a trajectory or "moving" is a correction of the youngest run of its
   id still without a result (a run that ended at "done" is open again: its
   window goes on to the next end status), a result goes to a run without
   motion, and anything else opens a run of its own (rule 1). Only a
   message without a readable goal id is outside any run.
3. A run's motion window in the arm's clock: it starts at the "moving"
   status stamp, else at the trajectory's non-zero header.stamp, else at the
   result's start_stamp_ns; it ends at the "done"/"preempted"/"aborted"
   status stamp, else at the result's end_stamp_ns, and never later than the
   start of the next younger motion when no run between them may still move
   (the arm moves one motion at a time: a preempting trajectory stamped t_s
   ends the preempted window at t_s).
4. A stream message belongs to the oldest run whose window holds its stamp
   (ends included, so a boundary state goes to the run that ends there). It
   is written at once when that window's end is known; into a window still
   open at its end it is written after ``hold_ns`` (the status that would
   end the window earlier can be on its way). A message no window holds is
   buffered (at most ``max_buffered``) while a run whose start is not known
   yet (or known only from its trajectory's stamp, which "moving" overrules)
   could take it: one whose goal came before the stamp's time (``hold_ns``
   of lateness allowed); otherwise, after ``outside_hold_ns`` (at least
   ``hold_ns``: a run whose goal the recorder missed opens with its
   verdict, which can come after the arm's state at its "moving" stamp),
   it is outside any run. Arrival order and log time never decide where a
   stream message goes.
5. A run ends at its terminal status or result, at its verdict when no
   trajectory follows, when a younger run's motion starts before it has
   started one ("superseded"), or when the arm's clock reaches the start of
   a younger run's motion. It is closed ``close_delay_ns`` after it ended,
   not before it has its verdict and its result (the server answers every
   goal with both, a refused one too; a backlogged server's verdict can come
   after the statuses of the motion it started) and, once "moving" came,
   its end status (unless a younger run got a status: the arm sends them in
   order), unless ``verdict_timeout_ns`` has passed since it ended,
   since its verdict came and since the latest message of the node that
   owes the rest: for a verdict the server's while it still answers older
   goals (a burst), for a result the server's, for an end status the arm's
   latest status (behind a burst a writer whose slowest reader is behind is
   held back for seconds while the others go on), and not before every
   stream topic has delivered a stamp past its end
   (a topic silent for ``close_delay_ns`` is not waited for): a stream that
   lags behind the statuses (a fast simulator: seconds at
   real_time_factor 0) is waited for, so a run never waits past its
   motion's end, as the stream shows it, plus ``close_delay_ns``. A run with no
   verdict and nothing else after ``verdict_timeout_ns`` is closed
   ("no-verdict"), counted from its goal, or from the server's latest
   message (verdict, trajectory or result) while it is still answering older
   goals (it answers in order: a burst is answered over seconds); a run open for ``max_run_ns``
   is closed too ("max-duration").
6. A streamed target (twolink/target) is one run: the verdict that starts
   it (``stream`` true) opens it; its targets, every trajectory (each new
   target's, no hold), its later
   verdicts (a refused target, accepted again) and its statuses go to the
   youngest run of its id that has no result yet; the first targets wait
   ``hold_ns`` for that verdict, and a target no such run takes (held after
   the stream's result) is outside. More end statuses of a run that has
   one (the trajectories in flight, each refused) stay in it.
"""

from bisect import bisect_right
from collections import Counter, deque
from dataclasses import dataclass, replace
from itertools import accumulate
import re

from twolink_reach_ros.control.topics import (GOAL_TOPIC, RESULT_TOPIC, STATUS_TOPIC,
                                              STREAM_TOPICS, TARGET_TOPIC, TOPIC_TYPES,
                                              TRAJECTORY_TOPIC, VERDICT_TOPIC)
from twolink_reach_ros.recording import cdr

#: The id the server gives a goal without one (``goal-N``): a goal without id joins a
#: run of such an id that its verdict opened (rule 1).
SERVER_NAMED = re.compile(r'goal-[0-9]+')
#: A timeout that never expires (``replay --summary`` reads a whole file so).
NEVER = float('inf')
#: The statuses that end a motion.
TERMINAL_STATES = ('done', 'preempted', 'aborted')
#: The result outcomes of the server, and the status that matches each.
OUTCOME_OF_STATE = {'done': 'succeeded', 'preempted': 'preempted', 'aborted': 'aborted'}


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

@dataclass(frozen=True)
class Goal:
    """
    A goal message; ``frame_id`` is its id, or '' when the server names it.

    ``target``: its positions (message order), or None when unread.
    """

    now_ns: int
    frame_id: str
    item: object = None
    target: object = None
    kind = 'goal'


@dataclass(frozen=True)
class Verdict:
    """
    A verdict: its goal id (None when unreadable); ``trajectory``: one follows.

    ``target``: the goal's target as the verdict gives it (joint order), or
    None; ``stream``: a verdict of a streamed target (rule 6).
    """

    now_ns: int
    goal_id: object
    trajectory: bool = True
    item: object = None
    target: object = None
    stream: bool = False
    kind = 'verdict'


@dataclass(frozen=True)
class Target:
    """A streamed target (twolink/target): its stream id (header.frame_id), rule 6."""

    now_ns: int
    goal_id: object
    item: object = None
    kind = 'target'


@dataclass(frozen=True)
class Trajectory:
    """A trajectory: its goal id (header.frame_id) and header.stamp (0: starts on receipt)."""

    now_ns: int
    goal_id: object
    stamp_ns: int = 0
    item: object = None
    kind = 'trajectory'


@dataclass(frozen=True)
class Status:
    """A simulator status: goal id, state, stamp_ns (None when missing)."""

    now_ns: int
    goal_id: object
    state: str
    stamp_ns: object = None
    item: object = None
    kind = 'status'


@dataclass(frozen=True)
class Result:
    """A server result: goal id, outcome, start_stamp_ns and end_stamp_ns (None when unknown)."""

    now_ns: int
    goal_id: object
    outcome: str
    start_stamp_ns: object = None
    end_stamp_ns: object = None
    item: object = None
    kind = 'result'


@dataclass(frozen=True)
class Stream:
    """A stamped stream message (joint state, clock, markers); stamp None when unreadable."""

    now_ns: int
    topic: str
    stamp_ns: object
    item: object = None
    kind = 'stream'


@dataclass(frozen=True)
class Tick:
    """Time passes (timeouts, held messages)."""

    now_ns: int
    kind = 'tick'


# -- actions --------------------------------------------------------------------

@dataclass(frozen=True)
class Open:
    """Create the run's file (``run.label`` names it)."""

    run: object


@dataclass(frozen=True)
class Write:
    """Write ``item`` (received at ``now_ns``) into the run's file; ``flush``: close the chunk."""

    run: object
    item: object
    now_ns: int
    flush: bool
    kind: str


@dataclass(frozen=True)
class Close:
    """Close the run's file; ``reason`` is what ended the run."""

    run: object
    reason: str


@dataclass(frozen=True)
class Outside:
    """``item`` belongs to no run (``reason`` says why; ``goal_id`` of an event message)."""

    item: object
    kind: str
    reason: str
    goal_id: object = None


class Run:
    """What the router knows of one goal's run (read its attributes, never set them)."""

    def __init__(self, number, frame_id, opened_ns, floor_ns, goal_received=True):
        self.number = number
        self.frame_id = frame_id
        self.goal_id = frame_id or None
        self.goal_received = goal_received  # its goal message came (rule 1)
        self.stream = False                 # a streamed target's run (rule 6)
        self.target = None                  # the target its verdict gives
        self.goal_target = None             # the positions of its goal message
        self.opened_ns = opened_ns          # receive time of its first message
        self.floor_ns = floor_ns            # its motion starts later (Router._floor)
        self.is_open = False                # Open emitted
        self.closed = False
        self.verdict = False
        self.verdict_ns = 0                 # when its verdict came
        self.motion = None                  # from the verdict: a trajectory follows (or not)
        self.trajectories = 0
        self.moving = False
        self.moving_ns = None
        self.trajectory_ns = None
        self.result = None                  # the result's outcome
        self.result_start_ns = None
        self.result_end_ns = None
        self.terminal = None                # 'done', 'preempted' or 'aborted'
        self.terminal_ns = None
        self.superseded_ns = None           # start of a younger run's motion
        self.ended_ns = None                # receive time when the run ended
        self.end = None                     # what ended it
        self.written = Counter()            # kind -> messages written
        self.early = []                     # writes before Open

    @property
    def label(self):
        """Return the run's goal id, or its frame_id, or ``unnamed-N``."""
        return self.goal_id or self.frame_id or f'unnamed-{self.number}'

    @property
    def start_ns(self):
        """Start of the motion window (arm's clock, ns), or None while unknown."""
        for value in (self.moving_ns, self.trajectory_ns, self.result_start_ns):
            if value is not None:
                return value
        return None

    @property
    def end_ns(self):
        """End of the motion window (arm's clock, ns), or None while unknown."""
        own = self.terminal_ns if self.terminal_ns is not None else self.result_end_ns
        ends = [v for v in (own, self.superseded_ns) if v is not None]
        return min(ends) if ends else None

    @property
    def outcome(self):
        """Return the result's outcome, else the one of the terminal status, else None."""
        return self.result or OUTCOME_OF_STATE.get(self.terminal)

    @property
    def untouched(self):
        """Tell whether nothing but the goal arrived yet (the verdict timeout applies)."""
        return not (self.verdict or self.trajectories or self.moving or self.terminal
                    or self.result is not None)

    def __repr__(self):
        return (f'Run(#{self.number} {self.label!r} window=[{self.start_ns}, {self.end_ns}] '
                f'end={self.end!r})')


def _stamp(value):
    """Return an integer stamp, or None for anything else (JSON can carry any type)."""
    if isinstance(value, bool) or not isinstance(value, (int, float)):
        return None
    if value != value or value in (float('inf'), float('-inf')):
        return None
    return int(value)


class Router:
    """Route events to runs by the rules of the module; see its docstring."""

    def __init__(self, settings=Settings()):
        self.settings = settings
        self._runs = []                     # in goal order; the closed ones leave at next look
        self._closed_since = 0              # runs closed since self._runs was last compacted
        self._by_id = {}                    # goal id (None: not known yet) -> its open runs
        self._goalless = []                 # runs opened without their goal (some got it since)
        self.count = 0
        self.latest_stamp_ns = None         # the arm's clock as far as received
        self._clock = deque()               # (receive time, latest stamp) of the last hold_ns
        self._topics = {}                   # stream topic -> (last stamp, its receive time)
        self.outside = Counter()            # (kind, reason) -> messages outside any run
        self._stream = deque()              # stream events not yet decided, younger than hold
        self._parked = deque()              # older ones that only a change can decide
        self._resting = deque()             # older ones no run takes, for outside_hold
        self._waiting = deque()             # event messages waiting for their run
        self._waiting_ids = Counter()       # goal id -> its event messages waiting
        self._lookup = _Windows([])         # the motion windows, to find a stamp's run
        self._claims = _Claims([])          # where runs whose start is unknown may move
        self._next_superseded = None        # the earliest end of a window by a younger start
        self._dirty = True                  # runs changed: refresh the windows and decide
        self._answered = (0, 0)             # (number, receive time) of the latest run answered
        self._server_ns = 0                 # when the server's latest message came
        self._status_ns = 0                 # when the arm's latest status came
        self._status_number = 0             # the youngest run that got a status

    @property
    def runs(self):
        """The runs not yet closed, in goal order."""
        if self._closed_since:
            self._runs = [r for r in self._runs if not r.closed]
            self._closed_since = 0
        return self._runs

    # -- the interface ----------------------------------------------------------

    def handle(self, event, advance=True):
        """
        Take one event; return the actions it causes, in order.

        ``advance=False`` places the event but lets time pass (timeouts,
        held messages, closing) only at the next event or tick that
        advances: a caller with a batch of messages received together (the
        recorder, behind a burst) advances once per batch, not once per
        message over every open run.
        """
        out = []
        kind = event.kind
        if kind in ('verdict', 'trajectory', 'result'):
            self._server_ns = max(self._server_ns, event.now_ns)
        elif kind == 'status':
            self._status_ns = max(self._status_ns, event.now_ns)
        if kind == 'stream':
            self._on_stream(event, out)
        elif kind == 'goal':
            self._on_goal(event, out)
        elif kind != 'tick':
            if event.goal_id is None or event.goal_id == '':
                self._outside(event, 'no goal id', out)
            elif _ends(event) and self._waiting_ids[str(event.goal_id)]:
                self._wait(event)                   # after the correction that waits
            elif not self._place(event, out):
                if kind == 'target' or (kind != 'verdict' and self._named(str(event.goal_id))):
                    self._wait(event)               # a younger goal of its id may come
                else:
                    self._open_for(event, out)
        if advance:
            self._advance(event.now_ns, out)
        return out

    def tick(self, now_ns):
        """Let time pass: the same as ``handle(Tick(now_ns))``."""
        return self.handle(Tick(now_ns))

    def finish(self, now_ns):
        """End and close every run, writing what their windows hold; return the actions."""
        out = []
        while self._waiting:                # corrections first: they reopen their runs
            self._give_up(self._unwait(), out)
            self._retry_waiting(out)
        self._refresh(now_ns)
        for run in self.runs:
            if run.ended_ns is None:
                run.ended_ns, run.end = now_ns, 'shutdown'
        self._drain(now_ns, out, final=True)
        for run in list(self.runs):
            self._close(run, run.end, out)
        return out

    def release(self, run, now_ns):
        """
        Write now the stream messages held for ``run``'s window; return the actions.

        For the recorder, as the run's file closes a chunk at its period: a
        message held ``hold_ns`` would otherwise wait for the next chunk, a
        whole period more. Only a window still open at its end holds
        messages back, and only while the windows are up to date (nothing
        placed since time last passed: an end status may have come) are they
        written; only the run's own messages are.
        """
        out = []
        if run.closed or not self._stream or self._dirty or not self._lookup.open_ended(run):
            return out
        keep = deque()
        for event in self._stream:
            if self._window_of(event.stamp_ns)[0] is run:
                self._write(run, event, out, flush=False)
            else:
                keep.append(event)
        self._stream = keep
        return out

    def configure(self, settings):
        """Take new settings (they apply at once, also to runs already ended)."""
        self.settings = settings
        self._dirty = True

    # -- goals and event messages -------------------------------------------------

    def _on_goal(self, event, out):
        frame_id = str(event.frame_id or '')
        if frame_id:
            lacking = (r for r in self._by_id.get(frame_id, ()) if not r.goal_received)
        else:
            self._goalless = [r for r in self._goalless if not (r.goal_received or r.closed)]
            lacking = (r for r in self._goalless if SERVER_NAMED.fullmatch(r.goal_id or '')
                       and _same_target(r.target, event.target))
        run = next((r for r in lacking if r.target is None or event.target is None
                    or _same_target(r.target, event.target)), None)
        if run is not None:                 # its verdict (or another message) came first
            run.goal_received = True
        else:
            self.count += 1
            run = Run(self.count, frame_id, event.now_ns, self._floor(event.now_ns))
            run.goal_target = event.target
            self._add(run)
            if run.goal_id is not None:
                self._open(run, out)
        self._write(run, event, out, flush=True)
        self._dirty = True
        self._retry_waiting(out)

    def _merge(self, anonymous, run, out):
        """Move the goal of a run without id (never opened) into ``run``, which lacked it."""
        run.goal_received = True
        for write in anonymous.early:
            self._write(run, _Item(write.item, write.now_ns, write.kind), out, write.flush)
        anonymous.early = []
        self._remove(anonymous)
        self._dirty = True

    def _named(self, goal_id):
        """Whether an open run has this goal id, or awaits one (a goal without id)."""
        return bool(self._by_id.get(goal_id) or self._by_id.get(None))

    def _add(self, run):
        """Take a new run, the youngest."""
        self._runs.append(run)
        self._by_id.setdefault(run.goal_id, []).append(run)
        if not run.goal_received:
            self._goalless.append(run)

    def _name(self, run, goal_id):
        """Give a run without id its verdict's id; it keeps its place in goal order."""
        self._by_id[None].remove(run)
        run.goal_id = goal_id
        same = self._by_id.setdefault(goal_id, [])
        numbers = [r.number for r in same]
        same.insert(bisect_right(numbers, run.number), run)

    def _remove(self, run):
        """Let a run leave (closed, or merged into another)."""
        run.closed = True
        self._closed_since += 1
        same = self._by_id[run.goal_id]
        same.remove(run)
        if not same:
            del self._by_id[run.goal_id]

    def _wait(self, event):
        self._waiting.append(event)
        self._waiting_ids[str(event.goal_id)] += 1

    def _unwait(self):
        event = self._waiting.popleft()
        self._waiting_ids[str(event.goal_id)] -= 1
        return event

    def _open_for(self, event, out):
        """Open a run for an event message of an id that no run takes (rule 1)."""
        self.count += 1
        goal_id = str(event.goal_id)
        run = Run(self.count, goal_id, event.now_ns, self._floor(event.now_ns),
                  goal_received=False)
        self._add(run)
        self._open(run, out)
        if not self._place(event, out, correction=True):     # cannot fail on a new run
            self._outside(event, 'unplaceable', out)
        self._dirty = True

    def _place(self, event, out, correction=False):
        """
        Give an event message to its run (rule 2); False when it has none yet.

        A trajectory or "moving" that no run lacks is a correction, and a result
        goes to a run whose verdict said no trajectory follows, only when
        ``correction`` (it waited for a younger goal of its id, which did not come).
        """
        goal_id = str(event.goal_id)
        kind = event.kind
        runs = self._by_id.get(goal_id, ())
        run = None
        if kind == 'target':
            # the youngest run of its stream that has not ended (rule 6); the first
            # targets of a stream wait for the verdict that opens its run
            run = next((r for r in reversed(runs) if r.result is None and not r.closed), None)
            if run is not None:
                run.goal_received = True
        elif kind == 'verdict':
            run = None
            if event.stream:                # a refusal, or accepted again: the live run's
                run = next((r for r in reversed(runs) if r.stream and r.result is None), None)
                if run is not None:
                    self._write(run, event, out, flush=True)
                    return True
            run = next((r for r in runs if not r.verdict), None)
            # goals without id, the one whose positions the verdict gives first
            anonymous = [r for r in self._by_id.get(None, ()) if not r.verdict]
            match = next((r for r in anonymous if _same_target(event.target, r.goal_target)),
                         None)
            if run is None:
                run = match or (anonymous[0] if anonymous else None)
                if run is not None:
                    self._name(run, goal_id)
                    self._open(run, out)
            elif (match is not None and not run.goal_received and SERVER_NAMED.fullmatch(goal_id)
                  and abs(match.opened_ns - run.opened_ns) <= self.settings.hold_ns):
                self._merge(match, run, out)    # its goal came after its motion's statuses
            if run is not None:
                run.verdict = True
                run.verdict_ns = event.now_ns
                if run.number > self._answered[0]:
                    self._answered = (run.number, event.now_ns)
                run.motion = bool(event.trajectory)
                run.target = event.target
                run.stream = bool(event.stream)
        elif kind == 'trajectory':
            run = next((r for r in runs if r.motion is not False and not r.trajectories), None)
            if run is None:                 # a stream's next trajectory: no hold needed
                run = _resumed(next((r for r in reversed(runs) if r.stream
                                     and _may_go_on(r)), None))
            if run is None and correction:
                run = _resumed(next((r for r in reversed(runs)
                                     if r.trajectories and _may_go_on(r)), None))
            if run is not None:
                stamp = _stamp(event.stamp_ns)
                if not run.trajectories and stamp:
                    run.trajectory_ns = stamp
                run.trajectories += 1
        elif kind == 'status':
            run = self._status_run(event, runs, correction)
        elif kind == 'result':
            # the server's result of an accepted goal: a run without motion only at last,
            # but a 'rejected' one (a refused goal's, at once) first to such a run
            run = None
            if event.outcome == 'rejected':
                run = next((r for r in runs if r.result is None and r.motion is False), None)
            if run is None:
                run = next((r for r in runs if r.result is None and r.motion is not False),
                           None)
            if run is None and correction:
                run = next((r for r in runs if r.result is None), None)
            if run is not None:
                run.result = str(event.outcome)
                if run.motion is not False:
                    run.result_start_ns = _stamp(event.start_stamp_ns)
                    run.result_end_ns = _stamp(event.end_stamp_ns)
                if run.end == 'superseded':
                    run.end = run.result
        if run is None:
            return False
        if kind == 'status':
            self._status_number = max(self._status_number, run.number)
        self._write(run, event, out, flush=kind != 'trajectory')
        self._dirty = True
        if kind == 'verdict':
            self._retry_waiting(out)
        return True

    @staticmethod
    def _status_run(event, runs, correction):
        state = event.state
        stamp = _stamp(event.stamp_ns)
        if state == 'moving':
            run = next((r for r in runs if r.motion is not False and not r.moving
                        and r.terminal is None), None)
            if run is not None:
                run.moving_ns = stamp
            elif correction:                    # moving again
                run = _resumed(next((r for r in reversed(runs) if r.moving and _may_go_on(r)),
                                    None))
            if run is not None:
                run.moving = True
            return run
        if state in TERMINAL_STATES:
            run = next((r for r in runs if r.terminal is None and r.motion is not False), None)
            if run is not None:
                run.terminal = state
                run.terminal_ns = stamp
                if run.end == 'superseded':     # its own word on how it ended
                    run.end = state
            elif correction:
                # one more end of a run that has one (a stream's trajectories in flight,
                # each refused): the youngest open run of its id keeps it
                run = next((r for r in reversed(runs) if r.terminal is not None), None)
            return run
        return next((r for r in runs if r.ended_ns is None), None)

    def _give_up(self, event, out):
        """Place an event message that waited in vain: a correction, or a run of its own."""
        if self._place(event, out, correction=True):
            return
        if event.kind == 'target':          # a held target after its stream ended
            self._outside(event, 'no run of its stream', out)
        else:
            self._open_for(event, out)

    def _retry_waiting(self, out):
        """Place what waits and now can, in the order received for each goal id."""
        if not self._waiting:
            return
        waiting, self._waiting = self._waiting, deque()
        self._waiting_ids = Counter()
        blocked = set()
        for event in waiting:
            goal_id = str(event.goal_id)
            if (_ends(event) and goal_id in blocked) or not self._place(event, out):
                blocked.add(goal_id)
                self._wait(event)

    # -- stream messages ---------------------------------------------------------

    def _on_stream(self, event, out):
        stamp = _stamp(event.stamp_ns)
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
            run, open_ended = self._window_of(stamp)
            if run is not None and not open_ended:
                self._write(run, event, out, flush=False)
                return
        self._stream.append(event)

    def _floor(self, now_ns):
        """
        Return the arm's clock as received ``hold_ns`` before ``now_ns``.

        A goal received now (``hold_ns`` late at most) starts its motion later.
        """
        before = now_ns - self.settings.hold_ns
        clock = self._clock
        while len(clock) > 1 and clock[1][0] <= before:
            clock.popleft()
        return clock[0][1] if clock and clock[0][0] <= before else None

    def _window_of(self, stamp):
        """Return the run whose window holds ``stamp`` (oldest first) and if it is open-ended."""
        return self._lookup.find(stamp)

    def _claimable(self, stamp):
        """Whether a run whose motion window is not known yet could still take ``stamp``."""
        return self._claims.holds(stamp)

    def _decide(self, event, now_ns, out, final):
        """
        Write a stream message or put it outside; else return where it waits.

        'young' (not ``hold_ns`` old), 'parked' (a run whose start is not
        known may take it: it waits for a change) or 'resting' (no run takes
        it, but one may still open: ``outside_hold_ns``).
        """
        run, open_ended = self._window_of(event.stamp_ns)
        age = now_ns - event.now_ns
        aged = final or age >= self.settings.hold_ns
        if run is not None and (not open_ended or aged):
            self._write(run, event, out, flush=False)
        elif not aged:
            return 'young'
        elif run is None and (final or not self._claimable(event.stamp_ns)):
            if not final and age < self.settings.outside_hold_ns:
                return 'resting'
            self._outside(event, 'no run', out)
        else:
            return 'parked'
        return None

    def _drain(self, now_ns, out, changed=True, final=False):
        """
        Decide the buffered stream messages that can be decided now.

        After a change every one is looked at again; otherwise only those that
        have just waited ``hold_ns``, or ``outside_hold_ns`` when no run takes
        them (the parked ones wait for a change).
        """
        queues = {'young': self._stream, 'parked': self._parked, 'resting': self._resting}
        if changed or final:
            waiting = [self._parked, self._resting, self._stream]
            self._parked, self._resting, self._stream = deque(), deque(), deque()
            queues = {'young': self._stream, 'parked': self._parked, 'resting': self._resting}
            for events in waiting:
                for event in events:
                    where = self._decide(event, now_ns, out, final)
                    if where is not None:
                        queues[where].append(event)
            if len(self._resting) > 1:      # in receive order again: they leave by age
                self._resting = deque(sorted(self._resting, key=lambda e: e.now_ns))
                queues['resting'] = self._resting
        else:
            for name, wait in (('young', self.settings.hold_ns),
                               ('resting', self.settings.outside_hold_ns)):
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

    def _refresh(self, now_ns):
        """Bring the windows up to date and mark the runs that ended (rules 3 and 5)."""
        runs = self.runs
        latest = self.latest_stamp_ns
        starts = [run.start_ns for run in runs]
        # the younger runs that can end an older one's window, nearest last: a run that
        # neither started nor may move (a refused goal) is passed over, so a burst of
        # refusals costs no scan at all
        younger = []
        for i in range(len(runs) - 1, -1, -1):         # youngest first
            run = runs[i]
            start = starts[i]
            # the next younger motion ends this one, unless a run between may still move
            for j in reversed(younger):
                other = starts[j]
                if other is None:                   # it may still move: nothing known yet
                    break
                if start is None or other > start:
                    if run.superseded_ns is None or other < run.superseded_ns:
                        run.superseded_ns = other   # kept: the younger run may close first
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
                        or (latest is not None and latest >= run.superseded_ns)):
                    reason = 'superseded'
                if reason is not None:
                    run.ended_ns, run.end = now_ns, reason
            if start is not None or _may_move(run):
                younger.append(i)
        self._lookup = _Windows([(r, s, r.end_ns) for r, s in zip(runs, starts)
                                 if s is not None])
        # a start from the trajectory's stamp alone is provisional: "moving" may move it
        self._claims = _Claims([(r.floor_ns, r.superseded_ns) for r in runs
                                if r.moving_ns is None and r.result_start_ns is None
                                and _may_move(r)])
        self._next_superseded = min((r.superseded_ns for r in runs if r.ended_ns is None
                                     and r.superseded_ns is not None), default=None)
        self._dirty = False

    def _advance(self, now_ns, out):
        settings = self.settings
        # event messages first: a correction given up now reopens the window that the
        # stream messages of the same age are decided by
        while self._waiting and now_ns - self._waiting[0].now_ns >= settings.hold_ns:
            self._give_up(self._unwait(), out)
            self._retry_waiting(out)        # the ones of its id that waited behind it
        changed = self._dirty
        if changed:
            self._refresh(now_ns)
        self._drain(now_ns, out, changed=changed)
        answered_number, answered_ns = self._answered
        for run in list(self.runs):
            age = now_ns - run.opened_ns
            # the server answers its goals in order: while it still answers older ones
            # (a burst: its verdicts can be held back by readers behind while its
            # trajectories and results go on), this one's verdict is not overdue
            waited = age if answered_number >= run.number else min(
                age, now_ns - max(answered_ns, self._server_ns))
            if run.ended_ns is None and run.untouched and waited >= settings.verdict_timeout_ns:
                run.ended_ns, run.end = now_ns, 'no-verdict'
                self._close(run, 'no-verdict', out)
            elif age >= settings.max_run_ns:
                if run.ended_ns is None:
                    run.ended_ns, run.end = now_ns, 'max-duration'
                self._close(run, 'max-duration', out)
            elif (run.ended_ns is not None
                  and now_ns - run.ended_ns >= settings.close_delay_ns
                  and self.stream_passed(run.end_ns, now_ns)
                  and self._answered_or_overdue(run, now_ns, waited)):
                self._close(run, run.end, out)
        if self._dirty:                     # runs were closed
            self._refresh(now_ns)
            self._drain(now_ns, out)

    def _answered_or_overdue(self, run, now_ns, waited):
        """
        Tell whether an ended run is complete, or waited long enough for the rest (rule 5).

        Complete: its verdict, its result and, once it was "moving", its end
        status unless a younger run got a status (the arm sends its statuses
        in order: this one's end is lost). Long enough: ``verdict_timeout_ns``
        from its end and from its verdict, and from the latest message of
        whoever still owes one: ``waited`` for a verdict (the server may still
        be answering older goals), the server's latest message for a result,
        the arm's latest status for an end status (behind a burst the writers
        of the slowest readers' topics are held back for seconds while the
        others go on).
        """
        status_due = (run.moving and run.terminal is None
                      and self._status_number <= run.number)
        if run.verdict and run.result is not None and not status_due:
            return True
        since = now_ns - max(run.ended_ns, run.verdict_ns)
        if not run.verdict:
            since = min(since, waited)
        if run.result is None:
            since = min(since, now_ns - self._server_ns)
        if status_due:
            since = min(since, now_ns - self._status_ns)
        return since >= self.settings.verdict_timeout_ns

    def stream_passed(self, end_ns, now_ns):
        """
        Tell whether every stream topic has delivered a stamp past ``end_ns``.

        Each topic comes in order, so then nothing stamped up to the end is
        still on its way. A topic silent for ``close_delay_ns`` is not waited
        for (a foreign arm may stop publishing at rest, a simulator may die).
        """
        if end_ns is None:
            return True
        silent = now_ns - self.settings.close_delay_ns
        return all(latest > end_ns or received <= silent
                   for latest, received in self._topics.values())

    # -- output ------------------------------------------------------------------

    def _open(self, run, out):
        if not run.is_open:
            run.is_open = True
            out.append(Open(run))
            out.extend(run.early)
            run.early = []

    def _write(self, run, event, out, flush):
        run.written[event.kind] += 1
        write = Write(run, event.item, event.now_ns, flush, event.kind)
        if run.is_open:
            out.append(write)
        else:
            run.early.append(write)

    def _close(self, run, reason, out):
        """Write what the run's window holds, then close it."""
        if run.closed:
            return
        if run in self._lookup:
            for name in ('_parked', '_resting', '_stream'):
                keep = deque()
                for event in getattr(self, name):
                    if self._window_of(event.stamp_ns)[0] is run:
                        self._write(run, event, out, flush=False)
                    else:
                        keep.append(event)
                setattr(self, name, keep)
        self._open(run, out)
        self._remove(run)               # its window is passed over from now on
        self._dirty = True
        out.append(Close(run, reason))

    def _outside(self, event, reason, out):
        self.outside[(event.kind, reason)] += 1
        out.append(Outside(event.item, event.kind, reason, getattr(event, 'goal_id', None)))


class _Windows:
    """
    The motion windows of the open runs, to find the one that holds a stamp.

    ``windows``: (run, start, end or None), oldest run first. Sorted by
    start, with the latest end so far: a lookup looks only at the windows
    that start before the stamp and may still reach it, a few of them when
    the motions come one after another. A closed run's window is passed over.
    """

    def __init__(self, windows):
        order = sorted(range(len(windows)), key=lambda i: windows[i][1])
        self.starts = [windows[i][1] for i in order]
        self.ends = [NEVER if windows[i][2] is None else windows[i][2] for i in order]
        self.reach = list(accumulate(self.ends, max))
        self.entries = [(i, windows[i][0], windows[i][2] is None) for i in order]
        self.runs = {id(w[0]): w[2] is None for w in windows}

    def __contains__(self, run):
        return id(run) in self.runs

    def open_ended(self, run):
        """Whether the run has a window whose end is not known yet."""
        return self.runs.get(id(run), False)

    def find(self, stamp):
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

    ``spans``: (floor or None, superseded or None) of each such run: it may
    take a stamp from its floor to the younger start that ends it, both
    included. Kept as the union of the spans, for a lookup by bisection.
    """

    def __init__(self, spans):
        merged = []
        for low, high in sorted((-NEVER if f is None else f, NEVER if s is None else s)
                                for f, s in spans):
            if low > high:
                continue
            if merged and low <= merged[-1][1]:
                merged[-1][1] = max(merged[-1][1], high)
            else:
                merged.append([low, high])
        self.lows = [low for low, _ in merged]
        self.highs = [high for _, high in merged]

    def holds(self, stamp):
        """Whether some span holds ``stamp``."""
        k = bisect_right(self.lows, stamp) - 1
        return k >= 0 and stamp <= self.highs[k]


@dataclass(frozen=True)
class _Item:
    """What :meth:`Router._write` needs of an event (to write an item again elsewhere)."""

    item: object
    now_ns: int
    kind: str


def _same_target(verdict_target, goal_target):
    """Whether a verdict's target (joint order) is a goal's positions (message order)."""
    try:
        return (verdict_target is not None and goal_target is not None
                and sorted(float(x) for x in verdict_target)
                == sorted(float(x) for x in goal_target))
    except (TypeError, ValueError):
        return False


def _ends(event):
    """Whether an event message can end a run (a result, an end status)."""
    return event.kind == 'result' or (event.kind == 'status'
                                      and event.state in TERMINAL_STATES)


def _may_go_on(run):
    """Whether a run that has moved can take a correction: no result, no other end yet."""
    return (run.result is None and not run.closed
            and (run.ended_ns is None or run.end == 'done'))


def _resumed(run):
    """Open a run that ended at "done" again for its correction (its window goes on)."""
    if run is not None and run.ended_ns is not None:
        run.terminal = run.terminal_ns = run.ended_ns = run.end = None
    return run


def _may_move(run):
    """Whether a run without a known start may still have a motion."""
    return (run.motion is not False and run.terminal != 'aborted'
            and (run.ended_ns is None or run.trajectories > 0))


def with_times(settings, **seconds):
    """Return ``settings`` with some durations given in seconds (``close_delay=0.5``)."""
    return replace(settings, **{f'{name}_ns': value * 1e9 for name, value in seconds.items()})


def event_of(role, data, now_ns, item=None):
    """Return the router event of the CDR bytes of a topic role, or None (cdr.event_of then)."""
    if role in STREAM_TOPICS:
        return Stream(now_ns, role, cdr.stream_stamp(TOPIC_TYPES[role], data), item)
    if role == GOAL_TOPIC:
        try:
            _, frame_id, names, positions = cdr.joint_state(data)
        except cdr.CdrError:
            return None
        return Goal(now_ns, frame_id, item, tuple(positions) or None)
    if role == TARGET_TOPIC:
        try:
            _, frame_id = cdr.header(data)
        except cdr.CdrError:
            return None
        return Target(now_ns, frame_id or None, item)
    if role == TRAJECTORY_TOPIC:
        try:
            stamp, frame_id = cdr.header(data)
        except cdr.CdrError:
            return None
        return Trajectory(now_ns, frame_id, stamp, item)
    if role not in (VERDICT_TOPIC, STATUS_TOPIC, RESULT_TOPIC):
        return None
    values = cdr._record(data)
    goal_id = cdr._id(values)
    if role == VERDICT_TOPIC:
        target = values.get('target')
        return Verdict(now_ns, goal_id, bool(values.get('trajectory')), item,
                       target if isinstance(target, list) else None,
                       bool(values.get('stream')))
    if role == STATUS_TOPIC:
        return Status(now_ns, goal_id, str(values.get('state', '')),
                      values.get('stamp_ns'), item)
    return Result(now_ns, goal_id, str(values.get('outcome', '')),
                  values.get('start_stamp_ns'), values.get('end_stamp_ns'), item)

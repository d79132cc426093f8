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
a function of :mod:`router_rules` with a test of the same name in
test/test_router.py, and docs/recordings.md says them in words:

- a message joins a run: :func:`join_oldest_lacking`,
  :func:`join_run_lacking_its_goal`, :func:`match_goal_without_id`,
  :func:`merge_late_goal`, :func:`join_live_stream`, or is a closed run's
  late one: :func:`late_for_closed_run`;
- or it waits, then corrects a run or opens one: :func:`wait_for_younger_run`,
  :func:`wait_behind_correction`, :func:`correct_youngest`;
- a stream message goes by its stamp: :func:`decide_stream`;
- a run ends and closes: :func:`end_windows`, :func:`complete_or_overdue`,
  :func:`streams_passed`, or is given up: :func:`waited_for_verdict`,
  :func:`give_up`.

A :class:`Run` (:mod:`run_record`) is the state of one run; only its own
methods change it. The events and settings are :mod:`router_records`'s, the
actions :mod:`run_record`'s; this module exports them with the Router.
"""

from bisect import bisect_right
from collections import Counter, deque
from dataclasses import replace
from typing import Generic, Optional, Union

from twolink_reach_ros.recording.router_records import (
    Event, EventMessage, Goal, Item, Item_co, LATE, LATE_MEMORY, NEVER, OUTCOME_OF_STATE,
    PATIENT, REPAIR_NS, Result, Settings, Status, Stream, Target, TERMINAL_STATES, Tick,
    Trajectory, Verdict, with_times)
from twolink_reach_ros.recording.router_rules import (
    Claims, complete_or_overdue, contested, correct_youngest, decide_stream, Decision,
    end_windows, ends_a_run, give_up, join_live_stream, join_oldest_lacking,
    join_run_lacking_its_goal, kind_of, late_for_closed_run, match_goal_without_id,
    merge_late_goal, OUTSIDE, PARKED, RESTING, streams_passed, wait_behind_correction,
    wait_for_younger_run, waited_for_verdict, Windows, WRITE, YOUNG)
from twolink_reach_ros.recording.run_record import Action, Close, Open, Outside, Run, Write

#: The router's interface: what a caller hands in and gets back (the rules are
#: router_rules's).
__all__ = [
    'Action', 'Close', 'Event', 'EventMessage', 'Goal', 'Item', 'Item_co', 'LATE', 'LATE_MEMORY',
    'NEVER', 'Open', 'OUTCOME_OF_STATE', 'Outside', 'PATIENT', 'REPAIR_NS', 'Result', 'Router',
    'Run', 'Settings', 'Status', 'Stream', 'Target', 'TERMINAL_STATES', 'Tick', 'Trajectory',
    'Verdict', 'with_times', 'Write',
]


# -- the router -------------------------------------------------------------------------

class Router(Generic[Item]):
    """Route events to runs by the rules of :mod:`router_rules` (see this module's docstring)."""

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
        self._lookup = Windows([])          # the motion windows, to find a stamp's run
        self._claims = Claims([])           # where runs whose start is unknown may move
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
        self._stream = self._write_held(run, self._stream, out)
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
            if run is not None and not open_ended:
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

    def _decide(self, event: Stream[Item], now_ns: int, out: list[Action[Item]],
                final: bool) -> Optional[Decision]:
        """Write a stream message or put it outside; else return where it waits."""
        stamp = event.stamp_ns or 0
        run, open_ended = self._lookup.find(stamp)
        edge = run is not None and not final and contested(self.runs, run, stamp)
        where = decide_stream(run, open_ended, stamp, now_ns - event.now_ns, final,
                              self._claims, self.settings, now_ns < self._repaired_ns, edge)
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
        self._lookup = Windows([(r, s, r.end_ns, b) for r, s, b in zip(runs, starts, bounds)
                                if s is not None])
        # a start from the trajectory's stamp alone is provisional: "moving" may move it
        self._claims = Claims([(r.floor_ns, r.superseded_ns) for r in runs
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

    def _write_held(self, run: Run, held: deque[Stream[Item]],
                    out: list[Action[Item]]) -> deque[Stream[Item]]:
        """Write the stream messages of ``held`` that the run's window holds; return the rest."""
        keep: deque[Stream[Item]] = deque()
        for event in held:
            if self._window_of(event)[0] is run:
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

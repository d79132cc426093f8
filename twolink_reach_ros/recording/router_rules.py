"""
The router's rules: which run a message joins, where a stream message goes, when a run ends.

Pure functions (no ROS, no files, no state of their own): each has a test
of the same name in test/test_router.py, and docs/recordings.md says them
in words; :class:`router.Router` applies them (:mod:`router`'s docstring
lists them by what they decide).
"""

from bisect import bisect_right
from collections import Counter
from itertools import accumulate
import re
from typing import Final, Iterable, Literal, Optional, Sequence, Union

from twolink_reach_ros.recording.router_records import (
    EventMessage, Goal, NEVER, Result, Settings, Status, Stream, Target, TERMINAL_STATES,
    Trajectory, Verdict)
from twolink_reach_ros.recording.run_record import Run

#: The id the server gives a goal without one (``goal-N``).
SERVER_NAMED = re.compile(r'goal-[0-9]+')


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


def contested(runs: Sequence[Run], found: Run, stamp: int) -> bool:
    """
    Tell whether a stream message's run may still change to an older one at a window's edge.

    ``found`` is the oldest run whose window holds ``stamp``; a motion's last
    stamp can be the next one's first, and then the older run takes it. Two
    edges are not settled yet: ``stamp`` at the start of ``found``'s window
    while a run older than it, whose start is not known, may take it too (its
    span as in :class:`Claims`: floor to the younger start that ends it); and
    ``stamp`` at the end of ``found``'s window where that end is only the
    younger start (``superseded_ns``) while its own end (its end status or
    result) may still come and end it before, until the run closes.
    """
    if (stamp == found.superseded_ns and not found.closed
            and found.terminal_ns is None and found.result_end_ns is None):
        return True
    if stamp != found.start_ns:
        return False
    for run in runs:
        if run is found:
            return False
        if (run.moving_ns is None and run.result_start_ns is None and run.may_move()
                and not run.closed
                and (run.floor_ns is None or run.floor_ns <= stamp)
                and (run.superseded_ns is None or stamp <= run.superseded_ns)):
            return True
    return False


def decide_stream(found: Optional[Run], open_ended: bool, stamp: int, age: float,
                  final: bool, claims: 'Claims', settings: Settings,
                  repairing: bool = False, contested: bool = False) -> Decision:
    """
    Say where a stream message goes (see WRITE and the others).

    ``found``: the oldest run whose window holds its ``stamp`` (ends
    included), ``open_ended`` when that window's end is not known yet;
    ``age``: how long ago it was received; ``final``: nothing more comes.
    It is written at once into a window with a known end, after ``hold_ns``
    into an open-ended one (the status that ends the window earlier can be
    on its way), but not while DDS may still deliver again what it lost in a
    stall of the recorder (``repairing``, :meth:`Router.stalled`: that
    status may be among it). A message no window holds waits while a run
    whose start is not known may take it (``claims``), else
    ``outside_hold_ns``, then it is outside. A message at a window's edge
    that may still go to an older run (``contested``, :func:`contested`)
    waits for a change as well. Arrival order and log time never decide
    where it goes.
    """
    aged = final or age >= settings.hold_ns
    if found is not None and contested and not final:
        return PARKED
    if found is not None and (not open_ended or (aged and (final or not repairing))):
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
    its result and, for a motion (a trajectory follows its verdict) of an
    arm that sends statuses (a run got one: ``status_number`` > 0), its
    "moving" and end status unless a younger run got a status
    (``status_number``: the arm sends its statuses in order, so this one's
    are lost); and the trajectory its verdict announces. The result can
    come before any of them (each topic has a writer of its own, and after
    a stall of the recorder each is repaired at its own pace: a trajectory,
    sent in fragments, last); a foreign arm that sends no statuses is
    recorded from its result alone. A goal's writer (the user's client)
    retransmits on its own heartbeat, seconds behind the server's messages
    when the recorder was stalled. The server answers every
    goal with both, a refused one too, and behind a burst each writer is
    held back by its slowest reader: a verdict can come after the statuses
    of its motion, a "done" after its result. Long enough:
    ``verdict_timeout_ns`` since it ended, since its verdict and since the
    latest message of whoever still owes one: ``waited`` for a verdict (the
    server may still be answering older goals), the server's latest message
    (``server_ns``) for a result or a trajectory, the arm's latest status
    (``status_ns``) for a status; and ``repaired``, the time since what DDS
    lost during a stall of the recorder came again (:meth:`Router.stalled`).
    """
    status_due = (run.terminal is None and status_number <= run.number
                  and (run.moving or (run.motion is not False and status_number > 0)))
    goal_due = not (run.goal_received or run.stop or run.stream)
    trajectory_due = run.motion is True and not run.trajectories
    correction_due = run.owes_any()
    if (run.verdict and run.result is not None and not status_due and not goal_due
            and not trajectory_due and not correction_due):
        return True
    ended_ns = run.ended_ns if run.ended_ns is not None else now_ns
    since: float = now_ns - max(ended_ns, run.verdict_ns)
    if not run.verdict:
        since = min(since, waited)
    if run.result is None or trajectory_due:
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


# -- where the motion windows are ----------------------------------------------

class Windows:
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
        self.runs = {id(w[0]): w[2] is None for w in windows}

    def __contains__(self, run: Run) -> bool:
        return id(run) in self.runs

    def open_ended(self, run: Run) -> bool:
        """Tell whether the run has a window whose end is not known yet."""
        return self.runs.get(id(run), False)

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


class Claims:
    """
    Where the runs whose motion start is not known yet may still move.

    ``spans``: (floor or None, superseded or None) of each such run: it may
    take a stamp from its floor to the younger start that ends it, both
    included. Kept as the union of the spans, for a lookup by bisection.
    """

    def __init__(self, spans: Iterable[tuple[Optional[int], Optional[int]]]) -> None:
        merged: list[list[float]] = []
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

    def holds(self, stamp: int) -> bool:
        """Tell whether some span holds ``stamp``."""
        k = bisect_right(self.lows, stamp) - 1
        return k >= 0 and stamp <= self.highs[k]

"""
The router without ROS: which message goes to which run, in milliseconds.

Scenarios by hand (one run, duplicate goal ids, lost verdicts, preemption,
queued goals, a foreign arm that publishes only joint states and results,
messages delivered before or after the status that frames them), a
simulated arm whose topics are delivered with random delays (each run must
hold exactly the messages of its goal and the joint states stamped in its
motion), and random event streams (every message written once or counted
outside, every run closed).
"""

import ast
from collections import Counter, defaultdict
from dataclasses import replace
from pathlib import Path
import random

from hypothesis import example, given, settings, strategies as st
import pytest
from twolink_reach_ros.recording import router as rt, router_rules as rules

MS = 1_000_000
S = 1_000_000_000
JS = 'joint_states'
CLOCK = 'clock'


# -- the rules, each on its own (a test of the rule's name) ---------------------------

def run_of(number, goal_id='g', *events, goal_received=True, opened_ns=0, floor_ns=None,
           goal_target=None):
    """Return a run that took ``events``, each the one it lacked."""
    run = rt.Run(number, goal_id, opened_ns, floor_ns, goal_received, goal_target)
    for event in events:
        run.take(event)
    return run


def verdict(trajectory=True, target=None, stream=False, goal_id='g'):
    return rt.Verdict(0, goal_id, trajectory, None, target, stream)


def status(state, stamp=None):
    return rt.Status(0, 'g', state, stamp)


def result(outcome='succeeded', start=None, end=None):
    return rt.Result(0, 'g', outcome, start, end)


TRAJECTORY = rt.Trajectory(0, 'g')


def test_join_oldest_lacking():
    refused = run_of(1, 'g', verdict(trajectory=False))
    moving = run_of(2, 'g', verdict(), TRAJECTORY, status('moving', 5))
    done = run_of(3, 'g', verdict(), TRAJECTORY, status('moving', 6), status('done', 7))
    fresh = run_of(4)
    runs = [refused, moving, done, fresh]
    assert rules.join_oldest_lacking(runs, verdict()) is fresh
    assert rules.join_oldest_lacking(runs, TRAJECTORY) is fresh       # the refused one gets none
    assert rules.join_oldest_lacking(runs, status('moving')) is fresh
    assert rules.join_oldest_lacking(runs, status('preempted')) is moving
    assert rules.join_oldest_lacking(runs, status('odd')) is refused   # any run not ended
    refused.end_at(1, 'verdict')
    assert rules.join_oldest_lacking(runs, status('odd')) is moving
    assert rules.join_oldest_lacking(runs, result()) is moving
    assert rules.join_oldest_lacking(runs, result('rejected')) is refused
    refused.take(result('rejected'))
    assert rules.join_oldest_lacking(runs, result('rejected')) is moving
    assert rules.join_oldest_lacking(runs, rt.Target(0, 'g')) is None
    assert rules.join_oldest_lacking([refused, done], TRAJECTORY) is None


def test_join_live_stream():
    plain = run_of(1, 's', verdict())
    stream = run_of(2, 's', verdict(stream=True), TRAJECTORY)
    answered = run_of(3, 's', verdict(stream=True), TRAJECTORY, result())
    runs = [plain, stream, answered]
    assert rules.join_live_stream(runs, rt.Target(0, 's')) is stream     # the youngest unanswered
    assert rules.join_live_stream(runs, verdict(stream=True)) is stream
    assert rules.join_live_stream(runs, TRAJECTORY) is stream
    assert rules.join_live_stream([plain, answered], rt.Target(0, 's')) is plain
    assert rules.join_live_stream([plain, answered], TRAJECTORY) is None
    assert rules.join_live_stream(runs, status('moving')) is None
    stream.end_at(1, 'preempted')                   # ended otherwise than at "done"
    assert rules.join_live_stream(runs, TRAJECTORY) is None


def test_correct_youngest():
    older = run_of(1, 'c', verdict(), TRAJECTORY, status('moving', 1), status('done', 2))
    younger = run_of(2, 'c', verdict(), TRAJECTORY, status('moving', 3), status('done', 4))
    refused = run_of(3, 'c', verdict(trajectory=False))
    runs = [older, younger, refused]
    younger.end_at(10, 'done')
    assert rules.correct_youngest(runs, TRAJECTORY) is younger        # "done" goes on
    assert rules.correct_youngest(runs, status('moving')) is younger
    assert rules.correct_youngest(runs, status('aborted')) is younger
    assert rules.correct_youngest(runs, result()) is older           # the oldest unanswered
    younger.take(result())
    assert rules.correct_youngest(runs, TRAJECTORY) is older
    older.end_at(11, 'preempted')
    assert rules.correct_youngest(runs, TRAJECTORY) is None
    assert rules.correct_youngest(runs, result()) is older
    assert rules.correct_youngest(runs, status('odd')) is None
    assert rules.correct_youngest(runs, verdict()) is None
    # a correction opens a run that ended at "done" again
    younger = run_of(2, 'c', verdict(), TRAJECTORY, status('moving', 3), status('done', 4))
    younger.end_at(10, 'done')
    younger.take_another(TRAJECTORY)
    assert (younger.ended_ns, younger.terminal, younger.trajectories) == (None, None, 2)


def test_wait_for_younger_run():
    assert rules.wait_for_younger_run(rt.Target(0, 's'), named=False)
    assert not rules.wait_for_younger_run(verdict(), named=True)      # never a correction
    for event in (TRAJECTORY, status('moving'), status('done'), result()):
        assert rules.wait_for_younger_run(event, named=True)
        assert not rules.wait_for_younger_run(event, named=False)


def test_wait_behind_correction():
    waiting = Counter({'g': 1})
    assert rules.wait_behind_correction(result(), waiting)
    assert rules.wait_behind_correction(status('done'), waiting)
    assert not rules.wait_behind_correction(status('moving'), waiting)
    assert not rules.wait_behind_correction(TRAJECTORY, waiting)
    assert not rules.wait_behind_correction(result(), Counter({'other': 1, 'g': 0}))


def test_join_run_lacking_its_goal():
    has_it = run_of(1, 'g')
    other_target = run_of(2, 'g', verdict(target=(0.5, 0.5)), goal_received=False)
    lacking = run_of(3, 'g', verdict(target=(0.2, 0.1)), goal_received=False)
    unanswered = run_of(4, 'g', goal_received=False)
    runs = [has_it, other_target, lacking, unanswered]
    assert rules.join_run_lacking_its_goal(runs, rt.Goal(0, 'g', None, (0.1, 0.2))) is lacking
    assert rules.join_run_lacking_its_goal(runs, rt.Goal(0, 'g', None, (0.9, 0.9))) is unanswered
    assert rules.join_run_lacking_its_goal(runs, rt.Goal(0, 'g')) is other_target   # positions?
    # without id: only a run of an id the server gave, whose verdict gives its positions
    named = run_of(5, 'goal-7', verdict(target=(0.1, 0.2), goal_id='goal-7'),
                   goal_received=False)
    chosen = run_of(6, 'mine', verdict(target=(0.1, 0.2)), goal_received=False)
    assert rules.join_run_lacking_its_goal([chosen, named], rt.Goal(0, '', None, (0.2, 0.1))) \
        is named
    assert rules.join_run_lacking_its_goal([chosen, named], rt.Goal(0, '', None, (0.3, 0.1))) \
        is None
    assert rules.join_run_lacking_its_goal([chosen, named], rt.Goal(0, '')) is None


def test_match_goal_without_id():
    first = run_of(1, '', goal_target=(0.3, 0.4))
    second = run_of(2, '', goal_target=(0.1, 0.2))
    runs = [first, second]
    assert rules.match_goal_without_id(runs, verdict(target=(0.2, 0.1))) is second
    assert rules.match_goal_without_id(runs, verdict(target=(0.2, 0.2))) is None
    assert rules.match_goal_without_id(runs, verdict(target=())) is None    # not numbers
    assert rules.match_goal_without_id(runs, verdict()) is None


def test_merge_late_goal():
    run = run_of(3, 'goal-3', goal_received=False, opened_ns=1000)
    goal = run_of(4, '', opened_ns=1400)
    assert rules.merge_late_goal(run, goal, 'goal-3', hold_ns=500)
    assert not rules.merge_late_goal(run, goal, 'goal-3', hold_ns=300)       # too far apart
    assert not rules.merge_late_goal(run, goal, 'g3', hold_ns=500)           # not the server's
    run.take_goal()
    assert not rules.merge_late_goal(run, goal, 'goal-3', hold_ns=500)       # it has its goal


def test_decide_stream():
    settings = rt.Settings(hold_ns=100, outside_hold_ns=300)
    run = run_of(1)
    claims = rules.Claims([(50, 80)])                 # a run that has not started may take these

    def decide(found=None, open_ended=False, stamp=10, age=0, final=False, repairing=False):
        return rules.decide_stream(found, open_ended, stamp, age, final, claims, settings,
                                   repairing)
    assert decide(run) == rules.WRITE                  # a window with a known end: at once
    assert decide(run, open_ended=True) == rules.YOUNG     # its end may be on its way
    assert decide(run, open_ended=True, age=100) == rules.WRITE
    assert decide(run, open_ended=True, final=True) == rules.WRITE
    # after a stall its end status may come at the writer's next heartbeat
    assert decide(run, open_ended=True, age=10**6, repairing=True) == rules.PARKED
    assert decide(run, repairing=True) == rules.WRITE
    assert decide(run, open_ended=True, final=True, repairing=True) == rules.WRITE
    assert decide(age=99) == rules.YOUNG
    assert decide(age=100) == rules.RESTING            # no run takes it, one may still open
    assert decide(age=300) == rules.OUTSIDE
    assert decide(stamp=60, age=1000) == rules.PARKED  # for the run that may take it
    assert decide(stamp=60, final=True) == rules.OUTSIDE


def test_end_windows():
    first = run_of(1, 'a', verdict(), TRAJECTORY, status('moving', 100))
    between = run_of(2, 'b', verdict(), TRAJECTORY)      # sent, not started: it may move
    last = run_of(3, 'c', verdict(), TRAJECTORY, status('moving', 200))
    runs = [first, between, last]

    def end(latest):
        rules.end_windows(runs, [run.start_ns for run in runs], latest, now_ns=7)
    end(150)
    assert between.superseded_ns == 200 and between.ended_ns is None
    assert first.superseded_ns is None              # the run between may still move first
    between.take(status('aborted'))                 # the arm refused it: it will not move
    end(150)
    assert between.end == 'aborted'
    assert first.superseded_ns == 200 and first.end_ns == 200 and first.ended_ns is None
    end(200)                                        # the arm's clock reached the younger start
    assert (first.ended_ns, first.end) == (7, 'superseded')
    last.take(status('done', 250))
    end(260)
    assert (last.ended_ns, last.end) == (7, 'done')
    # a run that has not started one when a younger motion starts is superseded at once
    waiting = run_of(1, 'x', verdict())
    rules.end_windows([waiting, last], [None, 200], None, now_ns=8)
    assert (waiting.ended_ns, waiting.end, waiting.end_ns) == (8, 'superseded', 200)
    # and one whose verdict says no trajectory follows ends at it
    refused = run_of(1, 'r', verdict(trajectory=False))
    rules.end_windows([refused], [None], None, now_ns=9)
    assert (refused.ended_ns, refused.end) == (9, 'verdict')


def test_waited_for_verdict():
    run = run_of(5, opened_ns=100)
    # the server has answered this goal or a younger one: from the goal's arrival
    assert rules.waited_for_verdict(run, 1100, answered=(5, 900), server_ns=1000) == 1000
    # it still answers older goals: since its latest answer or message, at most since then
    assert rules.waited_for_verdict(run, 1100, answered=(3, 900), server_ns=800) == 200
    assert rules.waited_for_verdict(run, 1100, answered=(3, 900), server_ns=1050) == 50
    assert rules.waited_for_verdict(run, 1100, answered=(3, 0), server_ns=0) == 1000


def test_give_up():
    settings = rt.Settings(verdict_timeout_ns=1000, max_run_ns=5000)
    goal_only = run_of(1, opened_ns=0)
    assert rules.give_up(goal_only, 999, 999, settings) is None
    assert rules.give_up(goal_only, 1000, 1000, settings) == 'no-verdict'
    answered = run_of(2, 'g', verdict(), opened_ns=0)
    assert rules.give_up(answered, 4999, 4999, settings) is None
    assert rules.give_up(answered, 5000, 5000, settings) == 'max-duration'
    goal_only.end_at(10, 'shutdown')                # an ended run waits for its close
    assert rules.give_up(goal_only, 1000, 1000, settings) is None


def test_complete_or_overdue():
    settings = rt.Settings(verdict_timeout_ns=1000)
    run = run_of(2, 'g', verdict(), TRAJECTORY, status('moving', 5), result())
    run.end_at(100, 'succeeded')

    def check(now_ns, status_number=2, status_ns=0, waited=0, server_ns=0):
        return rules.complete_or_overdue(run, now_ns, waited, status_number, server_ns,
                                         status_ns, settings)
    # "moving" came: its end status is owed, a verdict_timeout after the arm's last status
    assert not check(1099) and check(1100)
    assert not check(1100, status_ns=500) and check(1500, status_ns=500)
    assert check(101, status_number=3)              # a younger run got a status: lost
    run.take(status('done', 9))
    assert check(101)                               # it has all it gets
    # no result: a verdict_timeout after the end, the verdict and the server's latest
    run = run_of(2, 'g', verdict(trajectory=False))
    run.end_at(100, 'verdict')
    assert not check(1099) and check(1100)
    assert not check(1100, server_ns=400) and check(1400, server_ns=400)
    run.take(result('rejected'))
    assert check(101)
    # no verdict: as long as the server may still be answering older goals (waited)
    run = run_of(2, 'g', result())
    run.end_at(100, 'succeeded')
    assert not check(1100, waited=999) and check(1100, waited=1000)
    # a motion's result, no status yet: an arm that sends statuses (an older run got one)
    # owes its "moving" and end status, a verdict_timeout after the end and its last status
    run = run_of(2, 'g', verdict(), TRAJECTORY, result())
    run.end_at(100, 'succeeded')
    assert not check(1099, status_number=1) and check(1100, status_number=1)
    assert not check(1100, status_number=1, status_ns=500) and check(1500, status_number=1,
                                                                     status_ns=500)
    assert check(101, status_number=0)              # no status ever: a foreign arm
    assert check(101, status_number=3)              # a younger run got a status: lost
    run = run_of(2, 'g', verdict(), TRAJECTORY, status('aborted', 5), result('aborted'))
    run.end_at(100, 'aborted')
    assert check(101, status_number=2)              # refused by the arm: it never moves
    run = run_of(2, 'g', verdict(trajectory=False), result('rejected'))
    run.end_at(100, 'verdict')
    assert check(101, status_number=1)              # no motion: no status
    # a motion's result and statuses before its trajectory (after a stall each topic is
    # repaired at its own pace): it is owed, a verdict_timeout after the end and the server's
    # latest message
    run = run_of(2, 'g', verdict(), status('moving', 5), status('done', 9), result())
    run.end_at(100, 'succeeded')
    assert not check(1099) and check(1100)
    assert not check(1100, server_ns=400) and check(1400, server_ns=400)
    run.take(TRAJECTORY)
    assert check(101)


def test_streams_passed():
    topics = {'joint_states': (500, 90), 'clock': (400, 60)}
    assert rules.streams_passed(topics, None, 100, close_delay_ns=50)
    assert rules.streams_passed(topics, 399, 100, close_delay_ns=50)
    assert not rules.streams_passed(topics, 400, 100, close_delay_ns=50)    # the clock is behind
    assert rules.streams_passed(topics, 400, 110, close_delay_ns=50)        # silent for 50
    assert not rules.streams_passed(topics, 500, 110, close_delay_ns=50)


def _own(target):
    """Tell whether an assignment target is a name, an item, or an attribute of ``self``."""
    if isinstance(target, (ast.Tuple, ast.List)):
        return all(_own(element) for element in target.elts)
    if isinstance(target, ast.Starred):
        return _own(target.value)
    if isinstance(target, ast.Attribute):
        return isinstance(target.value, ast.Name) and target.value.id == 'self'
    return isinstance(target, (ast.Name, ast.Subscript))     # a local, an item of a container


def test_only_a_runs_own_methods_change_it():
    """No code of the router sets an attribute of anything but ``self`` (a run, its own)."""
    folder = Path(rt.__file__).parent
    trees = [ast.parse((folder / f'{name}.py').read_text(encoding='utf-8'))
             for name in ('router', 'router_rules', 'router_records', 'run_record')]
    wrong = []
    for node in (node for tree in trees for node in ast.walk(tree)):
        if isinstance(node, ast.Assign):
            targets = node.targets
        elif isinstance(node, (ast.AugAssign, ast.AnnAssign)):
            targets = [node.target]
        elif isinstance(node, ast.Call) and getattr(node.func, 'id', '') == 'setattr':
            targets = [ast.Attribute(value=node.args[0], attr='?')]
        else:
            continue
        wrong += [f'line {node.lineno}: {ast.unparse(t)}' for t in targets if not _own(t)]
    assert wrong == []


# -- scenarios ------------------------------------------------------------------------

class Harness:
    """A router and every action it gave, with the receive time of the event behind it."""

    def __init__(self, batched=False, **seconds):
        base = {'close_delay': 0.5, 'hold': 0.2, 'verdict_timeout': 3.0, 'max_run': 600.0}
        base.update(seconds)
        self.router = rt.Router(rt.with_times(rt.Settings(), **base))
        self.actions = []               # (now_ns, action)
        self.now = 0
        self.batched = batched          # time passes only at ticks (a recorder behind)

    def send(self, event):
        self.now = max(self.now, event.now_ns)
        advance = not self.batched or event.kind == 'tick'
        for action in self.router.handle(event, advance):
            self.actions.append((event.now_ns, action))

    def tick_until(self, end_ns, step_ns=10 * MS):
        t = self.now
        while t <= end_ns:
            self.send(rt.Tick(t))
            t += step_ns

    def finish(self, now_ns=None):
        now_ns = self.now if now_ns is None else now_ns
        for action in self.router.finish(now_ns):
            self.actions.append((now_ns, action))

    # what came out

    def runs(self):
        return [a.run for _, a in self.actions if isinstance(a, rt.Open)]

    def items(self, run):
        return [a.item for _, a in self.actions if isinstance(a, rt.Write) and a.run is run]

    def written(self):
        """Return the items written to each run, by id(run), in the order written."""
        written = defaultdict(list)
        for _, action in self.actions:
            if isinstance(action, rt.Write):
                written[id(action.run)].append(action.item)
        return written

    def outside(self):
        return [a.item for _, a in self.actions if isinstance(a, rt.Outside)]

    def closed_at(self, run):
        return next(t for t, a in self.actions if isinstance(a, rt.Close) and a.run is run)

    def close_reason(self, run):
        return next(a.reason for _, a in self.actions if isinstance(a, rt.Close) and a.run is run)


def states(h, first_ns, last_ns, receive_ns, step_ns=10 * MS, topic=JS, tag=''):
    """Send stream messages stamped from ``first_ns`` to ``last_ns``; return their items."""
    sent = []
    for i, stamp in enumerate(range(first_ns, last_ns + 1, step_ns)):
        item = f'{topic}{tag}@{stamp // MS}'
        h.send(rt.Stream(receive_ns + i * 1000, topic, stamp, item))
        sent.append(item)
    return sent


def motion(h, goal_id, t_ns, start_ns, end_ns, frame_id=None, tag='', result=True):
    """Send one whole run from ``t_ns`` on: goal, verdict, trajectory, moving, states, done..."""
    label = f'{goal_id}{tag}'
    h.send(rt.Goal(t_ns, goal_id if frame_id is None else frame_id, f'goal:{label}'))
    h.send(rt.Verdict(t_ns + 1 * MS, goal_id, True, f'verdict:{label}'))
    h.send(rt.Trajectory(t_ns + 1 * MS, goal_id, 0, f'trajectory:{label}'))
    h.send(rt.Status(t_ns + 2 * MS, goal_id, 'moving', start_ns, f'moving:{label}'))
    sent = states(h, start_ns, end_ns, t_ns + 3 * MS, tag=tag)
    h.send(rt.Status(t_ns + 4 * MS, goal_id, 'done', end_ns, f'done:{label}'))
    if not result:
        return [f'goal:{label}', f'verdict:{label}', f'trajectory:{label}',
                f'moving:{label}', *sent, f'done:{label}']
    h.send(rt.Result(t_ns + 4 * MS, goal_id, 'succeeded', start_ns, end_ns, f'result:{label}'))
    return [f'goal:{label}', f'verdict:{label}', f'trajectory:{label}',
            f'moving:{label}', *sent, f'done:{label}', f'result:{label}']


def test_one_run_takes_the_states_of_its_motion_by_stamp():
    h = Harness()
    rest = states(h, 900 * MS, 990 * MS, 0, tag='rest')
    expected = motion(h, 'g1', 1 * S, 1000 * MS, 1500 * MS)
    after = states(h, 1510 * MS, 1600 * MS, 1 * S + 5 * MS, tag='after')
    h.tick_until(1 * S + 600 * MS)
    run, = h.runs()
    assert sorted(h.items(run)) == sorted(expected)
    assert sorted(h.outside()) == sorted(rest + after)
    # closed close_delay after its "done" arrived, not before
    assert 1 * S + 504 * MS <= h.closed_at(run) <= 1 * S + 514 * MS
    assert h.close_reason(run) == 'done' and run.outcome == 'succeeded'
    assert (run.start_ns, run.end_ns) == (1000 * MS, 1500 * MS)


def test_states_received_before_moving_or_after_done_belong_by_stamp():
    # a busy recorder: the status that frames the motion comes late, or early
    h = Harness()
    h.send(rt.Goal(0, 'g', 'goal'))
    h.send(rt.Verdict(1 * MS, 'g', True, 'verdict'))
    early = states(h, 1000 * MS, 1200 * MS, 2 * MS)          # before "moving"
    h.send(rt.Status(50 * MS, 'g', 'moving', 1000 * MS, 'moving'))
    h.send(rt.Status(60 * MS, 'g', 'done', 1400 * MS, 'done'))
    late = states(h, 1210 * MS, 1400 * MS, 300 * MS)         # after "done", within close_delay
    beyond = states(h, 1410 * MS, 1450 * MS, 310 * MS)
    h.tick_until(900 * MS)                  # outside after outside_hold (0.5 s)
    run, = h.runs()
    assert sorted(h.items(run)) == sorted(['goal', 'verdict', 'moving', 'done'] + early + late)
    assert sorted(h.outside()) == sorted(beyond)


def test_a_run_waits_for_a_lagging_stream_but_not_for_a_silent_one():
    # real_time_factor 0: the statuses come seconds before the joint states they frame
    h = Harness()
    h.send(rt.Goal(0, 'fast', 'goal'))
    h.send(rt.Verdict(1 * MS, 'fast', True, 'verdict'))
    h.send(rt.Trajectory(1 * MS, 'fast', 0, 'trajectory'))
    states(h, 0, 90 * MS, 2 * MS, tag='before')             # the previous motion, late
    h.send(rt.Status(3 * MS, 'fast', 'moving', 1000 * MS, 'moving'))
    h.send(rt.Status(4 * MS, 'fast', 'done', 2000 * MS, 'done'))
    h.send(rt.Result(4 * MS, 'fast', 'succeeded', 1000 * MS, 2000 * MS, 'result'))
    lagging = []
    for i in range(20):                                     # 2 s late, 0.1 s apart
        lagging += states(h, 1000 * MS + i * 50 * MS, 1040 * MS + i * 50 * MS,
                          100 * MS * (i + 1))
    lagging += states(h, 2000 * MS, 2000 * MS, 2100 * MS)
    after = states(h, 2010 * MS, 2010 * MS, 2200 * MS, tag='after')
    h.tick_until(2800 * MS)
    run, = h.runs()
    assert [m for m in h.items(run) if m.startswith(JS)] == lagging
    assert 2200 * MS <= h.closed_at(run) <= 2210 * MS       # when the stream passed its end
    assert after[0] in h.outside()
    # a stream that stops (a foreign arm at rest) does not keep the run open
    h.send(rt.Goal(3 * S, 'quiet', 'goal:quiet'))
    h.send(rt.Verdict(3 * S, 'quiet', True, 'verdict:quiet'))
    h.send(rt.Trajectory(3 * S, 'quiet', 0, 'trajectory:quiet'))
    h.send(rt.Status(3 * S, 'quiet', 'moving', 2020 * MS, 'moving:quiet'))
    h.send(rt.Status(3 * S + 1 * MS, 'quiet', 'done', 5000 * MS, 'done:quiet'))
    h.send(rt.Result(3 * S + 1 * MS, 'quiet', 'succeeded', 2020 * MS, 5000 * MS, 'result:q'))
    h.tick_until(4 * S)
    quiet = h.runs()[1]
    assert 3 * S + 501 * MS <= h.closed_at(quiet) <= 3 * S + 511 * MS


def test_a_restarted_arm_clock_does_not_close_runs_early():
    # the clock went to 50 s, then a new simulator starts again near 0
    h = Harness()
    old = states(h, 50 * S, 50 * S, 0, tag='old')
    h.tick_until(500 * MS)
    assert h.outside() == old
    h.send(rt.Goal(1 * S, 'new', 'goal'))
    h.send(rt.Verdict(1 * S, 'new', True, 'verdict'))
    h.send(rt.Status(1 * S, 'new', 'moving', 1000 * MS, 'moving'))
    h.send(rt.Status(1 * S + 1 * MS, 'new', 'done', 1100 * MS, 'done'))
    early = states(h, 1000 * MS, 1050 * MS, 1 * S + 2 * MS)
    late = states(h, 1060 * MS, 1100 * MS, 1 * S + 700 * MS)     # behind close_delay
    states(h, 1110 * MS, 1110 * MS, 1 * S + 800 * MS, tag='after')
    h.tick_until(1 * S + 900 * MS)
    run, = h.runs()
    assert [m for m in h.items(run) if m.startswith(JS)] == early + late


def test_duplicate_goal_ids_each_get_their_own_run():
    h = Harness()
    first = motion(h, 'dup', 0, 1000 * MS, 1300 * MS, tag='#1')
    # sent again 0.2 s after its "done": the first run is still open (close_delay)
    second = motion(h, 'dup', 204 * MS, 1500 * MS, 1800 * MS, tag='#2')
    h.tick_until(1 * S)
    one, two = h.runs()
    assert sorted(h.items(one)) == sorted(first)
    assert sorted(h.items(two)) == sorted(second)
    assert h.outside() == []
    # neither waits past its end plus close_delay
    assert h.closed_at(one) <= 4 * MS + 510 * MS
    assert h.closed_at(two) <= 208 * MS + 510 * MS


def test_a_goal_the_server_never_answered_and_its_resend():
    h = Harness(verdict_timeout=1.0)
    h.send(rt.Goal(0, 'x', 'goal:lost'))
    h.tick_until(1010 * MS)
    lost, = h.runs()
    assert h.close_reason(lost) == 'no-verdict' and h.items(lost) == ['goal:lost']
    assert 1000 * MS <= h.closed_at(lost) <= 1010 * MS
    resent = motion(h, 'x', 2 * S, 5000 * MS, 5100 * MS, tag='#2')
    h.tick_until(3 * S)
    _, run = h.runs()
    assert sorted(h.items(run)) == sorted(resent) and h.close_reason(run) == 'done'


def test_a_burst_answered_over_longer_than_the_verdict_timeout_loses_no_run():
    # 40 goals at once; the server answers one every 0.1 s, 4 s in all (verdict_timeout 1 s):
    # a goal whose older ones are still being answered is not given up, one skipped is
    h = Harness(verdict_timeout=1.0)
    for i in range(40):
        h.send(rt.Goal(i * 1000, f'b{i}', f'goal:{i}'))
    for i in range(40):
        if i != 20:                         # the server never got b20
            h.send(rt.Verdict(100 * MS * (i + 1), f'b{i}', False, f'verdict:{i}'))
        h.tick_until(100 * MS * (i + 1) + 50 * MS)
    h.tick_until(6 * S)
    runs = {run.label: run for run in h.runs()}
    assert len(runs) == 40
    assert all(h.items(runs[f'b{i}']) == [f'goal:{i}', f'verdict:{i}'] for i in range(40)
               if i != 20)
    assert h.close_reason(runs['b20']) == 'no-verdict'
    # given up a verdict_timeout after the server answered the goal after it
    assert 2.2 * S <= h.closed_at(runs['b20']) <= 2.2 * S + 60 * MS


def test_a_resend_before_the_verdict_timeout_is_answered_in_goal_order():
    # two goals 'x', one verdict: it belongs to the oldest run of 'x' that lacks one
    h = Harness(verdict_timeout=1.0)
    h.send(rt.Goal(0, 'x', 'goal:1'))
    h.send(rt.Goal(100 * MS, 'x', 'goal:2'))
    h.send(rt.Verdict(101 * MS, 'x', False, 'verdict'))
    h.tick_until(1200 * MS)
    one, two = h.runs()
    assert h.items(one) == ['goal:1', 'verdict'] and h.close_reason(one) == 'verdict'
    assert h.items(two) == ['goal:2'] and h.close_reason(two) == 'no-verdict'


def test_goals_without_id_take_the_ids_of_their_verdicts_in_order():
    h = Harness()
    h.send(rt.Goal(0, '', 'goal:a'))
    h.send(rt.Goal(1 * MS, '', 'goal:b'))
    assert h.runs() == []                       # no file name yet
    h.send(rt.Verdict(2 * MS, 'goal-1', True, 'verdict:1'))
    h.send(rt.Verdict(3 * MS, 'goal-2', False, 'verdict:2'))
    h.send(rt.Trajectory(4 * MS, 'goal-1', 0, 'trajectory:1'))
    h.send(rt.Status(5 * MS, 'goal-1', 'moving', 10 * MS, 'moving:1'))
    h.send(rt.Status(6 * MS, 'goal-1', 'done', 10 * MS, 'done:1'))
    h.tick_until(600 * MS)
    one, two = h.runs()
    assert (one.label, two.label) == ('goal-1', 'goal-2')
    assert h.items(one) == ['goal:a', 'verdict:1', 'trajectory:1', 'moving:1', 'done:1']
    assert h.items(two) == ['goal:b', 'verdict:2']


def test_preemption_splits_the_stream_at_the_switch_instant():
    h = Harness()
    h.send(rt.Goal(0, 'A', 'goal:A'))
    h.send(rt.Verdict(1 * MS, 'A', True, 'verdict:A'))
    h.send(rt.Trajectory(1 * MS, 'A', 0, 'trajectory:A'))
    h.send(rt.Status(2 * MS, 'A', 'moving', 1000 * MS, 'moving:A'))
    a_states = states(h, 1000 * MS, 1200 * MS, 3 * MS)
    h.send(rt.Goal(10 * MS, 'B', 'goal:B'))
    h.send(rt.Verdict(11 * MS, 'B', True, 'verdict:B'))
    h.send(rt.Trajectory(11 * MS, 'B', 1300 * MS, 'trajectory:B'))   # switch at t_s = 1.3 s
    mixed = states(h, 1210 * MS, 1500 * MS, 12 * MS)                 # before A's "preempted"
    h.send(rt.Status(20 * MS, 'A', 'preempted', 1300 * MS, 'preempted:A'))
    h.send(rt.Result(20 * MS, 'A', 'preempted', 1000 * MS, 1300 * MS, 'result:A'))
    h.send(rt.Status(20 * MS, 'B', 'moving', 1300 * MS, 'moving:B'))
    h.send(rt.Status(30 * MS, 'B', 'done', 1500 * MS, 'done:B'))
    h.send(rt.Result(30 * MS, 'B', 'succeeded', 1300 * MS, 1500 * MS, 'result:B'))
    h.tick_until(700 * MS)
    a, b = h.runs()
    to_a = [m for m in mixed if int(m.split('@')[1]) <= 1300]
    assert sorted(h.items(a)) == sorted(['goal:A', 'verdict:A', 'trajectory:A', 'moving:A',
                                         'preempted:A', 'result:A'] + a_states + to_a)
    assert sorted(h.items(b)) == sorted(['goal:B', 'verdict:B', 'trajectory:B', 'moving:B',
                                         'done:B', 'result:B']
                                        + [m for m in mixed if m not in to_a])
    assert a.outcome == 'preempted' and (a.start_ns, a.end_ns) == (1000 * MS, 1300 * MS)
    assert h.close_reason(a) == 'preempted'


def test_a_lost_preempted_status_still_ends_the_run_at_the_next_motion():
    h = Harness()
    h.send(rt.Goal(0, 'A', 'goal:A'))
    h.send(rt.Verdict(1 * MS, 'A', True, 'verdict:A'))
    h.send(rt.Trajectory(1 * MS, 'A', 0, 'trajectory:A'))
    h.send(rt.Status(2 * MS, 'A', 'moving', 1000 * MS, 'moving:A'))
    h.send(rt.Goal(10 * MS, 'B', 'goal:B'))
    h.send(rt.Verdict(11 * MS, 'B', True, 'verdict:B'))
    h.send(rt.Trajectory(11 * MS, 'B', 0, 'trajectory:B'))
    h.send(rt.Status(12 * MS, 'B', 'moving', 1100 * MS, 'moving:B'))
    mixed = states(h, 1000 * MS, 1200 * MS, 13 * MS)
    # A's "preempted" is lost, its result is not (it names no end stamp the stream knows)
    h.send(rt.Result(13 * MS, 'A', 'preempted', 1000 * MS, None, 'result:A'))
    h.tick_until(13 * MS + 200 * MS + 510 * MS)
    a, b = h.runs()
    # A never got its end status: its window ends where B's motion starts, then it closes
    assert h.close_reason(a) == 'preempted' and a.end_ns == 1100 * MS
    assert [m for m in h.items(a) if m.startswith(JS)] == [
        m for m in mixed if int(m.split('@')[1]) <= 1100]
    assert h.closed_at(a) <= 13 * MS + 510 * MS + 20 * MS


def test_a_queued_goal_waits_for_its_turn():
    h = Harness()
    h.send(rt.Goal(0, 'A', 'goal:A'))
    h.send(rt.Verdict(1 * MS, 'A', True, 'verdict:A'))
    h.send(rt.Trajectory(1 * MS, 'A', 0, 'trajectory:A'))
    h.send(rt.Status(2 * MS, 'A', 'moving', 1000 * MS, 'moving:A'))
    h.send(rt.Goal(3 * MS, 'B', 'goal:B'))                    # queued by the server
    h.send(rt.Verdict(4 * MS, 'B', True, 'verdict:B'))
    a_states = states(h, 1000 * MS, 2000 * MS, 5 * MS)
    h.send(rt.Status(20 * MS, 'A', 'done', 2000 * MS, 'done:A'))
    h.send(rt.Trajectory(21 * MS, 'B', 0, 'trajectory:B'))
    rest = states(h, 2010 * MS, 2050 * MS, 22 * MS, tag='rest')
    h.send(rt.Status(30 * MS, 'B', 'moving', 2060 * MS, 'moving:B'))
    b_states = states(h, 2060 * MS, 2500 * MS, 31 * MS)
    h.send(rt.Status(40 * MS, 'B', 'done', 2500 * MS, 'done:B'))
    h.tick_until(1 * S)
    a, b = h.runs()
    assert [m for m in h.items(a) if m.startswith(JS)] == a_states
    assert [m for m in h.items(b) if m.startswith(JS)] == b_states
    assert h.items(b)[:2] == ['goal:B', 'verdict:B']
    assert sorted(h.outside()) == sorted(rest)


def test_a_foreign_arm_with_results_and_no_status():
    # only joint states from the arm; the server's result frames the motion afterwards
    h = Harness()
    h.send(rt.Goal(0, 'f', 'goal'))
    h.send(rt.Verdict(1 * MS, 'f', True, 'verdict'))
    h.send(rt.Trajectory(1 * MS, 'f', 0, 'trajectory'))
    before = states(h, 400 * MS, 490 * MS, 2 * MS, tag='rest')
    during = states(h, 500 * MS, 3000 * MS, 3 * MS)        # 2.5 s of motion, all buffered
    h.send(rt.Result(3500 * MS, 'f', 'succeeded', 500 * MS, 3000 * MS, 'result'))
    h.tick_until(4100 * MS, step_ns=50 * MS)
    run, = h.runs()
    assert sorted(h.items(run)) == sorted(['goal', 'verdict', 'trajectory', 'result'] + during)
    assert sorted(h.outside()) == sorted(before)
    assert run.outcome == 'succeeded' and h.close_reason(run) == 'succeeded'


def test_a_stamped_trajectory_starts_the_window_without_a_status():
    h = Harness()
    h.send(rt.Goal(0, 't', 'goal'))
    h.send(rt.Verdict(1 * MS, 't', True, 'verdict'))
    h.send(rt.Trajectory(1 * MS, 't', 700 * MS, 'trajectory'))
    sent = states(h, 600 * MS, 900 * MS, 2 * MS)
    h.send(rt.Result(10 * MS, 't', 'aborted', None, 800 * MS, 'result'))
    h.tick_until(600 * MS)
    run, = h.runs()
    assert [m for m in h.items(run) if m.startswith(JS)] == [
        m for m in sent if 700 <= int(m.split('@')[1]) <= 800]
    assert run.outcome == 'aborted'


def test_a_trajectory_stamped_in_another_clock_is_overruled_by_moving():
    # a server that stamps trajectories with its wall clock: the "moving" stamp wins, and
    # the states that came before it wait for it
    h = Harness()
    h.send(rt.Goal(0, 'w', 'goal'))
    h.send(rt.Verdict(1 * MS, 'w', True, 'verdict'))
    h.send(rt.Trajectory(1 * MS, 'w', 1_797_000_000 * S, 'trajectory'))
    early = states(h, 1000 * MS, 1100 * MS, 2 * MS)
    h.tick_until(300 * MS)                          # longer than hold
    h.send(rt.Status(310 * MS, 'w', 'moving', 1000 * MS, 'moving'))
    h.send(rt.Status(311 * MS, 'w', 'done', 1100 * MS, 'done'))
    h.tick_until(800 * MS)
    run, = h.runs()
    assert [m for m in h.items(run) if m.startswith(JS)] == early
    assert (run.start_ns, run.end_ns) == (1000 * MS, 1100 * MS)


def test_a_verdict_without_trajectory_ends_the_run_at_once():
    h = Harness()
    h.send(rt.Goal(0, 'r', 'goal'))
    h.send(rt.Verdict(1 * MS, 'r', False, 'verdict'))
    noise = states(h, 0, 100 * MS, 2 * MS)
    h.send(rt.Result(100 * MS, 'r', 'rejected', None, None, 'result'))   # within close_delay
    h.tick_until(600 * MS)
    run, = h.runs()
    assert h.items(run) == ['goal', 'verdict', 'result']
    assert h.close_reason(run) == 'verdict' and 501 * MS <= h.closed_at(run) <= 511 * MS
    assert sorted(h.outside()) == sorted(noise)


def test_an_aborted_trajectory_ends_its_run_without_motion():
    h = Harness()
    h.send(rt.Goal(0, 'a', 'goal'))
    h.send(rt.Verdict(1 * MS, 'a', True, 'verdict'))
    h.send(rt.Trajectory(1 * MS, 'a', 0, 'trajectory'))
    h.send(rt.Status(2 * MS, 'a', 'aborted', 50 * MS, 'aborted'))
    noise = states(h, 0, 100 * MS, 3 * MS)
    h.tick_until(600 * MS)
    run, = h.runs()
    assert h.items(run) == ['goal', 'verdict', 'trajectory', 'aborted']
    assert run.outcome == 'aborted' and sorted(h.outside()) == sorted(noise)


def test_a_verdict_before_its_goal_opens_the_run_and_the_goal_joins_it():
    h = Harness()
    h.send(rt.Verdict(0, 'early', True, 'verdict'))
    h.send(rt.Trajectory(0, 'early', 0, 'trajectory'))
    h.send(rt.Goal(50 * MS, 'early', 'goal'))
    h.send(rt.Status(60 * MS, 'nobody', 'done', 0, 'stray'))
    h.tick_until(400 * MS)
    run, stray = h.runs()
    assert h.items(run) == ['verdict', 'trajectory', 'goal'] and run.goal_received
    # a message of an id no run has opens a run of its own: nothing is outside
    assert h.items(stray) == ['stray'] and not stray.goal_received
    assert h.outside() == []


def missed_goal_run(h, goal_id='g', t_ns=0):
    """Send a whole run of ``goal_id`` but its goal (the recorder missed it); return the items."""
    h.send(rt.Verdict(t_ns, goal_id, True, f'verdict:{goal_id}', (0.3, 0.1)))
    h.send(rt.Trajectory(t_ns + 1 * MS, goal_id, 0, f'trajectory:{goal_id}'))
    h.send(rt.Status(t_ns + 2 * MS, goal_id, 'moving', t_ns + 100 * MS, f'moving:{goal_id}'))
    sent = states(h, t_ns + 100 * MS, t_ns + 300 * MS, t_ns + 3 * MS, tag=goal_id)
    h.send(rt.Status(t_ns + 4 * MS, goal_id, 'done', t_ns + 300 * MS, f'done:{goal_id}'))
    h.send(rt.Result(t_ns + 5 * MS, goal_id, 'succeeded', t_ns + 100 * MS, t_ns + 300 * MS,
                     f'result:{goal_id}'))
    return [f'verdict:{goal_id}', f'trajectory:{goal_id}', f'moving:{goal_id}',
            f'done:{goal_id}', f'result:{goal_id}', *sent]


def test_a_run_whose_goal_message_never_came_is_recorded_whole():
    # the recorder missed the goal (it knew the sender too late): the verdict opens the
    # run, which waits verdict_timeout for its goal after it ended, then closes without
    h = Harness()
    expected = missed_goal_run(h)
    h.tick_until(3 * S)
    run, = h.runs()
    assert run not in [a.run for _, a in h.actions if isinstance(a, rt.Close)]
    h.tick_until(3100 * MS)
    assert sorted(h.items(run)) == sorted(expected)
    assert not run.goal_received and h.close_reason(run) == 'done'
    assert 3005 * MS <= h.closed_at(run) <= 3020 * MS


def test_a_late_goal_joins_its_run_while_the_run_waits_for_it():
    # a stopped recorder (SIGSTOP) gets the goal seconds after the rest of its run: the
    # goal's writer retransmits on its own heartbeat
    h = Harness()
    expected = missed_goal_run(h)
    h.tick_until(2 * S)                 # closed after close_delay, before the fix
    h.send(rt.Goal(2 * S, 'g', 'goal:g', (0.1, 0.3)))
    h.tick_until(3 * S)
    run, = h.runs()
    assert sorted(h.items(run)) == sorted(expected + ['goal:g']) and run.goal_received
    assert h.close_reason(run) == 'done' and h.closed_at(run) <= 2600 * MS
    assert h.outside() == []


def test_late_for_closed_run():
    closed = [(frozenset({'goal'}), (0.3, 0.1)), (frozenset({'result', 'goal'}), None)]
    assert rules.late_for_closed_run(closed, rt.Goal(0, 'g', None, (0.1, 0.3))) == 0
    assert rules.late_for_closed_run(closed, rt.Goal(0, 'g', None, None)) == 0
    assert rules.late_for_closed_run(closed, rt.Goal(0, 'g', None, (0.5, 0.5))) == 1
    assert rules.late_for_closed_run(closed, result()) == 1
    assert rules.late_for_closed_run(closed, verdict()) is None     # no closed run lacks one
    assert rules.late_for_closed_run(closed, status('done')) is None
    assert rules.late_for_closed_run([(frozenset({'end'}), None)], status('done')) == 0
    assert rules.late_for_closed_run([(frozenset({'end'}), None)], status('moving')) is None
    assert rules.late_for_closed_run([], rt.Goal(0, 'g')) is None


def test_a_goal_after_its_run_closed_is_outside_not_a_run_of_its_own():
    # the goal comes after its run closed (a recorder stopped for longer than its writer
    # retransmits): it opens no file of its own, it waits verdict_timeout for an answer
    # (a goal id sent again gets one) and goes to the outside file, said to be late
    h = Harness()
    expected = missed_goal_run(h)
    h.tick_until(3100 * MS)
    h.send(rt.Goal(4 * S, 'g', 'goal:g', (0.1, 0.3)))
    h.tick_until(8 * S)
    run, = h.runs()
    assert sorted(h.items(run)) == sorted(expected) and not run.goal_received
    assert h.outside() == ['goal:g']
    assert h.router.outside == Counter({('goal', rt.LATE): 1})
    assert [a.goal_id for _, a in h.actions if isinstance(a, rt.Outside)] == ['g']
    # a goal of that id sent again and answered is a new run, with its goal
    again = motion(h, 'g', 9 * S, 9100 * MS, 9300 * MS, tag='again')
    h.tick_until(10 * S)
    _, second = h.runs()
    assert sorted(h.items(second)) == sorted(again) and second.goal_received
    assert h.items(second)[0] == 'goal:gagain'          # its file opens with its goal
    # the same while the closed run still waits for its late goal: the answer opens the
    # held file, with the goal first
    missed_goal_run(h, 'h', 16 * S)
    h.tick_until(20 * S)
    resent = motion(h, 'h', 21 * S, 21100 * MS, 21300 * MS, tag='again')
    h.tick_until(22 * S)
    assert [r.label for r in h.runs()] == ['g', 'g', 'h', 'h']
    assert sorted(h.items(h.runs()[3])) == sorted(resent) and h.outside() == ['goal:g']
    assert h.items(h.runs()[3])[0] == 'goal:hagain'
    # and a goal without answer, of an id whose run lacked nothing, is a run as before
    h.send(rt.Goal(23 * S, 'g', 'unanswered'))
    h.tick_until(27 * S)
    assert h.items(h.runs()[4]) == ['unanswered']


def test_a_result_after_its_run_closed_is_outside():
    # the server's result held back past the verdict timeout (a stalled recorder): the run
    # closed without it; the result comes alone and opens no run
    h = Harness()
    h.send(rt.Goal(0, 'g', 'goal'))
    h.send(rt.Verdict(1 * MS, 'g', False, 'verdict'))
    h.tick_until(4 * S)
    run, = h.runs()
    assert h.close_reason(run) == 'verdict' and h.items(run) == ['goal', 'verdict']
    h.send(rt.Result(5 * S, 'g', 'rejected', None, None, 'result'))
    h.tick_until(9 * S)
    assert h.runs() == [run] and h.outside() == ['result']
    assert h.router.outside == Counter({('result', rt.LATE): 1})


def test_a_stop_is_a_run_of_its_own_with_its_braking_motion():
    h = Harness()
    h.send(rt.Goal(0, 'A', 'goal:A'))
    h.send(rt.Verdict(1 * MS, 'A', True, 'verdict:A'))
    h.send(rt.Trajectory(1 * MS, 'A', 0, 'trajectory:A'))
    h.send(rt.Status(2 * MS, 'A', 'moving', 100 * MS, 'moving:A'))
    first = ['goal:A', 'verdict:A', 'trajectory:A', 'moving:A']
    early = states(h, 100 * MS, 500 * MS, 5 * MS)
    # the stop service: no goal message, a trajectory stop-1 stamped at the switch
    h.send(rt.Trajectory(10 * MS, 'stop-1', 500 * MS, 'trajectory:stop'))
    h.send(rt.Status(11 * MS, 'A', 'preempted', 500 * MS, 'preempted:A'))
    h.send(rt.Result(12 * MS, 'A', 'preempted', 100 * MS, 500 * MS, 'result:A'))
    h.send(rt.Status(13 * MS, 'stop-1', 'moving', 500 * MS, 'moving:stop'))
    braking = states(h, 510 * MS, 800 * MS, 20 * MS)
    h.send(rt.Status(30 * MS, 'stop-1', 'done', 800 * MS, 'done:stop'))
    h.send(rt.Result(31 * MS, 'stop-1', 'succeeded', 500 * MS, 800 * MS, 'result:stop'))
    h.tick_until(1 * S)
    a, stop = h.runs()
    assert stop.label == 'stop-1' and not stop.goal_received
    assert sorted(h.items(a)) == sorted(first + early + ['preempted:A', 'result:A'])
    assert sorted(h.items(stop)) == sorted(['trajectory:stop', 'moving:stop', *braking,
                                           'done:stop', 'result:stop'])
    assert h.outside() == []


def test_a_streamed_target_is_one_run_with_its_targets_and_every_trajectory():
    h = Harness()
    h.send(rt.Target(0, 'circle', 'target:0'))               # before the verdict: it waits
    h.send(rt.Trajectory(2 * MS, 'circle', 100 * MS, 'trajectory:0'))
    h.send(rt.Verdict(3 * MS, 'circle', True, 'verdict', [0.1, 0.2], stream=True))
    h.send(rt.Status(4 * MS, 'circle', 'moving', 100 * MS, 'moving'))
    items = ['target:0', 'trajectory:0', 'verdict', 'moving']
    for k in range(1, 30):                                   # 100 Hz: no hold for any
        h.send(rt.Target(k * 10 * MS, 'circle', f'target:{k}'))
        h.send(rt.Trajectory(k * 10 * MS + 1, 'circle', (100 + 10 * k) * MS, f'trajectory:{k}'))
        items += [f'target:{k}', f'trajectory:{k}']
    items += states(h, 100 * MS, 600 * MS, 20 * MS)
    h.send(rt.Verdict(301 * MS, 'circle', False, 'refused', None, stream=True))
    h.send(rt.Status(700 * MS, 'circle', 'done', 600 * MS, 'done'))
    h.send(rt.Result(701 * MS, 'circle', 'succeeded', 100 * MS, 600 * MS, 'result'))
    items += ['refused', 'done', 'result']
    h.send(rt.Target(750 * MS, 'circle', 'held'))            # after the result: outside
    h.tick_until(2 * S)
    run, = h.runs()
    assert sorted(h.items(run)) == sorted(items) and run.goal_received and run.stream
    assert h.outside() == ['held'] and h.close_reason(run) == 'done'


def test_more_end_statuses_of_a_stream_stay_in_its_run():
    # three trajectories in flight when the arm refuses the first: three 'aborted'
    h = Harness()
    h.send(rt.Verdict(0, 's', True, 'verdict', stream=True))
    for k in range(3):
        h.send(rt.Trajectory(k * MS, 's', (100 + k) * MS, f'trajectory:{k}'))
    for k in range(3):
        h.send(rt.Status(10 * MS + k, 's', 'aborted', (100 + k) * MS, f'aborted:{k}'))
    h.send(rt.Result(20 * MS, 's', 'aborted', None, None, 'result'))
    h.tick_until(2 * S)
    run, = h.runs()
    assert sorted(h.items(run)) == sorted(['verdict', 'result'] + [
        f'{kind}:{k}' for kind in ('trajectory', 'aborted') for k in range(3)])


def test_a_correction_after_done_goes_on_in_the_same_run():
    h = Harness(close_delay=0.5)
    first = motion(h, 'c', 0, 100 * MS, 300 * MS, result=False)
    # at rest outside the tolerance: the server corrects from the measured state
    h.send(rt.Trajectory(100 * MS, 'c', 0, 'trajectory:2'))
    h.send(rt.Status(101 * MS, 'c', 'moving', 350 * MS, 'moving:2'))
    second = states(h, 350 * MS, 450 * MS, 102 * MS, tag='b')
    h.send(rt.Status(103 * MS, 'c', 'done', 450 * MS, 'done:2'))
    h.send(rt.Result(104 * MS, 'c', 'succeeded', 100 * MS, 450 * MS, 'result'))
    h.tick_until(2 * S)
    run, = h.runs()
    expected = first + second + ['trajectory:2', 'moving:2', 'done:2', 'result']
    assert sorted(h.items(run)) == sorted(expected)
    assert (run.start_ns, run.end_ns) == (100 * MS, 450 * MS)


@pytest.mark.parametrize('order', [('trajectory', 'moving', 'done'),
                                   ('moving', 'trajectory', 'done'),
                                   ('done', 'moving', 'trajectory')])
def test_a_correction_delivered_after_its_result_joins_its_run(order):
    # a stalled recorder gets each topic at its own pace: the result (which counts the
    # correction) before the correction's trajectory and statuses, in any order; they,
    # and the joint states of the corrected motion, go to the run (not a second file of
    # its id), and its window ends at the result's end
    h = Harness(close_delay=0.5)
    first = motion(h, 'c', 0, 100 * MS, 300 * MS, result=False)
    h.send(rt.Result(100 * MS, 'c', 'succeeded', 100 * MS, 450 * MS, 'result', corrections=1))
    messages = {'trajectory': rt.Trajectory(0, 'c', 0, 'trajectory:2'),
                'moving': rt.Status(0, 'c', 'moving', 350 * MS, 'moving:2'),
                'done': rt.Status(0, 'c', 'done', 450 * MS, 'done:2')}
    for k, kind in enumerate(order):
        h.send(replace(messages[kind], now_ns=(150 + 100 * k) * MS))
    second = states(h, 310 * MS, 450 * MS, 500 * MS, tag='b')
    after = states(h, 460 * MS, 600 * MS, 510 * MS, tag='after')
    h.tick_until(5 * S)
    run, = h.runs()
    expected = first + second + ['trajectory:2', 'moving:2', 'done:2', 'result']
    assert sorted(h.items(run)) == sorted(expected)
    assert (run.start_ns, run.end_ns) == (100 * MS, 450 * MS)
    assert sorted(h.outside()) == sorted(after)


def test_a_correction_delivered_after_a_younger_start_joins_its_run():
    # a stalled recorder: the younger goal's motion (its statuses, the joint states past
    # its start) comes before the older one's correction (trajectory, statuses, result):
    # the older run, superseded meanwhile, takes its correction, not a second file
    h = Harness(close_delay=0.5)
    h.send(rt.Goal(0, 'a', 'goal:a'))
    h.send(rt.Goal(0, 'b', 'goal:b'))
    h.send(rt.Verdict(1 * MS, 'a', True, 'verdict:a'))
    h.send(rt.Verdict(1 * MS, 'b', True, 'verdict:b'))
    h.send(rt.Trajectory(2 * MS, 'a', 0, 'trajectory:a'))
    h.send(rt.Trajectory(2 * MS, 'b', 0, 'trajectory:b'))
    h.send(rt.Status(3 * MS, 'b', 'moving', 600 * MS, 'moving:b'))
    first = states(h, 100 * MS, 350 * MS, 4 * MS, tag='a')
    b_states = states(h, 600 * MS, 800 * MS, 5 * MS, tag='b')
    h.tick_until(300 * MS)
    h.send(rt.Trajectory(310 * MS, 'a', 350 * MS, 'trajectory:a2'))
    h.send(rt.Status(320 * MS, 'a', 'moving', 100 * MS, 'moving:a'))
    h.send(rt.Status(320 * MS, 'a', 'done', 300 * MS, 'done:a'))
    h.send(rt.Status(330 * MS, 'a', 'moving', 350 * MS, 'moving:a2'))
    h.send(rt.Status(330 * MS, 'a', 'done', 500 * MS, 'done:a2'))
    h.send(rt.Result(340 * MS, 'a', 'succeeded', 100 * MS, 500 * MS, 'result:a', corrections=1))
    h.send(rt.Status(340 * MS, 'b', 'done', 800 * MS, 'done:b'))
    h.send(rt.Result(340 * MS, 'b', 'succeeded', 600 * MS, 800 * MS, 'result:b'))
    h.tick_until(5 * S)
    a, b = h.runs()
    assert sorted(h.items(a)) == sorted(
        ['goal:a', 'verdict:a', 'trajectory:a', 'trajectory:a2', 'moving:a', 'done:a',
         'moving:a2', 'done:a2', 'result:a'] + first)
    assert sorted(h.items(b)) == sorted(
        ['goal:b', 'verdict:b', 'trajectory:b', 'moving:b', 'done:b', 'result:b'] + b_states)


def test_a_result_that_counts_a_correction_waits_for_it_then_closes():
    # the correction never comes (lost): the run closes verdict_timeout after its
    # result; the correction coming later is late for it, outside
    h = Harness(close_delay=0.5, verdict_timeout=3.0)
    first = motion(h, 'c', 0, 100 * MS, 300 * MS, result=False)
    h.send(rt.Result(100 * MS, 'c', 'succeeded', 100 * MS, 450 * MS, 'result', corrections=1))
    states(h, 310 * MS, 600 * MS, 200 * MS, tag='b')
    closed = lambda: [a.run for _, a in h.actions if isinstance(a, rt.Close)]  # noqa: E731
    h.tick_until(int(2.5 * S))
    assert len(h.runs()) == 1 and not closed()
    h.tick_until(4 * S)
    run, = closed()
    assert set(first + ['result']) <= set(h.items(run))
    h.send(rt.Trajectory(5 * S, 'c', 0, 'trajectory:2'))
    h.tick_until(10 * S)
    assert len(h.runs()) == 1 and 'trajectory:2' in h.outside()


@pytest.mark.parametrize('stalled', [True, False])
def test_after_a_stall_a_run_waits_for_what_dds_delivers_again(stalled):
    # the recorder was stopped from 0.1 s to 3.5 s: the goal it got (stamped 0.1 s) has
    # waited 3.4 s, more than verdict_timeout, but its verdict and the rest, lost to a
    # full transport buffer, come at the server's next heartbeat (REPAIR_NS later); the
    # run gets them; the verdict timeout counts again from then: without the stall
    # noted, the run would close without its verdict
    h = Harness(verdict_timeout=3.0)
    h.send(rt.Goal(100 * MS, 'g', 'goal'))
    if stalled:
        h.router.stalled(3500 * MS)
    h.tick_until(3500 * MS + rt.REPAIR_NS - 100 * MS)
    t = 3400 * MS + rt.REPAIR_NS
    h.send(rt.Verdict(t, 'g', True, 'verdict'))
    h.send(rt.Trajectory(t, 'g', 0, 'trajectory'))
    h.send(rt.Status(t, 'g', 'moving', 100 * MS, 'moving'))
    sent = states(h, 100 * MS, 300 * MS, t)
    h.send(rt.Status(t, 'g', 'done', 300 * MS, 'done'))
    h.send(rt.Result(t, 'g', 'succeeded', 100 * MS, 300 * MS, 'result'))
    h.tick_until(t + 5 * S)
    whole = ['goal', 'verdict', 'trajectory', 'moving', 'done', 'result'] + sent
    if stalled:
        run, = h.runs()
        assert sorted(h.items(run)) == sorted(whole)
        assert h.close_reason(run) == 'done'
    else:
        assert h.close_reason(h.runs()[0]) == 'no-verdict'
        assert h.items(h.runs()[0]) == ['goal']


@pytest.mark.parametrize('stalled', [True, False])
def test_after_a_stall_an_open_window_takes_no_younger_motion_s_states(stalled):
    # after a stall the youngest run's motion (statuses, joint states) comes first; the
    # statuses of the two older runs, dropped by the transport, come at the server's next
    # heartbeat: meanwhile the oldest window is open-ended (the middle run, started from
    # rest, has no known start to end it), but it reaches no further than the youngest
    # run's start, whose motion's states are the youngest run's (noted stall or not)
    h = Harness(close_delay=0.5)
    h.send(rt.Goal(0, 'a', 'goal:a'))
    h.send(rt.Verdict(1 * MS, 'a', True, 'verdict:a'))
    h.send(rt.Trajectory(1 * MS, 'a', 0, 'trajectory:a'))
    h.send(rt.Status(2 * MS, 'a', 'moving', 100 * MS, 'moving:a'))
    first = states(h, 100 * MS, 300 * MS, 3 * MS, tag='a')
    if stalled:
        h.router.stalled(10 * MS)
    h.send(rt.Goal(20 * MS, 'm', 'goal:m'))
    h.send(rt.Verdict(20 * MS, 'm', True, 'verdict:m'))
    h.send(rt.Trajectory(20 * MS, 'm', 0, 'trajectory:m'))
    h.send(rt.Goal(20 * MS, 'b', 'goal:b'))
    h.send(rt.Verdict(20 * MS, 'b', True, 'verdict:b'))
    h.send(rt.Trajectory(20 * MS, 'b', 0, 'trajectory:b'))
    h.send(rt.Status(21 * MS, 'b', 'moving', 500 * MS, 'moving:b'))
    second = states(h, 510 * MS, 700 * MS, 22 * MS, tag='b')
    h.send(rt.Status(23 * MS, 'b', 'done', 700 * MS, 'done:b'))
    h.send(rt.Result(23 * MS, 'b', 'succeeded', 500 * MS, 700 * MS, 'result:b'))
    h.tick_until(2 * S)
    t = 2 * S + 10 * MS
    h.send(rt.Status(t, 'a', 'done', 300 * MS, 'done:a'))
    h.send(rt.Result(t, 'a', 'succeeded', 100 * MS, 300 * MS, 'result:a'))
    h.send(rt.Status(t, 'm', 'moving', 310 * MS, 'moving:m'))
    h.send(rt.Status(t, 'm', 'done', 490 * MS, 'done:m'))
    h.send(rt.Result(t, 'm', 'succeeded', 310 * MS, 490 * MS, 'result:m'))
    h.tick_until(t + 5 * S)
    a, m, b = h.runs()
    assert sorted(h.items(a)) == sorted(
        ['goal:a', 'verdict:a', 'trajectory:a', 'moving:a', 'done:a', 'result:a'] + first)
    assert sorted(h.items(b)) == sorted(
        ['goal:b', 'verdict:b', 'trajectory:b', 'moving:b', 'done:b', 'result:b'] + second)


def test_a_stall_does_not_keep_a_complete_run_open():
    h = Harness(verdict_timeout=3.0)
    expected = motion(h, 'g', 0, 100 * MS, 300 * MS)
    h.router.stalled(400 * MS)
    h.tick_until(1500 * MS)
    run, = h.runs()
    assert sorted(h.items(run)) == sorted(expected)
    assert h.closed_at(run) < 1500 * MS


def test_unreadable_messages_are_outside_and_a_long_run_is_closed():
    h = Harness(max_run=2.0)
    h.send(rt.Verdict(0, None, True, 'no id'))
    h.send(rt.Stream(0, JS, None, 'no stamp'))
    h.send(rt.Goal(0, 'slow', 'goal'))
    h.send(rt.Verdict(1 * MS, 'slow', True, 'verdict'))      # the trajectory never comes
    h.tick_until(2100 * MS, step_ns=100 * MS)
    run, = h.runs()
    assert h.close_reason(run) == 'max-duration'
    assert sorted(h.outside()) == ['no id', 'no stamp']


def test_the_buffer_is_bounded():
    h = Harness()
    h.router.configure(replace(h.router.settings, max_buffered=100, hold_ns=100 * S))
    h.send(rt.Goal(0, 'waiting', 'goal'))                # its motion never starts
    h.send(rt.Verdict(0, 'waiting', True, 'verdict'))
    sent = states(h, 10 * MS, 3000 * MS, 1 * MS)        # 300 states it could take
    h.send(rt.Tick(2 * MS))
    assert len(h.outside()) == len(sent) - 100
    assert h.outside() == sent[:len(sent) - 100]        # the oldest go first


def test_a_new_close_delay_applies_to_runs_already_ended():
    h = Harness(close_delay=10.0)
    motion(h, 'c', 0, 100 * MS, 200 * MS)
    h.tick_until(300 * MS)
    assert all(not isinstance(a, rt.Close) for _, a in h.actions)
    h.router.configure(rt.with_times(h.router.settings, close_delay=0.1))
    h.send(rt.Tick(310 * MS))
    run, = h.runs()
    assert h.closed_at(run) == 310 * MS


def test_finish_writes_open_windows_and_closes_every_run():
    h = Harness()
    h.send(rt.Goal(0, 'cut', 'goal'))
    h.send(rt.Verdict(1 * MS, 'cut', True, 'verdict'))
    h.send(rt.Status(2 * MS, 'cut', 'moving', 0, 'moving'))
    sent = states(h, 0, 50 * MS, 3 * MS)                 # still held: the window is open
    h.send(rt.Goal(5 * MS, '', 'goal:anonymous'))
    h.finish(6 * MS)
    cut, anonymous = h.runs()
    assert h.items(cut) == ['goal', 'verdict', 'moving'] + sent
    assert h.close_reason(cut) == 'shutdown'
    assert anonymous.label == 'unnamed-2' and h.items(anonymous) == ['goal:anonymous']


def test_the_patient_router_reads_a_whole_file():
    router = rt.Router(rt.PATIENT)
    actions = []
    for event in (rt.Goal(0, 'g', 'goal'), rt.Verdict(10 * S, 'g', True, 'verdict'),
                  rt.Stream(20 * S, JS, 5, 'js'), rt.Status(30 * S, 'g', 'moving', 5, 'moving')):
        actions += router.handle(event)
    actions += router.finish(40 * S)
    writes = [a.item for a in actions if isinstance(a, rt.Write)]
    assert writes == ['goal', 'verdict', 'moving', 'js']


# -- a simulated arm, delivered with random delays --------------------------------


def simulate(rng, goals=40, max_delay_ns=40 * MS, statuses=True, results=True, missed=0.0):
    """
    Return (events in receive order, expected items per goal, stream items outside).

    The arm publishes joint states and clock every 10 ms of its clock (= wall
    time here) at rest and in motion. Goals come at random times with ids
    drawn from a few (duplicates), some anonymous, some never answered (their
    id is not reused for the verdict timeout), some rejected, some queued,
    some preempting the motion in progress. Each topic keeps its order; the
    topics are delivered with independent random delays. A share ``missed``
    of the goal messages that the server answers never reaches the recorder
    (it discovered their sender too late): the rest of their run must.
    """
    published = []                  # (publish time, topic, event factory)
    truth = defaultdict(list)       # goal index -> expected items
    windows = []                    # (start, end, goal index) of every motion
    t = 0
    arm_free_at = 0
    queue_end = 0
    server_count = 0
    last_lost = {}
    last_trajectory = 0
    for index in range(goals):
        t += rng.randrange(50 * MS, 400 * MS)
        kind = rng.random()
        frame_id = rng.choice(['a', 'b', 'c', '']) if kind > 0.1 else f'lost{index % 3}'
        if frame_id.startswith('lost'):
            if t - last_lost.get(frame_id, -10 * S) < 4 * S:
                frame_id = 'a'
            else:
                last_lost[frame_id] = t
        label = f'#{index}'
        target = (rng.uniform(-3, 3), rng.uniform(-3, 3))
        if frame_id.startswith('lost') or rng.random() >= missed:
            published.append((t, 'goal', lambda now, f=frame_id, i=label, q=target:
                              rt.Goal(now, f, 'goal' + i, q)))
            truth[index].append('goal' + label)
        if frame_id.startswith('lost'):
            continue
        server_count += 1
        goal_id = frame_id or f'goal-{server_count}'
        answer = t + 1 * MS
        accepted = rng.random() > 0.15
        published.append((answer, 'verdict', lambda now, g=goal_id, a=accepted, i=label,
                          q=target: rt.Verdict(now, g, a, 'verdict' + i, list(q))))
        truth[index].append('verdict' + label)
        if not accepted:
            continue
        # preempt only the motion in progress when nothing is queued behind it
        preempt = (rng.random() < 0.2 and windows and windows[-1][0] <= answer
                   and windows[-1][1] > answer + 50 * MS)
        duration = rng.randrange(0, 60) * 10 * MS
        if preempt:
            start = (answer // (10 * MS) + 3) * 10 * MS
            # the motion in progress (the last one) ends at the switch
            windows[-1] = (windows[-1][0], start) + windows[-1][2:]
            queue_end = start
            stamp = start
        else:
            start = max(queue_end, (answer // (10 * MS) + 1) * 10 * MS)
            stamp = 0
        end = start + duration
        queue_end = end
        windows.append((start, end, index, preempt))
        trajectory_time = answer if (preempt or start <= answer + 10 * MS) else start - 5 * MS
        # the server sends the trajectories in goal order
        trajectory_time = last_trajectory = max(trajectory_time, last_trajectory + 1000)
        published.append((trajectory_time, 'trajectory',
                          lambda now, g=goal_id, s=stamp, i=label:
                          rt.Trajectory(now, g, s, 'trajectory' + i)))
        truth[index].append('trajectory' + label)
        arm_free_at = max(arm_free_at, end)
        # statuses and results are published once the windows are final (below)
        windows[-1] = windows[-1] + (goal_id, label)
    # final windows: statuses at their instants, results just after
    for number, (start, end, index, preempt, goal_id, label) in enumerate(windows):
        if statuses:
            published.append((start, 'status', lambda now, g=goal_id, s=start, i=label:
                              rt.Status(now, g, 'moving', s, 'moving' + i)))
            truth[index].append('moving' + label)
            ended_early = number + 1 < len(windows) and windows[number + 1][3]
            state = 'preempted' if ended_early else 'done'
            published.append((end, 'status', lambda now, g=goal_id, e=end, st=state, i=label:
                              rt.Status(now, g, st, e, st + i)))
            truth[index].append(state + label)
        if results:
            published.append((end + 1 * MS, 'result', lambda now, g=goal_id, s=start, e=end,
                              i=label: rt.Result(now, g, 'succeeded', s, e, 'result' + i)))
            truth[index].append('result' + label)
    horizon = max(t, arm_free_at) + 1 * S
    outside = []
    for stamp in range(0, horizon, 10 * MS):
        owner = next((w[2] for w in windows if w[0] <= stamp <= w[1]), None)
        for topic in (JS, CLOCK):
            item = f'{topic}@{stamp}'
            published.append((stamp, topic, lambda now, tp=topic, s=stamp, it=item:
                              rt.Stream(now, tp, s, it)))
            (truth[owner] if owner is not None else outside).append(item)
    # delivery: per-topic order kept, random delays between topics
    published.sort(key=lambda p: p[0])
    last = {}
    delivered = []
    for order, (when, topic, factory) in enumerate(published):
        now = max(last.get(topic, 0), when + rng.randrange(0, max_delay_ns))
        last[topic] = now
        delivered.append((now, order, factory))
    delivered.sort(key=lambda d: (d[0], d[1]))
    events = []
    next_tick = 0
    for now, _, factory in delivered:
        while next_tick < now:
            events.append(rt.Tick(next_tick))
            next_tick += 50 * MS
        events.append(factory(now))
    end = delivered[-1][0] + 5 * S
    while next_tick <= end:
        events.append(rt.Tick(next_tick))
        next_tick += 50 * MS
    return events, truth, outside


@pytest.mark.parametrize('statuses, results, missed', [(True, True, 0.0), (True, False, 0.0),
                                                       (False, True, 0.0), (True, True, 0.3)])
@given(seed=st.integers(0, 2**32 - 1))
# (an arm without statuses whose next motion starts at the stamp the last one ended: that
# stream message was the younger run's while the older run's result waited)
@example(seed=103)
@example(seed=2327017583)
@settings(max_examples=6, deadline=None)
def test_a_simulated_arm_with_random_delays(statuses, results, missed, seed):
    rng = random.Random(seed)
    events, truth, outside = simulate(rng, statuses=statuses, results=results, missed=missed)
    h = Harness(close_delay=0.3, hold=0.1, verdict_timeout=3.0)
    for event in events:
        h.send(event)
    h.finish()
    runs = h.runs()
    assert len(runs) == len(truth)
    items = h.written()
    by_goal = {int(items[id(run)][0].split('#')[1]): run for run in runs}
    for index, expected in truth.items():
        assert sorted(items[id(by_goal[index])]) == sorted(expected), index
    assert sorted(h.outside()) == sorted(outside)


# -- random event streams ------------------------------------------------------------

IDS = ['a', 'b', '', 'goal-1', 'goal-2', None]
STATES = ['moving', 'done', 'preempted', 'aborted', 'odd']


def random_event(rng, now, n):
    kind = rng.choice(['goal', 'verdict', 'trajectory', 'status', 'result', 'stream',
                       'stream', 'stream', 'stream', 'tick'])
    stamp = rng.choice([None, 0, rng.randrange(0, 10 * S)]) if rng.random() < 0.3 else \
        rng.randrange(0, 10 * S)
    goal_id = rng.choice(IDS)
    item = f'{kind}{n}'
    if kind == 'goal':
        return rt.Goal(now, goal_id or '', item)
    if kind == 'verdict':
        return rt.Verdict(now, goal_id, rng.random() < 0.7, item)
    if kind == 'trajectory':
        return rt.Trajectory(now, goal_id, rng.choice([0, stamp or 0]), item)
    if kind == 'status':
        return rt.Status(now, goal_id, rng.choice(STATES), stamp, item)
    if kind == 'result':
        return rt.Result(now, goal_id, rng.choice(['succeeded', 'aborted', 'preempted']),
                         rng.choice([None, stamp]), rng.choice([None, stamp]), item)
    if kind == 'stream':
        return rt.Stream(now, rng.choice([JS, CLOCK]), stamp, item)
    return rt.Tick(now)


def check_invariants(actions, items, count):
    """Every item out exactly once; each run opened once, then written, then closed once."""
    out = Counter()
    state = {}
    for action in actions:
        if isinstance(action, rt.Open):
            assert action.run not in state
            state[action.run] = 'open'
        elif isinstance(action, rt.Write):
            assert state.get(action.run) == 'open'
            out[action.item] += 1
        elif isinstance(action, rt.Close):
            assert state.get(action.run) == 'open'
            state[action.run] = 'closed'
        else:
            out[action.item] += 1
    assert out == Counter(items)
    # runs are numbered up to count (a goal without id merged into its run has no file)
    assert len(state) <= count and set(state.values()) <= {'closed'}


def run_random(seed, length, close_delay, hold):
    rng = random.Random(seed)
    router = rt.Router(rt.with_times(rt.Settings(), close_delay=close_delay, hold=hold,
                                     verdict_timeout=1.0, max_run=20.0))
    actions, items = [], []
    now = 0
    for n in range(length):
        now += rng.randrange(0, 30 * MS)
        event = random_event(rng, now, n)
        if event.kind != 'tick':
            items.append(event.item)
        actions += router.handle(event)
    actions += router.finish(now)
    return actions, items, router


@given(seed=st.integers(0, 2**32 - 1), close_delay=st.sampled_from([0.0, 0.05, 0.5]),
       hold=st.sampled_from([0.0, 0.02, 0.2]))
@settings(max_examples=4, deadline=None)
def test_ten_thousand_random_events(seed, close_delay, hold):
    actions, items, router = run_random(seed, 10_000, close_delay, hold)
    check_invariants(actions, items, router.count)
    # event messages go only to runs of their goal id
    for action in actions:
        if isinstance(action, rt.Write) and action.kind not in ('goal', 'stream'):
            assert action.run.label is not None


@given(st.lists(st.tuples(st.sampled_from(['goal', 'verdict', 'trajectory', 'status',
                                           'result', 'stream', 'tick']),
                          st.sampled_from(IDS), st.sampled_from(STATES),
                          st.integers(0, 3 * S), st.integers(0, 200 * MS)), max_size=60))
@settings(max_examples=200, deadline=None)
def test_short_random_event_lists(events):
    router = rt.Router(rt.with_times(rt.Settings(), close_delay=0.1, hold=0.05,
                                     verdict_timeout=0.5, max_run=2.0))
    actions, items = [], []
    now = 0
    for n, (kind, goal_id, state, stamp, step) in enumerate(events):
        now += step
        item = f'{kind}{n}'
        event = {
            'goal': lambda: rt.Goal(now, goal_id or '', item),
            'verdict': lambda: rt.Verdict(now, goal_id, state != 'odd', item),
            'trajectory': lambda: rt.Trajectory(now, goal_id, stamp if state == 'odd' else 0,
                                                item),
            'status': lambda: rt.Status(now, goal_id, state, stamp, item),
            'result': lambda: rt.Result(now, goal_id, 'succeeded', stamp, stamp + 10, item),
            'stream': lambda: rt.Stream(now, JS, stamp, item),
            'tick': lambda: rt.Tick(now),
        }[kind]()
        if kind != 'tick':
            items.append(item)
        actions += router.handle(event)
    actions += router.finish(now)
    check_invariants(actions, items, router.count)


def test_a_verdict_after_the_statuses_and_result_of_its_motion_joins_the_run():
    # a backlogged server: its trajectory (sent before the verdict), the arm's statuses
    # and the result reach the recorder before the verdict
    h = Harness()
    h.send(rt.Goal(0, 'late', 'goal'))
    h.send(rt.Trajectory(10 * MS, 'late', 100 * MS, 'trajectory'))
    h.send(rt.Status(11 * MS, 'late', 'moving', 100 * MS, 'moving'))
    sent = states(h, 100 * MS, 200 * MS, 12 * MS)
    h.send(rt.Status(13 * MS, 'late', 'done', 200 * MS, 'done'))
    h.send(rt.Result(14 * MS, 'late', 'succeeded', 100 * MS, 200 * MS, 'result'))
    later = states(h, 210 * MS, 300 * MS, 15 * MS, tag='after')
    h.tick_until(1500 * MS)                         # close_delay has long passed
    h.send(rt.Verdict(1500 * MS, 'late', True, 'verdict'))
    h.tick_until(2500 * MS)
    run, = h.runs()
    assert sorted(h.items(run)) == sorted(['goal', 'trajectory', 'moving', 'done', 'result',
                                           'verdict'] + sent)
    assert h.close_reason(run) == 'done' and h.closed_at(run) <= 1510 * MS
    assert sorted(h.outside()) == sorted(later)


@pytest.mark.parametrize('statuses_after', [1.5, None])
def test_statuses_after_the_result_and_close_delay_join_the_run(statuses_after):
    # the stopped recorder took the first goal before it stopped; after SIGCONT the
    # verdict, trajectory and result came at once and the arm's statuses, lost to the
    # full transport buffer, seconds later (DDS's repair): the run, which has its goal,
    # waits for them (the arm sends statuses: an older run got them), unless they never come
    h = Harness(close_delay=0.5, verdict_timeout=3.0)
    motion(h, 'probe', 0, 100 * MS, 200 * MS)
    h.tick_until(1 * S)
    t = 2 * S
    h.send(rt.Goal(t, 'g', 'goal'))
    h.send(rt.Verdict(t + 1 * MS, 'g', True, 'verdict'))
    h.send(rt.Trajectory(t + 1 * MS, 'g', 0, 'trajectory'))
    h.send(rt.Result(t + 2 * MS, 'g', 'succeeded', 1100 * MS, 1300 * MS, 'result'))
    sent = states(h, 1100 * MS, 1300 * MS, t + 3 * MS)
    after = states(h, 1310 * MS, 1400 * MS, t + 4 * MS, tag='after')
    whole = ['goal', 'verdict', 'trajectory', 'result'] + sent
    if statuses_after is None:
        h.tick_until(t + 5 * S)
        _, run = h.runs()
        assert sorted(h.items(run)) == sorted(whole)
        assert t + 3002 * MS <= h.closed_at(run) <= t + 3012 * MS   # verdict_timeout after
        return
    late = t + int(statuses_after * S)
    h.tick_until(late - 10 * MS)
    h.send(rt.Status(late, 'g', 'moving', 1100 * MS, 'moving'))
    h.send(rt.Status(late, 'g', 'done', 1300 * MS, 'done'))
    h.tick_until(late + 3 * S)
    probe, run = h.runs()
    assert sorted(h.items(run)) == sorted(whole + ['moving', 'done'])
    assert h.close_reason(run) == 'succeeded' and h.closed_at(run) <= late + 10 * MS
    assert sorted(h.outside()) == sorted(after)


def test_a_trajectory_after_the_result_and_close_delay_joins_the_run():
    # after a stall the trajectory (sent in fragments, each repaired on its writer's
    # heartbeat) can come after the verdict, the statuses and the result: the run its verdict
    # announced it to waits for it, a verdict_timeout at most
    h = Harness(close_delay=0.5, verdict_timeout=3.0)
    t = 1 * S
    h.send(rt.Goal(t, 'g', 'goal'))
    h.send(rt.Verdict(t + 1 * MS, 'g', True, 'verdict'))
    h.send(rt.Status(t + 2 * MS, 'g', 'moving', 1100 * MS, 'moving'))
    sent = states(h, 1100 * MS, 1300 * MS, t + 3 * MS)
    h.send(rt.Status(t + 4 * MS, 'g', 'done', 1300 * MS, 'done'))
    h.send(rt.Result(t + 4 * MS, 'g', 'succeeded', 1100 * MS, 1300 * MS, 'result'))
    late = t + 1500 * MS
    h.tick_until(late - 10 * MS)
    h.send(rt.Trajectory(late, 'g', 0, 'trajectory'))
    h.tick_until(late + 3 * S)
    run, = h.runs()
    assert sorted(h.items(run)) == sorted(['goal', 'verdict', 'moving', 'done', 'result',
                                           'trajectory'] + sent)
    assert h.close_reason(run) == 'done' and h.closed_at(run) <= late + 10 * MS
    assert h.outside() == []


def test_a_run_whose_result_never_comes_closes_after_the_verdict_timeout():
    h = Harness()
    expected = motion(h, 'lost', 0, 100 * MS, 200 * MS, result=False)
    h.tick_until(5 * S)
    run, = h.runs()
    assert sorted(h.items(run)) == sorted(expected)
    assert 3004 * MS <= h.closed_at(run) <= 3014 * MS    # verdict_timeout after "done"


def _placed(h):
    return [(run.goal_id, sorted(h.items(run)), h.close_reason(run)) for run in h.runs()]


def test_messages_placed_in_batches_go_where_they_go_one_by_one():
    # the recorder behind a burst lets time pass once per batch (Router.handle advance)
    def scenario(h):
        for i in range(5):
            motion(h, f'g{i}', i * 10 * MS, 1000 * MS + i * 200 * MS, 1150 * MS + i * 200 * MS)
        h.send(rt.Goal(60 * MS, 'late', 'goal:late'))
        h.send(rt.Trajectory(61 * MS, 'late', 3000 * MS, 'trajectory:late'))
        h.send(rt.Status(62 * MS, 'late', 'moving', 3000 * MS, 'moving:late'))
        states(h, 3000 * MS, 3100 * MS, 63 * MS, tag='late')
        h.send(rt.Status(64 * MS, 'late', 'done', 3100 * MS, 'done:late'))
        h.send(rt.Result(65 * MS, 'late', 'succeeded', 3000 * MS, 3100 * MS, 'result:late'))
        h.send(rt.Verdict(70 * MS, 'late', True, 'verdict:late'))
        states(h, 3110 * MS, 3200 * MS, 80 * MS, tag='rest')
        h.tick_until(5 * S, step_ns=50 * MS)
        return _placed(h)
    one_by_one = scenario(Harness())
    assert len(one_by_one) == 6
    assert scenario(Harness(batched=True)) == one_by_one


def test_a_verdict_held_back_for_seconds_joins_while_the_server_goes_on():
    # a burst: the server's verdict writer is held back by readers behind, its
    # trajectories and results (and the arm's statuses) go on; the verdicts come in order
    h = Harness()
    h.send(rt.Goal(0, 'first', 'goal:first'))
    for i in range(100):
        h.send(rt.Goal(1 * MS, f'o{i}', f'goal:o{i}'))
    h.send(rt.Trajectory(10 * MS, 'first', 0, 'trajectory:first'))
    h.send(rt.Status(11 * MS, 'first', 'moving', 100 * MS, 'moving:first'))
    h.send(rt.Status(12 * MS, 'first', 'done', 100 * MS, 'done:first'))
    for i in range(100):                # the others' trajectories, 0.1 s apart, for 10 s
        t = 100 * MS * (i + 1)
        h.send(rt.Trajectory(t, f'o{i}', 0, f'trajectory:o{i}'))
        h.tick_until(t + 90 * MS)
    h.send(rt.Verdict(10_100 * MS, 'first', True, 'verdict:first'))
    h.send(rt.Result(10_101 * MS, 'first', 'succeeded', 100 * MS, 100 * MS, 'result:first'))
    h.tick_until(11 * S)
    first = [run for run in h.runs() if run.goal_id == 'first']
    assert len(first) == 1
    assert sorted(h.items(first[0])) == sorted(
        ['goal:first', 'trajectory:first', 'moving:first', 'done:first', 'verdict:first',
         'result:first'])


def test_a_result_held_back_for_seconds_joins_while_the_server_goes_on():
    # a burst: the server's result writer is held back by readers behind while its
    # trajectories (and the arm's statuses) go on; the results come 10 s late
    h = Harness()
    expected = motion(h, 'first', 0, 100 * MS, 100 * MS, result=False)
    for i in range(100):                # others' trajectories, 0.1 s apart, for 10 s
        t = 100 * MS * (i + 1)
        h.send(rt.Goal(t - 1 * MS, f'o{i}', f'goal:o{i}'))
        h.send(rt.Trajectory(t, f'o{i}', 0, f'trajectory:o{i}'))
        h.tick_until(t + 90 * MS)
    h.send(rt.Result(10_100 * MS, 'first', 'succeeded', 100 * MS, 100 * MS, 'result:first'))
    h.tick_until(11 * S)
    first = [run for run in h.runs() if run.goal_id == 'first']
    assert len(first) == 1
    assert sorted(h.items(first[0])) == sorted(expected + ['result:first'])


def test_an_end_status_after_the_result_joins_the_run():
    # the arm's status writer is behind the server's result writer: "done" comes
    # seconds after the result, and after close_delay
    h = Harness()
    h.send(rt.Goal(0, 'a', 'goal'))
    h.send(rt.Verdict(1 * MS, 'a', True, 'verdict'))
    h.send(rt.Trajectory(1 * MS, 'a', 0, 'trajectory'))
    h.send(rt.Status(2 * MS, 'a', 'moving', 100 * MS, 'moving'))
    h.send(rt.Result(3 * MS, 'a', 'succeeded', 100 * MS, 100 * MS, 'result'))
    h.tick_until(2500 * MS)
    h.send(rt.Status(2500 * MS, 'a', 'done', 100 * MS, 'done'))
    h.tick_until(4 * S)
    run, = h.runs()
    assert sorted(h.items(run)) == ['done', 'goal', 'moving', 'result', 'trajectory', 'verdict']
    assert h.close_reason(run) == 'succeeded' and h.closed_at(run) <= 2500 * MS + 20 * MS
    # with no end status ever, the run closes verdict_timeout after the arm's last status
    h = Harness()
    h.send(rt.Goal(0, 'b', 'goal'))
    h.send(rt.Verdict(1 * MS, 'b', True, 'verdict'))
    h.send(rt.Status(2 * MS, 'b', 'moving', 100 * MS, 'moving'))
    h.send(rt.Result(3 * MS, 'b', 'succeeded', 100 * MS, 100 * MS, 'result'))
    h.tick_until(4 * S)
    run, = h.runs()
    assert 3002 * MS <= h.closed_at(run) <= 3012 * MS


def test_the_state_at_moving_joins_a_run_whose_verdict_came_after_it():
    # the recorder missed the goal: the verdict opens the run; the arm started the
    # motion at its latest state's instant, and that state reached the recorder
    # longer than hold (0.2 s here) before the verdict and "moving"
    h = Harness()
    rest = states(h, 900 * MS, 990 * MS, 0)
    at_start = states(h, 1000 * MS, 1000 * MS, 5 * MS)
    h.tick_until(300 * MS)
    h.send(rt.Verdict(300 * MS, 'm', True, 'verdict'))
    h.send(rt.Trajectory(300 * MS, 'm', 0, 'trajectory'))
    h.send(rt.Status(301 * MS, 'm', 'moving', 1000 * MS, 'moving'))
    moving = states(h, 1010 * MS, 1100 * MS, 302 * MS)
    h.send(rt.Status(303 * MS, 'm', 'done', 1100 * MS, 'done'))
    h.send(rt.Result(303 * MS, 'm', 'succeeded', 1000 * MS, 1100 * MS, 'result'))
    h.tick_until(2 * S)
    run, = h.runs()
    assert not run.goal_received
    assert sorted(h.items(run)) == sorted(['verdict', 'trajectory', 'moving', 'done', 'result']
                                          + at_start + moving)
    assert sorted(h.outside()) == sorted(rest)


# -- a burst of goals, time passing as the recorder lets it ---------------------------

#: The recorder's timing with its default parameters (recorder_core.timing).
RECORDER_SECONDS = {'close_delay': 0.5, 'hold': 0.1, 'outside_hold': 0.25,
                    'verdict_timeout': 3.0, 'max_run': 600.0}


def burst(goals, accepted=0.1, seed=0):
    """
    Return the events of a burst of goals, each with whether it ends its batch, and the truth.

    As the recorder's burst in bench/bench_recording.py (the server refuses
    to queue, the goals are at the arm's rest position): ``goals`` goals
    with ids of their own, 0.1 ms apart, received in batches of 100; the
    server answers them in order 1 ms apart, most refused (a verdict
    without trajectory, a 'rejected' result), a share ``accepted`` with a
    zero-length motion (trajectory, "moving" and "done" at one stamp, on the
    10 ms grid, and the result), the answers of 10 ms in a batch. The arm
    publishes a joint state every 10 ms of its clock (the receive time), each
    in a batch of its own, and time passes every 50 ms. The truth: {goal id:
    its items}, a joint state to the oldest run whose motion has its stamp;
    the rest are outside.
    """
    rng = random.Random(seed)
    timed = []                          # (receive time, order, event, batch key)
    truth = {}
    windows = {}                        # stamp -> the goal ids moving at it, oldest first
    for i in range(goals):
        goal_id = f'b{i}'
        now = i * 100_000
        timed.append((now, len(timed), rt.Goal(now, goal_id, f'goal:{i}'), ('goal', i // 100)))
        truth[goal_id] = [f'goal:{i}']
    answered_ns = 1 * S
    for i in range(goals):
        goal_id = f'b{i}'
        now = answered_ns + i * MS
        key = ('answer', now // (10 * MS))
        moves = rng.random() < accepted
        answer = [rt.Verdict(now, goal_id, moves, f'verdict:{i}')]
        if moves:
            stamp = (now // (10 * MS) + 2) * 10 * MS
            answer += [rt.Trajectory(now + 1, goal_id, 0, f'trajectory:{i}'),
                       rt.Status(now + 2, goal_id, 'moving', stamp, f'moving:{i}'),
                       rt.Status(now + 3, goal_id, 'done', stamp, f'done:{i}'),
                       rt.Result(now + 4, goal_id, 'succeeded', stamp, stamp, f'result:{i}')]
            windows.setdefault(stamp, []).append(goal_id)
        else:
            answer.append(rt.Result(now + 1, goal_id, 'rejected', None, None, f'result:{i}'))
        for event in answer:
            timed.append((event.now_ns, len(timed), event, key))
            truth[goal_id].append(event.item)
    end = answered_ns + goals * MS + 1 * S
    for stamp in range(0, end, 10 * MS):
        item = f'{JS}@{stamp}'
        timed.append((stamp + 1 * MS, len(timed), rt.Stream(stamp + 1 * MS, JS, stamp, item),
                      ('stream', stamp)))
        if stamp in windows:
            truth[windows[stamp][0]].append(item)
    for tick in range(0, end + 5 * S, 50 * MS):
        timed.append((tick, len(timed), rt.Tick(tick), ('tick', tick)))
    timed.sort(key=lambda t: (t[0], t[1]))
    events = [(event, i + 1 == len(timed) or timed[i + 1][3] != key)
              for i, (_, _, event, key) in enumerate(timed)]
    return events, truth


#: As recorder_core: within a batch time passes every 10 ms of receive time at least,
#: and no more often than 10 us per open run.
ADVANCE_NS = 10 * MS
ADVANCE_PER_RUN_NS = 10_000


def route_as_recorder(router, events):
    """Route (event, ends its batch) as the recorder does; return the actions and the end."""
    actions = []
    advanced = 0
    for event, last in events:
        spacing = ADVANCE_PER_RUN_NS * len(router.runs)
        advance = ((last and spacing <= ADVANCE_NS)
                   or event.now_ns - advanced >= max(ADVANCE_NS, spacing))
        if advance:
            advanced = event.now_ns
        if event.kind != 'tick' or advance:
            actions += router.handle(event, advance)
    return actions + router.finish(events[-1][0].now_ns)


def test_a_burst_of_goals_answered_in_order_gives_each_goal_its_run():
    events, truth = burst(600, accepted=0.2)
    router = rt.Router(rt.with_times(rt.Settings(), **RECORDER_SECONDS))
    actions = route_as_recorder(router, events)
    items = [event.item for event, _ in events if event.kind != 'tick']
    check_invariants(actions, items, router.count)
    written = defaultdict(list)
    for action in actions:
        if isinstance(action, rt.Write):
            written[action.run.label].append(action.item)
    assert {goal_id: sorted(items) for goal_id, items in written.items()} == {
        goal_id: sorted(items) for goal_id, items in truth.items()}
    # a refused goal's run ends at its verdict, or at its result when both came before
    # time passed (in one batch)
    ends = {a.run.label: a.reason for a in actions if isinstance(a, rt.Close)}
    assert len(ends) == 600
    assert all(ends[goal_id] == 'done' if any(i.startswith('done') for i in items)
               else ends[goal_id] in ('verdict', 'rejected') for goal_id, items in truth.items())

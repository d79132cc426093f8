"""
The router against the router before its restructuring: the same actions, message for message.

test/oracles/router_before.py is the router of commit 724db7a (and the
cdr.event_of of that commit). A :class:`Twin` routes every event through
both and compares every action (which run, which item, when, flush, kind,
reason, and at an Open or Close what the recorder reads of the run) and,
after each call, the open runs, the counts outside and the arm's clock:

- every scenario of test_router.py, with the Twin in place of the router;
- random event lists (``ROUTER_DIFF_LISTS``, default 300), richer than
  test_router's (targets, streams, goals with positions, small buffers),
  placed in batches and released at random;
- simulated arms with random delays (``ROUTER_DIFF_ARMS``, default 30) and a
  burst of goals routed as the recorder routes it;
- recorded files: each of docs/runs/*.mcap and of the directories in
  ``ROUTER_DIFF_RUNS`` (``:``-separated; e.g. the output of ``make demo``)
  read patiently, as run_file reads it, and each directory's files merged by
  log time into the session the recorder received, routed with its timing.
"""

from collections import Counter
from dataclasses import asdict, fields
import os
from pathlib import Path
import random

from mcap.reader import make_reader
from oracles import router_before as old
import pytest
import test_router
from test_router import (burst, MS, random_event, RECORDER_SECONDS, route_as_recorder, S,
                         simulate)
from twolink_reach_ros.control.topics import role_of
from twolink_reach_ros.recording import cdr, router as rt

ROOT = Path(__file__).resolve().parents[1]
NEW_ROUTER = rt.Router
#: What the recorder and the readers read of a run.
SEEN = ('number', 'label', 'frame_id', 'goal_id', 'goal_received', 'opened_ns', 'start_ns',
        'end_ns', 'outcome', 'end', 'verdict', 'motion', 'trajectories', 'moving', 'ended_ns',
        'stream')


def count(name, default):
    return int(os.environ.get(name, default))


def seen(run):
    return tuple(getattr(run, name) for name in SEEN)


def shape(actions):
    """Return the actions as a caller sees them: run numbers and what it reads of each run."""
    shaped = []
    for action in actions:
        name = type(action).__name__
        if name == 'Open':
            shaped.append(('open', seen(action.run)))
        elif name == 'Write':
            shaped.append(('write', action.run.number, action.item, action.now_ns,
                           action.flush, action.kind))
        elif name == 'Close':
            shaped.append(('close', seen(action.run), action.reason))
        else:
            shaped.append(('outside', action.item, action.kind, action.reason, action.goal_id))
    return shaped


def view(router, now_ns):
    """Return what a caller can read of a router between calls."""
    return (router.count, [seen(run) for run in router.runs], dict(router.outside),
            router.latest_stamp_ns,
            [router.stream_passed(run.end_ns, now_ns) for run in router.runs])


def to_old(event):
    return getattr(old, type(event).__name__)(
        **{f.name: getattr(event, f.name) for f in fields(event)})


class Twin:
    """Today's router and the one before, fed alike; every answer compared, today's returned."""

    def __init__(self, settings=rt.Settings(), view_every=1):
        self.new = NEW_ROUTER(settings)
        self.old = old.Router(old.Settings(**asdict(settings)))
        self.view_every = view_every
        self.calls = 0
        self.now_ns = 0

    def __getattr__(self, name):
        return getattr(self.new, name)

    def _same(self, new, before, what):
        assert shape(new) == shape(before), what
        self.calls += 1
        if self.calls % self.view_every == 0:
            assert view(self.new, self.now_ns) == view(self.old, self.now_ns), what
        return new

    def handle(self, event, advance=True, old_event=None):
        self.now_ns = max(self.now_ns, event.now_ns)
        return self._same(self.new.handle(event, advance),
                          self.old.handle(old_event or to_old(event), advance), event)

    def tick(self, now_ns):
        self.now_ns = max(self.now_ns, now_ns)
        return self._same(self.new.tick(now_ns), self.old.tick(now_ns), ('tick', now_ns))

    def finish(self, now_ns):
        return self._same(self.new.finish(now_ns), self.old.finish(now_ns), ('finish', now_ns))

    def release(self, run, now_ns):
        twin = next((r for r in self.old.runs if r.number == run.number), None)
        before = [] if twin is None else self.old.release(twin, now_ns)
        return self._same(self.new.release(run, now_ns), before, ('release', run))

    def configure(self, settings):
        self.new.configure(settings)
        self.old.configure(old.Settings(**asdict(settings)))


# -- test_router's scenarios, with the twin -------------------------------------------

def scenarios():
    for name, test in sorted(vars(test_router).items()):
        if not name.startswith('test_') or not callable(test):
            continue
        marks = [m for m in getattr(test, 'pytestmark', []) if m.name == 'parametrize']
        if not marks:
            yield pytest.param(test, {}, id=name)
            continue
        mark, = marks
        names = [n.strip() for n in mark.args[0].split(',')]
        for values in mark.args[1]:
            yield pytest.param(test, dict(zip(names, values)), id=f'{name}{values}')


@pytest.mark.parametrize('test, arguments', list(scenarios()))
def test_every_scenario_routes_alike(monkeypatch, test, arguments):
    monkeypatch.setattr(rt, 'Router', Twin)
    test(**arguments)


# -- random event lists ----------------------------------------------------------------

IDS = ['a', 'b', '', 'goal-1', 'goal-2', 'goal-3', 'stop-1', 's', None]
STATES = ['moving', 'done', 'preempted', 'aborted', 'odd']
TARGETS = [None, (0.1, 0.2), (0.2, 0.1), (0.5, -0.5), ()]


def rich_event(rng, now, n):
    """Return a random event of any kind, with every field a message can bring (well typed)."""
    kind = rng.choice(['goal', 'verdict', 'trajectory', 'status', 'result', 'target',
                       'stream', 'stream', 'stream', 'tick'])
    stamp = (rng.choice([None, 0, rng.randrange(0, 10 * S)]) if rng.random() < 0.3
             else rng.randrange(0, 10 * S))
    goal_id = rng.choice(IDS)
    item = f'{kind}{n}'
    target = rng.choice(TARGETS)
    if kind == 'goal':
        return rt.Goal(now, goal_id or '', item, target or None)
    if kind == 'verdict':
        return rt.Verdict(now, goal_id, rng.random() < 0.7, item, target,
                          rng.random() < 0.15)
    if kind == 'trajectory':
        return rt.Trajectory(now, goal_id, rng.choice([0, stamp or 0]), item)
    if kind == 'status':
        return rt.Status(now, goal_id, rng.choice(STATES), stamp, item)
    if kind == 'result':
        return rt.Result(now, goal_id, rng.choice(['succeeded', 'aborted', 'preempted',
                                                   'rejected']),
                         rng.choice([None, stamp]), rng.choice([None, stamp]), item)
    if kind == 'target':
        return rt.Target(now, goal_id, item)
    if kind == 'stream':
        return rt.Stream(now, rng.choice(['joint_states', 'clock', 'markers']), stamp, item)
    return rt.Tick(now)


def random_seconds(rng):
    return {'close_delay': rng.choice([0.0, 0.05, 0.5]), 'hold': rng.choice([0.0, 0.02, 0.2]),
            'outside_hold': rng.choice([0.0, 0.05, 0.5]),
            'verdict_timeout': rng.choice([0.3, 1.0, 3.0]), 'max_run': rng.choice([2.0, 20.0])}


def route_random(seed):
    rng = random.Random(seed)
    settings = rt.with_times(rt.Settings(), **random_seconds(rng))
    if rng.random() < 0.2:
        settings = rt.Settings(**{**asdict(settings), 'max_buffered': rng.choice([0, 5, 50])})
    twin = Twin(settings)
    generate = rng.choice([random_event, rich_event, rich_event])
    now = 0
    for n in range(rng.choice([20, 100, 500, 2000])):
        now += rng.choice([0, rng.randrange(0, 30 * MS), rng.randrange(0, 300 * MS)])
        twin.handle(generate(rng, now, n), advance=rng.random() < 0.7)
        if rng.random() < 0.05 and twin.new.runs:
            twin.release(rng.choice(twin.new.runs), now)
        if rng.random() < 0.002:
            twin.configure(rt.with_times(twin.new.settings, **random_seconds(rng)))
    twin.finish(now)


def test_random_event_lists_route_alike():
    for seed in range(count('ROUTER_DIFF_LISTS', 300)):
        route_random(seed)


def test_simulated_arms_and_a_burst_route_alike():
    for seed in range(count('ROUTER_DIFF_ARMS', 30)):
        rng = random.Random(seed)
        events, _, _ = simulate(rng, statuses=rng.random() < 0.8, results=rng.random() < 0.8,
                                missed=rng.choice([0.0, 0.3]))
        twin = Twin(rt.with_times(rt.Settings(), **random_seconds(rng)))
        for event in events:
            twin.handle(event, advance=rng.random() < 0.8)
        twin.finish(events[-1].now_ns)
    events, _ = burst(count('ROUTER_DIFF_BURST', 1000))
    route_as_recorder(Twin(rt.with_times(rt.Settings(), **RECORDER_SECONDS), view_every=97),
                      events)


# -- recorded files ----------------------------------------------------------------------

def recorded(path):
    """Return the (role, log time, bytes) of a file's messages, in log-time order."""
    with open(path, 'rb') as stream:
        return [(role_of(channel.topic), message.log_time, bytes(message.data))
                for _, channel, message in make_reader(stream).iter_messages(
                    log_time_order=True)
                if role_of(channel.topic) is not None]


def route_messages(twin, messages, tick_ns=None):
    """Route recorded messages (both routers' events from the bytes), ticking between them."""
    kinds = Counter()
    next_tick = messages[0][1] if messages else 0
    for n, (role, log_time, data) in enumerate(messages):
        while tick_ns and next_tick < log_time:
            twin.tick(next_tick)
            next_tick += tick_ns
        item = (role, n)
        new, before = cdr.event_of(role, data, log_time, item), old.event_of(
            role, data, log_time, item)
        assert (new is None) == (before is None), role
        if new is not None:
            kinds[new.kind] += 1
            twin.handle(new, old_event=before)
    twin.finish(messages[-1][1] if messages else 0)
    return kinds


def directories():
    found = [ROOT / 'docs' / 'runs']
    found += [Path(d) for d in os.environ.get('ROUTER_DIFF_RUNS', '').split(':') if d]
    return found


def test_recorded_files_route_alike():
    files = 0
    for directory in directories():
        paths = sorted(directory.glob('*.mcap'))
        session = []
        for path in paths:
            messages = recorded(path)
            route_messages(Twin(rt.PATIENT, view_every=7), messages)
            session += messages
            files += 1
        session.sort(key=lambda m: m[1])
        kinds = route_messages(Twin(rt.with_times(rt.Settings(), **RECORDER_SECONDS)),
                               session, tick_ns=50 * MS)
        assert kinds['verdict'] and kinds['stream']
    assert files >= 2

"""
Micro-benchmark of the recording router alone, no files, no DDS (by hand).

    .venv/bin/python bench/bench_router.py [--against REV] [--repeat 5]

Two event lists, made before the clock starts (test/test_router.py's generators):

- ``random``: 50 000 events of ``random_event`` (few goal ids, every kind of
  message, unreadable fields, ticks), time passing at every event;
- ``burst``: 10 000 goals back to back, answered in order 1 ms apart (most
  refused, a tenth zero-length motions), joint states every 10 ms, time
  passing as the recorder lets it behind a burst (``route_as_recorder``).

Prints the best of ``--repeat`` rounds of each list, in s of this process's CPU time
(the machine's other work does not count) and in us per event.
``--against REV`` also times the router of a git revision (its
``recording/router.py``, else ``control/router.py``), in turns with today's
so that both see the same machine, and checks that both gave the same actions.
"""

import argparse
from dataclasses import asdict, fields
import importlib.util
from pathlib import Path
import random
import subprocess
import sys
import tempfile
import time

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT / 'test'))
sys.path.insert(0, str(ROOT))

from test_router import (burst, MS, random_event, RECORDER_SECONDS,  # noqa: E402
                         route_as_recorder)
from twolink_reach_ros.recording import router as today  # noqa: E402

PATHS = ('twolink_reach_ros/recording/router.py', 'twolink_reach_ros/control/router.py')


def router_of(revision):
    """Import the router module of a git revision (from a temporary file)."""
    for path in PATHS:
        shown = subprocess.run(['git', 'show', f'{revision}:{path}'], cwd=ROOT,
                               capture_output=True, text=True)
        if shown.returncode == 0:
            break
    else:
        sys.exit(f'bench_router: no router in {revision}')
    directory = Path(tempfile.mkdtemp(prefix='bench_router_'))
    source = directory / 'router_at_revision.py'
    source.write_text(shown.stdout)
    spec = importlib.util.spec_from_file_location('router_at_revision', source)
    module = importlib.util.module_from_spec(spec)
    sys.modules[spec.name] = module     # dataclasses look their module up while it runs
    spec.loader.exec_module(module)
    return module


def converted(event, module):
    """Return the same event as ``module``'s class of that name builds it."""
    return getattr(module, type(event).__name__)(
        **{f.name: getattr(event, f.name) for f in fields(event)})


def random_list(count, seed=1):
    rng = random.Random(seed)
    events, now = [], 0
    for n in range(count):
        now += rng.randrange(0, 30 * MS)
        events.append(random_event(rng, now, n))
    return events


def settings_of(module, seconds):
    return module.with_times(module.Settings(), **seconds)


def route_random(module, events):
    router = module.Router(settings_of(module, {'close_delay': 0.05, 'hold': 0.02,
                                                'verdict_timeout': 1.0, 'max_run': 20.0}))
    actions = []
    for event in events:
        actions += router.handle(event)
    return actions + router.finish(events[-1].now_ns)


def route_burst(module, events):
    return route_as_recorder(module.Router(settings_of(module, RECORDER_SECONDS)), events)


#: What the recorder reads of a run when it opens and closes its file.
SEEN = ('number', 'label', 'frame_id', 'opened_ns', 'goal_received', 'verdict', 'outcome',
        'start_ns', 'end_ns', 'end')


def shape(actions):
    """Return the actions as a caller sees them: run numbers, and what it reads of a run."""
    shaped = []
    for action in actions:
        values = asdict(action) if not hasattr(action, 'run') else {
            **{f.name: getattr(action, f.name) for f in fields(action) if f.name != 'run'},
            'run': tuple(getattr(action.run, name) for name in SEEN)}
        shaped.append((type(action).__name__, tuple(sorted(values.items()))))
    return shaped


def main():
    parser = argparse.ArgumentParser(description=__doc__.split('\n\n')[0])
    parser.add_argument('--against', metavar='REV', help='also time the router of this commit')
    parser.add_argument('--repeat', type=int, default=5)
    parser.add_argument('--events', type=int, default=50_000)
    parser.add_argument('--goals', type=int, default=10_000)
    args = parser.parse_args()
    modules = {'today': today}
    if args.against:
        modules[args.against] = router_of(args.against)
    randoms = random_list(args.events)
    bursts, _ = burst(args.goals)
    lists = {'random': (route_random, {name: [converted(e, m) for e in randoms]
                                       for name, m in modules.items()}),
             'burst': (route_burst, {name: [(converted(e, m), last) for e, last in bursts]
                                     for name, m in modules.items()})}
    print(f'| list | events | {" | ".join(modules)} |')
    print('| --- | ---: |' + ' ---: |' * len(modules))
    for name, (route, inputs) in lists.items():
        best = {module: float('inf') for module in modules}
        shapes = {}
        for _ in range(args.repeat):
            for module_name, module in modules.items():
                started = time.process_time()
                actions = route(module, inputs[module_name])
                best[module_name] = min(best[module_name], time.process_time() - started)
                shapes.setdefault(module_name, shape(actions))
        count = len(inputs['today'])
        cells = ' | '.join(f'{best[m]:.2f} s ({best[m] / count * 1e6:.1f} us/event)'
                           for m in modules)
        print(f'| {name} | {count} | {cells} |')
        if any(s != shapes['today'] for s in shapes.values()):
            sys.exit(f'bench_router: the routers disagree on the {name} list')


if __name__ == '__main__':
    main()

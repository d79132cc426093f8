"""
Benchmark of planning from a moving start, side by side with Ruckig (``make bench``).

- plan_from_state over random states within the limits: start angles
  uniform in [-pi, pi]^2, start velocities uniform in the box of the limits
  (2.5) (the parallelogram P of the decoupled velocities), targets uniform
  in start + [-box, box]^2: time per plan (each state planned ``--repeat``
  times, its fastest run kept, so that the other processes on the machine
  do not count as planning time), median and worst, and what binds;
- Ruckig (``ruckig``, acceleration-limited: ``max_jerk`` infinite) from the
  same states with the velocity limits a1, a2 and the acceleration box
  |phi1''| <= (M1^0 - M2^0) / (I1 + m2 L^2), |phi2''| <= M2^0 / I2 inside
  the torque limits (only when M1^0 > M2^0), timed state by state in turns
  with ours: its calculation times, its minimum times and the ratio
  T_ruckig / T_ours. Ruckig's box is a restriction of the torque limits, so
  the ratio is at least 1 when both are time-optimal: a check of ours as
  well;
- the goals of issue 21: our median within 10x Ruckig's, our 99th
  percentile at most 100 us and our worst at most 300 us; and, in a fresh
  process, the time to import the planner and its first plan.

Prints a table in Markdown, to paste into docs/benchmarks.md.

    .venv/bin/python bench/bench_moving_start.py [--states 10000] [--repeat 3]
"""

import argparse
from collections import Counter
import json
import math
import os
from pathlib import Path
import subprocess
import sys
import time

import numpy as np

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT))

from bench_core import kernel_state  # noqa: E402, I100
from twolink_reach_ros.core.moving_start import plan_from_state  # noqa: E402, I100
from twolink_reach_ros.core.params import load_parameters  # noqa: E402


def one_core():
    """Pin the process to one core, so numbers are per core."""
    if hasattr(os, 'sched_setaffinity'):
        os.sched_setaffinity(0, {min(os.sched_getaffinity(0))})


def random_states(p, count, box, seed):
    """Return ``count`` (start, start_velocity, target) triples (rad, rad/s)."""
    rng = np.random.default_rng(seed)
    starts = rng.uniform(-math.pi, math.pi, (count, 2))
    velocities = rng.uniform(-1.0, 1.0, (count, 2)) * [p.max_velocity1, p.max_velocity2]
    targets = starts + rng.uniform(-box, box, (count, 2))
    # Python floats, as a ROS message or a JSON line gives them (and Ruckig gets them)
    rows = zip(starts.tolist(), velocities.tolist(), targets.tolist())
    return [(tuple(s), tuple(w), tuple(t)) for s, w, t in rows]


def fastest(function, item, repeat):
    """Return (result, the fastest of ``repeat`` runs in seconds)."""
    best = math.inf
    for _ in range(repeat):
        start = time.perf_counter()
        result = function(*item)
        best = min(best, time.perf_counter() - start)
    return result, best


def ruckig_planner(p):
    """Return f(start, start_velocity, target) -> Ruckig's duration (s), or None."""
    limit1 = (p.max_torque1 - p.max_torque2) / p.inertia_psi
    if limit1 <= 0.0:
        return None
    from ruckig import InputParameter, Result, Ruckig, Trajectory
    otg = Ruckig(2)
    inp = InputParameter(2)
    inp.max_velocity = [p.max_velocity1, p.max_velocity2]
    inp.max_acceleration = [limit1, p.max_torque2 / p.inertia2]
    inp.max_jerk = [float('inf'), float('inf')]
    trajectory = Trajectory(2)

    def plan(start, velocity, target):
        inp.current_position = [float(start[0]), float(start[1])]
        inp.current_velocity = [float(velocity[0]), float(velocity[1])]
        inp.target_position = [float(target[0]), float(target[1])]
        result = otg.calculate(inp, trajectory)
        if result not in (Result.Working, Result.Finished):
            raise RuntimeError(f'ruckig failed: {result!r}')
        return trajectory.duration
    return plan


def main(argv=None):
    """Run the benchmark and print the table."""
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[1])
    parser.add_argument('--params', default=str(ROOT / 'config' / 'paper_case_a.yaml'))
    parser.add_argument('--states', type=int, default=10_000)
    parser.add_argument('--repeat', type=int, default=3, help='runs per state, fastest kept')
    parser.add_argument('--box', type=float, default=2.0, help='targets in start + [-box, box]^2')
    parser.add_argument('--seed', type=int, default=0)
    args = parser.parse_args(argv)
    one_core()
    p = load_parameters(args.params)
    items = random_states(p, args.states, args.box, args.seed)
    ruckig_plan = ruckig_planner(p)
    for item in items[:200]:                      # warm up
        plan_from_state(p, *item)
        if ruckig_plan is not None:
            ruckig_plan(*item)
    ours, seconds, kinds, switchings = [], [], Counter(), []
    theirs, their_seconds = [], []
    for item in items:
        # in turns, state by state: both planners see the same moment of the machine
        plan, best = fastest(lambda *a: plan_from_state(p, *a), item, args.repeat)
        ours.append(plan.T)
        seconds.append(best)
        kinds[plan.critical] += 1
        switchings.append(plan.switching_count)
        if ruckig_plan is not None:
            duration, best = fastest(ruckig_plan, item, args.repeat)
            theirs.append(duration)
            their_seconds.append(best)
    ours = np.array(ours)
    us = np.array(seconds) * 1e6
    worst = int(np.argmax(us))
    median, p99, top = np.median(us), np.percentile(us, 99), us.max()
    rows = [('planner', kernel_state()),
            ('plan_from_state, median', f'{median:.1f} us'),
            ('plan_from_state, 99th percentile (goal: at most 100 us)',
             f'{p99:.1f} us: {"met" if p99 <= 100.0 else "NOT met"}'),
            (f'plan_from_state, worst of {len(items)} (goal: at most 300 us)',
             f'{top:.1f} us: {"met" if top <= 300.0 else "NOT met"} ({ours[worst]:.3f} s plan, '
             f'critical {list_kind(items[worst], p)})'),
            ('what binds', ', '.join(f'{k} {v}' for k, v in kinds.most_common())),
            ('switchings per plan, mean / max',
             f'{np.mean(switchings):.2f} / {max(switchings)}'),
            ('T ours, median', f'{np.median(ours):.3f} s')]
    if ruckig_plan is None:
        rows.append(('Ruckig', 'n/a: M1^0 <= M2^0 leaves no acceleration box for phi1'))
    else:
        theirs = np.array(theirs)
        rus = np.array(their_seconds) * 1e6
        ratio = median / np.median(rus)
        t_ratio = theirs / np.where(ours > 0.0, ours, np.nan)
        rows += [('Ruckig, median / 99th percentile / worst (same run)',
                  f'{np.median(rus):.1f} / {np.percentile(rus, 99):.1f} / {rus.max():.1f} us'),
                 ('our median / Ruckig median (goal: at most 10x)',
                  f'{ratio:.1f}x: {"met" if ratio <= 10.0 else "NOT met"}'),
                 ('our 99th percentile / Ruckig median', f'{p99 / np.median(rus):.1f}x'),
                 ('T Ruckig, median', f'{np.median(theirs):.3f} s'),
                 ('T Ruckig / T ours', f'median {np.nanmedian(t_ratio):.3f}, '
                                       f'min {np.nanmin(t_ratio):.6f}, '
                                       f'max {np.nanmax(t_ratio):.3f}')]
    start_up = first_plan(p, items[0])
    rows.append(('a fresh process: import of the planner, then its first plan',
                 f'{start_up[0]:.0f} ms, then {start_up[1]:.0f} us'))
    print(f'parameters: {args.params}; {args.states} states: start in [-pi, pi]^2, '
          f'start velocity uniform within the limits, target in start + '
          f'[-{args.box}, {args.box}]^2 rad; fastest of {args.repeat} runs per state, '
          'one core')
    print('| measure | value |')
    print('| --- | --- |')
    for name, value in rows:
        print(f'| {name} | {value} |')
    return 0


def list_kind(item, p):
    """Return what binds for one state (for the worst row)."""
    return plan_from_state(p, *item).critical


def first_plan(p, item):
    """Return (ms to import the planner, us for the first plan) in a fresh process."""
    script = ('import json, sys, time\n'
              'start = time.perf_counter()\n'
              'from twolink_reach_ros.core.moving_start import plan_from_state\n'
              'from twolink_reach_ros.core.params import Arm\n'
              'imported = time.perf_counter()\n'
              'p = Arm(**json.loads(sys.argv[1]))\n'
              'item = json.loads(sys.argv[2])\n'
              'start_plan = time.perf_counter()\n'
              'plan_from_state(p, *[tuple(x) for x in item])\n'
              'done = time.perf_counter()\n'
              'print((imported - start) * 1e3, (done - start_plan) * 1e6)\n')
    out = subprocess.run([sys.executable, '-c', script, json.dumps(p.as_dict()),
                          json.dumps(item)], capture_output=True, text=True, check=True,
                         cwd=ROOT).stdout.split()
    return float(out[0]), float(out[1])


if __name__ == '__main__':
    sys.exit(main())

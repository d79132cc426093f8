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
  the torque limits (only when M1^0 > M2^0): its calculation times, its
  minimum times and the ratio T_ruckig / T_ours. Ruckig's box is a
  restriction of the torque limits, so the ratio is at least 1 when both
  are time-optimal: a check of ours as well.

Prints a table in Markdown, to paste into docs/benchmarks.md.

    .venv/bin/python bench/bench_moving_start.py [--states 10000] [--repeat 3]
"""

import argparse
from collections import Counter
import math
import os
from pathlib import Path
import sys
import time

import numpy as np

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT))

from twolink_reach_ros.core.moving_start import plan_from_state  # noqa: E402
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
    return [(tuple(s), tuple(w), tuple(t)) for s, w, t in zip(starts, velocities, targets)]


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
    for item in items[:200]:                      # warm up
        plan_from_state(p, *item)
    ours, seconds, kinds, switchings = [], [], Counter(), []
    for item in items:
        plan, best = fastest(lambda *a: plan_from_state(p, *a), item, args.repeat)
        ours.append(plan.T)
        seconds.append(best)
        kinds[plan.critical] += 1
        switchings.append(plan.switching_count)
    ours = np.array(ours)
    us = np.array(seconds) * 1e6
    worst = int(np.argmax(us))
    rows = [('plan_from_state, median', f'{np.median(us):.0f} us'),
            ('plan_from_state, 99th percentile', f'{np.percentile(us, 99):.0f} us'),
            ('plan_from_state, worst', f'{us.max():.0f} us ({kinds and ours[worst]:.3f} s '
                                       f'plan, critical {list_kind(items[worst], p)})'),
            ('what binds', ', '.join(f'{k} {v}' for k, v in kinds.most_common())),
            ('switchings per plan, mean / max',
             f'{np.mean(switchings):.2f} / {max(switchings)}'),
            ('T ours, median', f'{np.median(ours):.3f} s')]
    ruckig_plan = ruckig_planner(p)
    if ruckig_plan is None:
        rows.append(('Ruckig', 'n/a: M1^0 <= M2^0 leaves no acceleration box for phi1'))
    else:
        for item in items[:200]:
            ruckig_plan(*item)
        theirs, their_seconds = [], []
        for item in items:
            duration, best = fastest(ruckig_plan, item, args.repeat)
            theirs.append(duration)
            their_seconds.append(best)
        theirs = np.array(theirs)
        rus = np.array(their_seconds) * 1e6
        ratio = theirs / np.where(ours > 0.0, ours, np.nan)
        rows += [('Ruckig, median', f'{np.median(rus):.1f} us'),
                 ('Ruckig, worst', f'{rus.max():.1f} us'),
                 ('T Ruckig, median', f'{np.median(theirs):.3f} s'),
                 ('T Ruckig / T ours', f'median {np.nanmedian(ratio):.3f}, '
                                       f'min {np.nanmin(ratio):.6f}, '
                                       f'max {np.nanmax(ratio):.3f}')]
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


if __name__ == '__main__':
    sys.exit(main())

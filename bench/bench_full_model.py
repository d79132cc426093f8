"""
Benchmark of the full model's planner (link 2 unbalanced), beside a transcription (make bench).

- plan_full over random problems on four arms (the paper's cases (A) and
  (B), and the tests' heavy and weak_drive1 arms), com_offset of both signs
  at 0.3 and 0.6 of its bound sqrt(I2 / m2), from rest and from random
  velocities within the limits, targets uniform in the start plus the box
  around R(M*) (test/parameter_sets.domain_box): the time per plan on one
  core (the fastest of ``--repeat`` runs), its median, 99th percentile and
  worst, and the share of problems refused;
- the direct transcription of the same problems (test/oracles: CasADi and
  IPOPT, N = 400), timed in the same run on a subset (``--oracle``): its
  time per problem and the ratio to ours; and the minimum times of both
  (T_ours / T_transcription, at most 1 + 1e-4 when both agree);
- issue 27's goals: median at most 5 ms and 99th percentile at most 20 ms
  per plan;
- a streamed target (the circle of test/test_full_system.py on the heavy
  arm, d = 0.1 m, 6 s): each target planned from the running plan's state
  a target_period after the last, from its arcs on (``warm``, as the
  reach_server does) and by the full search alone, at target_period 0.05
  and 0.01 s: the time per plan of both, in the same run.

Prints a table in Markdown, to paste into docs/benchmarks.md.

    .venv/bin/python bench/bench_full_model.py [--problems 200] [--repeat 1] [--oracle 16]
"""

import argparse
import math
import os
from pathlib import Path
import sys
import time

import numpy as np

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT))
sys.path.insert(0, str(ROOT / 'test'))

from parameter_sets import ALL, domain_box  # noqa: E402, I100
from twolink_reach_ros.core import full_model  # noqa: E402, I100
from twolink_reach_ros.core.full_planner import FullModelError, plan_full  # noqa: E402

ARMS = ('case_a', 'case_b', 'heavy', 'weak_drive1')
FRACTIONS = (0.3, -0.3, 0.6, -0.6)


def one_core():
    """Pin the process to one core, so numbers are per core."""
    if hasattr(os, 'sched_setaffinity'):
        os.sched_setaffinity(0, {min(os.sched_getaffinity(0))})


def problems(count, seed):
    """(arm name, com_offset [m], start, start velocity, target) of ``count`` random problems."""
    rng = np.random.default_rng(seed)
    out = []
    for j in range(count):
        name = ARMS[j % len(ARMS)]
        p = ALL[name]
        fraction = FRACTIONS[(j // len(ARMS)) % len(FRACTIONS)]
        box = domain_box(p)
        start = tuple(rng.uniform(-math.pi, math.pi, 2).tolist())
        target = tuple((np.array(start) + rng.uniform(-box, box)).tolist())
        moving = (j // 16) % 2 == 1
        velocity = (0.0, 0.0)
        if moving:
            velocity = tuple((rng.uniform(-1.0, 1.0, 2)
                              * [p.max_velocity1, p.max_velocity2]).tolist())
        out.append((name, fraction * math.sqrt(p.inertia2 / p.link2_mass), start, velocity,
                    target))
    return out


def plan_once(problem):
    name, d, start, velocity, target = problem
    clock = time.perf_counter()
    try:
        plan = plan_full(ALL[name], d, target, start=start, start_velocity=velocity)
    except FullModelError:
        return time.perf_counter() - clock, None
    return time.perf_counter() - clock, plan


def stream_times(period, warm, seconds=6.0):
    """Return the times (ms) of the streamed circle's plans, every ``period`` s, in turn."""
    from parameter_sets import HEAVY
    d, radius, frequency = 0.1, 0.3, 0.2
    center = (-radius, 0.0)

    def circle(t):
        angle = 2.0 * math.pi * frequency * t
        return (center[0] + radius * math.cos(angle), center[1] + radius * math.sin(angle))
    plan = plan_full(HEAVY, d, circle(0.0))
    times = []
    t = 0.0
    while t < seconds:
        position, velocity, _ = plan.state(period)
        arcs = plan.motion.arcs_after(period) if warm else None
        t += period
        clock = time.perf_counter()
        plan = plan_full(HEAVY, d, circle(t), start=position, start_velocity=velocity,
                         warm=arcs)
        times.append(time.perf_counter() - clock)
    return np.array(times) * 1e3


def print_stream():
    print('\nA streamed target (the circle of test_full_system.py, heavy arm, d = 0.1 m), '
          "each target planned from the running plan's state:\n")
    print("| target_period | from the running plan's arcs: median / p99 / worst | "
          'the full search alone | median ratio |')
    print('|---|---|---|---|')
    for period in (0.05, 0.01):
        warm, cold = stream_times(period, True), stream_times(period, False)
        print(f'| {period} s | {np.median(warm):.1f} / {np.percentile(warm, 99):.0f} / '
              f'{warm.max():.0f} ms | {np.median(cold):.1f} / {np.percentile(cold, 99):.0f} / '
              f'{cold.max():.0f} ms | {np.median(cold) / np.median(warm):.1f}x |')


def main():
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[1])
    parser.add_argument('--problems', type=int, default=200)
    parser.add_argument('--repeat', type=int, default=1)
    parser.add_argument('--oracle', type=int, default=16,
                        help='problems also solved by the transcription (0: none)')
    parser.add_argument('--seed', type=int, default=2028)
    parser.add_argument('--no-stream', action='store_true', help='skip the streamed target')
    args = parser.parse_args()
    one_core()
    cases = problems(args.problems, args.seed)
    times, plans = [], []
    for problem in cases:
        best, plan = math.inf, None
        for _ in range(args.repeat):
            elapsed, plan = plan_once(problem)
            best = min(best, elapsed)
        times.append(best)
        plans.append(plan)
    ms = np.array(times) * 1e3
    refused = sum(plan is None for plan in plans)
    certified = sum(plan is not None and plan.certified for plan in plans)
    kernel = 'compiled' if full_model.KERNEL is not None else 'Python'
    print(f'## The full model\'s planner ({time.strftime("%Y-%m-%d")}, {kernel} kernel, '
          f'one core)\n')
    print(f'{len(cases)} random problems (four arms, com_offset +-0.3 and +-0.6 of its '
          f'bound, from rest and moving):\n')
    print('| per plan | median | 99th percentile | worst | refused | certified |')
    print('|---|---|---|---|---|---|')
    print(f'| plan_full | {np.median(ms):.2f} ms | {np.percentile(ms, 99):.1f} ms | '
          f'{ms.max():.0f} ms | {refused} ({100.0 * refused / len(cases):.1f} %) | '
          f'{certified} |')
    goal = np.median(ms) <= 5.0 and np.percentile(ms, 99) <= 20.0
    print(f'\nGoal (median <= 5 ms, 99th percentile <= 20 ms): '
          f'{"met" if goal else "NOT met"}.\n')
    for name in ARMS:
        mine = ms[[k for k, c in enumerate(cases) if c[0] == name]]
        print(f'- {name}: median {np.median(mine):.2f} ms, worst {mine.max():.0f} ms')
    if args.oracle:
        from oracles.full_transcription import transcribe
        print(f'\nThe transcription (CasADi + IPOPT, N = 400) on the first {args.oracle} '
              f'problems:\n')
        print('| problem | ours | transcription | ratio | T ours / T transcription |')
        print('|---|---|---|---|---|')
        ratios, agree = [], 0
        for k, problem in enumerate(cases[:args.oracle]):
            name, d, start, velocity, target = problem
            clock = time.perf_counter()
            oracle = transcribe(ALL[name], d, start, velocity, target, check=False)
            elapsed = time.perf_counter() - clock
            plan = plans[k]
            ratio = elapsed / times[k]
            ratios.append(ratio)
            relative = (plan.T / oracle.T) if (plan is not None and oracle.success) else math.nan
            agree += abs(relative - 1.0) <= 1e-4
            print(f'| {k} {name} | {times[k] * 1e3:.1f} ms | {elapsed:.2f} s | {ratio:.0f}x | '
                  f'{relative:.7f} |')
        print(f'\nMedian ratio transcription / ours: {np.median(ratios):.0f}x; T within 1e-4 '
              f'in {agree} of {args.oracle}.')
    if not args.no_stream:
        print_stream()


if __name__ == '__main__':
    main()

"""
Benchmark: plan_velocity_limited against the linear-program transcription.

For the paper's cases (A) and (B) (4.32), (4.33) this draws random targets,
times the planner (median over repeated calls, one core) and the LP
transcription of test/oracles/lp_transcription.py (grid of --n intervals,
bisection on T), and reports the relative gap (T_lp - T_v) / T_v. The grid
program is a restriction of the problem, so the gap is >= 0 up to the
bisection tolerance and shrinks like 1/n.

    .venv/bin/python bench/bench_velocity_limited.py [--targets 200] [--n 400] [--jobs 2]
"""

import argparse
from collections import Counter
from multiprocessing import Pool
import os
import sys
import time

import numpy as np

HERE = os.path.dirname(os.path.abspath(__file__))
sys.path.insert(0, os.path.join(HERE, '..'))
sys.path.insert(0, os.path.join(HERE, '..', 'test'))

from oracles.lp_transcription import lp_minimum_time  # noqa: E402, I100
from parameter_sets import CASE_A, CASE_B  # noqa: E402, I100
from twolink_reach_ros.core.velocity_limited import plan_velocity_limited  # noqa: E402

CASES = {'A': CASE_A, 'B': CASE_B}


def _lp_job(args):
    """Solve one LP target; return (T_lp dimensionless, seconds)."""
    case, d1, d2, n = args
    p = CASES[case]
    start = time.perf_counter()
    t_lp = lp_minimum_time(p.J, p.I2, p.M, p.a1, p.a2, d1, d2, n=n, rtol=1e-9)
    return t_lp, time.perf_counter() - start


def main():
    """Run the benchmark and print the table."""
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    # 60 targets keep make bench within a few minutes (each LP takes about 0.4 s); 200 before
    parser.add_argument('--targets', type=int, default=60)
    parser.add_argument('--n', type=int, default=400, help='LP grid intervals')
    parser.add_argument('--jobs', type=int, default=2, help='processes for the LPs')
    parser.add_argument('--seed', type=int, default=2025)
    parser.add_argument('--span', type=float, default=3.0, help='targets in [-span, span]^2')
    args = parser.parse_args()
    rng = np.random.default_rng(args.seed)
    rows = []
    for case, p in CASES.items():
        targets = rng.uniform(-args.span, args.span, (args.targets, 2))
        plan_times, t_v, kinds, switchings = [], [], Counter(), []
        for d1, d2 in targets:
            plan = plan_velocity_limited(p, (0.0, 0.0), (d1, d2))
            repeat = 20
            start = time.perf_counter()
            for _ in range(repeat):
                plan_velocity_limited(p, (0.0, 0.0), (d1, d2))
            plan_times.append((time.perf_counter() - start) / repeat)
            t_v.append(plan.T / p.time_scale)
            kinds[plan.critical] += 1
            switchings.append(plan.switching_count)
        jobs = [(case, d1, d2, args.n) for d1, d2 in targets]
        with Pool(args.jobs) as pool:
            results = pool.map(_lp_job, jobs)
        t_lp = np.array([r[0] for r in results])
        lp_times = np.array([r[1] for r in results])
        t_v = np.array(t_v)
        gap = (t_lp - t_v) / t_v
        rows.append((case, len(targets), 1e3 * np.median(plan_times),
                     1e3 * np.max(plan_times), 1e3 * np.median(lp_times), gap.max(),
                     gap.min(), np.median(gap), np.mean(switchings), dict(kinds)))
    print(f'LP grid n = {args.n}, targets uniform in [-{args.span}, {args.span}]^2 rad')
    print(f'{"case":>4} {"N":>4} {"plan ms med":>11} {"plan ms max":>11} '
          f'{"LP ms med":>9} {"gap max":>9} {"gap min":>10} {"gap med":>9} '
          f'{"sw mean":>7}  critical')
    for case, n, pm, px, lm, gmax, gmin, gmed, sw, kinds in rows:
        print(f'{case:>4} {n:>4} {pm:>11.3f} {px:>11.3f} {lm:>9.1f} {gmax:>9.2e} '
              f'{gmin:>10.2e} {gmed:>9.2e} {sw:>7.2f}  {kinds}')


if __name__ == '__main__':
    main()

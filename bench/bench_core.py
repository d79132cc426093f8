"""
Benchmark of the planner core, side by side with Ruckig (``make bench``).

- one verdict with its plan from rest (route a, domain.verdict: the relay
  and its peak velocities, as the record has them) and the server's whole
  answer (planner.plan_goal): median time per call;
- batch verdicts (domain.batch_verdict: the relay's kernel row by row, one
  core): targets per second;
- Ruckig computing a time-optimal rest-to-rest trajectory for the same two
  joints with the velocity limits a1, a2 and the acceleration box
  |phi1''| <= (M1^0 - M2^0) / (I1 + m2 L^2), |phi2''| <= M2^0 / I2 (inside
  the torque limits), for the same targets: median time, throughput, and
  both minimum times.

The calls are timed in turns (ours, Ruckig's, ours, ...) in one process on
one core, so that both see the same machine; the ratio to Ruckig is the
goal's measure (issue 21: one verdict with its plan within 2x Ruckig's time
per call). The targets are Python floats, as a ROS message or a JSON line
gives them (Ruckig's binding converts them to C doubles).

Prints a table in Markdown, to paste into docs/benchmarks.md.
"""

import argparse
import importlib
import os
from pathlib import Path
import statistics
import sys
import time

import numpy as np

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT))

from twolink_reach_ros.core.domain import batch_verdict, verdict  # noqa: E402
from twolink_reach_ros.core.params import load_parameters  # noqa: E402
from twolink_reach_ros.core.planner import plan_goal  # noqa: E402


def one_core():
    """Pin the process to one core, so numbers are per core."""
    if hasattr(os, 'sched_setaffinity'):
        os.sched_setaffinity(0, {min(os.sched_getaffinity(0))})


def median_call_us(function, items, repeat=5):
    """Median over ``repeat`` rounds of the mean time per call of ``function``."""
    return median_calls_us({'f': function}, items, repeat)['f']


def median_calls_us(functions, items, repeat=7):
    """
    Return {name: median over ``repeat`` rounds of the mean time per call (us)}.

    Each round times every function over all items in turn, so that a slower
    or busier moment of the machine falls on all of them alike.
    """
    rounds = {name: [] for name in functions}
    for _ in range(repeat):
        for name, function in functions.items():
            start = time.perf_counter()
            for item in items:
                function(item)
            rounds[name].append((time.perf_counter() - start) / len(items) * 1e6)
    return {name: statistics.median(values) for name, values in rounds.items()}


def kernel_state():
    """Return which planner runs: the compiled kernels (core/kernel.py) or Python."""
    from twolink_reach_ros.core import kernel
    modules = [importlib.import_module(f'twolink_reach_ros.core.{name}')
               for name in kernel.KERNELS]
    if all(module.KERNEL is not None for module in modules):
        return 'compiled kernels (Cython)'
    missing = [module.__name__.rsplit('.', 1)[1] for module in modules if module.KERNEL is None]
    return f'Python ({", ".join(missing)} not compiled: make venv builds them)'


def ruckig_planner(p):
    """Return f(target) -> duration of Ruckig's time-optimal trajectory from 0."""
    from ruckig import InputParameter, Ruckig, Trajectory
    otg = Ruckig(2)
    inp = InputParameter(2)
    inp.current_position = [0.0, 0.0]
    inp.max_velocity = [p.max_velocity1, p.max_velocity2]
    inp.max_acceleration = [(p.max_torque1 - p.max_torque2) / p.inertia_psi,
                            p.max_torque2 / p.inertia2]
    inp.max_jerk = [float('inf'), float('inf')]
    trajectory = Trajectory(2)

    def plan(target):
        inp.target_position = [float(target[0]), float(target[1])]
        otg.calculate(inp, trajectory)
        return trajectory.duration
    return plan


def main(argv=None):
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[1])
    parser.add_argument('--params', default=str(ROOT / 'config' / 'paper_case_a.yaml'))
    parser.add_argument('--targets', type=int, default=20_000)
    parser.add_argument('--batch', type=int, default=5_000_000)
    args = parser.parse_args(argv)
    one_core()
    p = load_parameters(args.params)
    rng = np.random.default_rng(0)
    box = 2.0
    targets = rng.uniform(-box, box, size=(args.targets, 2))
    items = [tuple(t) for t in targets.tolist()]            # Python floats

    try:
        ruckig_plan = ruckig_planner(p)
    except ImportError:
        ruckig_plan = None
    functions = {'verdict': lambda t: verdict(p, (0.0, 0.0), t),
                 'plan_goal': lambda t: plan_goal(p, (0.0, 0.0), t)}
    if ruckig_plan is not None:
        functions['ruckig'] = ruckig_plan
    for function in functions.values():          # warm up
        for item in items[:1000]:
            function(item)
    times = median_calls_us(functions, items)
    single_us = times['verdict']
    batch_x = rng.uniform(-box, box, args.batch)
    batch_y = rng.uniform(-box, box, args.batch)
    batch_verdict(p, batch_x[:1000], batch_y[:1000])           # warm up
    rounds = []
    for _ in range(5):
        start = time.perf_counter()
        batch_verdict(p, batch_x, batch_y)
        rounds.append(time.perf_counter() - start)
    batch_rate = args.batch / statistics.median(rounds)

    rows = [('planner', kernel_state()),
            ('one verdict with its plan, from rest (median)', f'{single_us:.2f} us'),
            ('plan_goal from rest: verdict, plan, answer (median)',
             f'{times["plan_goal"]:.2f} us'),
            ('batch verdicts, one core', f'{batch_rate / 1e6:.1f} M targets/s')]
    if ruckig_plan is not None:
        ruckig_us = times['ruckig']
        ratio = single_us / ruckig_us
        rows += [('Ruckig, one trajectory (median, same run)', f'{ruckig_us:.2f} us'),
                 ('our verdict / Ruckig (goal: at most 2x)',
                  f'{ratio:.2f}x: {"met" if ratio <= 2.0 else "NOT met"}'),
                 ('our plan_goal / Ruckig', f'{times["plan_goal"] / ruckig_us:.2f}x'),
                 ('Ruckig, loop throughput', f'{1e6 / ruckig_us / 1e6:.2f} M targets/s'),
                 ('Ruckig loop / our batch', f'{(1e6 / ruckig_us) / batch_rate:.4f}x')]
        t_relay = np.array([verdict(p, (0.0, 0.0), t).plan.T for t in items[:2000]])
        t_ruckig = np.array([ruckig_plan(t) for t in items[:2000]])
        reach = batch_verdict(p, targets[:2000, 0], targets[:2000, 1]).reachable
        ratio = t_ruckig / t_relay
        rows += [('T relay (median, 2000 targets)', f'{np.median(t_relay):.3f} s'),
                 ('T Ruckig (median, same targets)', f'{np.median(t_ruckig):.3f} s'),
                 ('T Ruckig / T relay, targets in R(M*)',
                  f'median {np.median(ratio[reach]):.3f}, min {ratio[reach].min():.3f}'),
                 ('T Ruckig / T relay, targets outside',
                  f'median {np.median(ratio[~reach]):.3f}, min {ratio[~reach].min():.3f}')]
    print(f'parameters: {args.params}; targets uniform in [-{box}, {box}]^2 rad')
    print('| measure | value |')
    print('| --- | --- |')
    for name, value in rows:
        print(f'| {name} | {value} |')
    return 0


if __name__ == '__main__':
    sys.exit(main())

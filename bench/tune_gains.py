"""
The sweep that chose the simulator's default pd gains (``kp``, ``kd``).

For every pair of gains and every plant of the study (bench/study.py), one
goal from rest, (0, 0) -> (0.8, 1.0) rad on the paper's arm, planned with
``torque_margin`` 0.1 and corrected up to twice, as the server does: the
simulator's own core (sim_core.SimulatorCore, its pd law and its plant)
executes the trajectories the server would send (sampling.trajectory_points,
``sample_period`` 0.01 s, no efforts); at the end of each plan the arm is
held for ``--latency`` seconds (the server's reaction and ``preempt_lead``),
then corrected from its state when it is outside goal_tolerance or not at
rest. Without DDS: a pure sweep of the model, in about 3 minutes on 2 cores.

Prints, per pair of gains, the total time / exact-model T on each plant, the
worst and the mean, best first. The defaults, kp [10, 100] and kd [90, 40],
are among the best (docs/real-arm.md's study says why and what they cost).

    .venv/bin/python bench/tune_gains.py [--latency 0.08] [--jobs 2]
                                         [--joint2-angle absolute|relative]
"""

import argparse
from multiprocessing import Pool
from pathlib import Path
import sys

import numpy as np

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT / 'test'))
sys.path.insert(0, str(ROOT))

from ros_harness import PARAMS  # noqa: E402, I100 - what the study's nodes run with
from study import STRATEGIES, TARGET  # noqa: E402, I100 - the study's goal and strategy
from twolink_reach_ros.control.node_parameters import SIMULATOR  # noqa: E402
from twolink_reach_ros.control.sim_core import NS, ReceivedTrajectory, SimulatorCore  # noqa: E402
from twolink_reach_ros.core import tolerances  # noqa: E402
from twolink_reach_ros.core.conventions import CONVENTIONS, from_paper  # noqa: E402
from twolink_reach_ros.core.params import load_parameters, read_parameter_file  # noqa: E402
from twolink_reach_ros.core.planner import plan_goal  # noqa: E402
from twolink_reach_ros.core.sampling import trajectory_points  # noqa: E402

ARM = load_parameters(PARAMS)
STRATEGY = STRATEGIES['pd + margin + correction'][1]
MARGIN, MAX_CORRECTIONS = STRATEGY['torque_margin'], STRATEGY['max_corrections']
#: the server's convention, in which it measures the errors (the study's: absolute)
CONVENTION = read_parameter_file(PARAMS).get('joint2_angle', 'relative')
#: (centre-of-mass offset [m], mass scale): some of the study's plants, its combined case first
PLANTS = [(0.05, 1.1), (0.0, 1.0), (0.1, 1.0), (0.05, 1.0), (0.0, 0.8), (0.0, 1.2), (0.0, 1.1)]
NAMES = ('joint1', 'joint2')
#: joint 1 (kp, kd) and joint 2 (kp, kd) of the sweep
JOINT1 = [(kp, kd) for kp in (5.0, 10.0, 20.0, 30.0) for kd in (30.0, 60.0, 90.0, 150.0)]
JOINT2 = [(10.0, 10.0), (30.0, 15.0), (100.0, 20.0), (100.0, 40.0)]


def _trajectory(motion, goal_id):
    points = trajectory_points(motion, 0.01, 'absolute')
    rows = [(points.positions[i].tolist(), points.velocities[i].tolist(),
             points.accelerations[i].tolist(), [], int(points.time_ns[i]))
            for i in range(len(points))]
    return ReceivedTrajectory.from_message(goal_id, 0, NAMES, rows, NAMES, 'absolute')


def total_time(job):
    """Return the total time / exact-model T of one goal (inf when it never succeeds)."""
    (kp, kd), (offset, mass), latency, convention = job
    settings = SIMULATOR.validate(dict(
        ARM.as_dict(), joint2_angle='absolute', controller='pd', kp=list(kp), kd=list(kd),
        plant_com_offset=offset, plant_mass_scale=mass))
    planning = ARM.replace(max_torque1=ARM.max_torque1 * (1 - MARGIN),
                           max_torque2=ARM.max_torque2 * (1 - MARGIN))
    core = SimulatorCore(settings)
    motion = plan_goal(planning, (0.0, 0.0), TARGET).motion
    target = from_paper(TARGET, convention)
    for corrections in range(MAX_CORRECTIONS + 1):
        core.receive(_trajectory(motion, f'g{corrections}'))
        while core.moving:
            core.advance(core.time_ns + 10_000_000)
        position = from_paper(core.state.position, convention)
        error = max(abs(a - b) for a, b in zip(position, target))
        speed = max(abs(v) for v in from_paper(core.state.velocity, convention))
        if (error <= tolerances.GOAL_TOLERANCE
                and speed <= tolerances.STOPPED_VELOCITY_TOLERANCE):
            return core.time_ns / NS / plan_goal(ARM, (0.0, 0.0), TARGET).motion.T
        if corrections == MAX_CORRECTIONS:
            break
        core.advance(core.time_ns + int(latency * NS))
        motion = plan_goal(planning, tuple(core.state.position), TARGET,
                           start_velocity=tuple(core.state.velocity)).motion
    return float('inf')


def main(argv=None):
    parser = argparse.ArgumentParser(description=__doc__.strip().splitlines()[0])
    parser.add_argument('--latency', type=float, default=0.08)
    parser.add_argument('--jobs', type=int, default=2)
    parser.add_argument('--joint2-angle', choices=CONVENTIONS, default=CONVENTION,
                        help='the convention the server judges the errors in (default: the '
                             "study's, %(default)s)")
    args = parser.parse_args(argv)
    gains = [((k1, k2), (d1, d2)) for k1, d1 in JOINT1 for k2, d2 in JOINT2]
    jobs = [(pair, plant, args.latency, args.joint2_angle) for pair in gains for plant in PLANTS]
    with Pool(args.jobs) as pool:
        ratios = np.array(pool.map(total_time, jobs)).reshape(len(gains), len(PLANTS))
    order = np.lexsort((ratios.mean(axis=1), ratios.max(axis=1)))
    print('kp, kd | ' + ' | '.join(f'{o:g} m, x{m:g}' for o, m in PLANTS) + ' | worst | mean')
    for i in order:
        kp, kd = gains[i]
        print(f'{kp}, {kd} | ' + ' | '.join(f'{r:.3f}' for r in ratios[i])
              + f' | {ratios[i].max():.3f} | {ratios[i].mean():.3f}')
    return 0


if __name__ == '__main__':
    sys.exit(main())

"""
Study: how the time-optimal plans hold up on an imperfect arm (``make study``).

The whole system runs for every case of the relay: reach_server and simulator as
processes over DDS, the simulator's plant off the planner's model by a
centre-of-mass offset of link 2 (0 to 10 % of L, mass exact) or by a mass
error of link 2 (0.8 to 1.2, centre of mass exact), and the combined case of
the issue (5 % and 1.1). Four strategies of the balanced planner:

- open loop: feed-forward torques only, no correction;
- correction only: feed-forward, and the server plans again from the measured
  state when a motion ends outside goal_tolerance (max_corrections 2);
- pd + margin: the simulator's PD on the joint angles, the plan with 10 % of
  the torques kept for it (torque_margin 0.1), no correction;
- pd + margin + correction: both.

For every case one goal from rest, (0, 0) -> (0.8, 1.0) rad, the paper's arm;
its result gives the final position error (the largest joint error where the
server ended the goal: at success, or at its abort after goal_time_tolerance)
and the total time (from the start of the first motion to that end).

Then the full model's planner (full_planner.plan_full, link 2's centre of
mass off its joint in the model too), open loop without a torque margin, on
the plants of the centre-of-mass sweep (and up to 30 % of L) and of the
combined case: with the plant's offset d known, and with 0.8 d and 1.2 d.
Its torques(t) drive the simulator's plant (core/plant.Plant: the same
equations and RK4 steps as the simulator, torques held over each step and
split at the plan's switching instants), in this process; the final error
is the largest joint error at the plan's end T, and the goal succeeds when
it is within goal_tolerance with both joints slower than
stopped_velocity_tolerance there.

Every row also gives minimum_T, the full model's minimum time at the
plant's offset (nominal mass), and total_time / minimum_T. Writes
runs/study.csv and runs/study.png and prints a Markdown table.

    .venv/bin/python bench/study.py [--output-dir runs] [--jobs 2]
    .venv/bin/python bench/study.py --plot STUDY.csv OUT.png    # the picture of a study's CSV

(docs/study.csv is the study of the docs; tools/update-pictures draws docs/study.png
from it.)
"""

import argparse
import csv
import json
import os
from pathlib import Path
import subprocess
import sys
import time

import numpy as np

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT / 'test'))
sys.path.insert(0, str(ROOT))
os.environ['ROS_AUTOMATIC_DISCOVERY_RANGE'] = 'LOCALHOST'

STRATEGIES = {
    'open loop': ({'controller': 'feedforward'}, {'torque_margin': 0.0, 'max_corrections': 0}),
    'correction only': ({'controller': 'feedforward'},
                        {'torque_margin': 0.0, 'max_corrections': 2}),
    'pd + margin': ({'controller': 'pd'}, {'torque_margin': 0.1, 'max_corrections': 0}),
    'pd + margin + correction': ({'controller': 'pd'},
                                 {'torque_margin': 0.1, 'max_corrections': 2}),
}
L = 1.0                                   # the paper's arm (config/params.yaml)
OFFSETS = [0.0, 0.01, 0.02, 0.03, 0.05, 0.07, 0.1]
MASSES = [0.8, 0.85, 0.9, 0.95, 1.0, 1.05, 1.1, 1.15, 1.2]
TARGET = (0.8, 1.0)
#: The full-model planner's strategies: the planner's com_offset over the plant's.
FULL_STRATEGIES = {'full model, d known': 1.0, 'full model, 0.8 d': 0.8,
                   'full model, 1.2 d': 1.2}
FULL_OFFSETS = OFFSETS + [0.2, 0.3]
FIELDS = ('sweep', 'strategy', 'com_offset', 'mass_scale', 'outcome', 'final_error',
          'total_time', 'planned_T', 'corrections', 'time_ratio', 'minimum_T',
          'minimum_ratio')


def cases():
    """Return (sweep, com offset, mass scale) of every plant of the study."""
    result = [('com_offset', d * L, 1.0) for d in OFFSETS]
    result += [('mass_scale', 0.0, m) for m in MASSES]
    return result + [('goal', 0.05 * L, 1.1)]


def run_case(job):
    """Run one goal on one plant with one strategy; return a row."""
    number, sweep, offset, mass, strategy = job
    from ros_harness import ensure_rclpy, Listener, node_command, NodeProcess
    ensure_rclpy()
    simulator_overrides, server_overrides = STRATEGIES[strategy]
    simulator = NodeProcess(node_command(
        'simulator', 'real_time_factor:=0.0', f'plant_com_offset:={offset!r}',
        f'plant_mass_scale:={mass!r}',
        *(f'{k}:={v}' for k, v in simulator_overrides.items())))
    server = NodeProcess(node_command(
        'reach_server', *(f'{k}:={v!r}' for k, v in server_overrides.items())))
    listener = Listener(f'study_{number}', joint_states=True)
    try:
        listener.wait_for_system(timeout=60)
        goal_id = f'study-{number}'
        start = listener.rest_position()
        listener.send_goal((start[0] + TARGET[0], start[1] + TARGET[1]), goal_id=goal_id)
        verdict = listener.verdict_of(goal_id, timeout=30)
        result = listener.result_of(goal_id, timeout=120)
    finally:
        listener.close()
        simulator.stop()
        server.stop()
    error = max(result['final_position_error']) if result['final_position_error'] else None
    return {'sweep': sweep, 'strategy': strategy, 'com_offset': offset, 'mass_scale': mass,
            'outcome': result['outcome'], 'final_error': error,
            'total_time': result['duration'], 'planned_T': verdict['planned_T'],
            'corrections': result['corrections']}


def full_cases():
    """Return (sweep, com offset, mass scale) of every plant of the full-model planner."""
    return [('com_offset', d * L, 1.0) for d in FULL_OFFSETS] + [('goal', 0.05 * L, 1.1)]


def arm_of_the_study():
    """Return the arm of the study's nodes (their parameter file)."""
    from ros_harness import PARAMS
    from twolink_reach_ros.core.params import load_parameters
    return load_parameters(PARAMS)


def minimum_time(arm, com_offset):
    """Return the full model's minimum time to TARGET from rest at ``com_offset`` (s)."""
    from twolink_reach_ros.core.full_planner import plan_full
    return plan_full(arm, com_offset, TARGET).T


def open_loop(arm, plan, com_offset, mass_scale):
    """
    Drive the simulator's plant with a plan's torques(t), open loop; return its end state.

    core/plant.Plant at the simulator's default integration_step: the
    torques at the middle of each step held over it, the steps split at the
    plan's switching instants. Returns (positions, velocities) at the plan's end.
    """
    from twolink_reach_ros.core.dynamics import ArmState
    from twolink_reach_ros.core.plant import DEFAULT_STEP, Plant, PlantModel
    plant = Plant(PlantModel(arm, com_offset=com_offset, mass_scale=mass_scale))
    motion = plan.motion
    bounds = np.union1d(np.asarray(motion.times), np.arange(0.0, motion.T, DEFAULT_STEP))
    bounds = np.append(bounds[bounds < motion.T], motion.T)
    state = ArmState([0.0, 0.0])
    for a, b in zip(bounds[:-1], bounds[1:]):
        m1, m2 = plan.torques(0.5 * (a + b))
        plant.advance(state, m1, m2, b - a)
    return state.position, state.velocity


def run_full_case(arm, sweep, offset, mass, strategy):
    """Plan with the full model at the strategy's offset, run it open loop; return a row."""
    from twolink_reach_ros.core import tolerances
    from twolink_reach_ros.core.full_planner import plan_full
    plan = plan_full(arm, FULL_STRATEGIES[strategy] * offset, TARGET)
    position, velocity = open_loop(arm, plan, offset, mass)
    error = max(abs(a - b) for a, b in zip(position, TARGET))
    still = max(abs(v) for v in velocity) <= tolerances.STOPPED_VELOCITY_TOLERANCE
    outcome = 'succeeded' if error <= tolerances.GOAL_TOLERANCE and still else 'missed'
    return {'sweep': sweep, 'strategy': strategy, 'com_offset': offset, 'mass_scale': mass,
            'outcome': outcome, 'final_error': error, 'total_time': plan.T,
            'planned_T': plan.T, 'corrections': 0}


def plot(rows, path):
    """Draw the final error and total time against the model error, one curve per strategy."""
    from matplotlib.figure import Figure
    fig = Figure(figsize=(11.0, 7.5))
    axes = fig.subplots(2, 2, sharex='col')
    for column, (sweep, label) in enumerate((
            ('com_offset', 'centre-of-mass offset of link 2 [% of L]'),
            ('mass_scale', 'mass error of link 2 [%]'))):
        for strategy in [*STRATEGIES, *FULL_STRATEGIES]:
            mine = [r for r in rows if r['sweep'] == sweep and r['strategy'] == strategy]
            if not mine:
                continue
            x = [100 * (r['com_offset'] / L if sweep == 'com_offset' else r['mass_scale'] - 1)
                 for r in mine]
            axes[0, column].semilogy(
                x, [max(r['final_error'], 1e-15) if r['final_error'] is not None else np.nan
                    for r in mine], 'o-', label=strategy)
            axes[1, column].plot(x, [r['time_ratio'] if r['time_ratio'] is not None
                                     else np.nan for r in mine], 'o-', label=strategy)
        axes[0, column].axhline(1e-3, color='0.5', ls=':', lw=1.0)
        axes[1, column].axhline(1.15, color='0.5', ls=':', lw=1.0)
        axes[0, column].set_ylabel('final position error [rad]')
        axes[1, column].set_ylabel('total time / exact-model T')
        axes[1, column].set_xlabel(label)
        for ax in axes[:, column]:
            ax.grid(True, alpha=0.3)
    axes[0, 0].legend(fontsize=8)
    fig.suptitle('The relay and the full-model planner on an imperfect arm: goal (0, 0) -> '
                 '(0.8, 1.0) rad, the paper arm;\ndotted: goal_tolerance 1e-3 rad and 1.15 T')
    fig.tight_layout()
    fig.savefig(path, dpi=110)


def read_rows(path):
    """Return the rows of a study's CSV (as run_all returns them, time_ratio included)."""
    numbers = {'com_offset': float, 'mass_scale': float, 'final_error': float,
               'total_time': float, 'planned_T': float, 'corrections': int,
               'time_ratio': float, 'minimum_T': float, 'minimum_ratio': float}
    with open(path, newline='') as stream:
        return [{name: (numbers[name](value) if value != '' else None)
                 if name in numbers else value for name, value in row.items()}
                for row in csv.DictReader(stream)]


def run_all(jobs, parallel):
    """
    Run every case in a process of its own, ``parallel`` at a time; return the rows.

    Each case has a DDS domain of its own; a case that fails is retried once,
    then reported with outcome 'failed' (a crashed case cannot stop the study).
    """
    rows = [None] * len(jobs)
    queue = [(job, 0) for job in jobs]
    running = []
    while queue or running:
        while queue and len(running) < parallel:
            job, attempt = queue.pop(0)
            env = dict(os.environ, ROS_DOMAIN_ID=str(150 + (job[0] * 2 + attempt) % 80))
            process = subprocess.Popen([sys.executable, __file__, '--case', json.dumps(job)],
                                       stdout=subprocess.PIPE, text=True, env=env)
            running.append((process, job, attempt))
        time.sleep(0.2)
        for entry in list(running):
            process, job, attempt = entry
            if process.poll() is None:
                continue
            running.remove(entry)
            output = process.stdout.read().strip().splitlines()
            if process.returncode == 0 and output:
                rows[job[0]] = json.loads(output[-1])
            elif attempt == 0:
                queue.append((job, 1))
            else:
                number, sweep, offset, mass, strategy = job
                rows[job[0]] = {'sweep': sweep, 'strategy': strategy, 'com_offset': offset,
                                'mass_scale': mass, 'outcome': 'failed', 'final_error': None,
                                'total_time': None, 'planned_T': None, 'corrections': None}
    return rows


def torque_needed(com_offset, mass_scale, margin=0.1, samples=4000):
    """
    Return the peak |M_i| / M_i^0 that the true arm needs to follow the plan made with margin.

    The plan (the model's, with (1 - margin) M^0) is followed exactly by the
    plant's inverse dynamics at ``samples`` instants: above 1, no feedback
    within the torque limits can track it.
    """
    from ros_harness import PARAMS
    from twolink_reach_ros.core.params import load_parameters
    from twolink_reach_ros.core.planner import plan_goal
    from twolink_reach_ros.core.plant import PlantModel
    arm = load_parameters(PARAMS)
    planning = arm.replace(max_torque1=arm.max_torque1 * (1 - margin),
                           max_torque2=arm.max_torque2 * (1 - margin))
    motion = plan_goal(planning, (0.0, 0.0), TARGET).motion
    plant = PlantModel(arm, com_offset=com_offset, mass_scale=mass_scale)
    peak = [0.0, 0.0]
    for t in np.linspace(0.0, motion.T, samples, endpoint=False):
        q, qd, qdd = motion.state(t)
        torques = plant.inverse_dynamics(q, qd, qdd, 'absolute')
        peak = [max(p, abs(m) / limit) for p, m, limit in
                zip(peak, torques, (arm.max_torque1, arm.max_torque2))]
    return peak


def main(argv=None):
    parser = argparse.ArgumentParser(description=__doc__.strip().splitlines()[0])
    parser.add_argument('--output-dir', default=str(ROOT / 'runs'))
    parser.add_argument('--jobs', type=int, default=2)
    parser.add_argument('--case', help=argparse.SUPPRESS)
    parser.add_argument('--plot', nargs=2, metavar=('STUDY.csv', 'OUT.png'),
                        help="draw the picture of a study's CSV, run nothing")
    args = parser.parse_args(argv)
    if args.plot:
        plot(read_rows(args.plot[0]), args.plot[1])
        return 0
    if args.case:
        print(json.dumps(run_case(tuple(json.loads(args.case)))))
        return 0
    out = Path(args.output_dir)
    out.mkdir(parents=True, exist_ok=True)
    jobs = [(n, *case, strategy) for n, (case, strategy) in enumerate(
        (case, strategy) for case in cases() for strategy in STRATEGIES)]
    started = time.monotonic()
    rows = run_all(jobs, args.jobs)
    arm = arm_of_the_study()
    rows += [run_full_case(arm, *case, strategy) for case in full_cases()
             for strategy in FULL_STRATEGIES]
    exact = next(r for r in rows if r['sweep'] == 'com_offset' and r['com_offset'] == 0.0
                 and r['strategy'] == 'open loop')
    minima = {}
    for row in rows:
        row['time_ratio'] = (row['total_time'] / exact['planned_T']
                             if row['total_time'] is not None else None)
        offset = row['com_offset']
        if offset not in minima:
            minima[offset] = minimum_time(arm, offset)
        row['minimum_T'] = minima[offset]
        row['minimum_ratio'] = (row['total_time'] / minima[offset]
                                if row['total_time'] is not None else None)
    with open(out / 'study.csv', 'w', newline='') as stream:
        writer = csv.DictWriter(stream, FIELDS)
        writer.writeheader()
        writer.writerows(rows)
    plot(rows, out / 'study.png')
    print('| sweep | model error | strategy | outcome | final error [rad] | total time / T '
          '| total time / minimum T |')
    print('| --- | --- | --- | --- | --- | --- | --- |')
    for r in rows:
        error = f'{100 * r["com_offset"] / L:g} % L' if r['sweep'] == 'com_offset' else (
            f'mass {r["mass_scale"]:g}' if r['sweep'] == 'mass_scale'
            else f'{100 * r["com_offset"] / L:g} % L, mass {r["mass_scale"]:g}')
        final = f'{r["final_error"]:.2e}' if r['final_error'] is not None else '-'
        ratio = f'{r["time_ratio"]:.3f}' if r['time_ratio'] is not None else '-'
        minimum = f'{r["minimum_ratio"]:.3f}' if r['minimum_ratio'] is not None else '-'
        print(f'| {r["sweep"]} | {error} | {r["strategy"]} | {r["outcome"]} | {final} '
              f'| {ratio} | {minimum} |')
    need = torque_needed(0.05 * L, 1.1)
    print(f'\nthe plan with torque_margin 0.1 needs {need[0]:.3f} M1^0 and {need[1]:.3f} M2^0 '
          'on the arm with a 5 % offset and mass x 1.1 (inverse dynamics along the plan)')
    print(f'\n{len(rows)} runs in {time.monotonic() - started:.0f} s; '
          f'{out / "study.csv"}, {out / "study.png"}')
    return 0


if __name__ == '__main__':
    sys.exit(main())

"""
Benchmark of preempting trajectories: do they arrive before they start (``make bench``).

The reach_server (on_busy: preempt) and the simulator (real time) run as
processes; this process sends goals that preempt the moving arm, one
``--gap`` after the previous one started moving, alternating between two far
targets (the paper's arm: motions of seconds, so every goal preempts). A
preempting trajectory is stamped t_s = now + ``preempt_lead``; the simulator
notes when it arrived in its own clock (the ``lateness`` of its ``moving``
status: arrival - stamp, negative when early) and counts the late ones
(``late_trajectories``, in every status). For each configuration
(``sample_period``, ``preempt_lead``, set through the server's parameter
service) it prints, as Markdown:

- the points and bytes of a preempting trajectory;
- goal to its trajectory at this client (median, p99);
- the margin before the stamp as the simulator saw it (stamp - arrival:
  median, p1, worst) and the late ones (the simulator's counter);
- whether the configuration meets the bar of issue 21 (at least 99 %
  before the stamp).

    .venv/bin/python bench/bench_preemption.py [--goals 200] [--compare 100]
"""

import argparse
import os
from pathlib import Path
import statistics
import sys
import time

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT / 'bench'))
sys.path.insert(0, str(ROOT / 'test'))
sys.path.insert(0, str(ROOT))
os.environ['ROS_AUTOMATIC_DISCOVERY_RANGE'] = 'LOCALHOST'
os.environ.setdefault('ROS_DOMAIN_ID', str(170 + os.getpid() % 50))

from bench_system import arrival, arrivals_of, percentile, system  # noqa: E402
from rclpy.serialization import serialize_message  # noqa: E402
from ros_harness import set_parameter  # noqa: E402

from twolink_reach_ros.control.node_parameters import SERVER  # noqa: E402

#: Two far targets of the paper's arm (rad): each motion takes seconds.
TARGETS = ((1.0, 1.0), (-1.0, -1.0))


def latest_late_count(listener):
    """Return the simulator's count of late trajectories in its latest status (0: none)."""
    with listener.lock:
        for status in reversed(listener.statuses):
            if status.get('late_trajectories') is not None:
                return int(status['late_trajectories'])
    return 0


def preemptions(listener, count, gap, prefix, missing, timeout=5.0):
    """
    Send ``count`` goals, each ``gap`` s after the previous one started moving.

    Returns {'trajectory': [s or None] goal to trajectory at this client,
    'lateness': [s] of every preempting trajectory's moving or aborted
    status, 'aborted', 'not_preempting' (found the arm at rest), 'late'
    (the simulator's counter over the run), 'points', 'bytes'}.
    """
    result = {'trajectory': [], 'lateness': [], 'aborted': 0, 'not_preempting': 0,
              'points': None, 'bytes': None, 'count': count}
    late_before = latest_late_count(listener)
    previous = f'{prefix}-0'
    listener.send_goal(TARGETS[0], goal_id=previous)
    arrival(listener, 'status-moving', previous, timeout, missing)
    for i in range(1, count + 1):
        time.sleep(gap)
        goal_id = f'{prefix}-{i}'
        start = time.perf_counter()
        listener.send_goal(TARGETS[i % 2], goal_id=goal_id)
        at = arrival(listener, 'trajectory', goal_id, timeout, missing)
        result['trajectory'].append(None if at is None else at - start)
        verdict = listener.first.get(('verdict', goal_id))
        if verdict is not None and verdict.get('preempts') != previous:
            result['not_preempting'] += 1
        if at is not None and result['points'] is None:
            message = listener.first[('trajectory', goal_id)]
            result['points'] = len(message.points)
            result['bytes'] = len(serialize_message(message))
        started = arrivals_of(listener, ('status-moving', 'status-aborted'), [goal_id],
                              timeout, f'the status moving or aborted of {goal_id}', missing)
        for kind in ('status-moving', 'status-aborted'):
            status = listener.first.get((kind, goal_id))
            if status is not None and status.get('lateness') is not None:
                result['lateness'].append(status['lateness'])
        if started and ('status-aborted', goal_id) in listener.arrivals:
            result['aborted'] += 1
            reason = listener.first[('status-aborted', goal_id)].get('reason')
            missing.append(f'{goal_id} aborted by the simulator: {reason}')
        previous = goal_id
    time.sleep(0.2)
    result['late'] = latest_late_count(listener) - late_before
    return result


def row(sample_period, lead, result):
    """Return the Markdown row of one configuration."""
    count = result['count']
    arrived = [t for t in result['trajectory'] if t is not None]
    margins = sorted(-x for x in result['lateness'])      # stamp - arrival, s
    before = sum(m > 0.0 for m in margins)
    cells = [f'{sample_period:g}', f'{lead * 1e3:g} ms',
             f'{result["points"]}, {result["bytes"] / 1e3:.1f} kB' if result['points']
             else 'n/a']
    if arrived:
        cells.append(f'{statistics.median(arrived) * 1e3:.1f} / '
                     f'{percentile(arrived, 99) * 1e3:.1f} ms')
    else:
        cells.append('none arrived')
    if margins:
        cells.append(f'{statistics.median(margins) * 1e3:.1f} / '
                     f'{percentile(margins, 1) * 1e3:.1f} / {margins[0] * 1e3:.1f} ms')
    else:
        cells.append('n/a')
    share = before / count if count else 0.0
    cells.append(f'{before} of {count} ({share:.1%}); {result["late"]} late by the counter'
                 + (f', {result["aborted"]} aborted' if result['aborted'] else '')
                 + (f', {result["not_preempting"]} found the arm at rest'
                    if result['not_preempting'] else '')
                 + (f', {count - len(margins)} statuses lost' if len(margins) < count
                    else ''))
    cells.append('yes' if share >= 0.99 else 'no')
    return '| ' + ' | '.join(cells) + ' |'


def main(argv=None):
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[1])
    parser.add_argument('--goals', type=int, default=200,
                        help='preemptions with the default parameters')
    parser.add_argument('--compare', type=int, default=100,
                        help='preemptions of each other configuration; 0: none')
    parser.add_argument('--gap', type=float, default=0.1,
                        help='s from a motion start to the next goal')
    parser.add_argument('--also', action='append', default=[], metavar='PERIOD,LEAD',
                        help='another configuration to compare (sample_period,preempt_lead '
                             'in s), --compare goals each; the default list: 0.01,0.05 (the '
                             'old defaults), 0.01,0.1 and 0,0.02')
    args = parser.parse_args(argv)
    defaults = {e.name: e.default for e in SERVER.entries}
    default = (defaults['sample_period'], defaults['preempt_lead'])
    configurations = [(default, args.goals)]
    others = [tuple(float(x) for x in text.split(',')) for text in args.also] or [
        (0.01, 0.05), (0.01, 0.1), (0.0, 0.02)]
    if args.compare:
        for other in others:
            if other != default:
                configurations.append((other, args.compare))
    missing = []
    rows = []
    with system('bench_preemption', simulator_args=('real_time_factor:=1.0',),
                problems=missing) as listener:
        for k, ((sample_period, lead), count) in enumerate(configurations):
            for name, value in (('sample_period', sample_period), ('preempt_lead', lead)):
                answer = set_parameter(listener, 'reach_server', name, value)
                if not answer.successful:
                    missing.append(f'{name} {value} refused: {answer.reason}')
            result = preemptions(listener, count, args.gap, f'pre{k}', missing)
            rows.append(row(sample_period, lead, result))
            time.sleep(0.5)
            print(f'bench_preemption: sample_period {sample_period:g}, preempt_lead '
                  f'{lead:g} done', file=sys.stderr, flush=True)
    print(f'Preempting goals, each {args.gap:g} s after the previous motion started '
          '(real time, on_busy: preempt); the first row is the default configuration.\n')
    print('| sample_period | preempt_lead | points, bytes | goal to trajectory (median / p99) '
          '| before the stamp, at the simulator (median / p1 / worst) | arrived before '
          'the stamp | >= 99 % |')
    print('| --- | --- | --- | --- | --- | --- | --- |')
    for line in rows:
        print(line)
    if missing:
        print(f'\n{len(missing)} waits timed out or nodes failed to stop cleanly:')
        for line in missing[:20]:
            print(f'- {line}')
    return 0


if __name__ == '__main__':
    sys.exit(main())

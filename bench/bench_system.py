"""
Benchmark of the running system over DDS on loopback (``make bench``).

- goal-to-verdict and goal-to-trajectory latency, goals one at a time;
- the same for goals that preempt a moving arm (real time, on_busy: preempt);
- a burst of goals back to back (on_busy: queue): verdicts counted, the
  motions executed in order, one recorder file per run, the server's memory;
- the simulator with real_time_factor 0: simulated seconds per wall second;
- where goal-to-trajectory time goes (sample_period 0.01 and 0): the steps
  timed in this process, against the latency over DDS.

Every wait is for the very message then read, with a timeout naming it; a
message that never comes is counted as lost in the table (and named under
it), never a traceback. The defaults keep ``make bench`` within a few
minutes on 2 cores; the options give the longer runs (e.g. --goals 1000
--burst-goals 1000). The recorder's own claims (bursts, CPU per message,
chunks, the rates of real arms) are measured by bench_recording.py.

Every node is a real process; this process is only a client. Prints Markdown.
"""

import argparse
from contextlib import contextmanager
import json
import os
from pathlib import Path
import statistics
import sys
import tempfile
import time

from rclpy.serialization import deserialize_message, serialize_message

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT / 'test'))
sys.path.insert(0, str(ROOT))
os.environ['ROS_AUTOMATIC_DISCOVERY_RANGE'] = 'LOCALHOST'
os.environ.setdefault('ROS_DOMAIN_ID', str(120 + os.getpid() % 50))

from ros_harness import (ensure_rclpy, Listener, node_command, NodeProcess,  # noqa: E402
                         PARAMS, set_parameter)
from trajectory_msgs.msg import JointTrajectory  # noqa: E402

from twolink_reach_ros.control.node_parameters import SERVER  # noqa: E402
from twolink_reach_ros.control.server_core import ServerCore  # noqa: E402
from twolink_reach_ros.control.server_state import PublishTrajectory  # noqa: E402
from twolink_reach_ros.core.sampling import (  # noqa: E402
    trajectory_message, trajectory_points)
import yaml  # noqa: E402


class TimedListener(Listener):
    """
    A Listener that also notes when each verdict, trajectory and status arrived.

    ``arrivals[(kind, goal_id)]`` is the perf_counter time of the first
    message of that kind ('verdict', 'result', 'trajectory' or
    'status-<state>') for that goal, ``first[(kind, goal_id)]`` the message.
    Both are written under ``lock``; predicates of wait_for (which run under
    it) read them without taking it.
    """

    def __init__(self, name, joint_states=True):
        self.arrivals = {}
        self.first = {}
        super().__init__(name, joint_states)

    def _on(self, store, json_payload=False):
        def callback(msg):
            now = time.perf_counter()
            payload = json.loads(msg.data) if json_payload else msg
            key = None
            if json_payload:
                if store is self.verdicts:
                    kind = 'verdict'
                elif store is self.results:
                    kind = 'result'
                else:
                    kind = f'status-{payload.get("state")}'
                key = (kind, payload.get('goal_id'))
            elif store is self.trajectories:
                key = ('trajectory', msg.header.frame_id)
            with self.lock:
                store.append(payload)
                if key is not None and key not in self.arrivals:
                    self.arrivals[key] = now
                    self.first[key] = payload
        return callback


@contextmanager
def system(name, *server_args, simulator_args=('real_time_factor:=0.0',), problems=None):
    """
    Run reach_server and simulator as processes; yield a connected TimedListener.

    ros_harness.running_system, but a node that does not exit 0 when stopped
    (under load a stop can take longer than NodeProcess.stop's 2 s before its
    second SIGINT) is noted in ``problems`` instead of raising after the
    measurement: the table is still printed.
    """
    ensure_rclpy()
    server = NodeProcess(node_command('reach_server', *server_args))
    simulator = NodeProcess(node_command('simulator', *simulator_args))
    listener = TimedListener(name)
    try:
        listener.wait_for_system()
        yield listener
    finally:
        listener.close()
        for process in (server, simulator):
            code = process.stop()
            if code != 0 and problems is not None:
                tail = process.output().strip().splitlines()[-1:]
                problems.append(f'{Path(process.command[0]).name} ({name}) exited {code} when '
                                f'stopped; its last line: {tail[0] if tail else "(none)"}')


def percentile(values, q):
    ordered = sorted(values)
    return ordered[min(len(ordered) - 1, int(round(q / 100.0 * (len(ordered) - 1))))]


def summary(times, count):
    """
    Return 'median X ms, p99 Y ms, N lost of COUNT' of ``times`` (s; None: lost).

    ``count`` is how many were expected: those not in ``times`` are lost too
    (a run stopped early).
    """
    arrived = [t for t in times if t is not None]
    lost = count - len(arrived)
    if not arrived:
        return f'none arrived, {lost} lost of {count}'
    return (f'median {statistics.median(arrived) * 1e3:.2f} ms, '
            f'p99 {percentile(arrived, 99) * 1e3:.2f} ms, {lost} lost of {count}')


def describe(kind, goal_id):
    """Name a message: 'the verdict of lat-3', 'the status done of lat-3'."""
    return f'the {kind.replace("-", " ")} of {goal_id}'


def arrival(listener, kind, goal_id, timeout, missing):
    """
    Wait for the first ``kind`` message of ``goal_id``; return its arrival time.

    A message that does not come within ``timeout`` s is named in
    ``missing`` (the timeout's message) and None is returned.
    """
    key = (kind, goal_id)
    try:
        listener.wait_for(lambda: key in listener.arrivals, timeout=timeout,
                          what=describe(kind, goal_id))
    except AssertionError as error:
        missing.append(str(error))
        return None
    return listener.arrivals[key]


def arrivals_of(listener, kinds, goal_ids, timeout, what, missing):
    """
    Wait until each of ``goal_ids`` has a message of one of ``kinds``.

    Returns {goal_id: first arrival time}; the ids that got none within
    ``timeout`` s are left out and named in ``missing``.
    """
    pending = [list(goal_ids)]

    def arrived():
        # the predicate runs under the listener's lock: read, never lock
        pending[0] = [g for g in pending[0]
                      if not any((k, g) in listener.arrivals for k in kinds)]
        return not pending[0]
    try:
        listener.wait_for(arrived, timeout=timeout, what=what)
    except AssertionError as error:
        names = ', '.join(pending[0][:5]) + (', ...' if len(pending[0]) > 5 else '')
        missing.append(f'{error}: {len(pending[0])} of {len(goal_ids)} never came ({names})')
    found = {}
    with listener.lock:
        for goal_id in goal_ids:
            times = [listener.arrivals[(k, goal_id)] for k in kinds
                     if (k, goal_id) in listener.arrivals]
            if times:
                found[goal_id] = min(times)
    return found


#: The statuses that end a motion.
END_STATES = ('status-done', 'status-aborted', 'status-preempted')


def rss_kib(pid):
    """Return (VmRSS, VmHWM) of a process in KiB."""
    fields = {}
    for line in Path(f'/proc/{pid}/status').read_text().splitlines():
        key, _, value = line.partition(':')
        fields[key] = value.strip()
    return int(fields['VmRSS'].split()[0]), int(fields['VmHWM'].split()[0])


def latency(listener, count, missing, targets=((0.01, 0.01), (0.0, 0.0)), prefix='lat',
            timeout=5.0):
    """
    Goal-to-verdict and -trajectory latency of ``count`` goals, one at a time, when idle.

    Each goal waits for its own verdict, its trajectory (if accepted) and its
    end status before the next is sent; what does not come is counted as lost.
    Returns {'verdict': [s or None], 'trajectory': [s or None],
    'after_verdict': [s or None] (from the verdict to the trajectory),
    'done_lost' (no end status), 'not_done' (ended aborted or preempted),
    'rejected', 'count'}. Three goals in a row without any answer end the run
    (the rest count as lost).
    """
    result = {'verdict': [], 'trajectory': [], 'after_verdict': [], 'done_lost': 0,
              'not_done': 0, 'rejected': 0, 'count': count}
    silent = 0
    for i in range(count):
        goal_id = f'{prefix}-{i}'
        time.sleep(0.05)                    # the system idle: the last run settled
        start, at, verdict = send_for_verdict(listener, targets[i % len(targets)], goal_id,
                                              timeout, missing, result)
        if verdict is not None and not verdict.get('accepted'):
            continue
        at_trajectory = arrival(listener, 'trajectory', goal_id, timeout, missing)
        result['trajectory'].append(None if at_trajectory is None else at_trajectory - start)
        result['after_verdict'].append(None if None in (at, at_trajectory)
                                       else at_trajectory - at)
        # its end: done, or aborted by the simulator (then not 'done', but not lost)
        ends = arrivals_of(listener, END_STATES, [goal_id], timeout + 5.0,
                           f'the end status (done, aborted or preempted) of {goal_id}', missing)
        at_done = ends.get(goal_id)
        if at_done is None:
            result['done_lost'] += 1
        elif ('status-done', goal_id) not in listener.arrivals:
            result['not_done'] += 1
        silent = silent + 1 if (at, at_trajectory, at_done) == (None, None, None) else 0
        if silent >= 3:
            missing.append(f'stopped after {goal_id}: three goals in a row got no answer')
            break
    return result


def send_for_verdict(listener, target, goal_id, timeout, missing, result):
    """
    Send one goal and wait for its verdict; return (sent at, verdict at or None, verdict).

    Adds the latency (or None: lost) to ``result['verdict']`` and counts a
    refused goal in ``result['rejected']``.
    """
    start = time.perf_counter()
    listener.send_goal(target, goal_id=goal_id)
    at = arrival(listener, 'verdict', goal_id, timeout, missing)
    result['verdict'].append(None if at is None else at - start)
    verdict = listener.first.get(('verdict', goal_id))
    if verdict is not None and not verdict.get('accepted'):
        result['rejected'] += 1
    return start, at, verdict


def latency_rows(result, verdict_name, trajectory_name=None):
    """Return the table rows of a latency() result."""
    count = result['count']
    rejected = f', {result["rejected"]} rejected' if result['rejected'] else ''
    rows = [(verdict_name, summary(result['verdict'], count) + rejected)]
    if trajectory_name:
        rows.append((trajectory_name, summary(result['trajectory'],
                                              count - result['rejected'])))
    expected = count - result['rejected']
    done = len(result['trajectory']) - result['done_lost']
    not_done = f' ({result["not_done"]} aborted or preempted)' if result['not_done'] else ''
    rows.append((f'{verdict_name.split(",")[0]}: end statuses',
                 f'{done} arrived{not_done}, {expected - done} lost of {expected}'))
    return rows


def preemption(listener, count, missing, timeout=5.0):
    """
    Goal-to-verdict and -trajectory latency of goals that preempt a moving arm.

    The simulator runs in real time (real_time_factor 1), the server preempts
    (on_busy: preempt). Long motions alternate between two far targets; each
    goal is sent 0.1 s after the previous one started moving, and its latency
    runs from its sending to its own verdict and to the trajectory whose
    header.frame_id is its id. Returns the latency() fields, 'not_preempting'
    (verdicts whose ``preempts`` is not the previous goal: it had ended),
    'aborted' (by the simulator, with the 'reasons') and 'moving_lost'
    (neither a 'moving' nor an 'aborted' status came).
    """
    targets = ((1.0, 1.0), (-1.0, -1.0))
    result = {'verdict': [], 'trajectory': [], 'done_lost': 0, 'rejected': 0, 'count': count,
              'not_preempting': 0, 'moving_lost': 0, 'aborted': 0, 'reasons': []}
    previous = 'pre-0'
    listener.send_goal(targets[0], goal_id=previous)
    arrival(listener, 'status-moving', previous, timeout, missing)
    for i in range(1, count + 1):
        time.sleep(0.1)                     # the arm moves
        goal_id = f'pre-{i}'
        start, at, verdict = send_for_verdict(listener, targets[i % 2], goal_id, timeout,
                                              missing, result)
        if verdict is not None and not verdict.get('accepted'):
            continue
        if verdict is not None and verdict.get('preempts') != previous:
            result['not_preempting'] += 1
        at = arrival(listener, 'trajectory', goal_id, timeout, missing)
        result['trajectory'].append(None if at is None else at - start)
        # it starts preempt_lead after its planning: wait until it moves; a trajectory
        # that comes after its start instant is aborted by the simulator (the arm has
        # moved on from its start), and then the next goal starts from rest
        started = arrivals_of(listener, ('status-moving', 'status-aborted'), [goal_id],
                              timeout, f'the status moving or aborted of {goal_id}', missing)
        if not started:
            result['moving_lost'] += 1
        elif ('status-aborted', goal_id) in listener.arrivals:
            result['aborted'] += 1
            result['reasons'].append(listener.first[('status-aborted', goal_id)].get('reason'))
        previous = goal_id
    return result


def burst(listener, server, count, output_dir, missing):
    """
    Publish ``count`` goals back to back and follow each to its end.

    Waits for the verdict of every goal, then for the end status (done,
    preempted or aborted) of every accepted one; what never came is counted.
    """
    time.sleep(1.5)         # the recorder closes the last run after its close_delay
    before = rss_kib(server.process.pid)
    ids = [f'burst-{i}' for i in range(count)]
    targets = [(0.01, 0.01), (0.0, 0.0)]
    start = time.perf_counter()
    for i, goal_id in enumerate(ids):
        listener.send_goal(targets[i % 2], goal_id=goal_id)
    verdicts = arrivals_of(listener, ('verdict',), ids, 30.0 + 0.05 * count,
                           'the verdicts of the burst', missing)
    wanted = set(ids)
    with listener.lock:
        rejected = {g for g in verdicts if not listener.first[('verdict', g)].get('accepted')}
        received = [v['goal_id'] for v in listener.verdicts if v['goal_id'] in wanted]
    moving = [g for g in ids if g not in rejected]
    ends = arrivals_of(listener, END_STATES, moving,
                       30.0 + 0.2 * count, 'the end statuses of the burst', missing)
    time.sleep(2.0)
    after = rss_kib(server.process.pid)
    with listener.lock:
        order = [s['goal_id'] for s in listener.statuses
                 if s['state'] == 'done' and s['goal_id'] in wanted]
    index = {g: i for i, g in enumerate(ids)}
    files = len(list(Path(output_dir).glob('*_goal-burst-*.mcap')))
    return {
        'count': count, 'verdicts': len(verdicts), 'received': len(received),
        'rejected': len(rejected), 'moving': len(moving), 'ended': len(ends),
        'executed': len(order), 'in_order': order == sorted(order, key=index.get),
        'files': files,
        'verdict_time': max(verdicts.values(), default=start) - start,
        'total_time': max(ends.values(), default=start) - start,
        'rss_before': before, 'rss_after': after,
    }


def echo_floor(count, missing):
    """Round trip goal -> answer through a trivial node (bench/echo_node.py)."""
    ensure_rclpy()
    echo = NodeProcess([sys.executable, str(Path(__file__).with_name('echo_node.py'))])
    listener = TimedListener('bench_echo', joint_states=False)
    times = []
    try:
        listener.wait_for_graph('/twolink/goal', subscribers=1)
        listener.wait_for_graph('/twolink/verdict', publishers=1)
        time.sleep(1.5)
        for i in range(count):
            time.sleep(0.02)
            goal_id = f'echo-{i}'
            start = time.perf_counter()
            listener.send_goal((0.0, 0.0), goal_id=goal_id)
            at = arrival(listener, 'verdict', goal_id, 5.0, missing)
            times.append(None if at is None else at - start)
    finally:
        listener.close()
        echo.stop()
    return ('the floor: a trivial rclpy echo node, same round trip', summary(times, count))


def statuses_of(listener, goal_id, timeout, missing):
    """Wait for the 'moving' and the 'done' status of ``goal_id``; return both or None."""
    found = []
    for kind in ('status-moving', 'status-done'):
        if arrival(listener, kind, goal_id, timeout, missing) is None:
            return None
        found.append(listener.first[(kind, goal_id)])
    return found


def simulator_speed(displacement, missing):
    """
    Measure simulated seconds per wall second of one long motion, real_time_factor 0.

    Only the server and the simulator run, and this client does not subscribe
    to /joint_states: the simulator's own speed on this machine.
    """
    name = 'simulator alone, real_time_factor 0, 100 Hz states'
    ensure_rclpy()
    server = NodeProcess(node_command('reach_server'))
    simulator = NodeProcess(node_command('simulator', 'real_time_factor:=0.0'))
    listener = TimedListener('bench_speed', joint_states=False)
    try:
        listener.wait_for_graph('/twolink/goal', subscribers=1, publishers=1)
        listener.wait_for_graph('/twolink/status', subscribers=2, publishers=1)
        listener.wait_for_graph('/joint_states', subscribers=1, publishers=1)
        time.sleep(1.5)
        listener.send_goal(displacement, goal_id='speed')
        statuses = statuses_of(listener, 'speed', 120.0, missing)
    finally:
        listener.close()
        server.stop()
        simulator.stop()
    if statuses is None:
        return name, 'lost: a status of the run never came'
    moving, finished = statuses
    wall = finished['wall_duration']        # measured by the simulator itself
    simulated = (finished['stamp_ns'] - moving['stamp_ns']) * 1e-9
    return name, f'{simulated:.2f} simulated s in {wall:.3f} wall s: {simulated / wall:.0f}x'


def median_us(call, repetitions):
    """Median time of ``call()`` in microseconds over ``repetitions`` calls."""
    times = []
    for _ in range(repetitions):
        start = time.perf_counter()
        call()
        times.append(time.perf_counter() - start)
    return statistics.median(times) * 1e6


#: The typical goal of the breakdown: from rest at (0, 0), about 4.8 s.
TYPICAL_GOAL = (1.0, -0.5)


def in_process_steps(sample_period, repetitions):
    """
    Time, in this process, each step from a goal to the trajectory on the wire.

    The server's core plans TYPICAL_GOAL from rest (ServerCore.on_goal, the
    verdict record included); sampling.trajectory_points takes the points;
    sampling.trajectory_message builds the JointTrajectory;
    serialize_message serialises it (the publisher's side) and
    deserialize_message turns it back into a Python message (the
    subscriber's side, rclpy's same conversion). Returns (steps as [(name,
    median us)], number of points, bytes).
    """
    values = yaml.safe_load(PARAMS.read_text())['/**']['ros__parameters']
    settings = SERVER.validate(dict(values, sample_period=sample_period))
    core = ServerCore(settings)
    names = list(settings.joint_names)
    core.on_joint_state(names, [0.0, 0.0], [0.0, 0.0], 10**9, 100.0)
    actions = []

    def plan():
        core.active = None                  # at rest again, not busy
        actions[:] = core.on_goal('typical', names, list(TYPICAL_GOAL), 100.0)
    plan_us = median_us(plan, repetitions)
    trajectory = next(a for a in actions if isinstance(a, PublishTrajectory))
    sample = [None]

    def points():
        sample[0] = trajectory_points(trajectory.motion, sample_period, settings.joint2_angle)
    points_us = median_us(points, repetitions)
    message = [None]

    def build():
        message[0] = trajectory_message(sample[0], 'typical', trajectory.stamp_ns, names,
                                        settings.trajectory_effort)
    build_us = median_us(build, repetitions)
    wire = [None]

    def serialise():
        wire[0] = serialize_message(message[0])
    serialise_us = median_us(serialise, repetitions)
    deserialise_us = median_us(lambda: deserialize_message(wire[0], JointTrajectory),
                               repetitions)
    steps = [('plan (ServerCore.on_goal, from rest)', plan_us),
             ('points (sampling.trajectory_points)', points_us),
             ('build the JointTrajectory (sampling.trajectory_message)', build_us),
             ('serialise (serialize_message, the publisher)', serialise_us),
             ('deserialise (deserialize_message, the subscriber)', deserialise_us)]
    return steps, len(sample[0]), len(wire[0])


def over_dds(listener, goals, missing):
    """
    Run ``goals`` typical goals over DDS for each sample_period; return latency() results.

    The running server's sample_period is set through its parameter service
    (0.01, then 0, then back to 0.01); the goals alternate TYPICAL_GOAL and
    (0, 0), the same motion backwards.
    """
    results = {}
    for sample_period in (0.01, 0.0):
        answer = set_parameter(listener, 'reach_server', 'sample_period', sample_period)
        if not answer.successful:
            missing.append(f'sample_period {sample_period} refused: {answer.reason}')
            continue
        results[sample_period] = latency(listener, goals, missing,
                                         targets=(TYPICAL_GOAL, (0.0, 0.0)),
                                         prefix=f'typical-{int(sample_period * 1000)}')
    set_parameter(listener, 'reach_server', 'sample_period', 0.01)
    return results


def breakdown(dds, repetitions):
    """
    Print where goal-to-trajectory time goes, sample_period 0.01 and 0, as Markdown.

    The in-process steps (in_process_steps), then ``dds``, the latency over
    DDS of over_dds() (a fast simulator). What the steps do not explain is
    the DDS transport of the goal and the trajectory, the executors'
    wake-ups and the verdict's publication.
    """
    columns = {}
    for sample_period, result in dds.items():
        steps, count, size = in_process_steps(sample_period, repetitions)
        columns[sample_period] = (steps, count, size, result)
    if not columns:
        return
    goals = next(iter(columns.values()))[3]['count']
    header = ' | '.join(f'sample_period {p:g}: {columns[p][1]} points, {columns[p][2]} bytes'
                        for p in columns)
    print(f'| step (median) | {header} |')
    print('| --- |' + ' --- |' * len(columns))
    for row, (name, _) in enumerate(next(iter(columns.values()))[0]):
        cells = [f'{columns[p][0][row][1] / 1e3:.3f} ms' for p in columns]
        print(f'| {name} | ' + ' | '.join(cells) + ' |')
    total = {p: sum(us for _, us in columns[p][0]) / 1e6 for p in columns}
    cells = [f'{total[p] * 1e3:.3f} ms' for p in columns]
    print('| sum of the steps above | ' + ' | '.join(cells) + ' |')
    for name, field in (('goal to verdict over DDS', 'verdict'),
                        ('goal to trajectory over DDS', 'trajectory'),
                        ('its verdict to the trajectory, same goals', 'after_verdict')):
        cells = [summary(columns[p][3][field],
                         goals - (0 if field == 'verdict' else columns[p][3]['rejected']))
                 for p in columns]
        print(f'| {name}, {goals} goals | ' + ' | '.join(cells) + ' |')
    cells = []
    for p in columns:
        arrived = [t for t in columns[p][3]['trajectory'] if t is not None]
        cells.append(f'{(statistics.median(arrived) - total[p]) * 1e3:.3f} ms'
                     if arrived else 'n/a')
    print('| the rest: DDS transport of goal and trajectory, executors, the verdict '
          '(median goal to trajectory - sum) | ' + ' | '.join(cells) + ' |')


def main(argv=None):
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[1])
    parser.add_argument('--goals', type=int, default=150,
                        help='goals of the idle latency run')
    parser.add_argument('--burst-goals', type=int, default=100)
    parser.add_argument('--recorder-goals', type=int, default=60,
                        help='goals of the latency run with the recorder')
    parser.add_argument('--echo-goals', type=int, default=100)
    parser.add_argument('--preempt-goals', type=int, default=50)
    parser.add_argument('--breakdown-goals', type=int, default=30,
                        help='goals over DDS per sample_period in the breakdown; 0: none')
    args = parser.parse_args(argv)
    ensure_rclpy()
    output_dir = tempfile.mkdtemp(prefix='twolink-bench-')
    missing = []
    began = time.perf_counter()

    def progress(part):
        print(f'bench_system: {part} done after {time.perf_counter() - began:.0f} s',
              file=sys.stderr, flush=True)
    rows = [echo_floor(args.echo_goals, missing)]
    progress('the echo floor')
    # latency: server and fast simulator only
    with system('bench_latency', problems=missing) as listener:
        result = latency(listener, args.goals, missing)
        dds = over_dds(listener, args.breakdown_goals, missing) if args.breakdown_goals else {}
    progress('latency and the breakdown over DDS')
    rows += latency_rows(
        result, f'goal to verdict, {args.goals} goals one at a time (server + simulator)',
        'goal to trajectory, same goals')
    # preemption: the arm moving in real time, the server's default on_busy (preempt)
    with system('bench_preempt', simulator_args=('real_time_factor:=1.0',),
                problems=missing) as listener:
        result = preemption(listener, args.preempt_goals, missing)
    progress('preemption')
    aborted = ''
    if result['aborted']:
        aborted = (f'; {result["aborted"]} aborted by the simulator, e.g. '
                   f'"{result["reasons"][0]}"')
    rows += [
        (f'preempting goal to verdict, {args.preempt_goals} goals while the arm moves '
         '(real time, on_busy: preempt)',
         summary(result['verdict'], args.preempt_goals)
         + (f', {result["rejected"]} rejected' if result['rejected'] else '')
         + (f', {result["not_preempting"]} found the arm at rest' if result['not_preempting']
            else '')),
        ('preempting goal to its new trajectory, same goals',
         summary(result['trajectory'], args.preempt_goals - result['rejected']) + aborted
         + (f'; {result["moving_lost"]} start statuses lost' if result['moving_lost']
            else ''))]
    # the whole system with the recorder, and a listener taking every message;
    # the burst queues (on_busy: queue), so every motion is executed, in order
    server = NodeProcess(node_command('reach_server', 'on_busy:=queue'))
    simulator = NodeProcess(node_command('simulator', 'real_time_factor:=0.0'))
    recorder = NodeProcess(node_command('recorder', f'output_dir:={output_dir}'))
    listener = TimedListener('bench_system')
    try:
        listener.wait_for_graph('/twolink/goal', subscribers=2)     # server and recorder
        listener.wait_for_system()
        result = latency(listener, args.recorder_goals, missing, prefix='rec')
        rows += latency_rows(result, 'goal to verdict with recorder and a joint-state listener')
        result = burst(listener, server, args.burst_goals, output_dir, missing)
        rows += [
            (f'burst of {args.burst_goals} goals (on_busy: queue): verdicts (received)',
             f'{result["verdicts"]} ({result["received"]}) in {result["verdict_time"]:.2f} s, '
             f'{result["count"] - result["verdicts"]} lost of {result["count"]}'
             + (f', {result["rejected"]} rejected' if result['rejected'] else '')),
            ('burst: motions executed in order',
             f'{result["executed"]}, in order: {result["in_order"]}, all ended after '
             f'{result["total_time"]:.1f} s, {result["moving"] - result["ended"]} end '
             f'statuses lost of {result["moving"]}'),
            ('burst: recorder files written', f'{result["files"]}'),
            ('burst: server RSS before / after / peak',
             f'{result["rss_before"][0] / 1024:.1f} / {result["rss_after"][0] / 1024:.1f} / '
             f'{result["rss_after"][1] / 1024:.1f} MiB')]
    finally:
        listener.close()
        for process in (server, simulator, recorder):
            process.stop()
    progress('the system with the recorder, the burst')
    rows.append(simulator_speed((8.0, -8.0), missing))
    progress('the simulator alone')
    print('| measure | value |')
    print('| --- | --- |')
    for name, value in rows:
        print(f'| {name} | {value} |')
    if dds:
        print()
        breakdown(dds, 200)
    if missing:
        print(f'\n{len(missing)} waits timed out or nodes failed to stop cleanly:')
        for line in missing[:20]:
            print(f'- {line}')
    print(json.dumps({'output_dir': output_dir, 'timed_out': len(missing)}))
    return 0


if __name__ == '__main__':
    sys.exit(main())

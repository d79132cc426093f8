"""
Benchmark of the running system over DDS on loopback (``make bench``).

- goal-to-verdict and goal-to-trajectory latency, 1000 goals one at a time;
- a burst of 1000 goals back to back (on_busy: queue): verdicts counted, the
  motions executed in order, one recorder file per run, the server's memory;
- the simulator with real_time_factor 0: simulated seconds per wall second;
- the recorder: /joint_states at 1 kHz for 60 s, the count in the file
  against the count the simulator published.

Every node is a real process; this process is only a client. Prints Markdown.
"""

import argparse
import json
import os
from pathlib import Path
import statistics
import sys
import tempfile
import time

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT / 'test'))
sys.path.insert(0, str(ROOT))
os.environ['ROS_AUTOMATIC_DISCOVERY_RANGE'] = 'LOCALHOST'
os.environ.setdefault('ROS_DOMAIN_ID', str(120 + os.getpid() % 50))

from ros_harness import (ensure_rclpy, Listener, node_command, NodeProcess,  # noqa: E402
                         running_system)

from twolink_reach_ros import mcap_io  # noqa: E402


class TimedListener(Listener):
    """A Listener that also notes when each verdict and trajectory arrived."""

    def __init__(self, name, joint_states=True):
        self.arrivals = {}
        super().__init__(name, joint_states)

    def _on(self, store, json_payload=False):
        base = super()._on(store, json_payload)

        def callback(msg):
            now = time.perf_counter()
            base(msg)
            if json_payload:
                goal_id = store[-1].get('goal_id')
                kind = ('verdict' if store is self.verdicts
                        else f'status-{store[-1].get("state")}')
            elif store is self.trajectories:
                goal_id, kind = msg.header.frame_id, 'trajectory'
            else:
                return
            self.arrivals.setdefault((kind, goal_id), now)
        return callback


def percentile(values, q):
    ordered = sorted(values)
    return ordered[min(len(ordered) - 1, int(round(q / 100.0 * (len(ordered) - 1))))]


def rss_kib(pid):
    """Return (VmRSS, VmHWM) of a process in KiB."""
    fields = {}
    for line in Path(f'/proc/{pid}/status').read_text().splitlines():
        key, _, value = line.partition(':')
        fields[key] = value.strip()
    return int(fields['VmRSS'].split()[0]), int(fields['VmHWM'].split()[0])


def done(listener, goal_id):
    return any(s['goal_id'] == goal_id and s['state'] == 'done' for s in listener.statuses)


def latency(listener, count):
    """Goal-to-verdict and -trajectory latency of ``count`` goals, one at a time, when idle."""
    to_verdict, to_trajectory = [], []
    targets = [(0.01, 0.01), (0.0, 0.0)]
    for i in range(count):
        goal_id = f'lat-{i}'
        time.sleep(0.05)                    # the system idle: the last run settled
        start = time.perf_counter()
        listener.send_goal(targets[i % 2], goal_id=goal_id)
        listener.wait_for(lambda: done(listener, goal_id), timeout=30, what=goal_id)
        to_verdict.append(listener.arrivals[('verdict', goal_id)] - start)
        to_trajectory.append(listener.arrivals[('trajectory', goal_id)] - start)
    return to_verdict, to_trajectory


def burst(listener, server, count, output_dir):
    """Publish ``count`` goals back to back and follow them to the last 'done'."""
    time.sleep(1.5)         # the recorder closes the last run after its close_delay
    before = rss_kib(server.process.pid)
    n_verdicts = len(listener.verdicts)
    targets = [(0.01, 0.01), (0.0, 0.0)]
    start = time.perf_counter()
    for i in range(count):
        listener.send_goal(targets[i % 2], goal_id=f'burst-{i}')
    listener.wait_for(lambda: len(listener.verdicts) >= n_verdicts + count, timeout=120,
                      what='burst verdicts')
    verdict_time = time.perf_counter() - start
    last = f'burst-{count - 1}'
    listener.wait_for(lambda: done(listener, last), timeout=600, what='last burst motion')
    total_time = time.perf_counter() - start
    time.sleep(2.0)
    after = rss_kib(server.process.pid)
    ids = [v['goal_id'] for v in listener.verdicts[n_verdicts:]]
    order = [s['goal_id'] for s in listener.statuses
             if s['state'] == 'done' and s['goal_id'].startswith('burst-')]
    files = len(list(Path(output_dir).glob('*_goal-burst-*.mcap')))
    return {
        'verdicts': len(ids), 'unique': len(set(ids)),
        'in_order': order == [f'burst-{i}' for i in range(count)],
        'executed': len(order), 'files': files,
        'verdict_time': verdict_time, 'total_time': total_time,
        'rss_before': before, 'rss_after': after,
    }


def echo_floor(count):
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
            listener.wait_for(lambda: ('verdict', goal_id) in listener.arrivals, timeout=10)
            times.append(listener.arrivals[('verdict', goal_id)] - start)
    finally:
        listener.close()
        echo.stop()
    return ('the floor: a trivial rclpy echo node, same round trip',
            f'median {statistics.median(times) * 1e3:.2f} ms, '
            f'p99 {percentile(times, 99) * 1e3:.2f} ms')


def simulator_speed(displacement):
    """
    Measure simulated seconds per wall second of one long motion, real_time_factor 0.

    Only the server and the simulator run, and this client does not subscribe
    to /joint_states: the simulator's own speed on this machine.
    """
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
        listener.wait_for(lambda: done(listener, 'speed'), timeout=120, what='speed run')
    finally:
        listener.close()
        server.stop()
        simulator.stop()
    moving = next(s for s in listener.statuses if s['goal_id'] == 'speed'
                  and s['state'] == 'moving')
    finished = next(s for s in listener.statuses if s['goal_id'] == 'speed'
                    and s['state'] == 'done')
    wall = finished['wall_duration']        # measured by the simulator itself
    simulated = (finished['stamp_ns'] - moving['stamp_ns']) * 1e-9
    return ('simulator alone, real_time_factor 0, 100 Hz states',
            f'{simulated:.2f} simulated s in {wall:.3f} wall s: {simulated / wall:.0f}x')


def recorder_at_1khz(seconds, output_dir):
    """Record one motion of about ``seconds`` s with /joint_states at 1 kHz."""
    ensure_rclpy()
    server = NodeProcess(node_command('reach_server', 'max_trajectory_points:=10000000'))
    simulator = NodeProcess(node_command('simulator', 'publish_rate:=1000.0',
                                         'real_time_factor:=1.0'))
    recorder = NodeProcess(node_command('recorder', f'output_dir:={output_dir}'))
    listener = TimedListener('bench_recorder')
    try:
        listener.wait_for_graph('/twolink/goal', subscribers=2)     # server and recorder
        listener.wait_for_system()
        # link 1 cruises at max_velocity1 = 0.316 rad/s: 0.316 * seconds rad
        goal_id = 'kHz'
        listener.send_goal((0.3162 * seconds, 0.0), goal_id=goal_id)
        listener.wait_for(lambda: done(listener, goal_id), timeout=seconds * 3 + 30,
                          what='the 1 kHz run')
        status = next(s for s in listener.statuses
                      if s['goal_id'] == goal_id and s['state'] == 'done')
        moving = next(s for s in listener.statuses
                      if s['goal_id'] == goal_id and s['state'] == 'moving')
        time.sleep(2.0)
    finally:
        listener.close()
        for process in (server, simulator, recorder):
            process.stop()
    path = next(Path(output_dir).glob(f'*{goal_id}*.mcap'))
    recorded = 0
    for message in mcap_io.read_messages(path, topics=['/joint_states']):
        stamp = message.message.header.stamp
        t = stamp.sec + 1e-9 * stamp.nanosec
        # stamps are whole nanoseconds; states come 1 ms apart
        if moving['stamp_ns'] * 1e-9 + 1e-6 < t <= status['stamp_ns'] * 1e-9 + 1e-6:
            recorded += 1
    return ((status['stamp_ns'] - moving['stamp_ns']) * 1e-9, status['joint_states_published'],
            recorded)


def main(argv=None):
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[1])
    parser.add_argument('--goals', type=int, default=1000)
    parser.add_argument('--record-seconds', type=float, default=60.0)
    args = parser.parse_args(argv)
    ensure_rclpy()
    output_dir = tempfile.mkdtemp(prefix='twolink-bench-')
    rows = [echo_floor(300)]
    # latency: server and fast simulator only
    with running_system('bench_latency', listener_class=TimedListener) as listener:
        to_verdict, to_trajectory = latency(listener, args.goals)
    rows += [
        (f'goal to verdict, {args.goals} goals one at a time (server + simulator)',
         f'median {statistics.median(to_verdict) * 1e3:.2f} ms, '
         f'p99 {percentile(to_verdict, 99) * 1e3:.2f} ms'),
        ('goal to trajectory, same goals',
         f'median {statistics.median(to_trajectory) * 1e3:.2f} ms, '
         f'p99 {percentile(to_trajectory, 99) * 1e3:.2f} ms')]
    # the whole system with the recorder, and a listener taking every message
    server = NodeProcess(node_command('reach_server'))
    simulator = NodeProcess(node_command('simulator', 'real_time_factor:=0.0'))
    recorder = NodeProcess(node_command('recorder', f'output_dir:={output_dir}'))
    listener = TimedListener('bench_system')
    try:
        listener.wait_for_graph('/twolink/goal', subscribers=2)     # server and recorder
        listener.wait_for_system()
        to_verdict, _ = latency(listener, min(args.goals, 300))
        rows.append(('goal to verdict with recorder and a joint-state listener',
                     f'median {statistics.median(to_verdict) * 1e3:.2f} ms, '
                     f'p99 {percentile(to_verdict, 99) * 1e3:.2f} ms'))
        result = burst(listener, server, args.goals, output_dir)
        rows += [
            (f'burst of {args.goals} goals: verdicts (unique)',
             f'{result["verdicts"]} ({result["unique"]}) in {result["verdict_time"]:.2f} s'),
            ('burst: motions executed in order', f'{result["executed"]}, in order: '
             f'{result["in_order"]}, all done after {result["total_time"]:.1f} s'),
            ('burst: recorder files written', f'{result["files"]}'),
            ('burst: server RSS before / after / peak',
             f'{result["rss_before"][0] / 1024:.1f} / {result["rss_after"][0] / 1024:.1f} / '
             f'{result["rss_after"][1] / 1024:.1f} MiB')]
    finally:
        listener.close()
        for process in (server, simulator, recorder):
            process.stop()
    rows.append(simulator_speed((8.0, -8.0)))
    if args.record_seconds > 0:
        duration, published, recorded = recorder_at_1khz(args.record_seconds, output_dir)
        rows.append((f'recorder, /joint_states at 1 kHz for {duration:.1f} s',
                     f'{recorded} recorded of {published} published '
                     f'({published - recorded} lost)'))
    print('| measure | value |')
    print('| --- | --- |')
    for name, value in rows:
        print(f'| {name} | {value} |')
    print(json.dumps({'output_dir': output_dir}))
    return 0


if __name__ == '__main__':
    sys.exit(main())

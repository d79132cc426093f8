"""
Benchmark of a target that moves: a circle streamed at 100 Hz, then held (``make bench``).

The target runs along a circle of 0.3 rad in joint space at 0.2 Hz (0.38
rad/s), from where the arm rests, published on ``twolink/target`` at 100 Hz
for ``--seconds`` of real time and then held (published on until the
stream's result). Two arms: test/parameter_sets.HEAVY, which can follow it,
and the paper's arm (config/paper_case_a.yaml), whose a1 = 0.32 rad/s and
accelerations of about 0.3 rad/s^2 cannot. Over DDS (server and simulator
as processes, real time) it prints, per arm:

- the tracking lag: the distance (rad, joint space) between the arm, at
  each joint state, and the latest target sent when it arrived, median and
  worst while the target moves; the time from the last target to the
  stream's result;
- trajectories sent per target, the late ones (the simulator's counter),
  aborted statuses, the largest velocity of the joint states and torque of
  the trajectories (the model (2.1)) against their limits;

and, in this process (the server's core driving the simulator's core, the
same stream), the planning time per target: the plan alone
(``plan_goal`` from the running plan's state at t_s), and all the
server's work for one target (the core, the points, the JointTrajectory,
its serialisation), median and p99.

    .venv/bin/python bench/bench_tracking.py [--seconds 10]
"""

import argparse
import os
from pathlib import Path
import statistics
import sys
import tempfile
import time

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT / 'bench'))
sys.path.insert(0, str(ROOT / 'test'))
sys.path.insert(0, str(ROOT))
os.environ['ROS_AUTOMATIC_DISCOVERY_RANGE'] = 'LOCALHOST'
os.environ.setdefault('ROS_DOMAIN_ID', str(100 + os.getpid() % 20))

from bench_system import percentile  # noqa: E402
from parameter_sets import CASE_A, HEAVY  # noqa: E402
from rclpy.serialization import serialize_message  # noqa: E402
from ros_harness import running_system  # noqa: E402
from stream_harness import (circle, lag, stream_circle, TargetListener,  # noqa: E402
                            torque_ratio, velocity_ratio)
from test_stream_core import Loop  # noqa: E402

from twolink_reach_ros.control.server_state import PublishTrajectory  # noqa: E402
from twolink_reach_ros.core.sampling import (  # noqa: E402
    trajectory_message, trajectory_points)
import yaml  # noqa: E402

ARMS = (('HEAVY (test/parameter_sets.py)', HEAVY), ("the paper's arm (case A)", CASE_A))


def of(items, goal_id):
    return [item for item in list(items) if item['goal_id'] == goal_id]


def over_dds(arm, seconds, directory):
    """Stream the circle to the running system; return the measurements as a dict."""
    params = Path(directory) / 'arm.yaml'
    params.write_text(yaml.safe_dump({'/**': {'ros__parameters': dict(
        arm.as_dict(), joint2_angle='absolute')}}))
    stream = 'circle'
    with running_system('bench_tracking', simulator_args=('real_time_factor:=1.0',),
                        params_file=params, listener_class=TargetListener) as listener:
        sent, streamed, held, end_ns = stream_circle(
            listener, stream, seconds=seconds, hold=lambda: bool(of(listener.results, stream)))
        result = of(listener.results, stream)
        time.sleep(0.5)
        with listener.lock:
            statuses = of(listener.statuses, stream)
            trajectories = [t for t in listener.trajectories if t.header.frame_id == stream]
            tracking = list(listener.tracking)
            verdicts = of(listener.verdicts, stream)
    moving = [s['stamp_ns'] for s in statuses if s['state'] == 'moving']
    since = moving[0] if moving else None
    # while the target moves: from the first motion to the last target sent
    moving_lag = lag(tracking, since_ns=since, until_ns=end_ns)
    return {
        'targets': len(sent), 'distinct': len(set(sent)), 'trajectories': len(trajectories),
        'verdicts': len(verdicts), 'result': result[0] if result else None,
        'late': max((s.get('late_trajectories') or 0 for s in statuses), default=None),
        'aborted': sum(s['state'] == 'aborted' for s in statuses),
        'reasons': [f'status aborted: {s["reason"]}' for s in statuses
                    if s['state'] == 'aborted'] + [
            f'result {r["outcome"]}: {r["reason"]}' for r in result if r['reason']],
        'statuses': [s['state'] for s in statuses],
        'lag': moving_lag, 'settle': held - streamed,
        'velocity': velocity_ratio(arm, [t[2] for t in tracking]) if tracking else None,
        'torque': max((torque_ratio(arm, t) for t in trajectories), default=None),
    }


def in_process(arm, seconds):
    """
    Time the same stream per target, through the server's core and the simulator's core.

    Returns (plan seconds, whole-target seconds): plan_goal alone, as the core
    times it, and the core's call plus points, message and serialisation.
    """
    warm = Loop(arm=arm, delay_ms=5)        # the planner's first plans of an arm build
    for k in range(100):                    # its caches: not what a target costs
        warm.target(circle(k / 100.0, (-0.3, 0.0)), stream_id='warm-up')
        warm.step(10)
    loop = Loop(arm=arm, delay_ms=5)
    whole = []
    server = loop.server

    def timed(call):
        def wrapper(*args):
            started = time.perf_counter()
            actions = call(*args)
            for action in actions:
                if isinstance(action, PublishTrajectory):
                    settings = server.settings
                    points = trajectory_points(action.motion, settings.sample_period,
                                               settings.joint2_angle)
                    serialize_message(trajectory_message(points, action.goal_id,
                                                         action.stamp_ns,
                                                         settings.joint_names))
                    whole.append(time.perf_counter() - started)
            return actions
        return wrapper
    server.on_target = timed(server.on_target)
    server.on_stream_timer = timed(server.on_stream_timer)
    start = loop.position()
    center = (start[0] - 0.3, start[1])
    t0 = loop.wall
    while loop.wall - t0 < seconds:
        loop.target(circle(loop.wall - t0, center), stream_id='circle')
        loop.step(10)
    plans = list(server.live_stream.stream.plan_seconds)
    return plans, whole


def ms(values, q=None):
    if not values:
        return 'n/a'
    value = statistics.median(values) if q is None else percentile(values, q)
    return f'{value * 1e3:.3f}'


def main(argv=None):
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[1])
    parser.add_argument('--seconds', type=float, default=10.0,
                        help='real seconds of the moving target')
    args = parser.parse_args(argv)
    rows = []
    for name, arm in ARMS:
        with tempfile.TemporaryDirectory() as directory:
            measured = over_dds(arm, args.seconds, directory)
        plans, whole = in_process(arm, args.seconds)
        rows.append((name, measured, plans, whole))
        print(f'bench_tracking: {name} done', file=sys.stderr, flush=True)
    print(f'A target on a circle of 0.3 rad at 0.2 Hz, streamed at 100 Hz for '
          f'{args.seconds:g} s (real time, default parameters), then held.\n')
    print('| arm | lag while it moves: median / worst | last target to the result '
          '| trajectories / targets (distinct) | late, aborted | peak velocity / limit '
          '| peak torque / limit | result |')
    print('| --- | --- | --- | --- | --- | --- | --- | --- |')
    for name, m, _, _ in rows:
        result = m['result']
        outcome = 'none' if result is None else (
            f'{result["outcome"]}, {max(result["final_position_error"] or [float("nan")]):.1e}'
            ' rad off')
        lag_cell = (f'{statistics.median(m["lag"]):.4f} / {max(m["lag"]):.4f} rad'
                    if m['lag'] else 'n/a')
        print(f'| {name} | {lag_cell} | {m["settle"]:.2f} s | {m["trajectories"]} / '
              f'{m["targets"]} ({m["distinct"]}) | {m["late"]}, {m["aborted"]} | '
              f'{m["velocity"]:.9f} | {m["torque"]:.12f} | {outcome} |')
    for name, m, _, _ in rows:
        for reason in m['reasons'][:5]:
            print(f'- {name}: {reason}')
    print('\n| arm | plan per target (plan_goal from the running plan): median / p99 '
          '| all the server does per target (core, points, message, serialised): '
          'median / p99 |')
    print('| --- | --- | --- |')
    for name, _, plans, whole in rows:
        print(f'| {name} | {ms(plans)} / {ms(plans, 99)} ms ({len(plans)} plans) | '
              f'{ms(whole)} / {ms(whole, 99)} ms |')
    return 0


if __name__ == '__main__':
    sys.exit(main())

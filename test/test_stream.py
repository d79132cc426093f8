"""
A target that moves, over DDS: a circle streamed at 100 Hz, then held.

The server and the simulator run as processes in real time (a streamed
target is planned from the running plan at now + preempt_lead, in the
arm's clock); the test publishes the targets on ``twolink/target`` and
listens to everything. A fast arm (test/parameter_sets.HEAVY) can follow
the circle (0.3 rad, 0.2 Hz: 0.38 rad/s); the paper's arm could not (a1 =
0.32 rad/s), see bench/bench_tracking.py. ``make test`` streams one turn (5 s
of real time: the target moves in every direction once), ``make test-load``
two (10 s).

The lead is 0.15 s here, not the default 50 ms: the test runs beside the
rest of the suite on 2 cores, and a trajectory of the stream that came late
(a process starved for longer than the lead, a sample resent after the
writer's heartbeat) would be executed from the wrong state and the next one
refused, which is the bench's to measure (bench_tracking, bench_preemption),
not this test's: here every trajectory must come in time (the simulator's
counter) and be accepted.
"""

import os
from pathlib import Path
import signal
import threading
import time

from parameter_sets import HEAVY
import pytest
from ros_harness import run_problems, running_system
from stream_harness import (published_lag, stream_circle, TargetListener, torque_ratio,
                            tracking_around, velocity_ratio)
from twolink_reach_ros.core.units import NS
from twolink_reach_ros.recording import mcap_io
from twolink_reach_ros.recording.run_file import _messages, read_run
import yaml

pytestmark = pytest.mark.ros

STREAM = 'circle'
LEAD = 0.15


@pytest.fixture(scope='module')
def system(tmp_path_factory):
    params = tmp_path_factory.mktemp('stream') / 'heavy.yaml'
    values = dict(HEAVY.as_dict(), joint2_angle='absolute', preempt_lead=LEAD)
    params.write_text(yaml.safe_dump({'/**': {'ros__parameters': values}}))
    runs = tmp_path_factory.mktemp('stream_runs')
    with running_system('stream_test', simulator_args=('real_time_factor:=1.0',),
                        params_file=params, listener_class=TargetListener,
                        recorder_dir=runs) as listener:
        listener.recorder_dir = runs
        yield listener


def of(items, goal_id):
    return [item for item in list(items) if item['goal_id'] == goal_id]


@pytest.mark.parametrize('seconds', [5.0, pytest.param(10.0, marks=pytest.mark.load)])
def test_a_circle_streamed_is_followed_within_the_limits_and_ends_at_rest(system, seconds):
    for attempt in range(3):
        stream = f'{STREAM}-{seconds:g}s-{attempt}'     # a run of its own for each
        sent, _, _, _ = stream_circle(system, stream, seconds=seconds, rate=100.0,
                                      hold=lambda s=stream: bool(of(system.results, s)))
        system.wait_for(lambda s=stream: len(of(system.results, s))
                        >= len(of(system.verdicts, s)) > 0, what='the results of the stream')
        if len(of(system.verdicts, stream)) == 1 or system.longest_pause(stream) < 0.1:
            break
        # this process, starved, paused its targets for ten periods or more: long enough for
        # the arm to come to rest at the last one, which ends a stream (as it should; its
        # next target starts another): not this test's case; once more
    result = system.result_of(stream, timeout=10.0)
    ends = ('done', 'aborted', 'preempted')
    system.wait_for(lambda: any(s['state'] in ends for s in of(system.statuses, stream)),
                    what='the end status of the stream')
    verdicts = of(system.verdicts, stream)
    statuses = of(system.statuses, stream)
    assert result['outcome'] == 'succeeded', (result, [
        (s['state'], s['reason'], s['late_trajectories']) for s in statuses])
    with system.lock:
        trajectories = [t for t in system.trajectories if t.header.frame_id == stream]
        states = [s for s in system.joint_states
                  if s.header.stamp.sec * NS + s.header.stamp.nanosec >= statuses[0]['stamp_ns']]
        tracking = list(system.tracking)
    late = statuses[-1]['late_trajectories']
    # one verdict, every trajectory accepted: one motion from "moving" to "done" (a pause
    # of this publisher long enough for the arm to come to rest would end the stream)
    assert len(verdicts) == 1 and verdicts[0]['accepted'] and verdicts[0]['stream'], (
        verdicts, f'longest pause between targets {system.longest_pause(stream):.3f} s')
    assert not [s for s in statuses if s['state'] in ('aborted', 'preempted')], (statuses, late)
    assert late == 0
    assert statuses[0]['state'] == 'moving' and statuses[-1]['state'] == 'done'
    # at most one trajectory per target (nearly every one differs from the one before),
    # fewer when they come closer than target_period: on a busy machine a starved server
    # plans only the latest of those that waited (449 of 983 at a load of 10 on 2 cores)
    assert 0.1 * len(set(sent)) <= len(trajectories) <= len(set(sent)), len(trajectories)
    # every one stamped (t_s, in the arm's clock, which starts at 0 with the simulator)
    assert all(t.header.stamp.sec * NS + t.header.stamp.nanosec > 0 for t in trajectories)
    # no velocity limit broken in any joint state, no torque limit in any plan
    assert velocity_ratio(HEAVY, [s.velocity for s in states]) <= 1.0 + 1e-6
    assert max(torque_ratio(HEAVY, t) for t in trajectories) <= 1.0 + 1e-9
    # at rest within goal_tolerance (1e-3 rad per joint) of the last target
    rest = system.rest_position()
    assert max(abs(a - b) for a, b in zip(rest, sent[-1])) <= 1e-3
    assert max(result['final_position_error']) <= 1e-3
    # the arm followed the plans it got: when a joint state was published, the arm was
    # within 0.1 rad (its braking to each target at rest) of the target its latest
    # trajectory aims at, and the latest target sent by then had moved at most 0.38 rad/s
    # (the circle's speed) times the time since that one was sent. Read at publication
    # (clock offsets from the quickest deliveries), not when this busy process got round to
    # the joint state while its sender went on
    moving = [entry for entry in tracking if entry[0] >= statuses[0]['stamp_ns']]
    with system.lock:
        sends = list(system.sends)
    followed = published_lag(moving, sends, trajectories, 0.38, 0.1, stream)
    excess = [(distance - allowed, stamp) for stamp, distance, allowed in followed]
    assert len(excess) >= 0.9 * len(moving) > 0 and max(excess)[0] < 0.0, (
        max(excess), tracking_around(moving, followed, max(excess)[1]))
    # the recorder wrote the stream as one run: its targets, its verdict, every trajectory,
    # the statuses, the result and every joint state of the motion
    files = wait_for_file(system.recorder_dir, stream)
    assert len(files) == 1, files
    run = read_run(files[0])
    assert run_problems(files[0], goal=False)[0] == []
    assert len(run.trajectories) == len(trajectories) and run.verdict.stream
    assert run.result.outcome == 'succeeded' and run.goal_received
    # every streamed target (best effort: a few may be lost on a busy machine), and the
    # held one until the result came (those after it are in the outside file)
    targets = [m for m in _messages(files[0]) if m.role == 'twolink/target']
    assert len(targets) >= 0.9 * len(sent), (len(targets), len(sent))


def test_a_stream_outlives_a_server_held_up_while_the_arm_came_to_rest(system):
    # the server stopped (SIGSTOP) mid-stream until the arm rests at the last target
    # planned while newer ones wait in the server's queue, behind a joint state and a
    # status; it plans the latest when it runs again, and the stream goes on: one verdict
    # and one result, not a result at the old target and a second stream
    for attempt in range(3):
        stream = f'held-up-{attempt}'
        sent, statuses = held_up_stream(system, stream)
        states = [s['state'] for s in statuses]
        if 'aborted' in states:
            # the hold-up caught a trajectory between its plan and the arm, which refused it
            # when it came, late: as it should, but not this test's case; once more
            assert statuses[states.index('aborted')]['late_trajectories'] >= 1, statuses
            continue
        if 'done' in states[:-1]:
            break
        # the arm's last trajectory outlasted the hold-up (the longest the server's
        # joint_state_timeout allows): not this test's case either; once more
    else:
        pytest.fail(f"no hold-up was this test's case: {statuses}")
    # the arm did rest meanwhile (its trajectory ended: 'done', then 'moving' again)
    assert states[0] == 'moving' and 'done' in states[:-1] and states[-1] == 'done', states
    verdicts = of(system.verdicts, stream)
    assert len(verdicts) == 1 and verdicts[0]['accepted'], (
        verdicts, states, f'longest pause between targets {system.longest_pause(stream):.3f} s')
    assert [r['outcome'] for r in of(system.results, stream)] == ['succeeded']
    assert max(abs(a - b) for a, b in zip(system.rest_position(), sent[-1])) <= 1e-3


def held_up_stream(system, stream):
    """Stream the circle for 3 s, the server stopped for 0.4-0.8 s; return targets, statuses."""
    server = system.pids['reach_server']

    def stamps():
        with system.lock:
            return [t.header.stamp.sec * NS + t.header.stamp.nanosec
                    for t in system.trajectories if t.header.frame_id == stream]

    def rested():
        with system.lock:
            return any(s['state'] == 'done' for s in system.statuses
                       if s['goal_id'] == stream)

    def hold_up():
        # right after a trajectory came: the server is between two plans, most likely;
        # stopped for 0.4 s, longer until the arm (the simulator, not stopped) says it came
        # to rest, up to 0.8 s (a longer silence would be beyond the server's
        # joint_state_timeout, 1 s, when it looks at its latest joint state again)
        time.sleep(1.5)
        seen = len(stamps())
        while len(stamps()) == seen:
            time.sleep(2e-4)
        os.kill(server, signal.SIGSTOP)
        stopped = time.monotonic()
        while time.monotonic() - stopped < 0.8 and (
                time.monotonic() - stopped < 0.4 or not rested()):
            time.sleep(1e-3)
        os.kill(server, signal.SIGCONT)
    thread = threading.Thread(target=hold_up)
    thread.start()
    try:
        sent, _, _, _ = stream_circle(system, stream, seconds=3.0, rate=100.0,
                                      hold=lambda: bool(of(system.results, stream)))
    finally:
        thread.join()
        os.kill(server, signal.SIGCONT)
    system.result_of(stream, timeout=10.0)

    last = max(stamps())

    def ended():        # (wait_for holds the lock)
        statuses = of(system.statuses, stream)
        return statuses and (statuses[-1]['state'] == 'aborted' or (
            statuses[-1]['state'] == 'done' and statuses[-1]['stamp_ns'] > last))
    system.wait_for(ended, what='the last status of the stream')
    return sent, of(system.statuses, stream)


def wait_for_file(directory, goal_id, timeout=20.0):
    """Return the closed run files of ``goal_id`` once there is one."""
    deadline = time.monotonic() + timeout
    while True:
        files = []
        for path in Path(directory).glob(f'*_goal-{goal_id}.mcap'):
            try:
                mcap_io.check_file(path)
                files.append(path)
            except mcap_io.McapFileError:
                pass
        if files or time.monotonic() > deadline:
            return files
        time.sleep(0.2)

"""
Every goal heard, every run recorded, the hard ways: a plain client, a stall, a burst, 1 kHz.

Real nodes as processes over DDS, as in test_delivery.py (whose helpers
these tests share): a plain rclpy publisher that publishes as soon as the
server's subscription matched (the recorder may miss that goal message, and
must record the run whole anyway), goals while the simulator is stopped, a
burst of 2000 goals back to back, joint states at 1 kHz while an arm
moves for seconds, and goals while the recorder is stopped.
"""

import json
import os
import signal
import subprocess
import sys
import time

import pytest
from ros_harness import ensure_rclpy, Listener, run_problems
from test_delivery import complete_files, goal_files, Nodes, TARGETS, wait_for_files
from twolink_reach_ros.recording import mcap_io
from twolink_reach_ros.recording.router import LATE

pytestmark = pytest.mark.ros


def plain_client(goal_ids, timeout=20.0):
    """
    Run a fresh process that publishes each goal once its writer counts one subscription.

    That is the server's or the recorder's, whichever its process found first:
    the other may miss the goal. It waits for each verdict before the next
    goal, up to ``timeout``, and prints the verdicts and results it saw.
    """
    script = f"""
import json, sys, time
import rclpy
from rclpy.qos import QoSProfile, ReliabilityPolicy, HistoryPolicy
from sensor_msgs.msg import JointState
from std_msgs.msg import String
rclpy.init()
node = rclpy.create_node('plain_client')
seen = {{}}
qos = QoSProfile(depth=1000, reliability=ReliabilityPolicy.RELIABLE,
                 history=HistoryPolicy.KEEP_ALL)
for topic in ('twolink/verdict', 'twolink/result'):
    node.create_subscription(String, topic, lambda m, t=topic: seen.setdefault(
        (t, json.loads(m.data)['goal_id']), json.loads(m.data)), qos)
publisher = node.create_publisher(JointState, 'twolink/goal', 10)   # rclpy's default
while publisher.get_subscription_count() < 1:
    rclpy.spin_once(node, timeout_sec=0.01)
for i, goal_id in enumerate({list(goal_ids)!r}):
    msg = JointState()
    msg.header.frame_id = goal_id
    msg.name = ['joint1', 'joint2']
    msg.position = [float(x) for x in {TARGETS!r}[i % 2]]
    publisher.publish(msg)
    deadline = time.monotonic() + {timeout}
    while ('twolink/result', goal_id) not in seen and time.monotonic() < deadline:
        rclpy.spin_once(node, timeout_sec=0.01)
end = time.monotonic() + 1.0
while time.monotonic() < end:
    rclpy.spin_once(node, timeout_sec=0.01)
print(json.dumps([[t, g, r] for (t, g), r in seen.items()]))
"""
    done = subprocess.run([sys.executable, '-c', script], capture_output=True, text=True,
                          timeout=60 + timeout * len(goal_ids))
    assert done.returncode == 0, done.stderr
    seen = json.loads(done.stdout.splitlines()[-1])
    verdicts = {g: r for t, g, r in seen if t == 'twolink/verdict'}
    results = {g: r for t, g, r in seen if t == 'twolink/result'}
    return verdicts, results


@pytest.mark.parametrize('repeats', [1, pytest.param(5, marks=pytest.mark.load)])
def test_a_plain_client_ten_goals_with_fresh_nodes_every_answered_goal_recorded(
        tmp_path, repeats):
    """
    Fresh nodes each time; the recorder may miss a goal message, never its run.

    Once in make test, five times in make test-load (issue 19's test).
    """
    ensure_rclpy()
    answered = 0
    for repeat in range(repeats):
        output = tmp_path / f'runs{repeat}'
        nodes = Nodes(output)
        listener = Listener(f'twolink_delivery_plain_{repeat}')
        try:
            nodes.wait_until_recording(listener)
            ids = [f'plain{repeat}-{i}' for i in range(10)]
            verdicts, results = plain_client(ids)
        finally:
            listener.close()
            nodes.stop()
        # the server answered a goal: verdict and result (the client may have missed a
        # verdict published before its reader matched; the listener heard every one)
        heard = {v['goal_id'] for v in listener.verdicts} & set(ids)
        assert set(verdicts) <= heard
        files = wait_for_files(output, heard)
        assert sorted(files) == sorted(heard), nodes.output()[-4000:]
        for goal_id, path in files.items():
            problems, _, _ = run_problems(path, goal=False)
            assert problems == [], (goal_id, problems)
        answered += len(heard)
    assert answered >= 5 * repeats, answered      # most goals reach the server at all


@pytest.mark.load
def test_goals_while_the_simulator_stalls_are_recorded_whole(tmp_path):
    """
    The simulator does not step for half a second (a busy machine) while a goal comes.

    Its last joint state went out 0.3 s before the goal, so the recorder had
    no run for it: a motion that started there lacked it in its file.
    """
    ensure_rclpy()
    output = tmp_path / 'runs'
    nodes = Nodes(output)
    listener = Listener('twolink_delivery_stall')
    ids = [f'stall-{i}' for i in range(4)]
    try:
        nodes.wait_until_recording(listener)
        simulator = nodes.processes[1].process
        for i, goal_id in enumerate(ids):
            time.sleep(0.3)                         # at rest
            os.kill(simulator.pid, signal.SIGSTOP)
            try:
                time.sleep(0.3)
                listener.client.publish(TARGETS[i % 2], goal_id)
                time.sleep(0.2)
            finally:
                os.kill(simulator.pid, signal.SIGCONT)
            listener.result_of(goal_id, timeout=20.0)
    finally:
        listener.close()
        nodes.stop()
    files = wait_for_files(output, ids)
    assert sorted(files) == sorted(ids)
    for goal_id in ids:
        problems, _, _ = run_problems(files[goal_id])
        assert problems == [], (goal_id, problems)


@pytest.mark.load
def test_a_burst_of_2000_goals_gets_2000_verdicts_and_2000_files(tmp_path):
    """Back to back: the keep-all goal writer is held back, never a goal dropped."""
    ensure_rclpy()
    output = tmp_path / 'runs'
    nodes = Nodes(output, server=('on_busy:=reject',))
    listener = Listener('twolink_delivery_burst')
    count = 2000
    ids = [f'b{i}' for i in range(count)]
    wanted = set(ids)
    try:
        nodes.wait_until_recording(listener)
        here = listener.rest_position()
        started = time.monotonic()
        for goal_id in ids:
            listener.client.publish(here, goal_id)   # at rest there: zero-length motions
        assert listener.client.wait_acked(120.0)
        listener.wait_for(lambda: len(listener.client.results.keys() & wanted) == count,
                          timeout=180.0, what='every result of the burst')
        answered = time.monotonic() - started
        files = wait_for_files(output, ids, timeout=120.0)      # before the recorder stops
        time.sleep(1.0)                             # duplicates, if any, would come now
        verdicts, results = listener.answers(ids)
    finally:
        listener.close()
        nodes.stop()
    assert sorted(verdicts) == sorted(ids), answered          # each exactly once
    assert sorted(results) == sorted(ids)
    assert len(files) == count
    twice = {g: paths for g, paths in goal_files(output).items() if len(paths) > 1}
    assert twice == {}, [(p.name, run_problems(p)[0]) for ps in twice.values() for p in ps]
    assert complete_files(output, files) == (count, 0)


def test_joint_states_at_1_khz_are_all_recorded(tmp_path):
    """Real time, 1 kHz, with server, simulator, visualizer and recorder: counts, not times."""
    ensure_rclpy()
    output = tmp_path / 'runs'
    nodes = Nodes(output, simulator=('real_time_factor:=1.0', 'publish_rate:=1000.0'),
                  visualizer=True)
    listener = Listener('twolink_delivery_1khz')
    try:
        nodes.wait_until_recording(listener)
        verdict = listener.client.send((0.8, 0.2), 'khz')       # a motion of 5.3 s
        assert verdict.accepted and verdict.planned_T > 4.0
        listener.result_of('khz', timeout=30.0)
    finally:
        listener.close()
        nodes.stop()
    path = wait_for_files(output, ['khz'])['khz']
    problems, recorded, published = run_problems(path)
    assert problems == [] and published > 5000, (problems, recorded, published)


#: The longest SIGSTOP of the recorder in the test below [s], with the wait for the last
#: result: well within the 20 s after which Fast DDS's participants drop a silent one
#: (its default lease duration), and what it missed is lost (reported so).
STOPPED_FOR = 8.0


@pytest.mark.load
def test_goals_while_the_recorder_is_stopped_are_recorded_one_file_each(tmp_path):
    """
    SIGSTOP the recorder while ten goals come and are answered one after another, then SIGCONT.

    (Fewer goals on a slow machine: the stop stays within STOPPED_FOR.)

    The event topics wait in DDS (keep-all writers) and come at once, each
    at its own pace: the goals (the test's client retransmits on Fast DDS's
    default heartbeat, 3 s) seconds after their verdicts and results. Each
    goal is one run file, never a second file with only its late goal: the
    goal joins its run, or, later than the run waits for it, goes to the
    outside file as late. The simulator's keep-last joint states overflow
    meanwhile: each run counts what is lost in its motion (DDS reports
    some; the simulator's sequence numbers show all).
    """
    ensure_rclpy()
    output = tmp_path / 'runs'
    nodes = Nodes(output)
    listener = Listener('twolink_delivery_recorder_stopped')
    ids = []
    try:
        nodes.wait_until_recording(listener)
        recorder = nodes.processes[2].process
        os.kill(recorder.pid, signal.SIGSTOP)
        stopped = time.monotonic()
        try:
            for i in range(10):
                if time.monotonic() - stopped > STOPPED_FOR:
                    break
                ids.append(f'rs-{i}')
                listener.client.publish(TARGETS[i % 2], ids[-1])
                listener.result_of(ids[-1], timeout=STOPPED_FOR)
        finally:
            os.kill(recorder.pid, signal.SIGCONT)
        assert len(ids) >= 3, ids
        files = wait_for_files(output, ids, timeout=60.0)
        time.sleep(4.0)                 # a late goal's own file, if any, would open now
    finally:
        listener.close()
        nodes.stop()
    found = goal_files(output)
    twice = {g: [p.name for p in paths] for g, paths in found.items() if len(paths) > 1}
    assert twice == {}, [(p.name, run_problems(p)[0]) for g in twice for p in found[g]]
    assert sorted(files) == sorted(ids)
    without_goal = 0
    for goal_id in ids:
        problems, recorded, published = run_problems(files[goal_id], goal=False)
        run = mcap_io.read_metadata(files[goal_id])[mcap_io.RUN_RECORD]
        lost = mcap_io.json_field(run, 'messages_lost').get('/joint_states', 0)
        assert [p for p in problems if not p.startswith('joint states:')] == [], goal_id
        assert recorded + lost >= published > 0, (goal_id, recorded, lost, published)
        without_goal += run['goal_received'] == 'false'
    late = sum(mcap_io.json_field(mcap_io.read_metadata(path)[mcap_io.OUTSIDE_RECORD],
                                  'reasons').get(f'goal: {LATE}', 0)
               for path in output.glob('*_outside.mcap'))
    assert late == without_goal, (late, without_goal)

"""
Every goal heard, every run recorded: goals sent once, each from a fresh process.

Real nodes as processes over DDS (reach_server, simulator, recorder), and
goals sent the ways a user sends them from the command line:

- ``twolink_reach send`` from a new process each time (the package's
  client: it waits for the server and every recorder, publishes once, keeps
  the goal until every reader has it);
- a stand-in for ``ros2 topic pub --once`` (test/ros2_topic_pub.py) with
  the options the docs give.

The harder ways (a plain client, a burst, 1 kHz) are in test_delivery_load.py,
which shares the helpers here. A run file is complete when it holds the
goal, the verdict, the trajectory, "moving" and "done", the result and every
joint state the simulator published during the motion
(ros_harness.run_problems).
"""

import json
from pathlib import Path
import subprocess
import sys
import time

import pytest
from ros_harness import (BIN, ensure_rclpy, Listener, node_command, NodeProcess, ROOT,
                         run_problems)
from twolink_reach_ros.control.topics import (GOAL_TOPIC, RESULT_TOPIC, role_of, STATUS_TOPIC,
                                              TRAJECTORY_TOPIC, VERDICT_TOPIC)
from twolink_reach_ros.recording import mcap_io

pytestmark = pytest.mark.ros

PARAMS = ROOT / 'config' / 'params.yaml'        # joint 2 relative, as a user's arm
TARGETS = [(0.3, 0.1), (0.0, 0.0)]              # there and back: every goal moves


def goal_files(directory):
    """Return {goal id: [paths]} of the run files in ``directory`` (probes left out)."""
    found = {}
    for path in sorted(Path(directory).glob('*_goal-*.mcap')):
        goal_id = mcap_io.RUN_FILE_PATTERN.match(path.name).group('goal')
        if not goal_id.startswith('probe'):
            found.setdefault(goal_id, []).append(path)
    return found


class Nodes:
    """reach_server, simulator and recorder (and more) as processes, stopped like Ctrl-C."""

    def __init__(self, output_dir, server=(), simulator=('real_time_factor:=0.0',),
                 recorder=(), visualizer=False):
        self.output_dir = Path(output_dir)
        self.processes = [
            NodeProcess(node_command('reach_server', *server, params_file=PARAMS)),
            NodeProcess(node_command('simulator', *simulator, params_file=PARAMS)),
            NodeProcess(node_command('recorder', f'output_dir:={self.output_dir}', *recorder,
                                     params_file=PARAMS))]
        if visualizer:
            self.processes.append(NodeProcess(node_command('visualizer', params_file=PARAMS)))

    def wait_until_recording(self, listener):
        """Wait until the nodes serve and the recorder records (a probe, recorded whole)."""
        listener.wait_for_system(recorder_dir=self.output_dir)

    def stop(self):
        codes = NodeProcess.stop_all(self.processes)
        assert codes == [0] * len(codes), '\n'.join(p.output() for p in self.processes)

    def output(self):
        return '\n'.join(p.output() for p in self.processes)


def wait_for_files(directory, ids, timeout=20.0):
    """Wait until every goal of ``ids`` has a closed run file; return {id: path}."""
    deadline = time.monotonic() + timeout
    closed = {}
    while True:
        files = goal_files(directory)
        for goal_id in ids:
            if goal_id in closed:               # checked once: a closed file stays closed
                continue
            for path in files.get(goal_id, []):
                try:
                    mcap_io.check_file(path)
                    closed[goal_id] = path
                except mcap_io.McapFileError:
                    pass
        if len(closed) == len(ids) or time.monotonic() > deadline:
            return closed
        time.sleep(0.2)


def complete_files(output_dir, files):
    """
    Return (how many of ``files`` are complete, how many files of the directory are not readable).

    Complete: the goal, its verdict and result and, with a trajectory, two
    statuses ("moving" and its end), each exactly once.
    """
    whole = 0
    for path in files.values():
        counts = {role_of(t): info.count for t, info in mcap_io.read_topics(path).items()}
        need = {GOAL_TOPIC: 1, VERDICT_TOPIC: 1, RESULT_TOPIC: 1}
        if counts.get(TRAJECTORY_TOPIC):
            need.update({TRAJECTORY_TOPIC: 1, STATUS_TOPIC: 2})
        whole += all(counts.get(role) == n for role, n in need.items())
    unreadable = 0
    for path in Path(output_dir).glob('*.mcap'):
        try:
            mcap_io.check_file(path)
        except mcap_io.McapFileError:
            unreadable += 1
    return whole, unreadable


@pytest.fixture(scope='module')
def system(tmp_path_factory):
    """Run the nodes of the one-shot tests, recording into a directory of the module."""
    ensure_rclpy()
    output = tmp_path_factory.mktemp('runs')
    nodes = Nodes(output)
    listener = Listener('twolink_delivery_probe')
    try:
        nodes.wait_until_recording(listener)
        yield nodes, output
    finally:
        listener.close()
        nodes.stop()


@pytest.mark.parametrize('count', [3, pytest.param(20, marks=pytest.mark.load)])
def test_one_shot_sends_from_fresh_processes(system, count):
    """``count`` one-shot sends: 3 in make test, 20 in make test-load (issue 19's test)."""
    nodes, output = system
    ids = [f'once{count}-{i}' for i in range(count)]
    said = {}                   # goal id -> the send's stderr (a recorder found late, say)
    for i, goal_id in enumerate(ids):
        target = TARGETS[i % 2]
        done = subprocess.run(
            [str(BIN / 'twolink_reach'), 'send', *map(str, target), '--id', goal_id,
             '--params', str(PARAMS), '--wait', 'result', '--timeout', '20'],
            capture_output=True, text=True, timeout=60)
        assert done.returncode == 0, (goal_id, done.stdout, done.stderr)
        verdict, result = (json.loads(line) for line in done.stdout.splitlines())
        assert verdict['goal_id'] == goal_id and verdict['accepted'] and verdict['trajectory']
        assert verdict['target'] == list(target)
        assert result['goal_id'] == goal_id and result['outcome'] == 'succeeded'
        said[goal_id] = done.stderr
    files = wait_for_files(output, ids)
    missing = sorted(set(ids) - set(files))
    assert not missing, (missing, {i: said[i] for i in missing},
                         [line for line in nodes.output().splitlines()
                          if any(i in line for i in missing)][-40:])
    for goal_id, path in files.items():
        assert run_problems(path)[0] == [], (goal_id, path)
    assert all(len(paths) == 1 for goal_id, paths in goal_files(output).items()
               if goal_id in ids)


@pytest.mark.parametrize('count', [2, pytest.param(6, marks=pytest.mark.load)])
def test_ros2_topic_pub_once_with_the_documented_options(system, count):
    """``ros2 topic pub --once -w 2 --keep-alive 2``: the server and the recorder hear it."""
    _, output = system
    listener = Listener('twolink_delivery_listener')
    ids = [f'pub{count}-{i}' for i in range(count)]
    try:
        for i, goal_id in enumerate(ids):
            q = TARGETS[i % 2]
            values = (f'{{header: {{frame_id: {goal_id}}}, name: [joint1, joint2], '
                      f'position: [{q[0]}, {q[1]}]}}')
            done = subprocess.run(
                [sys.executable, str(Path(__file__).with_name('ros2_topic_pub.py')), '--once',
                 '-w', '2', '--keep-alive', '2', '/twolink/goal', 'sensor_msgs/msg/JointState',
                 values], capture_output=True, text=True, timeout=60)
            assert done.returncode == 0, done.stderr
            result = listener.result_of(goal_id, timeout=20.0)
            assert result['outcome'] == 'succeeded'
            assert listener.verdict_of(goal_id)['accepted']
    finally:
        listener.close()
    files = wait_for_files(output, ids)
    assert sorted(files) == sorted(ids)
    for path in files.values():
        assert run_problems(path)[0] == []


def test_send_wait_recorded_prints_its_own_run_file_each_time_an_id_is_sent(system):
    """
    The same ``--id`` twice to one recorder: each send prints its own run's file.

    The recorder's announcements are transient local: the second send's
    client gets the first run's announcement too, and must not take it for
    its own. A client that comes after both runs still gets the last one.
    """
    nodes, output = system
    paths = []
    for target in TARGETS:
        done = subprocess.run(
            [str(BIN / 'twolink_reach'), 'send', *map(str, target), '--id', 'twice',
             '--params', str(PARAMS), '--wait', 'recorded', '--timeout', '20'],
            capture_output=True, text=True, timeout=60)
        assert done.returncode == 0, (done.stdout, done.stderr)
        verdict, result, recorded = (json.loads(line) for line in done.stdout.splitlines())
        assert verdict['goal_id'] == result['goal_id'] == recorded['goal_id'] == 'twice'
        assert (recorded['kind'], recorded['outcome'], recorded['error'],
                recorded['recorder']) == ('goal', 'succeeded', None, '/recorder')
        path = Path(recorded['path'])
        mcap_io.check_file(path)                # closed when announced
        assert run_problems(path)[0] == [], path
        assert mcap_io.read_metadata(path)[mcap_io.RUN_RECORD]['goal_id'] == 'twice'
        paths.append(path)
    assert paths[0] != paths[1]
    assert sorted(goal_files(output)['twice']) == sorted(paths)
    listener = Listener('twolink_late_reader')
    try:
        record, = listener.client.recorded('twice', timeout=20)
        assert record.path == str(paths[1])
    finally:
        listener.close()

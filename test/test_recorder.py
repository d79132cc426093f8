"""
The recorder and replay as real processes, fed by a fake system over DDS.

The test process publishes realistic goals, verdicts, trajectories, joint
states, statuses and clock on the real topics (small fake runs of about half
a second); the recorder runs as its console script. The files are read with
the independent ``rosbags`` reader and checked with ``pymcap-cli doctor``.
"""

import json
import os
from pathlib import Path
import subprocess
import time

import pytest
from rclpy.node import Node
from ros_harness import BIN, ensure_rclpy, Listener, node_command, NodeProcess
from rosbags.highlevel import AnyReader
from rosgraph_msgs.msg import Clock
from sensor_msgs.msg import JointState
from std_msgs.msg import String
from test_mcap_io import doctor_problems, PARAMETERS, write_run
from trajectory_msgs.msg import JointTrajectory, JointTrajectoryPoint
from twolink_reach_ros import mcap_io, ros_common
from twolink_reach_ros.recorder import SUBSCRIPTIONS
from twolink_reach_ros.topics import role_of

TOPICS = SUBSCRIPTIONS       # the fake system publishes what the recorder subscribes to
NAMES = ['joint1', 'joint2']
ENV = dict(os.environ, RCUTILS_LOGGING_BUFFERED_STREAM='0')


class FakeSystem(Node):
    """Publishes what reach_server and simulator would, on the real topics."""

    def __init__(self):
        super().__init__('twolink_fake_system')
        self.publishers_ = {topic: self.create_publisher(cls, topic, qos)
                            for topic, (cls, qos) in TOPICS.items()}
        self.sim_ns = 0

    def wait_for_recorder(self, count=1, timeout=20.0):
        """
        Wait until the recorder's subscriptions match, and then for its side of discovery.

        A publisher sees a subscription before the subscription knows the
        publisher; what is published in between never arrives.
        """
        deadline = time.monotonic() + timeout
        while any(p.get_subscription_count() < count for p in self.publishers_.values()):
            assert time.monotonic() < deadline, 'the recorder did not subscribe'
            time.sleep(0.02)
        time.sleep(2.0)

    def goal(self, frame_id, target=(0.5, 0.2)):
        msg = JointState()
        msg.header.frame_id = frame_id
        msg.name = NAMES
        msg.position = [float(x) for x in target]
        self.publishers_[ros_common.GOAL_TOPIC].publish(msg)

    def verdict(self, goal_id, trajectory=True, accepted=True, target=(0.5, 0.2)):
        payload = {'goal_id': goal_id, 'accepted': accepted,
                   'error': None if accepted else 'outside the reachable domain',
                   'reachable': accepted, 'region': 'A' if accepted else None, 'T': 0.5,
                   'switching_times': [0.25], 'peak_velocity': [0.3, 0.2], 'violated': [],
                   'start': [0.0, 0.0], 'target': list(target), 'trajectory': trajectory}
        self.publishers_[ros_common.VERDICT_TOPIC].publish(String(data=json.dumps(payload)))
        if trajectory:
            msg = JointTrajectory()
            msg.header.frame_id = goal_id
            msg.joint_names = NAMES
            msg.points = [JointTrajectoryPoint(positions=[0.0, 0.0]),
                          JointTrajectoryPoint(positions=[float(x) for x in target])]
            self.publishers_[ros_common.TRAJECTORY_TOPIC].publish(msg)

    def status(self, goal_id, state):
        payload = {'goal_id': goal_id, 'state': state}
        if state == 'done':
            payload.update(final_position_error=[1e-4, -2e-4], final_velocity_error=[0.0, 1e-3])
        self.publishers_[ros_common.STATUS_TOPIC].publish(String(data=json.dumps(payload)))

    def states(self, count, velocity=(0.3, 0.2)):
        """``count`` joint states and clock messages at 100 Hz (sim time advances 10 ms)."""
        for _ in range(count):
            self.sim_ns += 10_000_000
            clock = Clock()
            clock.clock.sec, clock.clock.nanosec = divmod(self.sim_ns, 1_000_000_000)
            self.publishers_[ros_common.CLOCK_TOPIC].publish(clock)
            msg = JointState()
            msg.header.stamp = clock.clock
            msg.name = NAMES
            msg.position = [v * self.sim_ns * 1e-9 for v in velocity]
            msg.velocity = [float(v) for v in velocity]
            self.publishers_[ros_common.JOINT_STATES_TOPIC].publish(msg)
            time.sleep(0.01)

    def run(self, goal_id, frame_id=None, states=50, velocity=(0.3, 0.2)):
        """Publish a complete run: goal, verdict + trajectory, moving, states, done."""
        self.goal(goal_id if frame_id is None else frame_id)
        time.sleep(0.02)
        self.verdict(goal_id)
        self.status(goal_id, 'moving')
        self.states(states, velocity)
        self.status(goal_id, 'done')


@pytest.fixture(scope='module')
def system():
    ensure_rclpy()
    node = FakeSystem()
    yield node
    node.destroy_node()


@pytest.fixture
def start_recorder(tmp_path):
    processes = []

    def start(output_dir=None, *params):
        output_dir = tmp_path / 'runs' if output_dir is None else output_dir
        process = NodeProcess(node_command(
            'recorder', f'output_dir:={output_dir}', 'verdict_timeout:=1.0', 'close_delay:=0.3',
            *params), env=ENV)
        processes.append(process)
        return process
    yield start
    for process in processes:
        process.stop()


def wait_for_files(directory, count, timeout=10.0):
    """Wait until ``count`` complete (closed) MCAP files are in ``directory``."""
    deadline = time.monotonic() + timeout
    while True:
        files = sorted(Path(directory).glob('*.mcap')) if Path(directory).is_dir() else []
        complete = []
        for path in files:
            try:
                mcap_io.check_file(path)
                complete.append(path)
            except mcap_io.McapFileError:
                pass
        if len(complete) >= count or time.monotonic() > deadline:
            return complete
        time.sleep(0.05)


def read(path):
    """Return topic role -> list of decoded messages, read by rosbags."""
    result = {}
    with AnyReader([Path(path)]) as reader:
        for connection, _, raw in reader.messages():
            result.setdefault(role_of(connection.topic), []).append(
                reader.deserialize(raw, connection.msgtype))
    return result


def statuses(messages):
    return [json.loads(m.data) for m in messages.get(ros_common.STATUS_TOPIC, [])]


def test_one_run_one_file(system, start_recorder, tmp_path):
    start_recorder()
    system.wait_for_recorder()
    system.run('goal-1')
    files = wait_for_files(tmp_path / 'runs', 1)
    assert len(files) == 1
    match = mcap_io.RUN_FILE_PATTERN.match(files[0].name)
    assert match and match['goal'] == 'goal-1' and match['date'] == time.strftime('%Y%m%d')
    messages = read(files[0])
    assert {topic: len(m) for topic, m in messages.items()} == {
        ros_common.GOAL_TOPIC: 1, ros_common.VERDICT_TOPIC: 1, ros_common.TRAJECTORY_TOPIC: 1,
        ros_common.JOINT_STATES_TOPIC: 50, ros_common.STATUS_TOPIC: 2,
        ros_common.CLOCK_TOPIC: 50}
    assert list(messages[ros_common.GOAL_TOPIC][0].position) == [0.5, 0.2]
    assert json.loads(messages[ros_common.VERDICT_TOPIC][0].data)['goal_id'] == 'goal-1'
    assert messages[ros_common.TRAJECTORY_TOPIC][0].header.frame_id == 'goal-1'
    stamps = [m.clock.nanosec for m in messages[ros_common.CLOCK_TOPIC]]
    assert stamps == sorted(stamps) and len(set(stamps)) == 50
    assert [s['state'] for s in statuses(messages)] == ['moving', 'done']
    assert doctor_problems(files[0]) == []
    topics = mcap_io.read_topics(files[0])
    with AnyReader([files[0]]) as reader:
        for connection in reader.connections:
            assert topics[connection.topic].type_hash == reader.typestore.hash_rihs01(
                connection.msgtype)
            assert connection.ext.offered_qos_profiles[0].reliability.name == 'RELIABLE'
    summary = mcap_io.summarize(files[0])
    assert summary['goal_id'] == 'goal-1' and summary['done'] is True
    assert summary['peak_velocity'] == pytest.approx([0.3, 0.2])
    assert summary['limits'] == [PARAMETERS.max_velocity1, PARAMETERS.max_velocity2]
    assert summary['run']['end'] == 'done'


def test_server_made_ids_and_no_trajectory(system, start_recorder, tmp_path):
    start_recorder()
    system.wait_for_recorder()
    # two goals without ids queued; the server names them in goal order
    system.goal('', target=(0.1, 0.1))
    system.goal('', target=(0.2, 0.2))
    time.sleep(0.05)
    system.verdict('srv-1', target=(0.1, 0.1))
    system.verdict('srv-2', trajectory=False, accepted=False, target=(0.2, 0.2))
    time.sleep(0.6)                     # past srv-2's close_delay
    system.status('srv-1', 'moving')
    system.states(20)
    system.status('srv-1', 'done')
    files = wait_for_files(tmp_path / 'runs', 2)
    by_goal = {mcap_io.RUN_FILE_PATTERN.match(f.name)['goal']: f for f in files}
    assert set(by_goal) == {'srv-1', 'srv-2'}
    first, second = read(by_goal['srv-1']), read(by_goal['srv-2'])
    assert list(first[ros_common.GOAL_TOPIC][0].position) == [0.1, 0.1]
    assert list(second[ros_common.GOAL_TOPIC][0].position) == [0.2, 0.2]
    # the run without a trajectory ended at its verdict: no motion in its file
    assert ros_common.JOINT_STATES_TOPIC not in second
    # only its own verdict: srv-1's belongs to srv-1's run
    assert [json.loads(v.data)['goal_id'] for v in second[ros_common.VERDICT_TOPIC]] == \
        ['srv-2']
    assert mcap_io.summarize(by_goal['srv-2'])['run']['end'] == 'verdict'
    assert len(first[ros_common.JOINT_STATES_TOPIC]) == 20


def test_overlapping_runs(system, start_recorder, tmp_path):
    start_recorder()
    system.wait_for_recorder()
    system.goal('A')
    time.sleep(0.02)
    system.verdict('A')
    system.status('A', 'moving')
    system.states(10, velocity=(0.3, 0.2))
    system.goal('B')                    # queued while A moves
    time.sleep(0.02)
    system.verdict('B')
    system.states(10, velocity=(0.3, 0.2))
    system.status('A', 'done')
    time.sleep(0.6)                     # past A's close_delay
    system.status('B', 'moving')
    system.states(15, velocity=(0.1, 0.05))
    system.status('B', 'done')
    files = wait_for_files(tmp_path / 'runs', 2)
    by_goal = {mcap_io.RUN_FILE_PATTERN.match(f.name)['goal']: f for f in files}
    assert set(by_goal) == {'A', 'B'}
    a, b = read(by_goal['A']), read(by_goal['B'])
    # A's run holds A's messages and the states of A's motion, not B's goal
    assert len(a[ros_common.JOINT_STATES_TOPIC]) == 20
    assert len(a[ros_common.GOAL_TOPIC]) == 1
    assert [s['goal_id'] for s in statuses(a)] == ['A', 'A']
    # B's run: its goal and verdict while A moved, then its own motion only
    assert len(b[ros_common.JOINT_STATES_TOPIC]) == 15
    assert [s['goal_id'] for s in statuses(b)] == ['B', 'B']
    assert json.loads(b[ros_common.VERDICT_TOPIC][0].data)['goal_id'] == 'B'
    assert mcap_io.summarize(by_goal['A'])['peak_velocity'] == pytest.approx([0.3, 0.2])
    assert mcap_io.summarize(by_goal['B'])['peak_velocity'] == pytest.approx([0.1, 0.05])


def test_goal_ids_are_sanitised(system, start_recorder, tmp_path):
    output = tmp_path / 'a' / 'b' / 'runs'
    start_recorder(output)
    system.wait_for_recorder()
    system.run('../../etc/x', states=5)
    system.run('/tmp/' + 'y' * 300, states=5)
    files = wait_for_files(output, 2)
    assert len(files) == 2
    assert all(f.parent == output for f in files)
    assert sorted(mcap_io.RUN_FILE_PATTERN.match(f.name)['goal'] for f in files) == [
        '_.._etc_x', '_tmp_' + 'y' * (mcap_io.MAX_GOAL_ID_LENGTH - 5)]
    assert [p for p in tmp_path.rglob('*') if p.name in ('etc', 'x')] == []
    assert {mcap_io.summarize(f)['goal_id'] for f in files} == {
        '../../etc/x', '/tmp/' + 'y' * 300}


def test_goal_without_verdict_is_flushed(system, start_recorder, tmp_path):
    recorder = start_recorder()
    system.wait_for_recorder()
    system.goal('')                     # no id, and no server answers
    system.goal('late')                 # an id of its own: its run goes on
    time.sleep(0.05)
    system.states(5)
    files = wait_for_files(tmp_path / 'runs', 1, timeout=5.0)
    assert [mcap_io.RUN_FILE_PATTERN.match(f.name)['goal'] for f in files] == ['unnamed-1']
    assert mcap_io.summarize(files[0])['run']['end'] == 'no-verdict'
    system.verdict('late')
    system.status('late', 'moving')
    system.states(5)
    system.status('late', 'done')
    files = wait_for_files(tmp_path / 'runs', 2, timeout=5.0)
    late = next(f for f in files if 'late' in f.name)
    # the states at rest went to the oldest waiting run (unnamed-1), the
    # states of its own motion to 'late'
    assert len(read(late)[ros_common.JOINT_STATES_TOPIC]) == 5
    assert recorder.process.poll() is None


def test_sigint_mid_run_leaves_readable_files(system, start_recorder, tmp_path):
    recorder = start_recorder()
    system.wait_for_recorder()
    system.goal('cut')
    time.sleep(0.02)
    system.verdict('cut')
    system.status('cut', 'moving')
    system.states(20)
    system.goal('queued')               # no verdict yet: only buffered
    time.sleep(0.3)
    assert wait_for_files(tmp_path / 'runs', 1, timeout=0.5) == []   # still open
    assert recorder.stop() == 0
    files = wait_for_files(tmp_path / 'runs', 2, timeout=1.0)
    by_goal = {mcap_io.RUN_FILE_PATTERN.match(f.name)['goal']: f for f in files}
    assert set(by_goal) == {'cut', 'queued'}
    cut = read(by_goal['cut'])
    assert len(cut[ros_common.JOINT_STATES_TOPIC]) == 20
    assert doctor_problems(by_goal['cut']) == []
    summary = mcap_io.summarize(by_goal['cut'])
    assert summary['run']['end'] == 'shutdown' and summary['done'] is False
    assert read(by_goal['queued'])[ros_common.GOAL_TOPIC][0].header.frame_id == 'queued'


def test_unwritable_output_dir_logs_and_keeps_running(system, start_recorder, tmp_path,
                                                      monkeypatch):
    monkeypatch.setenv('TMPDIR', str(tmp_path))            # the recorder's log goes there
    blocker = tmp_path / 'blocker'
    blocker.write_text('a file where a directory should be\n')
    output = blocker / 'runs'
    recorder = start_recorder(output)
    system.wait_for_recorder()
    system.run('lost', states=5)
    deadline = time.monotonic() + 10
    while 'run of goal lost not recorded' not in recorder.output():
        assert time.monotonic() < deadline, recorder.output()
        time.sleep(0.05)
    assert 'is not usable' in recorder.output()
    assert recorder.process.poll() is None
    blocker.unlink()                    # the directory can be made now
    system.run('kept', states=5)
    files = wait_for_files(output, 1)
    assert [mcap_io.RUN_FILE_PATTERN.match(f.name)['goal'] for f in files] == ['kept']


def test_replay_republishes_with_timing(tmp_path):
    ensure_rclpy()
    path = write_run(tmp_path / 'run.mcap', goal_id='again')
    listener = Listener('twolink_replay_listener')
    clocks = []
    listener.create_subscription(Clock, ros_common.CLOCK_TOPIC,
                                 lambda m: clocks.append(time.monotonic()),
                                 ros_common.STREAM_QOS)
    goals = []
    listener.create_subscription(JointState, ros_common.GOAL_TOPIC, goals.append,
                                 ros_common.EVENT_QOS)
    arrivals = []
    listener.create_subscription(JointState, ros_common.JOINT_STATES_TOPIC,
                                 lambda m: arrivals.append(time.monotonic()),
                                 ros_common.STREAM_QOS)
    try:
        result = subprocess.run([str(BIN / 'replay'), str(path), '--rate', '2', '--delay', '1'],
                                capture_output=True, text=True, timeout=30, env=ENV)
        assert result.returncode == 0, result.stderr
        assert 'replayed 105 messages' in result.stdout
        listener.wait_for(lambda: len(listener.joint_states) == 50 and
                          len(listener.statuses) == 2, timeout=5, what='replayed messages')
        assert [v['goal_id'] for v in listener.verdicts] == ['again']
        assert [g.header.frame_id for g in goals] == ['again']
        assert [s['state'] for s in listener.statuses] == ['moving', 'done']
        assert listener.trajectories[0].header.frame_id == 'again'
        assert [m.position[0] for m in listener.joint_states] == pytest.approx(
            [0.3 * i * 0.01 for i in range(50)])
        assert len(clocks) == 50
        # 49 steps of 10 ms recorded, replayed twice as fast: about 0.245 s
        assert 0.15 < arrivals[-1] - arrivals[0] < 0.6
    finally:
        listener.close()


def test_replay_of_a_bad_file_needs_no_ros(tmp_path):
    path = tmp_path / 'bad.mcap'
    path.write_bytes(b'')
    result = subprocess.run([str(BIN / 'replay'), str(path)], capture_output=True, text=True,
                            timeout=30, env=dict(ENV, ROS_DOMAIN_ID='not a number'))
    assert result.returncode == 1
    assert result.stderr.strip() == f'replay: error: {path}: empty file, not an MCAP recording'


def test_replayed_run_is_recorded_byte_for_byte(start_recorder, tmp_path):
    original = write_run(tmp_path / 'original.mcap', goal_id='twice')
    first = start_recorder()            # replay waits for its subscriptions
    result = subprocess.run([str(BIN / 'replay'), str(original), '--rate', '4', '--delay', '0.5'],
                            capture_output=True, text=True, timeout=30, env=ENV)
    assert result.returncode == 0, result.stderr
    files = wait_for_files(tmp_path / 'runs', 1)
    assert len(files) == 1 and '_goal-twice' in files[0].name
    # DDS pads each payload with zeros to a multiple of 4 bytes (rosbags does not)
    before = [(m.topic, m.data + bytes(-len(m.data) % 4))
              for m in mcap_io.read_messages(original, decode=False)]
    after = [(m.topic, m.data) for m in mcap_io.read_messages(files[0], decode=False)]
    assert sorted(after) == sorted(before)
    assert first.stop() == 0
    again = tmp_path / 'again'          # a recorded file replays byte for byte
    start_recorder(again)
    result = subprocess.run([str(BIN / 'replay'), str(files[0]), '--rate', '4', '--delay', '0.5'],
                            capture_output=True, text=True, timeout=30, env=ENV)
    assert result.returncode == 0, result.stderr
    second = wait_for_files(again, 1)
    assert len(second) == 1
    assert sorted((m.topic, m.data) for m in mcap_io.read_messages(
        second[0], decode=False)) == sorted(after)


def test_killed_recorder_keeps_earlier_runs_and_the_rest_is_recoverable(
        system, start_recorder, tmp_path):
    recorder = start_recorder(None, 'chunk_size:=4096')
    system.wait_for_recorder()
    system.run('before-kill', states=20)
    assert len(wait_for_files(tmp_path / 'runs', 1)) == 1
    system.goal('killed')
    time.sleep(0.02)
    system.verdict('killed')
    system.status('killed', 'moving')
    system.states(150)                      # several 4 KiB chunks
    time.sleep(0.5)
    recorder.process.kill()                 # SIGKILL: no chance to close the file
    recorder.process.wait(10)
    files = sorted((tmp_path / 'runs').glob('*.mcap'))
    assert len(files) == 2
    earlier = next(f for f in files if 'before-kill' in f.name)
    broken = next(f for f in files if '_goal-killed' in f.name)
    # the earlier run is intact
    mcap_io.check_file(earlier)
    assert len(read(earlier)[ros_common.JOINT_STATES_TOPIC]) >= 20
    assert doctor_problems(earlier) == []
    # the interrupted one has no footer; replay --recover makes a valid file of it
    with pytest.raises(mcap_io.McapFileError):
        mcap_io.check_file(broken)
    recovered = tmp_path / 'recovered.mcap'
    done = subprocess.run([str(BIN / 'replay'), str(broken), '--recover', str(recovered)],
                          capture_output=True, text=True, timeout=60)
    assert done.returncode == 0, done.stderr
    count = int(done.stdout.split()[1])
    messages = read(recovered)
    assert count == sum(len(v) for v in messages.values())
    assert len(messages[ros_common.GOAL_TOPIC]) == 1
    assert json.loads(messages[ros_common.VERDICT_TOPIC][0].data)['goal_id'] == 'killed'
    assert len(messages[ros_common.JOINT_STATES_TOPIC]) >= 50
    assert doctor_problems(recovered) == []
    # recovering again does not overwrite
    again = subprocess.run([str(BIN / 'replay'), str(broken), '--recover', str(recovered)],
                           capture_output=True, text=True, timeout=60)
    assert again.returncode == 1 and 'not overwritten' in again.stderr


@pytest.fixture
def small_filesystem(tmp_path):
    """Mount a 256 KiB tmpfs (root only): writing more fails with ENOSPC, a full disk."""
    if os.geteuid() != 0:
        pytest.skip('mounting a small file system needs root')
    mount = tmp_path / 'small'
    mount.mkdir()
    done = subprocess.run(['mount', '-t', 'tmpfs', '-o', 'size=256k', 'tmpfs', str(mount)],
                          capture_output=True, text=True)
    if done.returncode != 0:
        pytest.skip(f'cannot mount a tmpfs here: {done.stderr.strip()}')
    try:
        yield mount
    finally:
        subprocess.run(['umount', '-l', str(mount)], check=False)


def test_full_disk_is_logged_and_the_recorder_keeps_running(
        system, start_recorder, small_filesystem):
    recorder = start_recorder(small_filesystem, 'chunk_size:=8192')
    system.wait_for_recorder()
    system.goal('filler')
    time.sleep(0.02)
    system.verdict('filler')
    system.status('filler', 'moving')
    system.states(50)
    big = small_filesystem / 'ballast'
    try:
        with open(big, 'wb', buffering=0) as stream:     # fill the disk to the brim
            while True:
                stream.write(b'\0' * 4096)
    except OSError:
        pass
    system.states(300)
    system.status('filler', 'done')
    time.sleep(1.5)
    assert recorder.process.poll() is None, 'the recorder died on a full disk'
    log = recorder.output()
    assert 'failed' in log and ('No space left' in log or 'Errno 28' in log), log[-2000:]
    # with space again, the next run is recorded
    big.unlink()
    for path in small_filesystem.glob('*.mcap'):
        path.unlink()
    system.run('after-full', states=20)
    files = wait_for_files(small_filesystem, 1)
    assert [f for f in files if 'after-full' in f.name]

"""
The recorder and replay as real processes over DDS, fed by a test-side publisher.

One recorder runs for the whole module in the namespace /left (its output
directory is switched per test through the parameter service); the test
process publishes what reach_server and simulator would, in the same
namespace, with the arm's clock in the stamps. The files are read with the
independent ``rosbags`` reader and checked with ``pymcap-cli doctor``. The
kill test starts recorders of its own and SIGKILLs them during 8 runs (20 in
``make test-load``).
"""

import json
import os
from pathlib import Path
import random
import signal
import subprocess
import threading
import time

from mcap.reader import make_reader
import pytest
from rcl_interfaces.srv import GetParameters
from rclpy.executors import SingleThreadedExecutor
from rclpy.node import Node
from ros_harness import BIN, ensure_rclpy, get_parameter, Listener, node_command, NodeProcess
from ros_harness import PARAMS
from ros_harness import set_parameter
from rosbags.highlevel import AnyReader
from rosgraph_msgs.msg import Clock
from sensor_msgs.msg import JointState
from std_msgs.msg import String
from test_mcap_io import doctor_problems, PARAMETERS, write_run
from trajectory_msgs.msg import JointTrajectory, JointTrajectoryPoint
from twolink_reach_ros.apps import replay
from twolink_reach_ros.control.topics import (CLOCK_TOPIC, GOAL_TOPIC, JOINT_STATES_TOPIC,
                                              RESULT_TOPIC, role_of, STATUS_TOPIC,
                                              TRAJECTORY_TOPIC, VERDICT_TOPIC)
from twolink_reach_ros.core.records import ResultRecord, StatusRecord, VerdictRecord
from twolink_reach_ros.recording import mcap_io
from twolink_reach_ros.ros import ros_common
from twolink_reach_ros.ros.client import call, NoAnswer, NoService
from twolink_reach_ros.ros.recorder import SUBSCRIPTIONS

pytestmark = pytest.mark.ros

NAMESPACE = '/left'
NAMES = ['joint1', 'joint2']
ENV = dict(os.environ, RCUTILS_LOGGING_BUFFERED_STREAM='0')
CLOSE_DELAY = 0.3
STEP_NS = 10_000_000


class FakeArm(Node):
    """Publishes what reach_server and simulator would, in NAMESPACE; spins in a thread."""

    def __init__(self):
        super().__init__('twolink_fake_arm', namespace=NAMESPACE)
        self.pubs = {role: self.create_publisher(cls, role, qos)
                     for role, (cls, qos) in SUBSCRIPTIONS.items()}
        self.sim_ns = 5 * 10**9
        self.log = []                           # (wall time, goal id or None, role, key)
        self.statuses = []                      # what a real simulator says
        self.create_subscription(String, STATUS_TOPIC,
                                 lambda m: self.statuses.append(json.loads(m.data)),
                                 ros_common.EVENT_QOS)
        self.executor_ = SingleThreadedExecutor()
        self.executor_.add_node(self)
        self.running = True
        self.thread = threading.Thread(target=self._spin, daemon=True)
        self.thread.start()

    def _spin(self):
        while self.running:
            self.executor_.spin_once(timeout_sec=0.05)

    def close(self):
        self.running = False
        self.thread.join()
        self.executor_.shutdown()
        self.destroy_node()

    def publish(self, role, message, goal_id=None, key=None):
        self.log.append((time.time(), goal_id, role, key))
        self.pubs[role].publish(message)

    def goal(self, frame_id, target=(0.5, 0.2)):
        msg = JointState()
        msg.header.frame_id = frame_id
        msg.name = NAMES
        msg.position = [float(x) for x in target]
        self.publish(GOAL_TOPIC, msg, frame_id, 'goal')

    def verdict(self, goal_id, trajectory=True, stamp_ns=0):
        record = VerdictRecord(goal_id=goal_id, accepted=True, reachable=True, region='Phi1',
                               T=0.5, start=[0.0, 0.0], target=[0.5, 0.2],
                               trajectory=trajectory)
        self.publish(VERDICT_TOPIC, String(data=record.to_json()), goal_id, 'verdict')
        if trajectory:
            msg = JointTrajectory()
            msg.header.frame_id = goal_id
            msg.header.stamp.sec, msg.header.stamp.nanosec = divmod(stamp_ns, 10**9)
            msg.joint_names = NAMES
            msg.points = [JointTrajectoryPoint(positions=[0.0, 0.0]),
                          JointTrajectoryPoint(positions=[0.5, 0.2])]
            self.publish(TRAJECTORY_TOPIC, msg, goal_id, 'trajectory')

    def status(self, goal_id, state, stamp_ns=None):
        record = StatusRecord(goal_id=goal_id, state=state,
                              stamp_ns=self.sim_ns if stamp_ns is None else stamp_ns)
        self.publish(STATUS_TOPIC, String(data=record.to_json()), goal_id, state)

    def result(self, goal_id, outcome='succeeded'):
        """Publish what the server answers every goal with at its end (the recorder waits)."""
        record = ResultRecord(goal_id=goal_id, outcome=outcome)
        self.publish(RESULT_TOPIC, String(data=record.to_json()), goal_id, 'result')

    def state(self, velocity, goal_id=None, stamp_ns=None):
        """One joint state and clock message stamped ``stamp_ns`` (default: the clock now)."""
        stamp_ns = self.sim_ns if stamp_ns is None else stamp_ns
        clock = Clock()
        clock.clock.sec, clock.clock.nanosec = divmod(stamp_ns, 10**9)
        msg = JointState()
        msg.header.stamp = clock.clock
        msg.name = NAMES
        msg.position = [v * stamp_ns * 1e-9 for v in velocity]
        msg.velocity = [float(v) for v in velocity]
        self.publish(CLOCK_TOPIC, clock, goal_id, stamp_ns)
        self.publish(JOINT_STATES_TOPIC, msg, goal_id, stamp_ns)

    def states(self, count, velocity=(0.3, 0.2), goal_id=None, period=0.005):
        """``count`` states, the arm's clock advancing 10 ms each; return their stamps."""
        stamps = []
        for _ in range(count):
            self.sim_ns += STEP_NS
            self.state(velocity, goal_id)
            stamps.append(self.sim_ns)
            time.sleep(period)
        return stamps

    def run(self, goal_id, states=30, velocity=(0.3, 0.2), period=0.005):
        """Publish a whole run: goal, verdict, trajectory, moving, states, done; return stamps."""
        self.goal(goal_id)
        time.sleep(0.01)
        self.verdict(goal_id)
        self.status(goal_id, 'moving')
        stamps = [self.sim_ns]
        self.state(velocity, goal_id)
        stamps += self.states(states, velocity, goal_id, period)
        self.status(goal_id, 'done')
        self.result(goal_id)
        return stamps


def answered(node, target, timeout=20.0):
    """
    Wait until ``target`` (a node) answers a parameter request from ``node``.

    A publisher sees a subscription before the subscription knows the
    publisher, and a SIGKILLed recorder's subscriptions stay matched for the
    20 s of its DDS lease: counting matched subscriptions proves nothing. An
    answered request does: the recorder then knows the test participant's
    writers, which were announced before the request's.
    """
    deadline = time.monotonic() + timeout
    client = node.create_client(GetParameters, f'{target}/get_parameters')
    try:
        while time.monotonic() < deadline:
            try:
                call(client, GetParameters.Request(names=['close_delay']), timeout=0.5)
                return
            except (NoService, NoAnswer):
                continue
        raise AssertionError(f'{target} never answered')
    finally:
        node.destroy_client(client)


@pytest.fixture(scope='module')
def arm():
    ensure_rclpy()
    node = FakeArm()
    yield node
    node.close()


@pytest.fixture(scope='module')
def recorder(arm, tmp_path_factory):
    """Run the module's recorder in NAMESPACE; yield (process, its node name)."""
    start = tmp_path_factory.mktemp('start')
    process = NodeProcess(node_command(
        'recorder', f'output_dir:={start}', 'verdict_timeout:=1.0',
        f'close_delay:={CLOSE_DELAY}', f'flush_period:={MODULE_FLUSH}',
        extra=()) + ['-r', f'__ns:={NAMESPACE}'], env=ENV)
    answered(arm, f'{NAMESPACE}/recorder')
    yield process, f'{NAMESPACE.strip("/")}/recorder'
    assert process.stop() == 0, process.output()[-3000:]


@pytest.fixture
def output(arm, recorder, tmp_path):
    """Point the module's recorder at a fresh directory; return it."""
    directory = tmp_path / 'runs'
    assert set_parameter(arm, recorder[1], 'output_dir', str(directory)).successful
    return directory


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
        time.sleep(0.02)


def read(path):
    """Return topic role -> list of decoded messages, read by rosbags."""
    result = {}
    with AnyReader([Path(path)]) as reader:
        for connection, _, raw in reader.messages():
            result.setdefault(role_of(connection.topic), []).append(
                reader.deserialize(raw, connection.msgtype))
    return result


def stamps_of(messages):
    return sorted(m.header.stamp.sec * 10**9 + m.header.stamp.nanosec
                  for m in messages.get(JOINT_STATES_TOPIC, []))


def goal_of(path):
    return mcap_io.RUN_FILE_PATTERN.match(Path(path).name)['goal']


def test_duplicate_ids_and_joint_states_by_stamp(arm, recorder, output):
    # 1. goal dup, its "moving" delayed behind half of its joint states (a busy recorder),
    #    "done" published before the last joint states (a fast simulator)
    arm.goal('dup')
    time.sleep(0.01)
    arm.verdict('dup')
    start = arm.sim_ns
    arm.state((0.3, 0.2))
    first = [start] + arm.states(15)
    arm.status('dup', 'moving', stamp_ns=start)
    end = arm.sim_ns + 15 * STEP_NS
    arm.status('dup', 'done', stamp_ns=end)
    arm.result('dup')
    done_sent = time.monotonic()
    first += arm.states(15)
    arm.states(10, velocity=(0.0, 0.0))                 # at rest after it: no run's
    # 2. the same id again, 0.5 s after its "done"
    time.sleep(0.5)
    second = arm.run('dup', states=20, velocity=(0.1, 0.05))
    # 3. a goal the server never answers, resent after the verdict timeout and answered
    arm.goal('again')
    time.sleep(1.3)
    third = arm.run('again', states=10)
    files = wait_for_files(output, 4, timeout=5.0)
    assert len(files) == 4, [f.name for f in files]
    by_start = {}
    for path in files:
        messages = read(path)
        by_start[(goal_of(path), bool(stamps_of(messages)) and stamps_of(messages)[0])] = \
            (path, messages)
    one_path, one = by_start[('dup', start)]
    two_path, two = by_start[('dup', second[0])]
    lost_path, lost = by_start[('again', False)]
    resent_path, resent = by_start[('again', third[0])]
    # each run holds its own goal, verdict, trajectory, statuses and the states of its motion
    assert stamps_of(one) == first and stamps_of(two) == second
    assert [json.loads(s.data)['state'] for s in one[STATUS_TOPIC]] == ['moving', 'done']
    assert [json.loads(s.data)['state'] for s in two[STATUS_TOPIC]] == ['moving', 'done']
    assert len(one[GOAL_TOPIC]) == len(two[GOAL_TOPIC]) == len(one[VERDICT_TOPIC]) == 1
    assert len(one[TRAJECTORY_TOPIC]) == len(two[TRAJECTORY_TOPIC]) == 1
    assert len(one[CLOCK_TOPIC]) == 31
    assert set(lost) == {GOAL_TOPIC} and stamps_of(resent) == third
    summary = replay.summarize(one_path)
    assert summary.peak_velocity == pytest.approx([0.3, 0.2]) and summary.joint_states == 31
    assert replay.summarize(two_path).peak_velocity == pytest.approx([0.1, 0.05])
    assert summary.run['end'] == 'done'
    assert replay.summarize(lost_path).run['end'] == 'no-verdict'
    # the resolved names are the channels; the first run was closed soon after its end
    assert set(mcap_io.read_topics(one_path)) == {f'{NAMESPACE}/{role}' for role in (
        GOAL_TOPIC, VERDICT_TOPIC, TRAJECTORY_TOPIC, STATUS_TOPIC, RESULT_TOPIC,
        JOINT_STATES_TOPIC, CLOCK_TOPIC)}
    closed = mcap_io.read_metadata(one_path)[mcap_io.RUN_RECORD]
    assert int(closed['end_stamp_ns']) == end
    assert one_path.stat().st_mtime - (time.time() - (time.monotonic() - done_sent)) < \
        CLOSE_DELAY + 0.5
    assert doctor_problems(one_path) == []
    with AnyReader([one_path]) as reader:
        for connection in reader.connections:
            assert mcap_io.read_topics(one_path)[connection.topic].type_hash == \
                reader.typestore.hash_rihs01(connection.msgtype)
            assert connection.ext.offered_qos_profiles[0].reliability.name == 'RELIABLE'


def test_parameters_over_the_service(arm, recorder, output):
    process, name = recorder
    log_start = len(process.output())
    for value in (-3.0, 'abc'):
        result = set_parameter(arm, name, 'close_delay', value)
        assert not result.successful and 'close_delay' in result.reason
    assert not set_parameter(arm, name, 'flush_period', 0.0).successful
    assert get_parameter(arm, name, 'close_delay') == CLOSE_DELAY
    try:
        # a long close_delay: a joint state stamped in the window 1 s after "done" is kept
        assert set_parameter(arm, name, 'close_delay', 2.0).successful
        stamps = arm.run('slow-close', states=5)
        time.sleep(1.0)
        arm.state((0.3, 0.2), stamp_ns=stamps[-1] - STEP_NS // 2)
        assert wait_for_files(output, 1, timeout=0.5) == []         # still open
        # a short one: the same 0.7 s late state arrives after the file was closed
        assert set_parameter(arm, name, 'close_delay', 0.2).successful
        long_id = 'fast-close-' + 'x' * 10_000
        quick = arm.run(long_id, states=5)
        time.sleep(0.7)
        arm.state((0.3, 0.2), stamp_ns=quick[-1] - STEP_NS // 2)
        files = wait_for_files(output, 2, timeout=3.0)
    finally:
        assert set_parameter(arm, name, 'close_delay', CLOSE_DELAY).successful
    by_goal = {goal_of(f)[:10]: read(f) for f in files}
    assert len(stamps_of(by_goal['slow-close'])) == 7
    assert stamps_of(by_goal['fast-close'])[-1] == quick[-1] and len(
        stamps_of(by_goal['fast-close'])) == 6
    log = process.output()[log_start:]
    assert 'parameter change refused (close_delay)' in log
    assert max(len(line) for line in log.splitlines()) < 400       # the 10 kB id shortened
    assert '(10011 chars)' in log
    start_up = process.output()[:log_start]
    assert f'from {NAMESPACE}/twolink/goal, {NAMESPACE}/twolink/verdict' in start_up
    assert f'{NAMESPACE}/joint_states' in start_up


def test_unwritable_output_dir_is_logged_and_the_recorder_goes_on(arm, recorder, tmp_path):
    process, name = recorder
    blocker = tmp_path / 'blocker'
    blocker.write_text('a file where a directory should be\n')
    output = blocker / 'runs'
    assert set_parameter(arm, name, 'output_dir', str(output)).successful
    log_start = len(process.output())
    arm.run('lost', states=3)
    deadline = time.monotonic() + 5
    while 'run of goal lost not recorded' not in process.output()[log_start:]:
        assert time.monotonic() < deadline, process.output()[log_start:]
        time.sleep(0.02)
    assert 'is not usable' in process.output()[log_start:]
    blocker.unlink()                    # the directory can be made now
    arm.run('kept', states=3)
    assert [goal_of(f) for f in wait_for_files(output, 1)] == ['kept']
    assert process.process.poll() is None


def test_a_changed_output_dir_is_judged_at_once(arm, recorder, tmp_path):
    """The log says at the change whether runs will be recorded, not only at the next run."""
    process, name = recorder
    blocker = tmp_path / 'blocker'
    blocker.write_text('a file where a directory should be\n')
    log_start = len(process.output())
    assert set_parameter(arm, name, 'output_dir', str(blocker)).successful
    assert set_parameter(arm, name, 'output_dir', str(tmp_path / 'fine')).successful
    deadline = time.monotonic() + 5
    while 'from now on' not in process.output()[log_start:]:
        assert time.monotonic() < deadline, process.output()[log_start:]
        time.sleep(0.02)
    log = process.output()[log_start:]
    assert (f'output_dir {blocker} is not usable: it is a file, not a directory; runs are '
            'not recorded until it is') in log
    assert f'recording runs to {tmp_path / "fine"} from now on' in log
    assert f'recording runs to {blocker}' not in log


def read_only_directory_command(directory, command):
    """Return ``command`` run with ``directory`` a read-only tmpfs (a mount namespace)."""
    if os.geteuid() != 0:
        pytest.skip('a read-only mount in a mount namespace needs root')
    probe = subprocess.run(['unshare', '-m', 'true'], capture_output=True, text=True)
    if probe.returncode != 0:
        pytest.skip(f'no mount namespace here: {probe.stderr.strip()}')
    directory.mkdir()
    return ['unshare', '-m', 'sh', '-c', 'mount -t tmpfs -o ro tmpfs "$0" && exec "$@"',
            str(directory), *command]


@pytest.mark.parametrize('case', ['a file', 'under a file', 'read-only', 'read-only, new'])
def test_an_unusable_output_dir_stops_the_recorder_at_start(tmp_path, case):
    """
    Nothing could be recorded: the recorder does not start (one line, exit code 2).

    Tests run as root, for whom every directory is writable: the read-only
    cases mount a read-only file system in a mount namespace of the recorder.
    """
    blocker = tmp_path / 'blocker'
    blocker.write_text('a file where a directory should be\n')
    read_only = tmp_path / 'read-only'
    directory, reason = {
        'a file': (blocker, 'it is a file, not a directory'),
        'under a file': (blocker / 'runs', 'Not a directory'),
        'read-only': (read_only, 'Read-only file system'),
        'read-only, new': (read_only / 'runs', 'Read-only file system'),
    }[case]
    command = node_command('recorder', f'output_dir:={directory}')
    if case.startswith('read-only'):
        command = read_only_directory_command(read_only, command)
    node = NodeProcess(command, env=ENV)
    code = node.process.wait(30)
    node.stop()
    output = node.output()
    lines = [line for line in output.splitlines() if line.strip()]
    assert code == 2, output
    assert len(lines) == 1 and lines[0].endswith(
        f'[recorder]: invalid parameters: output_dir {directory} is not usable: {reason}'), output
    assert 'recording runs to' not in output and not list(read_only.glob('**/*.mcap'))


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


def test_full_disk_is_logged_and_the_recorder_keeps_running(arm, recorder, small_filesystem):
    # (flaky before: started right after a SIGKILLed recorder, whose subscriptions stay
    # matched for 20 s, the test published before the new recorder had discovered it)
    process, name = recorder
    assert set_parameter(arm, name, 'output_dir', str(small_filesystem)).successful
    log_start = len(process.output())
    arm.goal('filler')
    time.sleep(0.01)
    arm.verdict('filler')
    arm.status('filler', 'moving')
    arm.states(20)
    deadline = time.monotonic() + 5
    while 'recording goal filler' not in process.output()[log_start:]:
        assert time.monotonic() < deadline, process.output()[log_start:]
        time.sleep(0.02)
    big = small_filesystem / 'ballast'
    try:
        with open(big, 'wb', buffering=0) as stream:     # fill the disk to the brim
            while True:
                stream.write(b'\0' * 4096)
    except OSError:
        pass
    arm.states(200, period=0.002)           # more than the last page of the file holds
    arm.status('filler', 'done')
    deadline = time.monotonic() + 5
    while 'failed' not in process.output()[log_start:]:
        assert time.monotonic() < deadline, process.output()[log_start:]
        time.sleep(0.02)
    log = process.output()[log_start:]
    assert 'No space left' in log or 'Errno 28' in log, log[-2000:]
    assert process.process.poll() is None, 'the recorder died on a full disk'
    # with space again, the next run is recorded
    time.sleep(CLOSE_DELAY + 0.2)
    big.unlink()
    for path in small_filesystem.glob('*.mcap'):
        path.unlink()
    arm.run('after-full', states=10)
    files = wait_for_files(small_filesystem, 1)
    assert [goal_of(f) for f in files] == ['after-full']


# -- a killed recorder loses at most flush_period ------------------------------------

KILLED = 3                  # recorders SIGKILLed at random instants during the runs
KILL_CLOSE = 1.0            # their close_delay [s]
RUN_STATES = 30
MODULE_FLUSH = 0.5          # flush_period of the module's recorder [s]


def recovered_keys(path):
    """Return what a run file holds: {(role, stamp, state or role)}."""
    keys = set()
    for role, messages in read(path).items():
        for m in messages:
            if role == JOINT_STATES_TOPIC:
                keys.add((role, m.header.stamp.sec * 10**9 + m.header.stamp.nanosec))
            elif role == CLOCK_TOPIC:
                keys.add((role, m.clock.sec * 10**9 + m.clock.nanosec))
            elif role == STATUS_TOPIC:
                keys.add((role, json.loads(m.data)['state']))
            else:
                keys.add((role, role.split('/')[-1]))
    return keys


def raw_messages(path):
    """Return [(topic, log time, bytes)] of a file, read with the mcap reader (fast)."""
    with open(path, 'rb') as stream:
        return [(channel.topic, message.log_time, message.data)
                for _, channel, message in make_reader(stream).iter_messages()]


def check_prefix(held, published, context):
    """Per stream topic, a cut file holds the first messages of its run, without a hole."""
    for role in (JOINT_STATES_TOPIC, CLOCK_TOPIC):
        sent = [key for _, r, key in published if r == role]
        kept = sorted(key for r, key in held if r == role)
        assert kept == sent[:len(kept)], (context, role)
    if any(r in (JOINT_STATES_TOPIC, CLOCK_TOPIC) for r, _ in held):
        assert {(GOAL_TOPIC, 'goal'), (VERDICT_TOPIC, 'verdict')} <= held, context


@pytest.mark.parametrize('runs', [8, pytest.param(20, marks=pytest.mark.load)])
def test_sigkill_at_random_instants_during_the_runs(arm, recorder, output, tmp_path, runs):
    """
    What a SIGKILL at a random instant leaves, in two ways (``runs`` runs: 8, 20 in test-load).

    The bytes on disk at an instant are what a SIGKILL then leaves (the OS
    keeps what was written, the process's buffers are lost): copies of the
    module recorder's open file at random instants, checked against the log
    times of the complete file it writes later, show exactly that all it
    logged more than flush_period before is on disk. And real SIGKILLs of
    three recorders at random instants: the cut files are recovered, hold
    their runs from the start without a hole, the runs closed before are
    complete; a fourth gets Ctrl-C and records the motion under way whole.
    """
    rng = random.Random()
    name = recorder[1]
    assert set_parameter(arm, name, 'flush_period', MODULE_FLUSH).successful
    recorders = []
    for index in range(KILLED + 1):             # the last one gets Ctrl-C instead
        directory = tmp_path / f'rec{index}'
        recorders.append((NodeProcess(node_command(
            'recorder', f'output_dir:={directory}', 'flush_period:=0.3',
            f'close_delay:={KILL_CLOSE}', 'chunk_size:=1000000') + [
            '-r', f'__ns:={NAMESPACE}', '-r', f'__node:=recorder_{index}'], env=ENV),
            directory))
    # (run, after how many of its states) for each recorder, and for two copies a run
    plan = [(rng.randrange(runs), rng.randrange(RUN_STATES)) for _ in recorders]
    copies = {(run, step) for run in range(runs) for step in rng.sample(
        range(RUN_STATES), 2)}
    copied = []                                 # (wall time, run, bytes)
    stopped = {}
    try:
        for index in range(len(recorders)):
            answered(arm, f'{NAMESPACE}/recorder_{index}')
        for run in range(runs):
            goal_id = f'kill{runs}-{run}'
            arm.goal(goal_id)
            time.sleep(0.005)
            arm.verdict(goal_id)
            arm.sim_ns += STEP_NS               # a rest state's step: no shared boundary
            arm.status(goal_id, 'moving')
            arm.state((0.3, 0.2), goal_id)
            for step in range(RUN_STATES):
                for index, when in enumerate(plan):
                    if when == (run, step):
                        process = recorders[index][0].process
                        if index < KILLED:
                            process.kill()      # SIGKILL: no chance to close its file
                        else:
                            process.send_signal(2)
                        stopped[index] = (time.time(), run)
                if (run, step) in copies:
                    for path in output.glob(f'*_goal-{goal_id}.mcap'):
                        copied.append((time.time(), run, path.read_bytes()))
                arm.states(1, goal_id=goal_id)
            arm.status(goal_id, 'done')
            arm.result(goal_id)
            time.sleep(0.02)
        assert recorders[KILLED][0].process.wait(10) == 0    # Ctrl-C: a clean exit
    finally:
        for process, _ in recorders:
            process.stop()
        assert set_parameter(arm, name, 'flush_period', 0.5).successful
    # the copies: all logged more than flush_period before is on disk
    finals = {int(goal_of(f)[len(f'kill{runs}-'):]): f for f in wait_for_files(output, runs)}
    assert len(copied) > runs
    wholes = {run: raw_messages(path) for run, path in finals.items()}
    for number, (wall, run, data) in enumerate(copied):
        whole = wholes[run]
        cut = tmp_path / f'copy-{number}.mcap'
        cut.write_bytes(data)
        try:
            replay.recover(cut, tmp_path / f'copy-{number}-out.mcap')
            held = set(raw_messages(tmp_path / f'copy-{number}-out.mcap'))
        except mcap_io.McapFileError as error:     # copied as the file was made
            assert 'nothing to recover' in str(error)
            held = set()
        due = [m for m in whole if m[1] * 1e-9 < wall - MODULE_FLUSH]
        assert [m for m in due if m not in held] == [], (run, wall, len(due))
        assert held <= set(whole)
    # the real SIGKILLs and the Ctrl-C
    log = recorders[KILLED][0].output()         # what it knew at Ctrl-C, from its log
    before = log[:log.index('stopping once the motions under way are recorded')]
    known = {int(line.split(f'kill{runs}-')[1].split()[0]) for line in before.splitlines()
             if f'recording goal kill{runs}-' in line}
    for index, (process, directory) in enumerate(recorders):
        stop_time, stop_run = stopped[index]
        for path in sorted(directory.glob('*.mcap')):
            run = int(goal_of(path)[len(f'kill{runs}-'):])
            mine = [(wall, role, key) for wall, goal_id, role, key in arm.log
                    if goal_id == f'kill{runs}-{run}']
            try:
                mcap_io.check_file(path)
            except mcap_io.McapFileError:
                # cut by SIGKILL: its run was on, or within its close_delay
                done = [wall for wall, role, key in mine if key == 'done']
                assert index < KILLED and (not done or stop_time - done[0] < KILL_CLOSE + 0.5)
                out = tmp_path / f'recovered-{index}-{run}.mcap'
                try:
                    replay.recover(path, out)
                except mcap_io.McapFileError as error:     # killed as the file was made
                    assert 'nothing to recover' in str(error)
                    continue
                check_prefix(recovered_keys(out), mine, (index, run, stopped))
                continue
            # complete: a run before the kill, or one the Ctrl-C'd recorder knew (it
            # goes on until their motions are recorded): counted in the statistics
            assert run < stop_run or index == KILLED, (index, run)
            if index == KILLED and run not in known:
                assert replay.summarize(path).run['end'] in ('shutdown', 'done')
                continue
            counts = {role_of(t): info.count for t, info in mcap_io.read_topics(path).items()}
            assert counts == {GOAL_TOPIC: 1, VERDICT_TOPIC: 1, TRAJECTORY_TOPIC: 1,
                              STATUS_TOPIC: 2, RESULT_TOPIC: 1, JOINT_STATES_TOPIC: RUN_STATES + 1,
                              CLOCK_TOPIC: RUN_STATES + 1}, (index, run, counts)


def test_a_real_arm_at_real_time_factor_0(arm, recorder, output, tmp_path):
    # reach_server and simulator as they are, in the recorder's namespace; at
    # real_time_factor 0 the joint states of a motion come in a burst, mostly after "done"
    nodes = [NodeProcess(node_command(name, *args) + ['-r', f'__ns:={NAMESPACE}'])
             for name, args in (('reach_server', ()),
                                ('simulator', ('real_time_factor:=0.0',)))]
    # and a second recorder, stopped with Ctrl-C as soon as the motion is "done"
    stopped = tmp_path / 'stopped'
    second = NodeProcess(node_command('recorder', f'output_dir:={stopped}') + [
        '-r', f'__ns:={NAMESPACE}', '-r', '__node:=recorder_ctrl_c'], env=ENV)
    try:
        def moved(goal_id, timeout, directories=(output,)):
            deadline = time.monotonic() + timeout
            found = set()
            while time.monotonic() < deadline and len(found) < len(directories):
                for directory in directories:
                    for path in wait_for_files(directory, 1, timeout=0.1):
                        if goal_of(path) == goal_id and (
                                replay.summarize(path).outcome == 'succeeded'):
                            found.add(directory)
            return len(found) == len(directories)
        answered(arm, f'{NAMESPACE}/recorder_ctrl_c')
        for attempt in range(30):       # until the server answers and both recorders hear all
            arm.goal(f'probe-{attempt}', target=(0.0, 0.0))
            if moved(f'probe-{attempt}', 1.0, (output, stopped)) and any(
                    s['goal_id'] == f'probe-{attempt}' and s['state'] == 'done'
                    for s in list(arm.statuses)):      # and this listener hears the arm
                break
        else:
            raise AssertionError('no probe moved: ' + nodes[0].output()[-2000:])
        arm.goal('rtf0', target=(0.4, 0.5))
        deadline = time.monotonic() + 20
        while not any(s['goal_id'] == 'rtf0' and s['state'] == 'done' for s in arm.statuses):
            assert time.monotonic() < deadline, nodes[1].output()[-2000:]
            time.sleep(0.001)
        second.process.send_signal(2)           # its joint states are still on their way
        assert second.process.wait(10) == 0
        assert moved('rtf0', 20.0), nodes[0].output()[-2000:]
        for node in nodes:      # Ctrl-C twice: the second comes while the node shuts down
            node.process.send_signal(2)
            time.sleep(0.01)
            node.process.send_signal(2)
    finally:
        codes = [node.stop() for node in nodes]
        second.stop()
    assert codes == [0, 0]
    files = [next(output.glob('*_goal-rtf0.mcap')), next(stopped.glob('*_goal-rtf0.mcap'))]
    for path in files:
        messages = read(path)
        statuses = [json.loads(m.data) for m in messages[STATUS_TOPIC]]
        assert [s['state'] for s in statuses] == ['moving', 'done']
        start, end = statuses[0]['stamp_ns'], statuses[1]['stamp_ns']
        stamps = stamps_of(messages)
        assert stamps[0] == start and stamps[-1] == end, path
        # every state of the motion (its ends too), one each 10 ms of the arm's clock
        assert len(stamps) == len(set(stamps)) == statuses[1]['joint_states_published']
        assert all(0 < b - a <= STEP_NS + 1 for a, b in zip(stamps, stamps[1:]))
        summary = replay.summarize(path)
        assert summary.outcome == 'succeeded' and summary.joint_states == len(stamps)
        assert summary.within_limits is True
    assert 'stopping once the motions under way are recorded' in second.output()


# -- replay ------------------------------------------------------------------------


def test_replay_republishes_with_timing(tmp_path):
    ensure_rclpy()
    path = write_run(tmp_path / 'run.mcap', goal_id='again', log_step_ns=10_000_000)
    listener = Listener('twolink_replay_listener')
    clocks = []
    listener.create_subscription(Clock, ros_common.CLOCK_TOPIC,
                                 lambda m: clocks.append(time.monotonic()),
                                 ros_common.STREAM_QOS)
    goals = []
    listener.create_subscription(JointState, ros_common.GOAL_TOPIC, goals.append,
                                 ros_common.EVENT_QOS)
    # when replay wrote each joint state (DDS source time, ns): a busy machine can
    # delay this listener's callbacks and deliver a burst, but not move these
    written = []
    listener.create_subscription(JointState, ros_common.JOINT_STATES_TOPIC,
                                 lambda m, info: written.append(info['source_timestamp']),
                                 ros_common.STREAM_QOS)
    try:
        result = subprocess.run([str(BIN / 'replay'), str(path), '--rate', '4', '--delay', '1'],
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
        # 49 steps of 20 ms of log time between joint states, replayed 4 times as fast
        assert 0.15e9 < written[-1] - written[0] < 0.6e9
    finally:
        listener.close()


def test_replay_of_one_topic_named_without_its_leading_slash(tmp_path):
    ensure_rclpy()
    path = write_run(tmp_path / 'run.mcap', goal_id='only')
    listener = Listener('twolink_replay_topic_listener')
    goals = []
    listener.create_subscription(JointState, ros_common.GOAL_TOPIC, goals.append,
                                 ros_common.EVENT_QOS)
    try:
        result = subprocess.run([str(BIN / 'replay'), str(path), '--topic', 'twolink/goal',
                                 '--delay', '0.5'],
                                capture_output=True, text=True, timeout=30, env=ENV)
        assert result.returncode == 0, result.stderr
        assert 'replayed 1 messages' in result.stdout
        listener.wait_for(lambda: goals, timeout=5, what='the goal')
        time.sleep(0.5)
        assert [g.header.frame_id for g in goals] == ['only']
        assert listener.verdicts == [] and listener.joint_states == []
    finally:
        listener.close()


def test_replay_of_a_bad_file_needs_no_ros(tmp_path):
    path = tmp_path / 'bad.mcap'
    path.write_bytes(b'')
    result = subprocess.run([str(BIN / 'replay'), str(path)], capture_output=True, text=True,
                            timeout=30, env=dict(ENV, ROS_DOMAIN_ID='not a number'))
    assert result.returncode == 1
    assert result.stderr.strip() == f'replay: error: {path}: empty file, not an MCAP recording'


def test_replayed_run_is_recorded_byte_for_byte(arm, recorder, output, tmp_path):
    original = write_run(tmp_path / 'original.mcap', goal_id='twice', namespace=NAMESPACE)
    result = subprocess.run([str(BIN / 'replay'), str(original), '--rate', '4', '--delay',
                             '0.5'], capture_output=True, text=True, timeout=30, env=ENV)
    assert result.returncode == 0, result.stderr
    files = wait_for_files(output, 1)
    assert len(files) == 1 and '_goal-twice' in files[0].name
    # DDS pads each payload with zeros to a multiple of 4 bytes (rosbags does not)
    before = [(m.topic, m.data + bytes(-len(m.data) % 4))
              for m in mcap_io.read_messages(original, decode=False)]
    after = [(m.topic, m.data) for m in mcap_io.read_messages(files[0], decode=False)]
    assert sorted(after) == sorted(before)
    assert replay.summarize(files[0]).peak_velocity == pytest.approx([0.3, 0.2])
    assert replay.summarize(files[0]).limits == (PARAMETERS.max_velocity1,
                                                 PARAMETERS.max_velocity2)


def test_a_second_ctrl_c_stops_the_recorder_at_its_next_tick(tmp_path, monkeypatch):
    # raised from the signal handler, the KeyboardInterrupt could cut a tick between the
    # router ending runs and the core closing their files (a 10 000-goal burst's
    # shutdown left 1665 files without summary): the handler only marks the stop, and
    # the node's next tick raises it
    from twolink_reach_ros.ros.recorder import Recorder
    ensure_rclpy()
    monkeypatch.chdir(tmp_path)
    previous = signal.getsignal(signal.SIGINT)
    node = Recorder(cli_args=['--ros-args', '--params-file', str(PARAMS)])
    try:
        os.kill(os.getpid(), signal.SIGINT)         # stop once the motions are recorded
        try:
            os.kill(os.getpid(), signal.SIGINT)     # at once: handled here, raises nothing
        except KeyboardInterrupt:
            pytest.fail('the second Ctrl-C raised where it came, not at a tick')
        assert node.stopping_since is not None and node.stop_now
        executor = SingleThreadedExecutor()
        executor.add_node(node)
        with pytest.raises(KeyboardInterrupt):
            deadline = time.monotonic() + 5.0
            while time.monotonic() < deadline:
                executor.spin_once(timeout_sec=0.1)
        executor.remove_node(node)
    finally:
        signal.signal(signal.SIGINT, previous)
        node.close()
        node.destroy_node()


def test_an_open_file_is_still_being_written_a_stopped_one_announced_a_killed_one_recovered(
        arm, tmp_path, capsys):
    """
    Two recorders of their own hold a run open (a goal, no verdict yet).

    While they run, replay says each file is still being written. One gets
    Ctrl-C: the run is closed ("shutdown") and announced on twolink/recorded
    to a client that waits for it, the file complete. The other is SIGKILLed:
    replay says its writer stopped before closing it, and --recover reads the
    goal back.
    """
    processes = {how: NodeProcess(node_command(
        'recorder', f'output_dir:={tmp_path / how}', 'verdict_timeout:=60.0') + [
        '-r', f'__ns:={NAMESPACE}', '-r', f'__node:=open_{how}'], env=ENV)
        for how in ('stopped', 'killed')}
    listener = Listener('twolink_open_file_listener', joint_states=False, namespace=NAMESPACE)
    client = listener.client
    try:
        for how in processes:
            answered(arm, f'{NAMESPACE}/open_{how}')
        arm.goal('open')
        deadline = time.monotonic() + 20
        paths = {}
        while len(paths) < 2 and time.monotonic() < deadline:
            paths = {how: path for how in processes
                     for path in (tmp_path / how).glob('*_goal-open.mcap')}
            time.sleep(0.05)
        assert len(paths) == 2
        while any(replay._unrecoverable(path) for path in paths.values()):
            assert time.monotonic() < deadline, 'the goal never reached the disk'
            time.sleep(0.05)                # (its chunk is written right after the header)
        for path in paths.values():
            assert replay.main(['--summary', str(path)]) == 1
            assert capsys.readouterr().err == (
                f'replay: error: {path}: still being written (the recorder has not closed '
                'it; try again or use --recover)\n')
        processes['stopped'].process.send_signal(signal.SIGINT)
        record, = client.recorded('open', timeout=20, recorders=[f'{NAMESPACE}/open_stopped'])
        assert (record.kind, record.end, record.messages, record.goal_received, record.error) \
            == ('goal', 'shutdown', 1, True, None)
        assert record.path == str(paths['stopped'].absolute())
        mcap_io.check_file(record.path)
        processes['killed'].process.kill()
        processes['killed'].process.wait(10)
        assert replay.main(['--summary', str(paths['killed'])]) == 1
        assert capsys.readouterr().err == (
            f'replay: error: {paths["killed"]}: truncated MCAP file (no footer): the writer '
            'was stopped before closing it\n')
        out = tmp_path / 'recovered.mcap'
        assert replay.main([str(paths['killed']), '--recover', str(out)]) == 0
        assert [m.topic for m in mcap_io.read_messages(out)] == [f'{NAMESPACE}/twolink/goal']
    finally:
        listener.close()
        assert processes['stopped'].stop() == 0
        processes['killed'].stop()

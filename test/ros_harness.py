"""
Start the package's nodes as real processes and listen to them over DDS.

Nothing here mocks ROS: the nodes are the console scripts of the installed
package, started as separate processes, and the test process is an ordinary
rclpy node that subscribes and publishes on the real topics.
"""

from contextlib import contextmanager
import itertools
import json
import os
from pathlib import Path
import signal
import subprocess
import sys
import threading
import time

from rcl_interfaces.msg import Parameter
from rcl_interfaces.srv import GetParameters, ListParameters, SetParametersAtomically
import rclpy
from rclpy.executors import SingleThreadedExecutor
from rclpy.node import Node
from sensor_msgs.msg import JointState
from std_msgs.msg import String
from trajectory_msgs.msg import JointTrajectory

from twolink_reach_ros.ros import ros_common
from twolink_reach_ros.ros.client import (call_service, NoAnswer, parameter_value,
                                          ReachClient, set_parameters)

ROOT = Path(__file__).resolve().parents[1]
#: The paper's arm in the paper's angles (joint2_angle absolute): the system tests reason
#: in phi; the joint convention is tested on its own (server core, simulator core,
#: the foreign arm).
PARAMS = ROOT / 'config' / 'paper_case_a.yaml'
BIN = Path(sys.executable).parent


def node_command(executable, *ros_args, params_file=PARAMS, extra=()):
    """Return the command line of a console script with ``--ros-args``."""
    command = [str(BIN / executable), *extra, '--ros-args']
    if params_file is not None:
        command += ['--params-file', str(params_file)]
    for arg in ros_args:
        command += ['-p', arg]
    return command


class NodeProcess:
    """A node running as a child process; stopped with SIGINT like Ctrl-C."""

    count = 0

    def __init__(self, command, env=None, cwd=None):
        self.command = command
        NodeProcess.count += 1
        self.log = open(Path(os.environ.get('TMPDIR', '/tmp')) /
                        f'twolink-{os.getpid()}-{NodeProcess.count}-{Path(command[0]).name}.log',
                        'w')
        self.process = subprocess.Popen(command, stdout=self.log, stderr=subprocess.STDOUT,
                                        env=env, cwd=cwd)

    def stop(self, timeout=10.0, signalled=False):
        """
        Send SIGINT (again after 2 s), wait, kill if needed; return the exit code.

        A SIGINT that arrives while Python and rclpy are still starting can be
        lost (the process then spins on), so a second one follows, as a user
        presses Ctrl-C twice. ``signalled``: the first one was sent already.
        """
        for wait in (2.0, timeout):
            if self.process.poll() is not None:
                break
            if not signalled:
                self.process.send_signal(signal.SIGINT)
            signalled = False
            try:
                self.process.wait(wait)
            except subprocess.TimeoutExpired:
                pass
        ros_common.kill_hung(self.process)      # its log then says where it hung
        self.log.close()
        if self.process.returncode in (1, -signal.SIGKILL) and self.left_hung():
            print(f'{Path(self.command[0]).name}: killed while Fast DDS destroyed its '
                  'participant (its work done; docs/design.md, known limits)', file=sys.stderr)
            return 0
        return self.process.returncode

    def left_hung(self):
        """Tell whether the node was ended in Fast DDS 2.14's participant destruction."""
        return ros_common.left_the_graph_hung(Path(self.log.name).read_text(errors='replace'))

    @staticmethod
    def stop_all(processes, timeout=10.0):
        """
        Stop processes together (SIGINT to each at once, as a terminal's Ctrl-C).

        Return their exit codes in order. One after another, each node's
        shutdown (1-2 s: closing files, leaving the graph) would add up.
        """
        for process in processes:
            if process.process.poll() is None:
                process.process.send_signal(signal.SIGINT)
        return [process.stop(timeout, signalled=True) for process in processes]

    def output(self):
        """Return what the process printed so far."""
        if not self.log.closed:
            self.log.flush()
        return Path(self.log.name).read_text()


def read_run(path):
    """
    Return {role: [...]} of a run file, read by the package's one reader (run_file).

    The verdict, statuses and result as JSON dicts, the joint states as their
    stamps (ns), the goal and trajectories as {goal_id, points}.
    """
    from twolink_reach_ros.recording.run_file import read_run as read_file
    run = read_file(path)
    found = {}
    if run.goal is not None:
        found['twolink/goal'] = [{'goal_id': run.goal.frame_id, 'points': 0}]
    if run.verdict is not None:
        found['twolink/verdict'] = [run.verdict.to_dict()]
    if run.trajectories:
        found['twolink/trajectory'] = [{'goal_id': t.goal_id, 'points': len(t.time)}
                                       for t in run.trajectories]
    if run.statuses:
        found['twolink/status'] = [s.to_dict() for s in run.statuses]
    if run.result is not None:
        found['twolink/result'] = [run.result.to_dict()]
    if run.joint_states:
        found['joint_states'] = [s.stamp_ns for s in run.joint_states]
    return found


def run_problems(path, motion=True, published=None, goal=True):
    """
    Return (what a run file lacks, joint states recorded, joint states published).

    Complete (an empty list): the goal message (unless ``goal`` is False), the
    verdict, the result, and for a ``motion`` a trajectory, "moving" and
    "done", and every joint state the simulator published during the motion
    (``published``, else its "done" status's joint_states_published), counted
    between the "moving" and the "done" stamps. The counts are 0 without a
    motion or without both statuses.
    """
    from twolink_reach_ros.recording.run_file import read_run as read_file
    run = read_file(path)
    missing = []
    if goal and run.goal is None:
        missing.append('the goal message')
    if run.verdict is None:
        missing.append('the verdict')
    if run.result is None:
        missing.append('the result')
    if not motion:
        return missing, 0, 0
    if not run.trajectories:
        missing.append('the trajectory')
    states = {s.state: s for s in run.statuses}
    if 'moving' not in states or 'done' not in states:
        return missing + ['the "moving" and "done" statuses'], 0, 0
    start, end = states['moving'].stamp_ns, states['done'].stamp_ns
    count = sum(1 for s in run.joint_states if start <= s.stamp_ns <= end)
    expected = states['done'].joint_states_published if published is None else published
    if count != expected:
        missing.append(f'joint states: {count} recorded of {expected} published')
    return missing, count, expected


def recorded(directory, goal_id, timeout=4.0):
    """
    Wait until the recorder has closed the run file of ``goal_id``: goal, verdict and status.

    The probe's statuses show that the recorder has discovered the simulator
    too (at 20 % loss its discovery can end after the server's).
    """
    deadline = time.monotonic() + timeout
    while time.monotonic() < deadline:
        for path in Path(directory).glob(f'*_goal-{goal_id}.mcap'):
            try:
                run = read_run(path)
                if (run.get('twolink/goal') and run.get('twolink/verdict')
                        and run.get('twolink/status')):
                    return True
            except Exception:  # noqa: B902 - still being written, or without a verdict
                pass
        time.sleep(0.2)
    return False


class Listener(Node):
    """A test-side node: publishes goals and records what the nodes publish."""

    def __init__(self, name='twolink_test_listener', joint_states=True, namespace=''):
        super().__init__(name, namespace=namespace)
        self.lock = threading.Lock()
        self.verdicts = []
        self.results = []
        self.trajectories = []
        self.statuses = []
        self.joint_states = []
        # goals go out through the package's own client (heard by the server and every
        # recorder, once each); its verdicts and results come back into the lists here
        self.client = ReachClient(self)
        self.sent_ids = self.client.sent
        self.goal_pub = self.client.goal_pub
        on_verdict = self._on(self.verdicts, json_payload=True)
        on_result = self._on(self.results, json_payload=True)
        self.client.hooks.append(lambda kind, record: (
            on_verdict if kind == 'verdict' else on_result)(String(data=record.to_json())))
        self.create_subscription(String, ros_common.STATUS_TOPIC,
                                 self._on(self.statuses, json_payload=True),
                                 ros_common.EVENT_QOS)
        self.create_subscription(JointTrajectory, ros_common.TRAJECTORY_TOPIC,
                                 self._on(self.trajectories), ros_common.EVENT_QOS)
        if joint_states:
            self.create_subscription(JointState, ros_common.JOINT_STATES_TOPIC,
                                     self._on(self.joint_states), ros_common.STREAM_QOS)
        self.executor_ = SingleThreadedExecutor()
        self.executor_.add_node(self)
        self.to_destroy = []        # (subscription, event): destroyed by the spin thread
        self.thread = threading.Thread(target=self._spin, daemon=True)
        self.running = True
        self.thread.start()

    def _spin(self):
        while self.running:
            self.executor_.spin_once(timeout_sec=0.05)
            with self.lock:
                pending, self.to_destroy = self.to_destroy, []
            for subscription, destroyed in pending:
                super().destroy_subscription(subscription)
                destroyed.set()

    def destroy_subscription(self, subscription):
        """
        Destroy ``subscription`` between two waits of the spin thread, and return then.

        Destroyed from another thread while the executor waits, rclpy raises
        InvalidHandle in the spin thread as it builds its next wait set, and
        that thread, ending, would take every later message of the test with it.
        """
        if not self.running or threading.current_thread() is self.thread:
            return super().destroy_subscription(subscription)
        destroyed = threading.Event()
        with self.lock:
            self.to_destroy.append((subscription, destroyed))
        assert destroyed.wait(10.0), 'the spin thread did not destroy the subscription'
        return True

    def _on(self, store, json_payload=False):
        def callback(msg):
            with self.lock:
                store.append(json.loads(msg.data) if json_payload else msg)
        return callback

    def send_goal(self, positions, names=('joint1', 'joint2'), goal_id='', timeout=20.0):
        """
        Publish a goal JointState, malformed ones too, through the package's client.

        A given id only once (verdicts are found by id); without an id the
        message goes out on the client's writer as it is (the server names it).
        """
        msg = JointState()
        msg.header.frame_id = goal_id
        msg.name = list(names)
        msg.position = [float(p) for p in positions]
        if goal_id:
            assert goal_id not in self.sent_ids, f'goal id {goal_id!r} sent twice'
            self.client.publish_message(msg, timeout)
        else:
            if not self.client._ready:
                self.client.wait_for_server(timeout)
            ros_common.publish_held(self.goal_pub, msg)

    def wait_for(self, predicate, timeout=20.0, what='condition'):
        """Wait until ``predicate()`` is true (checked under the lock)."""
        deadline = time.monotonic() + timeout
        while time.monotonic() < deadline:
            with self.lock:
                if predicate():
                    return
            time.sleep(0.01)
        raise AssertionError(f'timed out after {timeout} s waiting for {what}')

    def answers(self, goal_ids):
        """Return the goal ids of the verdicts and of the results of ``goal_ids`` heard."""
        wanted = set(goal_ids)
        with self.lock:
            return ([v['goal_id'] for v in self.verdicts if v['goal_id'] in wanted],
                    [r['goal_id'] for r in self.results if r['goal_id'] in wanted])

    def wait_for_subscribers(self, publisher, count=1, timeout=20.0):
        """Wait until ``publisher`` is matched by ``count`` subscriptions."""
        deadline = time.monotonic() + timeout
        while publisher.get_subscription_count() < count:
            if time.monotonic() > deadline:
                raise AssertionError('no subscriber matched the publisher')
            time.sleep(0.02)

    def wait_for_graph(self, topic, subscribers=0, publishers=0, timeout=20.0):
        """Wait until ``topic`` has at least that many subscribers and publishers."""
        deadline = time.monotonic() + timeout
        while (self.count_subscribers(topic) < subscribers
               or self.count_publishers(topic) < publishers):
            if time.monotonic() > deadline:
                raise AssertionError(f'{topic}: the nodes did not show up in {timeout} s')
            time.sleep(0.02)

    def wait_for_system(self, timeout=20.0, recorder_dir=None):
        """
        Wait until a reach_server and a simulator are up and connected.

        With ``recorder_dir``, also until the recorder writing there has
        recorded a probe goal with its goal message, verdict and status: it has
        discovered this listener's goal publisher, the server and the simulator.
        """
        # the server's goal subscription, and the recorder's (a recorder that starts
        # late, on a busy machine, would miss the probe's goal and the next one)
        self.wait_for_graph(ros_common.GOAL_TOPIC, subscribers=1 + (recorder_dir is not None),
                            publishers=1, timeout=timeout)
        self.wait_for_graph(ros_common.JOINT_STATES_TOPIC, subscribers=2, publishers=1,
                            timeout=timeout)
        self.wait_for_graph(ros_common.TRAJECTORY_TOPIC, subscribers=2, publishers=1,
                            timeout=timeout)
        self.wait_for_graph(ros_common.VERDICT_TOPIC, subscribers=1, publishers=1,
                            timeout=timeout)
        self.wait_for_graph(ros_common.STATUS_TOPIC, subscribers=2, publishers=1,
                            timeout=timeout)
        count = len(self.joint_states)
        self.wait_for(lambda: len(self.joint_states) > count + 2, timeout,
                      'joint states')
        goal_id = self.probe_server(timeout=timeout, recorder_dir=recorder_dir)
        self.wait_for(lambda: any(s['goal_id'] == goal_id and s['state'] == 'done'
                                  for s in self.statuses), timeout, 'probe done')
        time.sleep(0.5)                     # answers to lost-then-late probes

    def probe_server(self, names=('joint1', 'joint2'), timeout=20.0, recorder_dir=None):
        """
        Send goals to where the arm is until the server accepts one; return its id.

        The server has joint states once a goal to where the arm is (T = 0) is
        accepted; a goal sent before the server's side of discovery is done is
        lost or refused ("no joint state received yet"), so probe again (a new
        id each time) until one is accepted, and, with ``recorder_dir``, also
        recorded there.
        """
        deadline = time.monotonic() + timeout
        for attempt in itertools.count():
            goal_id = f'probe-{attempt}'
            if goal_id in self.sent_ids:            # probed before by this listener
                continue
            with self.lock:
                here = list(self.joint_states[-1].position)
            self.send_goal(here, names=names, goal_id=goal_id)
            try:
                record = self.verdict_of(goal_id, timeout=1.0)
            except AssertionError:
                record = None
            if record is not None and record['accepted'] and (
                    recorder_dir is None or recorded(recorder_dir, goal_id)):
                return goal_id
            if time.monotonic() > deadline:
                raise AssertionError(f'the server accepted no probe goal in {timeout} s'
                                     + (' that the recorder recorded' if recorder_dir else ''))
            time.sleep(0.2)

    def rest_position(self, timeout=20.0):
        """
        Return where the arm rests after every motion reported so far.

        The status and the joint states are separate topics: a fast simulator's
        "done" can overtake the joint states of the motion it ends, so wait for
        a joint state at rest that is not older than the latest "done".
        """
        found = []

        def settled():
            if not self.joint_states or (self.statuses
                                         and self.statuses[-1].get('state') == 'moving'):
                return False
            last = self.joint_states[-1]
            stamp = last.header.stamp.sec + 1e-9 * last.header.stamp.nanosec
            done = [s['stamp_ns'] * 1e-9 for s in self.statuses if s.get('state') == 'done']
            if done and stamp < done[-1] - 1e-6:
                return False
            found[:] = [tuple(last.position)]
            return max(map(abs, last.velocity)) < 1e-6
        self.wait_for(settled, timeout, 'the arm at rest after its last motion')
        return found[0]

    def verdict_of(self, goal_id, timeout=20.0):
        """Wait for the verdict of ``goal_id`` and return it."""
        found = []

        def arrived():
            found[:] = [v for v in self.verdicts if v.get('goal_id') == goal_id]
            return bool(found)
        self.wait_for(arrived, timeout, f'the verdict of {goal_id}')
        return found[0]

    def result_of(self, goal_id, timeout=20.0):
        """Wait for the result of ``goal_id`` and return it (exactly one must come)."""
        found = []

        def arrived():
            found[:] = [r for r in self.results if r.get('goal_id') == goal_id]
            return bool(found)
        self.wait_for(arrived, timeout, f'the result of {goal_id}')
        assert len(found) == 1, found
        return found[0]

    def close(self):
        """Stop spinning and destroy the node."""
        self.running = False
        self.thread.join()
        self.executor_.shutdown()
        self.destroy_node()


@contextmanager
def running_system(name, *server_args, simulator_args=('real_time_factor:=0.0',),
                   listener_class=None, params_file=PARAMS, recorder_dir=None):
    """
    Run reach_server and simulator as processes; yield a connected Listener.

    With ``recorder_dir`` a recorder runs too, writing there (the listener
    waits until it has recorded a probe).
    """
    ensure_rclpy()
    nodes = [NodeProcess(node_command('reach_server', *server_args, params_file=params_file)),
             NodeProcess(node_command('simulator', *simulator_args, params_file=params_file))]
    if recorder_dir is not None:
        nodes.append(NodeProcess(node_command('recorder', f'output_dir:={recorder_dir}',
                                              params_file=params_file)))
    listener = (listener_class or Listener)(name)
    # the nodes' process ids, by executable (a test may hold one up with SIGSTOP)
    listener.pids = {Path(node.command[0]).name: node.process.pid for node in nodes}
    try:
        listener.wait_for_system(recorder_dir=recorder_dir)
        yield listener
    finally:
        listener.close()
        codes = tuple(NodeProcess.stop_all(nodes))
        assert codes == (0,) * len(nodes), ''.join(node.output() for node in nodes)


def ensure_rclpy():
    """Initialise rclpy once in the test process."""
    if not rclpy.ok():
        rclpy.init()


def set_parameter(node, target_node, name, value):
    """Call ``/<target_node>/set_parameters`` like ``ros2 param set``; return the result."""
    return set_parameters(node, target_node, {name: value})[0]


def set_parameters_atomically(node, target_node, values):
    """Set several parameters in one atomic call; return the SetParametersResult."""
    request = SetParametersAtomically.Request(parameters=[
        Parameter(name=name, value=parameter_value(value)) for name, value in values.items()])
    return call_service(node, SetParametersAtomically,
                        f'/{target_node}/set_parameters_atomically', request).result


def call_again_unanswered(node, service_type, name, request):
    """
    Call a service that only reads; once more if its answer did not come.

    On a busy machine the node can answer before it has matched this
    client's response reader: Fast DDS waits 100 ms for it, then drops the
    response (the node logs "failed to send response (timeout): client will
    not receive response", rmw_response.cpp; ros2/rmw_fastrtps#704). By the
    second call the reader is matched.
    """
    try:
        return call_service(node, service_type, name, request)
    except NoAnswer:
        return call_service(node, service_type, name, request)


def get_parameter(node, target_node, name):
    """Call ``/<target_node>/get_parameters``; return the value as Python."""
    result = call_again_unanswered(node, GetParameters, f'/{target_node}/get_parameters',
                                   GetParameters.Request(names=[name]))
    return rclpy.parameter.parameter_value_to_python(result.values[0])


def list_parameters(node, target_node):
    """Call ``/<target_node>/list_parameters`` like ``ros2 param list``; return the names."""
    result = call_again_unanswered(node, ListParameters, f'/{target_node}/list_parameters',
                                   ListParameters.Request())
    return sorted(result.result.names)

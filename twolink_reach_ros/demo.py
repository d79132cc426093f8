"""
demo: the whole system on an embedded default, in under a minute.

Starts reach_server, simulator (as fast as possible) and recorder as separate
processes, sends the goals of ``config/demo_goals.yaml`` one after the other,
prints a table (goal, region, verdict, executed plan, the paper's minimum time
T*, the velocity-limited minimum time T_v, final error, file), and writes the
MCAP files and ``domain.png`` (the goals marked on R(M*)) into the output
directory. DDS stays on this machine: ROS_AUTOMATIC_DISCOVERY_RANGE is set to
LOCALHOST for this process and the nodes it starts.
"""

import argparse
import os
from pathlib import Path
import shutil
import signal
import subprocess
import sys
import threading
import time

from twolink_reach_ros.params import load_parameters, ParameterError
import yaml

EXECUTABLES = ('reach_server', 'simulator', 'recorder', 'visualizer')


def config_dir():
    """Return the config directory: the source tree's, else the installed share/."""
    source = Path(__file__).resolve().parents[1] / 'config'
    if (source / 'demo_goals.yaml').exists():
        return source
    try:
        from ament_index_python.packages import get_package_share_directory
        return Path(get_package_share_directory('twolink_reach_ros')) / 'config'
    except (ImportError, LookupError, OSError):
        return source


def executable(name):
    """Find a sibling program (in bin/ of a venv or lib/<pkg>/ of a workspace)."""
    here = Path(sys.argv[0]).resolve().parent / name
    if here.exists():
        return str(here)
    found = shutil.which(name)
    if found is None:
        raise FileNotFoundError(f'cannot find the executable {name}')
    return found


def read_goals(path):
    """Return [(goal id, (phi1, phi2))] from a demo goals file."""
    with open(path, encoding='utf-8') as stream:
        document = yaml.safe_load(stream)
    goals = []
    for entry in document['goals']:
        position = [float(x) for x in entry['position']]
        if len(position) != 2:
            raise ValueError(f'goal {entry.get("id")}: position needs 2 angles')
        goals.append((str(entry['id']), tuple(position)))
    return goals


def build_parser():
    config = config_dir()
    parser = argparse.ArgumentParser(prog='demo', description=__doc__.strip().splitlines()[0])
    parser.add_argument('--params', default=str(config / 'params.yaml'),
                        help='ROS 2 parameter file of the nodes')
    parser.add_argument('--goals', default=str(config / 'demo_goals.yaml'),
                        help='goals file (YAML: goals: [{id, position}])')
    parser.add_argument('--output-dir', default='runs', help='where MCAP files and '
                        'domain.png go')
    parser.add_argument('--timeout', type=float, default=20.0,
                        help='seconds to wait for each answer')
    return parser


class DemoClient:
    """The demo's own node: sends goals, waits for verdicts and "done" statuses."""

    def __init__(self):
        import json

        import rclpy
        from rclpy.executors import SingleThreadedExecutor
        from sensor_msgs.msg import JointState
        from std_msgs.msg import String

        from twolink_reach_ros import ros_common

        self.json = json
        self.rclpy = rclpy
        self.JointState = JointState
        self.ros_common = ros_common
        rclpy.init()
        self.node = rclpy.create_node('twolink_demo')
        self.lock = threading.Condition()
        self.verdicts = []
        self.statuses = []
        self.joint_states = 0
        self.goal_pub = self.node.create_publisher(JointState, ros_common.GOAL_TOPIC,
                                                   ros_common.EVENT_QOS)
        self.node.create_subscription(String, ros_common.VERDICT_TOPIC,
                                      lambda m: self._add(self.verdicts, m),
                                      ros_common.EVENT_QOS)
        self.node.create_subscription(String, ros_common.STATUS_TOPIC,
                                      lambda m: self._add(self.statuses, m),
                                      ros_common.EVENT_QOS)
        self.node.create_subscription(JointState, ros_common.JOINT_STATES_TOPIC,
                                      self._on_state, ros_common.STREAM_QOS)
        self.executor = SingleThreadedExecutor()
        self.executor.add_node(self.node)
        self.thread = threading.Thread(target=self.executor.spin, daemon=True)
        self.thread.start()

    def _add(self, store, msg):
        with self.lock:
            store.append(self.json.loads(msg.data))
            self.lock.notify_all()

    def _on_state(self, msg):
        with self.lock:
            self.joint_states += 1
            self.lock.notify_all()

    def wait(self, predicate, timeout, what):
        with self.lock:
            if not self.lock.wait_for(predicate, timeout):
                raise TimeoutError(f'no {what} within {timeout:g} s')

    def wait_for_nodes(self, timeout):
        """Wait until server, simulator and recorder are up and the server is serving."""
        topics = self.ros_common
        deadline = time.monotonic() + timeout
        while (self.node.count_subscribers(topics.GOAL_TOPIC) < 2
               or self.node.count_publishers(topics.VERDICT_TOPIC) < 1
               or self.node.count_subscribers(topics.JOINT_STATES_TOPIC) < 4):
            if time.monotonic() > deadline:
                raise TimeoutError('the nodes did not come up')
            time.sleep(0.05)
        self.wait(lambda: self.joint_states > 5, timeout, 'joint states')
        time.sleep(0.5)

    def send(self, goal_id, position, timeout):
        """Send one goal; return its verdict and, when it moved, its "done" status."""
        with self.lock:
            n = len(self.verdicts)
        msg = self.JointState()
        msg.header.frame_id = goal_id
        msg.name = ['joint1', 'joint2']
        msg.position = list(position)
        self.goal_pub.publish(msg)
        self.wait(lambda: len(self.verdicts) > n, timeout, f'verdict for {goal_id}')
        record = self.verdicts[n]
        status = None
        if record.get('trajectory'):
            def finished():
                return any(s.get('goal_id') == goal_id and s.get('state') == 'done'
                           for s in self.statuses)
            self.wait(finished, timeout, f'"done" of {goal_id}')
            status = next(s for s in self.statuses
                          if s.get('goal_id') == goal_id and s.get('state') == 'done')
        return record, status

    def close(self):
        self.executor.shutdown()
        self.node.destroy_node()
        self.rclpy.try_shutdown()


def start_nodes(params, output_dir):
    """Start the three nodes as processes; return them with their log files."""
    logs = Path(output_dir) / 'logs'
    logs.mkdir(parents=True, exist_ok=True)
    overrides = {'simulator': ['-p', 'real_time_factor:=0.0'],
                 'recorder': ['-p', f'output_dir:={Path(output_dir).resolve()}']}
    processes = []
    for name in EXECUTABLES:
        log = open(logs / f'{name}.log', 'w')
        command = [executable(name), '--ros-args', '--params-file', params,
                   *overrides.get(name, [])]
        processes.append((name, subprocess.Popen(command, stdout=log,
                                                 stderr=subprocess.STDOUT), log))
    return processes


def stop_nodes(processes):
    """
    Stop the nodes like Ctrl-C; return their exit codes by name.

    A SIGINT that reaches a node while it is still starting can be lost, so
    it is sent again every 2 s; after 15 s a node is killed.
    """
    deadline = time.monotonic() + 15.0
    while time.monotonic() < deadline:
        running = [p for _, p, _ in processes if p.poll() is None]
        if not running:
            break
        for process in running:
            process.send_signal(signal.SIGINT)
        for process in running:
            try:
                process.wait(max(0.0, min(2.0, deadline - time.monotonic())))
            except subprocess.TimeoutExpired:
                pass
    codes = {}
    for name, process, log in processes:
        if process.poll() is None:
            process.kill()
        codes[name] = process.wait()
        log.close()
    return codes


def _seconds(value):
    return f'{value:.3f}' if value is not None else '-'


def table(rows):
    """Format the result rows as a text table."""
    header = ('goal', 'region', 'verdict', 'executed', 'T* [s]', 'T_v [s]',
              'final error [rad]', 'file')
    lines = [header] + rows
    widths = [max(len(str(row[i])) for row in lines) for i in range(len(header))]
    text = ['  '.join(str(cell).ljust(w) for cell, w in zip(row, widths)) for row in lines]
    text.insert(1, '  '.join('-' * w for w in widths))
    return '\n'.join(text)


def split_ros_args(argv):
    """
    Split ``--ros-args`` off the command line, as the nodes take it.

    Returns (own arguments, the --params-file given after --ros-args or None).
    """
    argv = list(sys.argv[1:] if argv is None else argv)
    if '--ros-args' not in argv:
        return argv, None
    index = argv.index('--ros-args')
    own, ros = argv[:index], argv[index + 1:]
    params = None
    if '--params-file' in ros and ros.index('--params-file') + 1 < len(ros):
        params = ros[ros.index('--params-file') + 1]
    return own, params


def main(argv=None):
    own, ros_params = split_ros_args(argv)
    args = build_parser().parse_args(own)
    if ros_params is not None:
        args.params = ros_params
    os.environ['ROS_AUTOMATIC_DISCOVERY_RANGE'] = 'LOCALHOST'
    try:
        parameters = load_parameters(args.params)
        goals = read_goals(args.goals)
    except (ParameterError, OSError, ValueError, KeyError, TypeError) as error:
        print(f'demo: {error}', file=sys.stderr)
        return 2
    output_dir = Path(args.output_dir)
    output_dir.mkdir(parents=True, exist_ok=True)
    before = set(output_dir.glob('*.mcap'))
    started = time.monotonic()
    processes = start_nodes(args.params, output_dir)
    client = None
    results = []
    try:
        client = DemoClient()
        client.wait_for_nodes(args.timeout)
        for goal_id, position in goals:
            results.append((goal_id, position, *client.send(goal_id, position,
                                                            args.timeout)))
        time.sleep(1.0)     # let the recorder close the last run
    except (TimeoutError, FileNotFoundError) as error:
        print(f'demo: {error} (logs in {output_dir / "logs"})', file=sys.stderr)
        return 1
    except KeyboardInterrupt:
        return 130
    finally:
        if client is not None:
            client.close()
        codes = stop_nodes(processes)
    files = sorted(set(output_dir.glob('*.mcap')) - before)
    rows = []
    marks = []
    for goal_id, position, record, status in results:
        region = record.get('region') or '-'
        if not record.get('accepted'):
            answer = f'error: {record.get("error")}'
        elif record.get('reachable'):
            answer = 'in R(M*)'
        else:
            answer = 'outside: ' + ', '.join(record.get('violated') or [])
        error = max(status['final_position_error']) if status else None
        name = next((f.name for f in files if goal_id in f.name), '-')
        rows.append((goal_id, region, answer, record.get('plan') or '-',
                     _seconds(record.get('T')), _seconds(record.get('time_optimal_T')),
                     f'{error:.1e}' if error is not None else '-', name))
        if record.get('start') and record.get('target'):
            displacement = (record['target'][0] - record['start'][0],
                            record['target'][1] - record['start'][1])
            marks.append((goal_id, displacement, bool(record.get('reachable'))))
    print(table(rows))
    from twolink_reach_ros.pictures import draw_domain
    picture = draw_domain(parameters, output_dir / 'domain.png', goals=marks,
                          title='R(M*) with the demo goals (displacement from each start)')
    print(f'\n{len(files)} MCAP file(s) in {output_dir}/, picture {picture}')
    print(f'node exit codes: {codes}; {time.monotonic() - started:.1f} s')
    return 0 if all(code == 0 for code in codes.values()) else 1


if __name__ == '__main__':
    sys.exit(main())

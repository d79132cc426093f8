"""
demo: the whole system on an embedded default, in about half a minute.

Starts reach_server, simulator (as fast as possible), recorder and visualizer
as separate processes, sends the goals of ``config/demo_goals.yaml`` one
after the other, then, in real time, one goal preempted by another at 30 %
of its motion and one goal stopped by the stop service at 40 %. Prints a
table (goal, region, verdict, executed plan, the paper's minimum time T*,
the velocity-limited minimum time T_v, outcome, final error, file), and
writes the MCAP files, one picture of each recorded run beside it and
``domain.png`` (the goals marked on R(M*)) into the output directory. DDS
stays on this machine: ROS_AUTOMATIC_DISCOVERY_RANGE is set to LOCALHOST for
this process and the nodes it starts.
"""

import argparse
import math
import os
from pathlib import Path
import shutil
import signal
import subprocess
import sys
import time
from typing import Any, Callable, IO, Iterable, Sequence

from twolink_reach_ros.core.conventions import from_paper, to_paper
from twolink_reach_ros.core.params import load_parameters, ParameterError
from twolink_reach_ros.recording.recorder_core import output_dir_problem
import yaml

EXECUTABLES = ('reach_server', 'simulator', 'recorder', 'visualizer')

#: One goal of the demo: (goal id, its verdict, its result), the records as dicts.
Done = tuple[str, dict[str, Any], dict[str, Any]]
#: One node the demo started: (name, its process, its log file).
Started = tuple[str, 'subprocess.Popen[bytes]', IO[str]]


def config_dir() -> Path:
    """Return the config directory: the source tree's, else the installed share/."""
    source = Path(__file__).resolve().parents[2] / 'config'
    if (source / 'demo_goals.yaml').exists():
        return source
    try:
        from ament_index_python.packages import get_package_share_directory
        return Path(get_package_share_directory('twolink_reach_ros')) / 'config'
    except (ImportError, LookupError, OSError):
        return source


def executable(name: str) -> str:
    """Find a sibling program (in bin/ of a venv or lib/<pkg>/ of a workspace)."""
    here = Path(sys.argv[0]).resolve().parent / name
    if here.exists():
        return str(here)
    found = shutil.which(name)
    if found is None:
        raise FileNotFoundError(f'cannot find the executable {name}')
    return found


def read_goals(path: 'str | os.PathLike[str]') -> list[tuple[str, tuple[float, float]]]:
    """Return [(goal id, (phi1, phi2))], the paper's angles, from a demo goals file."""
    with open(path, encoding='utf-8') as stream:
        document = yaml.safe_load(stream)
    convention = document.get('joint2_angle', 'relative')
    goals = []
    for entry in document['goals']:
        position = [float(x) for x in entry['position']]
        if len(position) != 2:
            raise ValueError(f'goal {entry.get("id")}: position needs 2 angles')
        goals.append((str(entry['id']), to_paper(position, convention)))
    return goals


def build_parser() -> argparse.ArgumentParser:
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
    """
    The demo's side of the graph: the package's goal client, plus what the demo watches.

    Goals go through :class:`ReachClient` (heard by the server and the
    recorder, once each); the verdicts and results come back as dicts of
    their records, for the table.
    """

    def __init__(self, convention: str) -> None:
        # ROS message packages ship no annotations (no py.typed)
        from sensor_msgs.msg import JointState  # type: ignore[import-untyped, unused-ignore]

        from twolink_reach_ros.ros import ros_common
        from twolink_reach_ros.ros.client import ReachClient

        self.convention = convention
        self.client = ReachClient.create(name='twolink_demo')
        self.node = self.client.node
        self.lock = self.client.lock
        self.joint_states = 0
        self.node.create_subscription(JointState, ros_common.JOINT_STATES_TOPIC,
                                      self._on_state, ros_common.STREAM_QOS)

    def _on_state(self, msg: object) -> None:
        with self.lock:
            self.joint_states += 1
            self.lock.notify_all()

    def wait(self, predicate: Callable[[], bool], timeout: float, what: str) -> None:
        with self.lock:
            if not self.lock.wait_for(predicate, timeout):
                raise TimeoutError(f'no {what} within {timeout:g} s')

    def wait_for_nodes(self, timeout: float) -> None:
        """Wait until the server can hear this client and the simulator publishes."""
        from twolink_reach_ros.ros.client import NoServer
        try:
            self.client.wait_for_server(timeout)
        except NoServer as error:
            raise TimeoutError(str(error)) from None
        self.wait(lambda: self.joint_states > 5, timeout, 'joint states')

    @staticmethod
    def wait_for_recorder(log_path: 'str | os.PathLike[str]', timeout: float) -> None:
        """Wait until the recorder says that DDS matched a publisher to each of its topics."""
        from twolink_reach_ros.ros.recorder import ALL_MATCHED
        deadline = time.monotonic() + timeout
        while ALL_MATCHED not in Path(log_path).read_text():
            if time.monotonic() > deadline:
                raise TimeoutError(f'the recorder did not match every publisher ({log_path})')
            time.sleep(0.05)

    def verdict(self, goal_id: str) -> dict[str, Any] | None:
        """Return the verdict of ``goal_id`` as a dict, or None."""
        with self.lock:
            record = self.client.verdicts.get(goal_id)
        return None if record is None else record.to_dict()

    def send(self, goal_id: str, position: Sequence[float], timeout: float) -> dict[str, Any]:
        """Send one goal (paper's angles) and return its verdict as a dict."""
        from twolink_reach_ros.ros.client import ClientError
        try:
            record = self.client.send(from_paper(position, self.convention), goal_id, timeout)
        except ClientError as error:
            raise TimeoutError(str(error)) from None
        return record.to_dict()

    def send_moving(self, goal_id: str, position: Sequence[float], timeout: float
                    ) -> dict[str, Any]:
        """Send a goal that must move the arm; return its verdict (RuntimeError if refused)."""
        verdict = self.send(goal_id, position, timeout)
        if not verdict.get('trajectory') or verdict.get('planned_T') is None:
            raise RuntimeError(f'goal {goal_id} was not planned: {verdict.get("error")}')
        return verdict

    def result(self, goal_id: str, timeout: float) -> dict[str, Any]:
        """Wait for the result of ``goal_id`` and return it as a dict."""
        from twolink_reach_ros.ros.client import ClientError
        try:
            return self.client.result(goal_id, timeout).to_dict()
        except ClientError as error:
            raise TimeoutError(str(error)) from None

    def set_parameter(self, node: str, name: str, value: object) -> None:
        """Set a parameter of another node (as ``ros2 param set``); RuntimeError if refused."""
        from twolink_reach_ros.ros.client import set_parameters
        result = set_parameters(self.node, node, {name: value})[0]
        if not result.successful:
            raise RuntimeError(f'{node} refused {name}: {result.reason}')

    def stop(self) -> str:
        """Call the server's stop service; return its response message."""
        return self.client.stop()[1]

    def close(self) -> bool:
        """Leave the graph; False when that hung (the process then ends with os._exit)."""
        return self.client.close()


def start_nodes(params: str, output_dir: 'str | os.PathLike[str]') -> list[Started]:
    """Start the four nodes as processes; return them with their log files."""
    logs = Path(output_dir) / 'logs'
    logs.mkdir(parents=True, exist_ok=True)
    overrides = {'simulator': ['-p', 'real_time_factor:=0.0'],
                 'recorder': ['-p', f'output_dir:={Path(output_dir).resolve()}']}
    processes: list[Started] = []
    for name in EXECUTABLES:
        log = open(logs / f'{name}.log', 'w')
        command = [executable(name), '--ros-args', '--params-file', params,
                   *overrides.get(name, [])]
        processes.append((name, subprocess.Popen(command, stdout=log,
                                                 stderr=subprocess.STDOUT), log))
    return processes


def stop_nodes(processes: Sequence[Started]) -> dict[str, int]:
    """
    Stop the nodes like Ctrl-C; return their exit codes by name.

    A SIGINT that reaches a node while it is still starting can be lost, so
    it is sent again every 2 s; after 15 s a node is killed, after printing
    its threads' stacks to its log. A node ended in Fast DDS's participant
    destruction, its work done (:func:`ros_common.left_the_graph_hung`), is
    said so and counts as stopped cleanly (0), as in the tests' harness.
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
    from twolink_reach_ros.ros.ros_common import kill_hung, left_the_graph_hung
    codes = {}
    for name, process, log in processes:
        if process.poll() is None:
            print(f'demo: {name} did not stop in 15 s: killed (the stacks of its threads '
                  f'are at the end of {log.name})', file=sys.stderr)
            kill_hung(process)
        codes[name] = process.wait()
        log.close()
        if codes[name] in (1, -signal.SIGKILL) and left_the_graph_hung(
                Path(log.name).read_text(errors='replace')):
            print(f'demo: {name} hung leaving the DDS graph after its work was done '
                  "(Fast DDS 2.14's participant destruction; docs/design.md, known limits): "
                  'ended, a clean stop', file=sys.stderr)
            codes[name] = 0
    return codes


def _seconds(value: float | None) -> str:
    return f'{value:.3f}' if value is not None else '-'


def table(rows: Sequence[tuple[object, ...]]) -> str:
    """Format the result rows as a text table, its times named as docs/glossary.md does."""
    header = ('goal', 'region', 'verdict', 'executed', 'T [s]', 'T_v [s]', 'outcome',
              'final error [rad]', 'file')
    lines = [header, *rows]
    widths = [max(len(str(row[i])) for row in lines) for i in range(len(header))]
    text = ['  '.join(str(cell).ljust(w) for cell, w in zip(row, widths)) for row in lines]
    text.insert(1, '  '.join('-' * w for w in widths))
    text.append("T: under the torque limits alone (the paper's T* from rest, T_unconstrained "
                'from a moving state); T_v: under the velocity limits too (time_optimal_T)')
    return '\n'.join(text)


def params_file_of(argv: Iterable[str]) -> str | None:
    """Return the ``--params-file`` given after ``--ros-args``, or None."""
    argv = list(argv)
    if '--ros-args' not in argv:
        return None
    ros = argv[argv.index('--ros-args') + 1:]
    if '--params-file' in ros and ros.index('--params-file') + 1 < len(ros):
        return ros[ros.index('--params-file') + 1]
    return None


def run_goals(client: DemoClient, goals: Iterable[tuple[str, Sequence[float]]],
              timeout: float) -> list[Done]:
    """Run the goals one after the other; return (goal id, verdict, result) of each."""
    done = []
    for goal_id, position in goals:
        verdict = client.send(goal_id, position, timeout)
        done.append((goal_id, verdict, client.result(goal_id, timeout)))
    return done


def preempt_and_stop(client: DemoClient, timeout: float, last_target: Sequence[float]
                     ) -> tuple[list[Done], str]:
    """
    In real time: a goal preempted at 30 % of its motion, a goal stopped at 40 %.

    ``last_target`` is where the goals before left the arm (the message
    convention). Returns the (goal id, verdict, result) rows and the stop
    service's message.
    """
    client.set_parameter('simulator', 'real_time_factor', 1.0)
    time.sleep(0.5)             # joint states at the new pace before the first goal
    here = to_paper(last_target, client.convention)
    rows = []
    first = client.send_moving('to-be-preempted', (here[0] - 1.2, here[1] - 2.0), timeout)
    time.sleep(0.3 * first['planned_T'])
    second = client.send_moving('preempting', (here[0] - 0.4, here[1] + 1.0), timeout)
    rows.append(('to-be-preempted', first, client.result('to-be-preempted', timeout)))
    rows.append(('preempting', second, client.result('preempting', timeout + 20)))
    start = to_paper(second['target'], client.convention)
    third = client.send_moving('to-be-stopped', (start[0] + 1.0, start[1] - 1.5), timeout)
    time.sleep(0.4 * third['planned_T'])
    message = client.stop()
    rows.append(('to-be-stopped', third, client.result('to-be-stopped', timeout)))
    stop_id = message.split(':', 1)[0]          # "stop-N: stopping at ..."
    stop = client.result(stop_id, timeout)
    rows.append((stop_id, client.verdict(stop_id) or {'plan': 'stop'}, stop))
    return rows, message


def main(argv: Sequence[str] | None = None) -> int:
    from rclpy.utilities import remove_ros_args
    argv = list(sys.argv if argv is None else ['demo', *argv])
    parser = build_parser()
    try:
        own = remove_ros_args(argv)[1:]
    except Exception as error:  # noqa: B902 - rcl's RCLError on malformed ROS arguments
        parser.error(f'invalid ROS arguments: {str(error).splitlines()[0]}')
    args = parser.parse_args(own)
    if not math.isfinite(args.timeout) or args.timeout <= 0:
        parser.error(f'--timeout must be finite and positive, got {args.timeout!r}')
    args.params = params_file_of(argv) or args.params
    os.environ['ROS_AUTOMATIC_DISCOVERY_RANGE'] = 'LOCALHOST'
    try:
        parameters = load_parameters(args.params)
        convention = parameters.joint2_angle        # the file's, 'relative' when absent
        goals = read_goals(args.goals)
    except (ParameterError, OSError, ValueError, KeyError, TypeError) as error:
        print(f'demo: {error}', file=sys.stderr)
        return 2
    output_dir = Path(args.output_dir)
    problem = output_dir_problem(output_dir)        # creates it when missing
    if problem is not None:
        print(f'demo: --output-dir {output_dir} is not usable: {problem}', file=sys.stderr)
        return 2
    before = set(output_dir.glob('*.mcap'))
    started = time.monotonic()
    processes = start_nodes(args.params, output_dir)
    client = None
    try:
        client = DemoClient(convention)
        client.wait_for_nodes(args.timeout)
        client.wait_for_recorder(output_dir / 'logs' / 'recorder.log', args.timeout)
        results = run_goals(client, goals, args.timeout)
        more, stop_message = preempt_and_stop(client, args.timeout, results[-1][1]['target'])
        results += more
        time.sleep(1.0)     # let the recorder close the last run
    except (TimeoutError, FileNotFoundError, RuntimeError) as error:
        print(f'demo: {error} (logs in {output_dir / "logs"})', file=sys.stderr)
        return 1
    except KeyboardInterrupt:
        return 130
    finally:
        left = client.close() if client is not None else True
        codes = stop_nodes(processes)
    files = sorted(set(output_dir.glob('*.mcap')) - before)
    rows, marks, pictures, reasons = [], [], [], []
    from twolink_reach_ros.viz.run_plot import plot_run
    for goal_id, record, result in results:
        region = record.get('region') or '-'
        if record.get('plan') == 'stop':
            answer = 'stop service'
        elif not record.get('accepted'):
            answer = f'error: {record.get("error")}'
        elif record.get('reachable') is None:
            answer = 'from a moving state'
        elif record.get('reachable'):
            answer = 'in R(M*)'
        else:
            answer = 'outside: ' + ', '.join(record.get('violated') or [])
        errors = result.get('final_position_error')
        worst = max(errors) if errors else None
        path = next((f for f in files if f.name.endswith(f'_goal-{goal_id}.mcap')), None)
        if path is not None:
            try:
                plot_run(path, path.with_suffix('.png'))
                pictures.append(str(path.with_suffix('.png')))
            except Exception as problem:  # noqa: B902 - a picture must not stop the demo
                print(f'demo: no picture of {path.name}: {problem}', file=sys.stderr)
        rows.append((goal_id, region, answer, record.get('plan') or '-',
                     _seconds(record.get('T')), _seconds(record.get('time_optimal_T')),
                     result.get('outcome', '-'), f'{worst:.1e}' if worst is not None else '-',
                     path.name if path else '-'))
        if result.get('reason') and result.get('outcome') != 'preempted':
            reasons.append(f'{goal_id}: {result["outcome"]}: {result["reason"]}')
        if record.get('reachable') is not None and record.get('start') and record.get('target'):
            start = to_paper(record['start'], record['joint2_angle'])
            target = to_paper(record['target'], record['joint2_angle'])
            marks.append((goal_id, (target[0] - start[0], target[1] - start[1]),
                          bool(record.get('reachable'))))
    print(table(rows))
    for line in reasons:
        print(line)
    print(f'\nstop service: {stop_message}')
    from twolink_reach_ros.viz.pictures import draw_domain
    picture = draw_domain(parameters, output_dir / 'domain.png', goals=marks,
                          title='R(M*) with the demo goals (displacement from each start)')
    print(f'\n{len(files)} MCAP file(s) in {output_dir}/, picture {picture}')
    for run_picture in pictures:
        print(f'  run picture {run_picture}')
    print(f'node exit codes: {codes}; {time.monotonic() - started:.1f} s')
    code = 0 if all(code == 0 for code in codes.values()) else 1
    if not left:                    # Fast DDS hung leaving the graph: the work is done
        sys.stdout.flush()
        os._exit(code)
    return code


if __name__ == '__main__':
    sys.exit(main())

"""The demo executable, end to end: nodes as processes, MCAP files, pictures, preempt, stop."""

from pathlib import Path
import subprocess
import sys
import time

import pytest
from ros_harness import ROOT
from test_mcap_io import doctor_problems
from twolink_reach_ros.apps import replay
from twolink_reach_ros.control.topics import role_of, TARGET_TOPIC
from twolink_reach_ros.core.conventions import to_paper
from twolink_reach_ros.core.domain import verdict
from twolink_reach_ros.core.params import load_parameters
from twolink_reach_ros.recording import mcap_io
import yaml

pytestmark = pytest.mark.ros

#: The real-time part of the demo and the outcome each goal must have.
LIVE = {'to-be-preempted': 'preempted', 'preempting': 'succeeded',
        'to-be-stopped': 'preempted', 'stop-1': 'succeeded'}


@pytest.fixture(scope='module')
def demo(tmp_path_factory):
    """Run the demo once for the module; return (its output directory, the finished process)."""
    tmp_path = tmp_path_factory.mktemp('demo')
    done = subprocess.run([str(Path(sys.executable).with_name('demo')), '--output-dir',
                           str(tmp_path)], capture_output=True, text=True, timeout=180)
    return tmp_path, done


def test_demo_runs_every_goal_and_records_them(demo):
    tmp_path, done = demo
    assert done.returncode == 0, done.stdout + done.stderr + ''.join(
        f'\n--- {log.name}:\n{log.read_text()[-6000:]}'       # a killed node's stacks
        for log in sorted((tmp_path / 'logs').glob('*.log')))
    document = yaml.safe_load((ROOT / 'config' / 'demo_goals.yaml').read_text())
    goals = document['goals']
    parameters = load_parameters(ROOT / 'config' / 'params.yaml')
    files = sorted(tmp_path.glob('*_goal-*.mcap'))
    # one file per goal and one for the stop (a run of its own), one picture beside each
    assert len(files) == len(goals) + 4
    assert any(f.name.endswith('_goal-stop-1.mcap') for f in files)
    # what belonged to no run (the arm at rest between the goals) is in the outside file
    outside, = tmp_path.glob('*_outside.mcap')
    assert replay.summarize(outside).topics.get('/joint_states', 0) > 0
    for path in files:
        assert path.with_suffix('.png').read_bytes()[:4] == b'\x89PNG'
        assert str(path.with_suffix('.png')) in done.stdout
    assert (tmp_path / 'domain.png').read_bytes()[:4] == b'\x89PNG'
    regions = set()
    start = (0.0, 0.0)
    lines = done.stdout.splitlines()
    for goal in goals:
        line = next(row for row in lines if row.startswith(goal['id'] + ' '))
        target = to_paper(goal['position'], document['joint2_angle'])
        expected = verdict(parameters, start, target)
        regions.add((expected.plan.region, expected.reachable))
        assert expected.plan.region in line and 'succeeded' in line, done.stdout
        assert ('in R(M*)' in line) == expected.reachable
        path = next(f for f in files if f.name.endswith(f'_goal-{goal["id"]}.mcap'))
        summary = replay.summarize(path)           # read by the independent rosbags
        assert summary.goal_id == goal['id'] and summary.region == expected.plan.region
        # every topic, one goal, one verdict, one trajectory, moving and done
        counts = summary.topics
        assert set(mcap_io.RECORDED_TOPICS) - {TARGET_TOPIC} == {role_of(t) for t in counts}
        assert counts['/twolink/trajectory'] >= 1 and counts['/twolink/status'] >= 2
        assert counts['/joint_states'] > 100 and counts['/clock'] > 100
        assert doctor_problems(path) == []
        # in R(M*) the relay, outside it the velocity-limited plan is executed
        assert ('relay' in line) == expected.reachable
        assert summary.done and max(summary.final_position_error) < 1e-6
        assert summary.within_limits
        start = target
    # the demo covers Phi1 and Phi2 in R(M*) and a target outside it
    assert {('Phi1', True), ('Phi2', True)} <= regions
    assert any(not reachable for _, reachable in regions)
    # the real-time part: a preempted goal, the goal that preempts it, a stop
    for goal_id, outcome in LIVE.items():
        line = next(row for row in lines if row.startswith(goal_id + ' '))
        assert outcome in line, done.stdout        # the reasons follow the table
    assert 'stop service: stop-1: stopping at [' in done.stdout


def shipped_runs():
    """Return {shipped run file: the demo goal it is} (tools/update-pictures records them)."""
    from importlib.machinery import SourceFileLoader
    import types
    loader = SourceFileLoader('update_pictures', str(ROOT / 'tools' / 'update-pictures'))
    tool = types.ModuleType(loader.name)
    tool.__file__ = loader.path
    loader.exec_module(tool)
    return tool.RUNS


@pytest.mark.parametrize('sample, goal_id', sorted(shipped_runs().items()))
def test_the_shipped_runs_are_what_the_demo_records_today(demo, sample, goal_id):
    """
    The same file structure (test_samples.py) and the same story, timings aside.

    Not compared: counts, which depend on timing (a preempting trajectory that
    arrives late under load is corrected: a second trajectory and "moving").
    """
    from test_samples import structure
    from twolink_reach_ros.recording.run_file import read_run
    tmp_path, done = demo
    assert done.returncode == 0, done.stderr
    fresh, = tmp_path.glob(f'*_goal-{goal_id}.mcap')
    shipped = ROOT / sample
    assert structure(shipped) == structure(fresh)

    def story(path):
        run = read_run(path)
        ended = {k: v for k, v in mcap_io.read_metadata(path)[mcap_io.RUN_RECORD].items()
                 if k in ('goal_id', 'frame_id', 'goal_received', 'verdict', 'outcome')}
        return (run.goal is not None, run.verdict.accepted, run.verdict.plan,
                run.verdict.reachable, run.verdict.violated, bool(run.trajectories),
                {s.state for s in run.statuses}, run.result.outcome, ended)
    assert story(shipped) == story(fresh)


@pytest.mark.parametrize('case', ['output_dir a file', 'misspelt parameter'])
def test_demo_refuses_its_mistakes_before_starting_nodes(tmp_path, case):
    blocker = tmp_path / 'blocker'
    blocker.write_text('a file where a directory should be\n')
    typo = tmp_path / 'typo.yaml'
    typo.write_text((ROOT / 'config' / 'params.yaml').read_text().replace(
        'joint2_angle:', 'joint2_angel:'))
    args, message = {
        'output_dir a file': (['--output-dir', str(blocker)],
                              f'demo: --output-dir {blocker} is not usable: it is a file, '
                              'not a directory'),
        'misspelt parameter': (['--params', str(typo), '--output-dir', str(tmp_path / 'runs')],
                               'demo: unknown parameter joint2_angel (did you mean '
                               'joint2_angle?)'),
    }[case]
    done = subprocess.run([str(Path(sys.executable).with_name('demo')), *args],
                          capture_output=True, text=True, timeout=60)
    assert done.returncode == 2 and done.stdout == '', done.stdout + done.stderr
    assert done.stderr.count('\n') == 1 and done.stderr.startswith(message), done.stderr
    assert not (tmp_path / 'runs' / 'logs').exists()        # no node was started


@pytest.mark.parametrize('args, message', [
    (['--timeout', '0'], '--timeout must be finite and positive, got 0.0'),
    (['--timeout', 'nan'], '--timeout must be finite and positive, got nan'),
    (['--ros-args', '-p'], 'invalid ROS arguments: '),
])
def test_demo_names_wrong_usage_with_its_usage(tmp_path, args, message):
    done = subprocess.run([str(Path(sys.executable).with_name('demo')), '--output-dir',
                           str(tmp_path / 'runs'), *args], capture_output=True, text=True,
                          timeout=60)
    assert done.returncode == 2 and done.stdout == '', done.stdout + done.stderr
    assert done.stderr.startswith('usage: demo ') and 'Traceback' not in done.stderr
    assert f'\ndemo: error: {message}' in done.stderr, done.stderr
    assert not (tmp_path / 'runs').exists()


#: A node's end, as ros_common.run has it: Ctrl-C, then SIGINT ignored while it leaves the graph.
NODE = """
import faulthandler, signal, sys, threading, time
stop = threading.Event()
signal.signal(signal.SIGINT, lambda *_: stop.set())
print('started', flush=True)
stop.wait(20)
signal.signal(signal.SIGINT, signal.SIG_IGN)
print('work done', flush=True)
"""
HUNG_LEAVING = NODE + """
def destroy_node():                     # (rclpy's, where Fast DDS 2.14 can deadlock)
    time.sleep(60)

def destroy_within():                   # (ros_common's: faulthandler ends the process)
    faulthandler.dump_traceback_later(0.5, exit=True)
    threading.Thread(target=destroy_node, daemon=True).start()
    time.sleep(60)

destroy_within()
"""


@pytest.mark.parametrize('script, code', [(HUNG_LEAVING, 0), (NODE + 'sys.exit(1)', 1),
                                          (NODE, 0)])
def test_a_node_that_hung_leaving_the_graph_stopped_cleanly(tmp_path, script, code):
    """stop_nodes: an end in the participant's destruction, the work done, is a clean stop."""
    from twolink_reach_ros.apps.demo import stop_nodes
    log = open(tmp_path / 'node.log', 'w')
    process = subprocess.Popen([sys.executable, '-c', script], stdout=log,
                               stderr=subprocess.STDOUT)
    # started: the SIGINT is its own (one sent while Python still imports, 0.3 s on a busy
    # machine, would end it with a KeyboardInterrupt: not this test's case)
    deadline = time.monotonic() + 20.0
    while 'started' not in (tmp_path / 'node.log').read_text() and process.poll() is None:
        assert time.monotonic() < deadline, 'the node did not start in 20 s'
        time.sleep(0.01)
    codes = stop_nodes([('node', process, log)])
    assert codes == {'node': code}, (tmp_path / 'node.log').read_text()
    # (the hung one did end in faulthandler's exit, stacks in its log)
    assert script != HUNG_LEAVING or (
        process.returncode == 1 and 'in destroy_node' in (tmp_path / 'node.log').read_text())

"""The demo executable, end to end: nodes as processes, MCAP files, pictures, preempt, stop."""

from pathlib import Path
import subprocess
import sys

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


def test_demo_runs_every_goal_and_records_them(tmp_path):
    done = subprocess.run([str(Path(sys.executable).with_name('demo')), '--output-dir',
                           str(tmp_path)], capture_output=True, text=True, timeout=180)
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

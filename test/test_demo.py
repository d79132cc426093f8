"""The demo executable, end to end: nodes as processes, MCAP files, the picture."""

from pathlib import Path
import subprocess
import sys

import pytest
from ros_harness import ROOT
from test_mcap_io import doctor_problems
from twolink_reach_ros import mcap_io
from twolink_reach_ros.domain import verdict
from twolink_reach_ros.params import load_parameters
from twolink_reach_ros.topics import MARKERS_TOPIC, RESULT_TOPIC, role_of
import yaml

pytestmark = pytest.mark.ros


def test_demo_runs_every_goal_and_records_them(tmp_path):
    done = subprocess.run([str(Path(sys.executable).with_name('demo')), '--output-dir',
                           str(tmp_path)], capture_output=True, text=True, timeout=120)
    assert done.returncode == 0, done.stdout + done.stderr
    goals = yaml.safe_load((ROOT / 'config' / 'demo_goals.yaml').read_text())['goals']
    parameters = load_parameters(ROOT / 'config' / 'params.yaml')
    files = sorted(tmp_path.glob('*.mcap'))
    assert len(files) == len(goals)
    assert (tmp_path / 'domain.png').read_bytes()[:4] == b'\x89PNG'
    regions = set()
    start = (0.0, 0.0)
    for goal in goals:
        line = next(row for row in done.stdout.splitlines() if row.startswith(goal['id']))
        expected = verdict(parameters, start, goal['position'])
        regions.add((expected.plan.region, expected.reachable))
        assert expected.plan.region in line
        assert ('in R(M*)' in line) == expected.reachable
        path = next(f for f in files if goal['id'] in f.name)
        summary = mcap_io.summarize(path)          # read by the independent rosbags
        assert summary['goal_id'] == goal['id'] and summary['region'] == expected.plan.region
        # every topic, one goal, one verdict, one trajectory, moving and done
        counts = summary['topics']
        assert set(mcap_io.RECORDED_TOPICS) - {RESULT_TOPIC, MARKERS_TOPIC} <= {
            role_of(t) for t in counts}
        assert counts['/twolink/trajectory'] >= 1 and counts['/twolink/status'] >= 2
        assert counts['/joint_states'] > 100 and counts['/clock'] > 100
        assert doctor_problems(path) == []
        # in R(M*) the relay, outside it the velocity-limited plan is executed
        assert ('relay' in line) == expected.reachable
        assert summary['done'] and max(summary['final_position_error']) < 1e-6
        assert summary['within_limits']
        start = tuple(goal['position'])
    # the demo covers Phi1 and Phi2 in R(M*) and a target outside it
    assert {('Phi1', True), ('Phi2', True)} <= regions
    assert any(not reachable for _, reachable in regions)

"""The runnable examples of examples/, run as a user runs them; their numbers checked."""

from pathlib import Path
import subprocess
import sys

from parameter_sets import CASE_A
import pytest

from twolink_reach_ros.core.domain import verdict
from twolink_reach_ros.core.velocity_limited import plan_velocity_limited

ROOT = Path(__file__).resolve().parents[1]
EXAMPLES = ROOT / 'examples'


def run(name, *args, timeout=120, env=None):
    done = subprocess.run([sys.executable, str(EXAMPLES / name), *map(str, args)],
                          capture_output=True, text=True, timeout=timeout, cwd=ROOT, env=env)
    assert done.returncode == 0, done.stdout + done.stderr
    return done.stdout.splitlines()


def test_plan_and_plot(tmp_path):
    out = tmp_path / 'plan.png'
    lines = run('plan_and_plot.py', out)
    assert out.read_bytes()[:4] == b'\x89PNG'
    rows = {line[:12].strip(): line.split() for line in lines[1:4]}
    # relative joint angles of config/params.yaml -> the paper's phi for the core's verdict
    for q, phi in (((0.8, 0.2), (0.8, 1.0)), ((1.0, 4.0), (1.0, 5.0)), ((3.0, 0.0), (3.0, 3.0))):
        expected = verdict(CASE_A, (0.0, 0.0), phi)
        fields = rows[str(q)]
        assert fields[-3] == str(expected.reachable)
        assert float(fields[-2]) == pytest.approx(expected.plan.T, abs=5e-4)
    # the message of the last plan (velocity-limited) ends at T_v, at rest
    T_v = plan_velocity_limited(CASE_A, (0.0, 0.0), (3.0, 3.0)).T
    message = lines[4].split()
    assert message[0] == 'JointTrajectory:' and int(message[1]) >= T_v / 0.01
    assert float(message[6]) == pytest.approx(T_v, abs=1e-9)
    assert lines[4].endswith('velocities [0.0, 0.0]')
    assert lines[-1] == f'motion to (3.0, 0.0) drawn in {out}'


def test_sweep_grid():
    lines = run('sweep_grid.py', 21)
    assert lines[0].startswith('441 targets: ')
    inside = int(lines[0].split(': ')[1].split()[0])
    assert 0 < inside < 441 and 'largest T_v / T* = ' in lines[1]


@pytest.mark.ros
def test_send_goals_to_the_running_nodes(tmp_path):
    from ros_harness import ensure_rclpy, Listener, node_command, NodeProcess
    ensure_rclpy()
    params = ROOT / 'config' / 'params.yaml'           # the example's joint angles: relative
    server = NodeProcess(node_command('reach_server', params_file=params))
    simulator = NodeProcess(node_command('simulator', 'real_time_factor:=0.0',
                                         params_file=params))
    listener = Listener('examples_test')
    try:
        listener.wait_for_system()
        lines = run('send_goals.py', timeout=180)
    finally:
        listener.close()
        assert (server.stop(), simulator.stop()) == (0, 0), server.output()
    assert [line.split(':')[0] for line in lines] == [
        'example-in', 'example-in', 'example-outside', 'example-outside', 'example-back',
        'example-back']
    assert 'plan relay, in R(M*) True' in lines[0] and 'succeeded' in lines[1]
    assert 'plan velocity_limited, in R(M*) False' in lines[2] and 'succeeded' in lines[3]

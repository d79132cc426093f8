"""A colcon workspace build, and an executable started the way ``ros2 run`` starts it."""

import os
from pathlib import Path
import shutil
import subprocess
import sys

import pytest
from ros_harness import ensure_rclpy, Listener, node_command, NodeProcess, PARAMS, ROOT

pytestmark = pytest.mark.ros

EXECUTABLES = ('reach_server', 'simulator', 'recorder', 'replay', 'demo', 'twolink_reach',
               'visualizer', 'bridge')
PACKAGE = 'twolink_reach_ros'


@pytest.fixture(scope='module')
def workspace(tmp_path_factory):
    ws = tmp_path_factory.mktemp('ws')
    shutil.copytree(ROOT, ws / 'src' / PACKAGE, ignore=shutil.ignore_patterns(
        '.venv', '.git', 'build', 'install', 'log', 'runs', '__pycache__', '*.egg-info',
        '.pytest_cache', '.hypothesis'))
    colcon = Path(sys.executable).with_name('colcon')
    done = subprocess.run([str(colcon), 'build', '--base-paths', 'src'], cwd=ws,
                          capture_output=True, text=True, timeout=300)
    assert done.returncode == 0, done.stdout + done.stderr
    return ws


def ros_environment(ws):
    """Return the environment a sourced workspace gives: ament index, Python path."""
    prefix = ws / 'install' / PACKAGE
    env = dict(os.environ)
    env['AMENT_PREFIX_PATH'] = os.pathsep.join([str(prefix), sys.prefix])
    site = prefix / 'lib' / f'python{sys.version_info[0]}.{sys.version_info[1]}' / \
        'site-packages'
    env['PYTHONPATH'] = os.pathsep.join([str(site), env.get('PYTHONPATH', '')])
    return env


def test_every_executable_is_installed(workspace):
    lib = workspace / 'install' / PACKAGE / 'lib' / PACKAGE
    for name in EXECUTABLES:
        assert os.access(lib / name, os.X_OK), name
    share = workspace / 'install' / PACKAGE / 'share' / PACKAGE
    assert (share / 'package.xml').exists() and (share / 'config' / 'params.yaml').exists()


def test_ros2_run_style_start_serves_a_goal(workspace):
    env = ros_environment(workspace)
    # ros2 run PKG EXE runs <get_package_prefix(PKG)>/lib/PKG/EXE
    lookup = subprocess.run(
        [sys.executable, '-c', 'from ament_index_python.packages import get_package_prefix;'
         f'print(get_package_prefix("{PACKAGE}"))'], env=env, capture_output=True,
        text=True, timeout=60)
    assert lookup.returncode == 0, lookup.stderr
    prefix = Path(lookup.stdout.strip())
    assert prefix == workspace / 'install' / PACKAGE
    executable = prefix / 'lib' / PACKAGE / 'reach_server'
    ensure_rclpy()
    server = NodeProcess([str(executable), '--ros-args', '--params-file', str(PARAMS)],
                         env=env)
    simulator = NodeProcess(node_command('simulator', 'real_time_factor:=0.0'))
    listener = Listener('colcon_test')
    try:
        listener.wait_for_system()
        listener.send_goal((0.2, 0.1), goal_id='from-workspace')
        record = listener.verdict_of('from-workspace')
        assert record['goal_id'] == 'from-workspace' and record['accepted']
        assert record['reachable'] is True and record['trajectory'] is True
    finally:
        listener.close()
        assert (server.stop(), simulator.stop()) == (0, 0), server.output() + simulator.output()

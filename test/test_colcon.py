"""
The README's ROS 2 workspace, built and started as the README writes it.

The commands between ``<!-- workspace:begin -->`` and ``<!-- workspace:end -->``
run as they are, in bash, with ``~`` a temporary home. What a sourced ROS 2
Jazzy shell gives is set as its setup.bash would (the ament prefix of the ROS
packages, here those of the virtual environment, and colcon on the path), and
``ros2 run`` is a stand-in that does what ros2run does: it runs
``<get_package_prefix(PACKAGE)>/lib/PACKAGE/EXECUTABLE`` with the arguments.
(The old steps copied only the Python module: colcon exited 0 and installed
nothing.)
"""

import os
from pathlib import Path
import re
import sys

import pytest
from ros_harness import ensure_rclpy, Listener, node_command, NodeProcess, ROOT

pytestmark = pytest.mark.ros

EXECUTABLES = ('reach_server', 'simulator', 'recorder', 'replay', 'demo', 'twolink_reach',
               'visualizer', 'bridge')
PACKAGE = 'twolink_reach_ros'
ROS2_RUN = f'''#!{sys.executable}
"""ros2 run PACKAGE EXECUTABLE [ARGS]: as ros2run, the executable under the package's lib/."""
import os
import sys
from ament_index_python.packages import get_package_prefix
if sys.argv[1:2] != ['run']:
    sys.exit('only ros2 run is here')
package, executable, *arguments = sys.argv[2:]
path = os.path.join(get_package_prefix(package), 'lib', package, executable)
os.execv(path, [path, *arguments])
'''


def readme_commands(name):
    """Return the commands of the README's code block between the markers ``name``."""
    text = (ROOT / 'README.md').read_text()
    block = re.search(rf'<!-- {name}:begin -->\n```sh\n(.*?)```\n<!-- {name}:end -->', text,
                      re.S)
    assert block, f'the README has no block {name}'
    return [line for line in block.group(1).splitlines() if line.strip()]


def sourced_ros(home):
    """Return the environment of a shell where ROS 2 Jazzy is sourced, with ~ = ``home``."""
    bin_dir = home / 'ros' / 'bin'
    bin_dir.mkdir(parents=True)
    (bin_dir / 'ros2').write_text(ROS2_RUN)
    (bin_dir / 'ros2').chmod(0o755)
    env = dict(os.environ, HOME=str(home), AMENT_PREFIX_PATH=sys.prefix)
    env['PATH'] = os.pathsep.join([str(bin_dir), str(Path(sys.executable).parent),
                                   env.get('PATH', '')])
    env.pop('PYTHONPATH', None)
    # the planner's kernels: make venv compiles them with the same setup.py (and
    # test_kernel checks them); compiled again here they would cost half a minute of
    # CPU, so this build takes the pure-Python fallback the package ships with
    env['TWOLINK_PURE_PYTHON'] = '1'
    return env


def test_the_readme_s_workspace_builds_and_its_ros2_run_serves_a_goal(tmp_path):
    commands = readme_commands('workspace')
    assert commands[-1].startswith('ros2 run twolink_reach_ros reach_server ')
    assert not any('cp -r' in line for line in commands)
    home = tmp_path / 'home'
    env = sourced_ros(home)
    script = '\n'.join(commands[:-1] + ['exec ' + commands[-1]])
    ensure_rclpy()
    server = NodeProcess(['bash', '-e', '-c', script], env=env, cwd=ROOT)
    simulator = NodeProcess(node_command('simulator', 'real_time_factor:=0.0',
                                         params_file=ROOT / 'config' / 'params.yaml'))
    listener = Listener('colcon_test')
    try:
        listener.wait_for_system(timeout=180)         # the build comes first
        listener.send_goal((0.2, 0.1), goal_id='from-workspace')
        record = listener.verdict_of('from-workspace')
        assert record['goal_id'] == 'from-workspace' and record['accepted']
        assert record['reachable'] is True and record['trajectory'] is True
        assert record['joint2_angle'] == 'relative'   # the installed config/params.yaml
    finally:
        listener.close()
        assert (server.stop(), simulator.stop()) == (0, 0), server.output() + simulator.output()
    prefix = home / 'ws' / 'install' / PACKAGE
    for name in EXECUTABLES:
        assert os.access(prefix / 'lib' / PACKAGE / name, os.X_OK), name
    share = prefix / 'share' / PACKAGE
    assert (share / 'package.xml').exists() and (share / 'config' / 'params.yaml').exists()
    site = prefix / 'lib' / f'python{sys.version_info[0]}.{sys.version_info[1]}' / \
        'site-packages' / PACKAGE
    assert (site / 'py.typed').exists() and (site / 'core' / 'api.py').exists()
    assert 'Finished <<< twolink_reach_ros' in server.output()

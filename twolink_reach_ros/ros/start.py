"""
The nodes' console scripts: a command line with a bad parameter is refused at once.

A node's module imports rclpy, its messages and the node's core (numpy, the
planner's kernels): about a second before :func:`ros_common.run` could
check the command line. These entry points check it first with the
parameter tables alone (control/node_parameters: no rclpy, no numpy), the
same check and the same one line and exit code 2, and import the node only
when it passes (whose ``main`` then checks it again, in milliseconds).
"""

import importlib
import sys
from typing import Sequence

from twolink_reach_ros.control import node_parameters
from twolink_reach_ros.control.parameter_table import node_name_of, Table
from twolink_reach_ros.core.params import ParameterError


def check_command_line(table: Table, argv: Sequence[str]) -> tuple[str, str | None]:
    """Return the node's name on ``argv`` and why its parameters are refused (None: they pass)."""
    name = node_name_of(list(argv), table.node)
    try:
        table.check_arguments(list(argv), name)
    except ParameterError as error:
        return name, f'invalid parameters: {error}'
    return name, None


def fail(name: str, message: str) -> int:
    """Print a node's fatal one-line error as its logger would; return the exit code, 2."""
    print(f'[FATAL] [{name}]: {message}', file=sys.stderr)
    return 2


def _start(table: Table, module: str, args: Sequence[str] | None) -> None:
    name, problem = check_command_line(table, sys.argv if args is None else args)
    if problem is not None:
        sys.exit(fail(name, problem))
    importlib.import_module(f'twolink_reach_ros.ros.{module}').main(args)


def reach_server(args: Sequence[str] | None = None) -> None:
    """Run the reach_server node (ros/reach_server.py)."""
    _start(node_parameters.SERVER, 'reach_server', args)


def simulator(args: Sequence[str] | None = None) -> None:
    """Run the simulator node (ros/simulator.py)."""
    _start(node_parameters.SIMULATOR, 'simulator', args)


def recorder(args: Sequence[str] | None = None) -> None:
    """Run the recorder node (ros/recorder.py)."""
    _start(node_parameters.RECORDER, 'recorder', args)


def visualizer(args: Sequence[str] | None = None) -> None:
    """Run the visualizer node (ros/visualizer.py)."""
    _start(node_parameters.VISUALIZER, 'visualizer', args)


def bridge(args: Sequence[str] | None = None) -> None:
    """Run the bridge node (ros/bridge.py)."""
    _start(node_parameters.BRIDGE, 'bridge', args)

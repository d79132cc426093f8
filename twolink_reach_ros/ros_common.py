"""
What every node of the package shares: topic names, QoS, parameters, main loop.

This is the only module besides the nodes that imports rclpy.
"""

import sys

from rcl_interfaces.msg import ParameterDescriptor, SetParametersResult
import rclpy
from rclpy.executors import ExternalShutdownException
from rclpy.qos import HistoryPolicy, QoSProfile, ReliabilityPolicy

from twolink_reach_ros.params import ArmParameters, check_positive, ParameterError, PARAMETERS
from twolink_reach_ros.topics import (CLOCK_TOPIC, GOAL_TOPIC, JOINT_STATES_TOPIC,  # noqa: F401
                                      STATUS_TOPIC, TRAJECTORY_TOPIC, VERDICT_TOPIC)

DEFAULT_JOINT_NAMES = ['joint1', 'joint2']

#: Goals, verdicts, trajectories and status: reliable, deep enough for bursts.
EVENT_QOS = QoSProfile(depth=1000, reliability=ReliabilityPolicy.RELIABLE,
                       history=HistoryPolicy.KEEP_LAST)
#: Joint states and clock: reliable, with room for 1 s at 1 kHz of a slow reader.
STREAM_QOS = QoSProfile(depth=1000, reliability=ReliabilityPolicy.RELIABLE,
                        history=HistoryPolicy.KEEP_LAST)


def describe(description, read_only=False):
    """Return a descriptor that accepts ints for doubles (YAML ``1`` means 1.0)."""
    return ParameterDescriptor(description=description, read_only=read_only,
                               dynamic_typing=True)


def declare_arm_parameters(node, on_change=None):
    """
    Declare the arm parameters and ``joint_names``; return (ArmParameters, names).

    Raises ParameterError for an invalid value. After start-up a change
    through the parameter service is validated together with the other
    values and refused with the reason when invalid; once it is set,
    ``on_change(parameters, joint_names)`` is called.
    """
    for name, (unit, text) in PARAMETERS.items():
        node.declare_parameter(name, None, describe(f'{text} [{unit}]'))
    node.declare_parameter('joint_names', DEFAULT_JOINT_NAMES,
                           describe('Names of the two joints, link 1 first.'))
    values = {name: node.get_parameter(name).value for name in PARAMETERS}
    missing = [name for name, value in values.items() if value is None]
    if missing:
        raise ParameterError(
            f'missing parameter(s) {", ".join(missing)}: pass them with '
            '--ros-args --params-file config/params.yaml')
    parameters = ArmParameters.from_mapping(values)
    names = check_joint_names(node.get_parameter('joint_names').value)

    def validate(changes):
        current = {name: node.get_parameter(name).value for name in PARAMETERS}
        current_names = node.get_parameter('joint_names').value
        for change in changes:
            if change.name in PARAMETERS:
                current[change.name] = change.value
            elif change.name == 'joint_names':
                current_names = change.value
        try:
            new_parameters = ArmParameters.from_mapping(current)
            new_names = check_joint_names(current_names)
        except ParameterError as error:
            return SetParametersResult(successful=False, reason=str(error)), None
        return SetParametersResult(successful=True), (new_parameters, new_names)

    def on_set(changes):
        result, accepted = validate(changes)
        if accepted is None:
            node.get_logger().warning(f'parameter change refused: {result.reason}')
        return result

    def after_set(changes):
        if on_change is not None and any(
                c.name in PARAMETERS or c.name == 'joint_names' for c in changes):
            _, accepted = validate(())
            if accepted is not None:
                on_change(*accepted)

    node.add_on_set_parameters_callback(on_set)
    node.add_post_set_parameters_callback(after_set)
    return parameters, names


def check_joint_names(names):
    """Return the two joint names as a list, or raise ParameterError."""
    if names is None or isinstance(names, str) or len(names) != 2:
        raise ParameterError(f'joint_names must list 2 names, got {names!r}')
    names = [str(n) for n in names]
    if not all(names) or names[0] == names[1]:
        raise ParameterError(f'joint_names must be 2 distinct non-empty names, got {names}')
    return names


def declare_positive(node, name, default, description):
    """Declare a positive float parameter and return its validated value."""
    node.declare_parameter(name, default, describe(description))
    return check_positive(name, node.get_parameter(name).value)


def run(node_class, args=None):
    """
    Create ``node_class`` and spin it until Ctrl-C or shutdown; return the exit code.

    A ParameterError at start-up is logged and ends the process with code 2.
    """
    rclpy.init(args=args)
    node = None
    code = 0
    try:
        node = node_class()
        rclpy.spin(node)
    except ParameterError as error:
        name = node_class.NODE_NAME if hasattr(node_class, 'NODE_NAME') else 'node'
        rclpy.logging.get_logger(name).fatal(f'invalid parameters: {error}')
        code = 2
    except (KeyboardInterrupt, ExternalShutdownException):
        pass
    except RuntimeError:
        if rclpy.ok():
            raise
        # Ctrl-C shuts the context down under the executor, and rclpy can then
        # fail to take a message that was ready: that is a clean shutdown too
    finally:
        if node is not None:
            close = getattr(node, 'close', None)
            if close is not None:
                close()
            node.destroy_node()
        rclpy.try_shutdown()
    return code


def main_for(node_class):
    """Return a console-script ``main()`` for ``node_class``."""
    def main(args=None):
        sys.exit(run(node_class, args))
    return main

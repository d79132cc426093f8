"""
bridge: the live topics on a Foxglove WebSocket, for the Foxglove app without ROS.

Subscribes the topics of ``topics`` (default: joint_states,
twolink/markers, twolink/verdict, twolink/status, twolink/result,
twolink/trajectory; relative names resolve in the node's namespace) as raw
CDR (rclpy ``raw=True``: the bytes are never decoded) and logs each message
as it arrived on a channel of a Foxglove SDK WebSocket server at
``address``:``port`` (loopback by default). Every channel is advertised at
start-up under the resolved topic name, message encoding ``cdr``, schema
encoding ``ros2msg`` with the rosbag2-style complete message definition
(rosbag2_format.message_definition: the .msg text of the type, then each nested
type once), as ros2 bag and the recorder write them, so that the app
decodes the messages as it decodes a recording. The log time of a message
is its receive time (system clock, ns), the same for every channel:
the std_msgs/String JSON topics have no header, and the simulator's stamps
are simulated time. Ctrl-C stops the server and closes the connections.

The arm's parameters are read like in every node (one parameter file
starts them all) and only logged.
"""

import importlib
import time
from typing import Any, Callable

import foxglove
from foxglove.websocket import WebSocketServer
from rclpy.qos import QoSProfile

from twolink_reach_ros.control import node_parameters
from twolink_reach_ros.control.topics import (JOINT_STATES_TOPIC, MARKERS_TOPIC, role_of,
                                              TOPIC_TYPES)
from twolink_reach_ros.recording import rosbag2_format
from twolink_reach_ros.ros import ros_common

#: The WebSocket subprotocol of the SDK's server (the same wire format as
#: foxglove.websocket.v1, which it does not accept): clients offer both.
SUBPROTOCOLS = ('foxglove.websocket.v1', 'foxglove.sdk.v1')


def message_class(type_name: str) -> Any:
    """Return the generated Python class of ``pkg/msg/Type`` (Any: of any message)."""
    package, namespace, name = type_name.split('/')
    return getattr(importlib.import_module(f'{package}.{namespace}'), name)


def qos_of(role: str) -> QoSProfile:
    """Return the QoS a bridge subscription of a topic role uses."""
    if role in (JOINT_STATES_TOPIC, MARKERS_TOPIC):
        return ros_common.STREAM_QOS
    return ros_common.EVENT_QOS


class Bridge(ros_common.TableNode):
    """Log the topics' CDR bytes on the channels of a Foxglove WebSocket server."""

    TABLE = node_parameters.BRIDGE

    def __init__(self) -> None:
        super().__init__()
        self.server: WebSocketServer | None = None
        self.channels: list[foxglove.Channel] = []
        settings = self.settings
        self.foxglove_context = foxglove.Context()
        definitions: dict[str, bytes] = {}
        served = []
        for topic in settings.topics:
            role = role_of(topic)
            assert role is not None     # the table's known_topics checked every name
            type_name = TOPIC_TYPES[role]
            if type_name not in definitions:
                definitions[type_name] = rosbag2_format.message_definition(type_name).encode()
            name = ros_common.resolved(self, topic)
            channel = foxglove.Channel(
                name, message_encoding='cdr', context=self.foxglove_context,
                schema=foxglove.Schema(name=type_name, encoding='ros2msg',
                                       data=definitions[type_name]))
            self.channels.append(channel)
            self.create_subscription(message_class(type_name), topic, self._forward(channel),
                                     qos_of(role), raw=True)
            served.append(name)
        try:
            self.server = foxglove.start_server(
                name=f'twolink_reach_ros bridge {self.get_fully_qualified_name()}',
                host=settings.address, port=settings.port, context=self.foxglove_context)
        except RuntimeError as error:
            text = str(error).splitlines()[0] if str(error) else type(error).__name__
            self.close()
            raise SystemExit(f'[FATAL] [{self.TABLE.node}]: cannot serve on '
                             f'{settings.address}:{settings.port}: {text}') from None
        arm = settings.arm
        self.get_logger().info(
            f'Foxglove WebSocket on ws://{settings.address}:{self.server.port} serving '
            f'{", ".join(served)} (arm: L {arm.link_length:g} m, limits '
            f'{arm.max_velocity1:g}, {arm.max_velocity2:g} rad/s, {arm.max_torque1:g}, '
            f'{arm.max_torque2:g} N m)')

    @property
    def port(self) -> int:
        """Return the port the server listens on (0 when stopped)."""
        return self.server.port if self.server is not None else 0

    @staticmethod
    def _forward(channel: foxglove.Channel) -> Callable[[bytes], None]:
        def callback(data: bytes) -> None:
            if channel.has_sinks():
                channel.log(bytes(data), log_time=time.time_ns())
        return callback

    def close(self) -> None:
        """Stop the server (clients are disconnected) and close the channels."""
        if self.server is not None:
            self.server.stop()
            self.server = None
        for channel in self.channels:
            channel.close()
        self.channels = []


main = ros_common.main_for(Bridge)

if __name__ == '__main__':
    main()

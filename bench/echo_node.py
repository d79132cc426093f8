"""
A trivial rclpy node for the latency floor of ``bench_system.py``.

It answers every goal on /twolink/goal with a String on /twolink/verdict that
holds only the goal id: the same two DDS hops as the reach_server, no work.
It offers /twolink/result too (never published): the package's client waits
for a writer of both before it sends.
"""

import json
import sys

import rclpy
from rclpy.executors import ExternalShutdownException
from sensor_msgs.msg import JointState
from std_msgs.msg import String

from twolink_reach_ros.ros import ros_common


def main():
    rclpy.init(args=sys.argv)
    node = rclpy.create_node('echo_floor')
    publisher = node.create_publisher(String, ros_common.VERDICT_TOPIC, ros_common.EVENT_QOS)
    node.create_publisher(String, ros_common.RESULT_TOPIC, ros_common.EVENT_QOS)

    def echo(msg):
        publisher.publish(String(data=json.dumps({'goal_id': msg.header.frame_id})))
    node.create_subscription(JointState, ros_common.GOAL_TOPIC, echo, ros_common.EVENT_QOS)
    try:
        rclpy.spin(node)
    except (KeyboardInterrupt, ExternalShutdownException):
        pass
    node.destroy_node()
    rclpy.try_shutdown()


if __name__ == '__main__':
    main()

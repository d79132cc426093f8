"""
Do what ``ros2 topic pub`` (ros2cli, jazzy) does, for a JointState goal.

The ``ros2`` CLI is not installable here, so the tests run this instead.

    python test/ros2_topic_pub.py [--once] [-w N] [--keep-alive S] TOPIC TYPE VALUES

As ros2topic/verb/pub.py on the jazzy branch: the DirectNode spins 0.5 s
(``spin_time``) before anything; the publisher has the ``default`` QoS profile
(reliable, volatile, keep last 10); with ``--once`` it waits for ``-w``
matched subscriptions (default 1), polling every 0.1 s, publishes one message
and sleeps ``--keep-alive`` seconds (default 0.1) before the process ends.
VALUES is the YAML of the message; only the fields a goal uses are filled
(``header.frame_id``, ``name``, ``position``): the stand-in for
rosidl_runtime_py's set_message_fields, which has no wheel here.
"""

import argparse
import os
import time

import rclpy
from rclpy.qos import QoSPresetProfiles
from sensor_msgs.msg import JointState
import yaml

DEFAULT_WAIT_TIME = 0.1         # ros2topic/verb/pub.py
SPIN_TIME = 0.5                 # ros2cli/node/direct.py DEFAULT_TIMEOUT


def main(argv=None):
    parser = argparse.ArgumentParser()
    parser.add_argument('topic_name')
    parser.add_argument('message_type')
    parser.add_argument('values')
    parser.add_argument('-1', '--once', action='store_true')
    parser.add_argument('-w', '--wait-matching-subscriptions', type=int, default=None)
    parser.add_argument('--keep-alive', type=float, default=0.1)
    args = parser.parse_args(argv)
    assert args.message_type == 'sensor_msgs/msg/JointState', args.message_type
    assert args.once, 'only --once is mimicked'
    wait_for = (args.wait_matching_subscriptions
                if args.wait_matching_subscriptions is not None else 1)
    values = yaml.safe_load(args.values)
    rclpy.init()
    node = rclpy.create_node(f'_ros2cli_{os.getpid()}', start_parameter_services=False)
    timer = node.create_timer(SPIN_TIME, lambda: None)
    end = time.monotonic() + SPIN_TIME
    while time.monotonic() < end:
        rclpy.spin_once(node, timeout_sec=0.05)
    node.destroy_timer(timer)
    publisher = node.create_publisher(JointState, args.topic_name,
                                      QoSPresetProfiles.get_from_short_key('default'))
    while publisher.get_subscription_count() < wait_for:
        time.sleep(DEFAULT_WAIT_TIME)
    msg = JointState()
    msg.header.frame_id = str(values.get('header', {}).get('frame_id', ''))
    msg.name = [str(n) for n in values.get('name', [])]
    msg.position = [float(p) for p in values.get('position', [])]
    publisher.publish(msg)
    time.sleep(args.keep_alive)
    node.destroy_node()
    rclpy.try_shutdown()
    return 0


if __name__ == '__main__':
    raise SystemExit(main())

"""
The ROS 2 nodes (one per module, each with ``main()``) and what they share.

The only layer that imports rclpy, with the tools of :mod:`twolink_reach_ros.apps`.
"""

"""
Run files, without ROS: rosbag2-compatible MCAP writing and reading.

Imports only :mod:`twolink_reach_ros.core` and :mod:`twolink_reach_ros.control`.
"""

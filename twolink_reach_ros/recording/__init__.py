"""
Run files, without ROS: which message belongs to which run, rosbag2-compatible MCAP files.

Imports only :mod:`twolink_reach_ros.core` and :mod:`twolink_reach_ros.control`.
"""

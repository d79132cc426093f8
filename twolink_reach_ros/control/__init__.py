"""
The nodes' decisions, without ROS: server, simulator, recording router, names and parameters.

Imports only :mod:`twolink_reach_ros.core`.
"""

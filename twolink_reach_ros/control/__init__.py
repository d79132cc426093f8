"""
The nodes' decisions, without ROS: server, simulator, names and parameters.

Imports only :mod:`twolink_reach_ros.core`.
"""

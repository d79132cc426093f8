"""Test set-up shared by every test: DDS stays on loopback, one domain per run."""

import os

# Every rclpy process of the tests (this one and the nodes it starts, which
# inherit the environment) keeps discovery on this machine and uses a domain
# of its own, so that parallel runs never see each other.
os.environ['ROS_AUTOMATIC_DISCOVERY_RANGE'] = 'LOCALHOST'
os.environ.setdefault('ROS_DOMAIN_ID', str(1 + os.getpid() % 100))

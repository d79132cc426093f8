"""
The mathematics of the arm, without ROS: parameters, dynamics, the paper's relay and domain.

The minimum-time planners, the batch, the records of the messages, the joint
convention and the trajectory sampling. Imports nothing of the package
outside this folder.
"""

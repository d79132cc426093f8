"""
Pictures, markers, the Foxglove layout and the URDF, without ROS.

Imports only the layers before it: core, control, recording.
"""

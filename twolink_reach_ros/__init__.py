"""
twolink_reach_ros: reachable domains of a two-link arm under relay controls.

The mathematics (no ROS): :mod:`params` (parameters and scaling 2.6),
:mod:`relay` (section 3), :mod:`domain` (section 4), :mod:`sampling`
(trajectory points), :mod:`pictures`. The nodes are one per module.
"""

"""
The package's units besides SI: the nanoseconds of ROS time (pure: no ROS).

Stamps and durations on the wire, and the arm's clock of the nodes, count
integer nanoseconds; the mathematics counts seconds. ``stamp_ns / NS`` is
seconds (exactly rounded: integer division), ``round(seconds * NS)``
nanoseconds.
"""

#: Nanoseconds per second.
NS = 1_000_000_000

"""
Checks of the visualizer's markers against the joint states they draw (test helper).

Written for any message objects with the fields of sensor_msgs/JointState
and visualization_msgs/MarkerArray (rclpy's, or rosbags' of a recording),
so that the same check runs live and on a recorded run. The forward
kinematics here is the test's own (nothing imported from the package but
the marker namespaces and ids, which are the interface).
"""

import math

from twolink_reach_ros.viz.markers import ARM_IDS, ARM_NS

CYLINDER = 3     # visualization_msgs/Marker.CYLINDER
ADD = 0          # visualization_msgs/Marker.ADD


def stamp_ns(stamp):
    return int(stamp.sec) * 1_000_000_000 + int(stamp.nanosec)


def link_points(q, link_length, convention, link2_length=None):
    """O1, O2, O3 of joint values (q1, q2) in ``convention`` (the test's own kinematics)."""
    length2 = link2_length or link_length
    phi1 = q[0]
    phi2 = q[1] if convention == 'absolute' else q[0] + q[1]
    o2 = (link_length * math.cos(phi1), link_length * math.sin(phi1), 0.0)
    o3 = (o2[0] + length2 * math.cos(phi2), o2[1] + length2 * math.sin(phi2), 0.0)
    return (0.0, 0.0, 0.0), o2, o3


def rotate_z_axis(q):
    """Return the image of the z axis under the unit quaternion (x, y, z, w)."""
    x, y, z, w = q
    return (2 * (x * z + w * y), 2 * (y * z - w * x), 1 - 2 * (x * x + y * y))


def cylinder_ends(marker):
    """Return the end points of a CYLINDER marker: centre -+ half its length on its axis."""
    o = marker.pose.orientation
    axis = rotate_z_axis((o.x, o.y, o.z, o.w))
    half = marker.scale.z / 2.0
    c = marker.pose.position
    return (tuple(v - half * a for v, a in zip((c.x, c.y, c.z), axis)),
            tuple(v + half * a for v, a in zip((c.x, c.y, c.z), axis)))


def distance(a, b):
    return math.sqrt(sum((x - y) ** 2 for x, y in zip(a, b)))


def ends_error(marker, start, end):
    """Largest distance of the marker's ends from (start, end), in either order."""
    a, b = cylinder_ends(marker)
    return min(max(distance(a, start), distance(b, end)),
               max(distance(a, end), distance(b, start)))


def check_links(joint_states, marker_arrays, link_length, convention,
                joint_names=('joint1', 'joint2'), link2_length=None, tolerance=1e-9):
    """
    Check that every marker array draws the joint state of its stamp.

    Every marker of an array has the array's stamp, frame ``base``, and that
    stamp is a joint state's; links 1 and 2 (ARM_NS, ids link1 and link2) are
    ADD cylinders whose end points are O1-O2 and O2-O3 of that joint state
    within ``tolerance`` m. Returns (number of arrays, largest error) and
    raises AssertionError naming the first array that fails.
    """
    by_stamp = {}
    for state in joint_states:
        names = list(state.name)
        q = [float(state.position[names.index(n)]) for n in joint_names]
        by_stamp.setdefault(stamp_ns(state.header.stamp), []).append(q)
    worst = 0.0
    for k, array in enumerate(marker_arrays):
        stamps = {stamp_ns(m.header.stamp) for m in array.markers}
        assert len(stamps) == 1, f'array {k}: markers with different stamps {stamps}'
        stamp = stamps.pop()
        assert {m.header.frame_id for m in array.markers} == {'base'}, f'array {k}'
        assert stamp in by_stamp, f'array {k}: no joint state stamped {stamp}'
        links = {m.id: m for m in array.markers if m.ns == ARM_NS}
        errors = []
        for q in by_stamp[stamp]:
            o1, o2, o3 = link_points(q, link_length, convention, link2_length)
            error = 0.0
            for name, (a, b) in (('link1', (o1, o2)), ('link2', (o2, o3))):
                marker = links[ARM_IDS[name]]
                assert marker.type == CYLINDER and marker.action == ADD, f'array {k}'
                error = max(error, ends_error(marker, a, b))
            errors.append(error)
        error = min(errors)
        assert error <= tolerance, f'array {k} (stamp {stamp}): links {error:.3g} m off'
        worst = max(worst, error)
    return len(marker_arrays), worst

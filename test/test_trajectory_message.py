"""
sampling.trajectory_message: the message its constructors would build.

Compared as messages and through the wire (serialised, then deserialised:
CDR's padding bytes are not defined, so the bytes themselves can differ).
"""

from builtin_interfaces.msg import Duration
import numpy as np
from parameter_sets import CASE_A
import pytest
from rclpy.serialization import deserialize_message, serialize_message
from trajectory_msgs.msg import JointTrajectory, JointTrajectoryPoint

from twolink_reach_ros.core.planner import plan_goal
from twolink_reach_ros.core.sampling import trajectory_message, trajectory_points

NAMES = ('joint1', 'joint2')


def reference(points, goal_id, stamp_ns, effort):
    """Build the message with the generated constructors, point by point."""
    msg = JointTrajectory()
    msg.header.stamp.sec, msg.header.stamp.nanosec = divmod(stamp_ns, 1_000_000_000)
    msg.header.frame_id = goal_id
    msg.joint_names = list(NAMES)
    for i, ns in enumerate(points.time_ns.tolist()):
        point = JointTrajectoryPoint(
            positions=points.positions[i].tolist(), velocities=points.velocities[i].tolist(),
            accelerations=points.accelerations[i].tolist(),
            time_from_start=Duration(sec=ns // 1_000_000_000, nanosec=ns % 1_000_000_000))
        if effort:
            point.effort = points.efforts[i].tolist()
        msg.points.append(point)
    return msg


@pytest.mark.parametrize('sample_period', [0.01, 0.0])
@pytest.mark.parametrize('effort', [False, True])
def test_the_message_is_the_constructors_one(sample_period, effort):
    motion = plan_goal(CASE_A, (0.0, 0.0), (1.0, -0.5)).motion
    points = trajectory_points(motion, sample_period)
    stamp_ns = 12_345_678_901
    msg = trajectory_message(points, 'goal-7', stamp_ns, NAMES, effort)
    expected = reference(points, 'goal-7', stamp_ns, effort)
    assert msg == expected
    assert deserialize_message(serialize_message(msg), JointTrajectory) == expected
    assert len(msg.points) == len(points) > 1
    last = msg.points[-1]
    assert list(last.velocities) == [0.0, 0.0]
    assert (last.time_from_start.sec * 1_000_000_000 + last.time_from_start.nanosec
            == int(points.time_ns[-1]))
    assert np.allclose([list(p.positions) for p in msg.points], points.positions)
    assert all(len(p.effort) == (2 if effort else 0) for p in msg.points)

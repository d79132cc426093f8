"""
The fields the recorder routes by, read from CDR bytes, against rclpy's own serializer.

rclpy (rmw_fastrtps's type support) writes the messages; our reader must
find in the bytes exactly what the message held, for the messages the
system sends and for edge cases (empty strings and sequences, odd lengths
before 8-byte doubles, non-ASCII ids, negative stamps), and refuse bytes
that are not a message of that type.
"""

import json

import pytest
from rclpy.serialization import serialize_message
from rosgraph_msgs.msg import Clock
from sensor_msgs.msg import JointState
from std_msgs.msg import String
from trajectory_msgs.msg import JointTrajectory, JointTrajectoryPoint
from twolink_reach_ros.recording import cdr, router
from visualization_msgs.msg import Marker, MarkerArray


def joint_state(frame_id='g1', names=('joint1', 'joint2'), positions=(0.8, 0.2), sec=12,
                nanosec=345):
    msg = JointState()
    msg.header.stamp.sec, msg.header.stamp.nanosec = sec, nanosec
    msg.header.frame_id = frame_id
    msg.name = list(names)
    msg.position = [float(p) for p in positions]
    return msg


@pytest.mark.parametrize('frame_id, names, positions', [
    ('g1', ('joint1', 'joint2'), (0.8, 0.2)),
    ('', ('joint2', 'joint1'), (-1.5, 3.25)),                    # empty id, either order
    ('ab', ('j', 'shoulder_joint_long'), (1e15, -1e-300)),       # odd lengths before doubles
    ('gøal-ü', ('joint1',), (float('inf'),)),                     # UTF-8, one joint
    ('x' * 300, (), ()),                                         # long id, no joints
])
def test_a_goal_joint_state_is_read_as_rclpy_wrote_it(frame_id, names, positions):
    data = serialize_message(joint_state(frame_id, names, positions))
    stamp, got_id, got_names, got_positions = cdr.joint_state(data)
    assert stamp == 12 * 1_000_000_000 + 345
    assert (got_id, got_names, got_positions) == (frame_id, list(names), list(positions))


def test_every_array_of_a_joint_state_is_read_as_rclpy_wrote_it():
    msg = joint_state('', ('joint1', 'joint2'), (0.1, -0.2))
    msg.velocity = [1.5, -2.5]
    msg.effort = []
    assert cdr.joint_state(serialize_message(msg), everything=True) == (
        12_000_000_345, '', ['joint1', 'joint2'], [0.1, -0.2], [1.5, -2.5], [])


def test_a_trajectory_header_is_read_as_rclpy_wrote_it():
    msg = JointTrajectory()
    msg.header.stamp.sec, msg.header.stamp.nanosec = -3, 999_999_999    # before the epoch
    msg.header.frame_id = 'stop-12'
    msg.joint_names = ['joint1', 'joint2']
    msg.points = [JointTrajectoryPoint(positions=[0.0, 1.0])]
    assert cdr.header(serialize_message(msg)) == (-3 * 1_000_000_000 + 999_999_999, 'stop-12')


@pytest.mark.parametrize('text', ['', '{"goal_id": "g", "state": "done"}', 'é' * 1001])
def test_a_string_is_read_as_rclpy_wrote_it(text):
    assert cdr.string(serialize_message(String(data=text))) == text


def test_stream_stamps_of_every_stream_type():
    clock = Clock()
    clock.clock.sec, clock.clock.nanosec = 7, 8
    marker = Marker()
    marker.header.stamp.sec, marker.header.stamp.nanosec = 9, 10
    cases = {'sensor_msgs/msg/JointState': (joint_state(), 12_000_000_345),
             'rosgraph_msgs/msg/Clock': (clock, 7_000_000_008),
             'visualization_msgs/msg/MarkerArray': (MarkerArray(markers=[marker]),
                                                    9_000_000_010)}
    for type_name, (msg, stamp) in cases.items():
        assert cdr.stream_stamp(type_name, serialize_message(msg)) == stamp
    # an empty marker array has no stamp
    assert cdr.stream_stamp('visualization_msgs/msg/MarkerArray',
                            serialize_message(MarkerArray())) is None


@pytest.mark.parametrize('case', ['empty', 'header only', 'no encapsulation', 'truncated'])
def test_bytes_that_are_no_such_message_are_refused(case):
    data = {'empty': b'', 'header only': b'\x00\x01',
            'no encapsulation': b'\x07\x07\x00\x00' + b'\x00' * 40,
            # (the padding bytes of a serialized message are whatever memory held)
            'truncated': serialize_message(joint_state())[:20]}[case]
    with pytest.raises(cdr.CdrError):
        cdr.joint_state(data)


def test_the_events_of_the_topics_carry_what_routing_needs():
    goal = cdr.event_of('twolink/goal', serialize_message(joint_state('g7')), 5, 'item')
    assert goal == router.Goal(5, 'g7', 'item', (0.8, 0.2))
    verdict = cdr.event_of('twolink/verdict', serialize_message(String(data=json.dumps(
        {'goal_id': 'g7', 'trajectory': True, 'target': [0.8, 0.2]}))), 6)
    assert verdict == router.Verdict(6, 'g7', True, None, (0.8, 0.2))
    status = cdr.event_of('twolink/status', serialize_message(String(data=json.dumps(
        {'goal_id': 'g7', 'state': 'moving', 'stamp_ns': 99}))), 7)
    assert status == router.Status(7, 'g7', 'moving', 99)
    result = cdr.event_of('twolink/result', serialize_message(String(data=json.dumps(
        {'goal_id': 'g7', 'outcome': 'succeeded', 'start_stamp_ns': 1,
         'end_stamp_ns': 2}))), 8)
    assert result == router.Result(8, 'g7', 'succeeded', 1, 2)
    # JSON numbers that are no stamps, a target that is no list of numbers
    odd = cdr.event_of('twolink/status', serialize_message(String(data=json.dumps(
        {'goal_id': 'g7', 'state': 'done', 'stamp_ns': 1.5e9}))), 7)
    assert odd.stamp_ns == 1_500_000_000
    for stamp in (True, 'x', None, [1]):
        odd = cdr.event_of('twolink/result', serialize_message(String(data=json.dumps(
            {'goal_id': 'g7', 'outcome': 'succeeded', 'start_stamp_ns': stamp,
             'end_stamp_ns': 3}))), 8)
        assert (odd.start_stamp_ns, odd.end_stamp_ns) == (None, 3)
    for target, read in ((['0.5', 1], (0.5, 1.0)), (['x', 1], ()), ([[1]], ()), ('x', None)):
        odd = cdr.event_of('twolink/verdict', serialize_message(String(data=json.dumps(
            {'goal_id': 'g7', 'target': target}))), 6)
        assert odd.target == read
    # a verdict that is not JSON: no goal id, so the router keeps it outside every run
    broken = cdr.event_of('twolink/verdict', serialize_message(String(data='{nope')), 9)
    assert broken.goal_id is None
    assert cdr.event_of('twolink/goal', b'\x00\x01\x00\x00', 10) is None

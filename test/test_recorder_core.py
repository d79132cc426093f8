"""
The recorder's chunks without ROS: one per flush_period, and a SIGKILL loses at most that.

The pure :class:`RecorderCore` gets the CDR bytes of an arm's messages (goal,
verdict, trajectory, "moving", joint states at 100 Hz for seconds, "done",
result) with receive times, and a tick every 10 ms (the node ticks every 50 ms
and wakes up when a run file's chunk is due, RecorderCore.next_due_ns).
The file's bytes copied at every tick are what a SIGKILL then would leave.
"""

import io

from mcap.exceptions import McapError
from mcap.reader import make_reader
from mcap.records import Message
from mcap.stream_reader import StreamReader
import pytest
from rclpy.serialization import serialize_message
from rosgraph_msgs.msg import Clock
from sensor_msgs.msg import JointState
from std_msgs.msg import String
from trajectory_msgs.msg import JointTrajectory
from twolink_reach_ros.control.node_parameters import RECORDER
from twolink_reach_ros.control.topics import (CLOCK_TOPIC, GOAL_TOPIC, JOINT_STATES_TOPIC,
                                              RESULT_TOPIC, STATUS_TOPIC, TOPIC_TYPES,
                                              TRAJECTORY_TOPIC, VERDICT_TOPIC)
from twolink_reach_ros.core.records import ResultRecord, StatusRecord, VerdictRecord
from twolink_reach_ros.recording.recorder_core import RecorderCore

MS = 1_000_000
S = 1_000_000_000
T0 = 1_800_000_000 * S              # receive times: the wall clock
STEP = 10 * MS                      # joint states at 100 Hz, a tick after each


def joint_state(stamp_ns, frame_id=''):
    message = JointState()
    message.header.stamp.sec, message.header.stamp.nanosec = divmod(stamp_ns, S)
    message.header.frame_id = frame_id
    message.name = ['joint1', 'joint2']
    message.position = [0.0, 0.0]
    message.velocity = [0.0, 0.0]
    return serialize_message(message)


def clock(stamp_ns):
    message = Clock()
    message.clock.sec, message.clock.nanosec = divmod(stamp_ns, S)
    return serialize_message(message)


def text(record):
    return serialize_message(String(data=record.to_json()))


def core_in(directory, **values):
    settings = RECORDER.validate({
        **{e.name: e.default for e in RECORDER.entries if e.default is not None},
        'link_length': 1.0, 'link2_mass': 1.0, 'inertia1': 1.0, 'inertia2': 1.0,
        'max_torque1': 1.0, 'max_torque2': 1.0, 'max_velocity1': 1.0, 'max_velocity2': 1.0,
        'output_dir': str(directory), **values})
    names = {role: '/' + role for role in TOPIC_TYPES}
    return RecorderCore(settings, names, lambda role: [], lambda level, line: None)


def on_disk(data):
    """Return the log times of the messages in the finished chunks of a file's bytes."""
    found = []
    try:
        for record in StreamReader(io.BytesIO(data)).records:
            if isinstance(record, Message):
                found.append(record.log_time)
    except (McapError, ValueError, EOFError):
        pass                        # the open end of a cut file
    return found


@pytest.mark.parametrize('flush_period', [1.0, 0.3])
def test_a_motion_gets_one_chunk_per_flush_period_and_a_sigkill_loses_at_most_that(
        tmp_path, flush_period):
    core = core_in(tmp_path, flush_period=flush_period)
    seconds = 6.3                                   # of motion
    period = int(flush_period * S)
    now = T0
    core.on_message(GOAL_TOPIC, joint_state(0, 'm'), now)
    now += MS
    core.on_message(VERDICT_TOPIC, text(VerdictRecord(goal_id='m', accepted=True, trajectory=True,
                                                      target=[0.1, 0.0])), now)
    trajectory = JointTrajectory()
    trajectory.header.frame_id = 'm'
    core.on_message(TRAJECTORY_TOPIC, serialize_message(trajectory), now)
    core.on_message(STATUS_TOPIC, text(StatusRecord(goal_id='m', state='moving',
                                                    stamp_ns=STEP)), now)
    path = next(tmp_path.glob('*_goal-m.mcap'))
    copies = []                                     # (instant, bytes on disk then)
    steps = int(seconds * S / STEP)
    for step in range(1, steps + 1):
        now += STEP
        core.on_message(JOINT_STATES_TOPIC, joint_state(step * STEP), now)
        core.on_message(CLOCK_TOPIC, clock(step * STEP), now)
        core.tick(now + 1)
        copies.append((now + 1, path.read_bytes()))
    now += MS
    core.on_message(STATUS_TOPIC, text(StatusRecord(goal_id='m', state='done',
                                                    stamp_ns=steps * STEP)), now)
    core.on_message(RESULT_TOPIC, text(ResultRecord(goal_id='m', outcome='succeeded')), now)
    core.finish(now + 2 * S)
    with open(path, 'rb') as stream:
        reader = make_reader(stream)
        summary = reader.get_summary()
        logged = sorted(m.log_time for _, _, m in reader.iter_messages())
    # a SIGKILL at any tick loses only what came in the last flush_period
    for instant, data in copies:
        kept = set(on_disk(data))
        lost = [t for t in logged if t <= instant - period and t not in kept]
        assert lost == [], (instant - T0, len(lost))
    # one chunk per flush_period of the stream, plus the goal's, verdict's, statuses'
    # and result's (each closes one) and the last one
    events = 5
    span = summary.statistics.message_end_time - summary.statistics.message_start_time
    assert summary.statistics.message_count == 5 + 1 + 2 * steps
    assert summary.statistics.chunk_count <= span // period + 1 + events, (
        summary.statistics.chunk_count, span / S)
    # and not fewer than the SIGKILL bound needs
    assert summary.statistics.chunk_count >= span // period

"""
The recorder's chunks without ROS: one per flush_period, and a SIGKILL loses at most that.

The pure :class:`RecorderCore` gets the CDR bytes of an arm's messages (goal,
verdict, trajectory, "moving", joint states at 100 Hz for seconds, "done",
result) with receive times, and a tick every 10 ms (the node ticks every 50 ms
and wakes up when a run file's chunk is due, RecorderCore.next_due_ns).
The file's bytes copied at every tick are what a SIGKILL then would leave.
And the messages DDS reports lost: counted in the run they belong to.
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
from twolink_reach_ros.core.units import NS
from twolink_reach_ros.recording import mcap_io, recorder_core, router
from twolink_reach_ros.recording.recorder_core import RecorderCore

MS = 1_000_000
T0 = 1_800_000_000 * NS              # receive times: the wall clock
STEP = 10 * MS                      # joint states at 100 Hz, a tick after each


def joint_state(stamp_ns, frame_id=''):
    message = JointState()
    message.header.stamp.sec, message.header.stamp.nanosec = divmod(stamp_ns, NS)
    message.header.frame_id = frame_id
    message.name = ['joint1', 'joint2']
    message.position = [0.0, 0.0]
    message.velocity = [0.0, 0.0]
    return serialize_message(message)


def clock(stamp_ns):
    message = Clock()
    message.clock.sec, message.clock.nanosec = divmod(stamp_ns, NS)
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
    period = int(flush_period * NS)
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
    steps = int(seconds * NS / STEP)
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
    core.finish(now + 2 * NS)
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
        summary.statistics.chunk_count, span / NS)
    # and not fewer than the SIGKILL bound needs
    assert summary.statistics.chunk_count >= span // period


def test_every_file_closed_is_announced_once_it_is_complete(tmp_path):
    # a goal's run, a stop's (no goal message, plan "stop"), a refused goal's, and the
    # outside file at the end: one announcement each, when the file has its footer
    announced = []

    def announce(record):
        if record.path is not None:
            mcap_io.check_file(record.path)         # complete: summary and footer
            assert mcap_io.being_written(record.path) is False
            counts = {t: info.count for t, info in mcap_io.read_topics(record.path).items()}
            assert sum(counts.values()) == record.messages
        announced.append(record)
    core = core_in(tmp_path / 'runs', close_delay=0.1)
    core.announce = announce
    now = T0
    core.on_message(GOAL_TOPIC, joint_state(0, 'g'), now)
    core.on_message(VERDICT_TOPIC, text(VerdictRecord(goal_id='g', accepted=True,
                                                      trajectory=True, target=[0.0, 0.0])), now)
    trajectory = JointTrajectory()
    trajectory.header.frame_id = 'g'
    core.on_message(TRAJECTORY_TOPIC, serialize_message(trajectory), now)
    core.on_message(STATUS_TOPIC, text(StatusRecord(goal_id='g', state='moving', stamp_ns=STEP)),
                    now)
    core.on_message(JOINT_STATES_TOPIC, joint_state(2 * STEP), now + STEP)
    core.on_message(STATUS_TOPIC, text(StatusRecord(goal_id='g', state='done',
                                                    stamp_ns=3 * STEP)), now + 2 * STEP)
    core.on_message(RESULT_TOPIC, text(ResultRecord(goal_id='g', outcome='succeeded')),
                    now + 2 * STEP)
    core.on_message(JOINT_STATES_TOPIC, joint_state(4 * STEP), now + 3 * STEP)
    core.on_message(VERDICT_TOPIC, text(VerdictRecord(goal_id='stop-1', accepted=True,
                                                      trajectory=False, plan='stop')),
                    now + 4 * STEP)
    core.on_message(RESULT_TOPIC, text(ResultRecord(goal_id='stop-1', outcome='succeeded')),
                    now + 4 * STEP)
    core.on_message(GOAL_TOPIC, joint_state(0, 'far'), now + 5 * STEP)
    core.on_message(VERDICT_TOPIC, text(VerdictRecord(goal_id='far', accepted=False,
                                                      target=[0.0, 0.0])), now + 5 * STEP)
    core.on_message(RESULT_TOPIC, text(ResultRecord(goal_id='far', outcome='rejected')),
                    now + 5 * STEP)
    for k in range(1, 200):
        core.tick(now + 5 * STEP + k * STEP)
    assert [(r.kind, r.goal_id) for r in announced] == [
        ('goal', 'g'), ('stop', 'stop-1'), ('goal', 'far')]
    goal, stop, far = announced
    assert (goal.end, goal.outcome, goal.goal_received, goal.error) == (
        'done', 'succeeded', True, None)      # the end status came first
    assert goal.path == str(next((tmp_path / 'runs').glob('*_goal-g.mcap')).absolute())
    assert goal.messages == 7       # goal, verdict, trajectory, 2 statuses, state, result
    assert (stop.goal_received, stop.outcome) == (False, 'succeeded')
    assert (far.end, far.outcome) == ('verdict', 'rejected')
    core.finish(now + 5 * NS)
    outside = announced[3:]
    assert [(r.kind, r.goal_id, r.end, r.messages) for r in outside] == [
        ('outside', None, 'shutdown', 1)]           # the state at rest after the motion
    assert all(record.recorder is None for record in announced)    # the node names itself


def test_a_run_that_cannot_be_written_is_announced_with_its_error(tmp_path):
    announced = []
    (tmp_path / 'file').write_text('not a directory')
    core = core_in(tmp_path / 'file' / 'runs', close_delay=0.1)
    core.announce = announced.append
    core.on_message(GOAL_TOPIC, joint_state(0, 'lost'), T0)
    core.on_message(VERDICT_TOPIC, text(VerdictRecord(goal_id='lost', target=[0.0, 0.0])), T0)
    core.on_message(RESULT_TOPIC, text(ResultRecord(goal_id='lost', outcome='rejected')), T0)
    for k in range(1, 100):
        core.tick(T0 + k * STEP)
    assert [(r.goal_id, r.path, r.messages) for r in announced] == [('lost', None, 0)]
    assert announced[0].error.startswith(f'output_dir {tmp_path / "file" / "runs"} is not usable')


@pytest.mark.parametrize('window', [(STEP, 50 * STEP), (25 * STEP, 50 * STEP),
                                    (STEP, 25 * STEP), (25 * STEP, 26 * STEP)],
                         ids=['gap inside', 'gap across its start', 'gap across its end',
                              'gap around it'])
@pytest.mark.parametrize('reported', ['before the gap is seen', 'after the gap is seen',
                                      'never'])
def test_joint_states_that_dds_lost_are_counted_in_the_run_whose_motion_they_fall_in(
        tmp_path, reported, window):
    # a keep-last publisher dropped 9 joint states (stamps 210..290 ms) while the recorder
    # was stopped: DDS reports the loss (the message-lost event) before or after the
    # recorder takes the state after the gap; only the run whose motion meets the gap
    # (inside it, across either end, or within it) counts it (not the queued goal's, whose
    # file is open then too), in its metadata, its announcement and its log line, and the
    # end totals; with one publisher matched, also when DDS never reports it (Fast DDS
    # answers a request for a message its history dropped with a GAP, "irrelevant"), and
    # a report after the gap is not counted twice
    announced, logged = [], []
    core = core_in(tmp_path)
    core.on_writers(JOINT_STATES_TOPIC, 1)
    core.announce = announced.append
    core.log = lambda level, line: logged.append((level, line))
    now = T0
    sequence = 0
    for goal_id in ('lossy', 'whole'):      # both files open when the loss is reported
        core.on_message(GOAL_TOPIC, joint_state(0, goal_id), now)
    for goal_id, (start, end), (first, last) in (('lossy', window, (STEP, 50 * STEP)),
                                                 ('whole', (60 * STEP, 90 * STEP),
                                                  (60 * STEP, 90 * STEP))):
        core.on_message(VERDICT_TOPIC, text(VerdictRecord(goal_id=goal_id, accepted=True,
                                                          trajectory=True)), now)
        trajectory = JointTrajectory()
        trajectory.header.frame_id = goal_id
        core.on_message(TRAJECTORY_TOPIC, serialize_message(trajectory), now)
        core.on_message(STATUS_TOPIC, text(StatusRecord(goal_id=goal_id, state='moving',
                                                        stamp_ns=start)), now)
        for stamp in range(first, last + 1, STEP):
            sequence += 1
            if goal_id == 'lossy' and 21 * STEP <= stamp <= 29 * STEP:
                continue                            # lost in the publisher's history
            now += MS
            if stamp == 30 * STEP and reported == 'before the gap is seen':
                core.on_lost(JOINT_STATES_TOPIC, 9)
            core.on_message(JOINT_STATES_TOPIC, joint_state(stamp), now, sequence=sequence)
            if stamp == 30 * STEP and reported == 'after the gap is seen':
                core.on_lost(JOINT_STATES_TOPIC, 9)
            core.tick(now)
        now += MS
        core.on_message(STATUS_TOPIC, text(StatusRecord(goal_id=goal_id, state='done',
                                                        stamp_ns=end)), now)
        core.on_message(RESULT_TOPIC, text(ResultRecord(goal_id=goal_id, outcome='succeeded')),
                        now)
        for _ in range(100):
            now += STEP
            core.tick(now)
    core.finish(now)
    by_id = {record.goal_id: record for record in announced}
    assert by_id['lossy'].messages_lost == 9 and by_id['whole'].messages_lost == 0
    lossy = mcap_io.read_metadata(by_id['lossy'].path)[mcap_io.RUN_RECORD]
    assert mcap_io.json_field(lossy, 'messages_lost') == {'/joint_states': 9}
    assert 'messages_lost' not in mcap_io.read_metadata(by_id['whole'].path)[mcap_io.RUN_RECORD]
    warnings = [line for level, line in logged if level == 'warning']
    assert any('lossy' in line and '9 messages of /joint_states' in line for line in warnings)
    assert any(line.startswith('DDS lost 9 messages of /joint_states') for line in warnings)
    assert warnings[-1].endswith('in all: 9 messages of /joint_states')


def test_a_lost_event_message_counts_in_every_file_open(tmp_path):
    # a best-effort streamed target, or any topic without stamps: not located, so every
    # file open when DDS reported it counts it
    announced = []
    core = core_in(tmp_path)
    core.announce = announced.append
    for goal_id in ('a', 'b'):
        core.on_message(GOAL_TOPIC, joint_state(0, goal_id), T0)
    core.on_lost(RESULT_TOPIC, 2)
    core.finish(T0 + NS)
    assert [(r.goal_id, r.messages_lost) for r in announced] == [('a', 2), ('b', 2)]


def test_two_publishers_interleaving_their_numbers_lose_nothing(tmp_path):
    # two joint-state publishers: their sequence numbers jump back and forth, which is
    # no loss unless DDS reports one
    announced = []
    core = core_in(tmp_path)
    core.announce = announced.append
    core.on_writers(JOINT_STATES_TOPIC, 2)
    now = T0
    core.on_message(GOAL_TOPIC, joint_state(0, 'a'), now)
    core.on_message(VERDICT_TOPIC, text(VerdictRecord(goal_id='a', accepted=True,
                                                      trajectory=True)), now)
    trajectory = JointTrajectory()
    trajectory.header.frame_id = 'a'
    core.on_message(TRAJECTORY_TOPIC, serialize_message(trajectory), now)
    core.on_message(STATUS_TOPIC, text(StatusRecord(goal_id='a', state='moving',
                                                    stamp_ns=STEP)), now)
    for i, stamp in enumerate(range(STEP, 40 * STEP, STEP)):
        now += MS
        sequence = 1000 + i // 2 if i % 2 else 1 + i // 2
        core.on_message(JOINT_STATES_TOPIC, joint_state(stamp), now, sequence=sequence)
        core.tick(now)
    now += MS
    core.on_message(STATUS_TOPIC, text(StatusRecord(goal_id='a', state='done',
                                                    stamp_ns=30 * STEP)), now)
    core.on_message(RESULT_TOPIC, text(ResultRecord(goal_id='a', outcome='succeeded')), now)
    for _ in range(100):
        now += STEP
        core.tick(now)
    core.finish(now)
    assert [r.messages_lost for r in announced if r.goal_id == 'a'] == [0]
    assert sum(r.messages_lost for r in announced) == 0 and core.dds_lost == {}


def test_a_tick_long_after_the_last_one_is_a_stall(tmp_path):
    # the node ticks every 50 ms; a gap beyond STALL_NS (stopped, starved) is logged and
    # makes the router wait for what DDS delivers again
    logged = []
    core = core_in(tmp_path)
    core.log = lambda level, line: logged.append((level, line))
    for k in range(5):
        core.wake(T0 + k * 50 * MS, T0 + k * 50 * MS)
    assert core.router._repaired_ns == 0 and not logged
    late = T0 + 200 * MS + recorder_core.STALL_NS + MS
    core.wake(late, late)
    assert core.router._repaired_ns == late + router.REPAIR_NS
    assert [level for level, _ in logged] == ['warning']
    assert 'took nothing for 1.0 s' in logged[0][1]

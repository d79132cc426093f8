"""
Run files without ROS: rosbag2's format (definitions, hashes, QoS YAML), names, writing.

The CDR bytes of the messages are made by the independent ``rosbags``
serialiser, and the files are read back by ``rosbags`` and checked by
``pymcap-cli doctor``. ``write_run`` makes the synthetic run files that
test_replay and test_recorder use too.
"""

import json
from pathlib import Path
import sys

from hypothesis import given, settings, strategies as st
import numpy as np
import pytest
from rosbags.highlevel import AnyReader
from rosbags.rosbag2.metadata import parse_qos
from rosbags.typesys import get_types_from_msg, get_typestore, Stores
from twolink_reach_ros.apps import replay
from twolink_reach_ros.control.topics import MARKERS_TOPIC, role_of, TARGET_TOPIC
from twolink_reach_ros.core.params import load_parameters
from twolink_reach_ros.core.records import StatusRecord, VerdictRecord
from twolink_reach_ros.recording import cdr as cdr_fields, mcap_io
from twolink_reach_ros.recording import rosbag2_format as fmt
import yaml

ROOT = Path(__file__).resolve().parents[1]
BIN = Path(sys.executable).parent
STORE = get_typestore(Stores.ROS2_JAZZY)
PARAMETERS = load_parameters(ROOT / 'config' / 'params.yaml')
#: Findings of pymcap-cli doctor that are no defects: SUMMARY_OFFSET_WITHOUT_GROUP on
#: any file of the mcap Python writer (an empty AttachmentIndex group is still given a
#: SummaryOffset); CHUNK_COMPRESSION_INEFFICIENT on the tiny chunks the recorder closes
#: at each goal, verdict and status (the Python writer compresses every chunk, where
#: libmcap keeps a chunk uncompressed when compression does not make it smaller).
DOCTOR_FALSE_POSITIVES = {'SUMMARY_OFFSET_WITHOUT_GROUP', 'CHUNK_COMPRESSION_INEFFICIENT'}


def doctor_problems(path):
    """
    Errors and warnings of ``pymcap-cli doctor`` less the known false positives.

    The doctor command's own calls (open_input, examine_mcap), in this process:
    the command line would spend over a second loading the whole CLI per file.
    """
    from pymcap_cli.core.input_handler import open_input
    from pymcap_cli.doctor import examine_mcap, Severity
    with open_input(str(path), buffering=0) as (stream, size):
        report = examine_mcap(stream, size, str(path))
    assert report.record_count > 0, f'no doctor report: {path}'
    return [f'{finding.code.value}: {finding.message}' for finding in report.findings
            if finding.severity in (Severity.ERROR, Severity.WARNING)
            and finding.code.value not in DOCTOR_FALSE_POSITIVES]


def cdr(type_name, **fields):
    """CDR bytes of a message, serialised by rosbags."""
    return STORE.serialize_cdr(STORE.types[type_name](**fields), type_name)


def header(sec=0, nanosec=0, frame_id=''):
    return STORE.types['std_msgs/msg/Header'](
        stamp=STORE.types['builtin_interfaces/msg/Time'](sec=sec, nanosec=nanosec),
        frame_id=frame_id)


def joint_state(position, velocity=(), frame_id='', stamp_ns=0):
    return cdr('sensor_msgs/msg/JointState',
               header=header(stamp_ns // 10**9, stamp_ns % 10**9, frame_id),
               name=['joint1', 'joint2'], position=np.array(position, dtype=float),
               velocity=np.array(velocity, dtype=float), effort=np.array([], dtype=float))


def string(payload):
    return cdr('std_msgs/msg/String', data=json.dumps(payload))


def verdict(goal_id, trajectory=True, target=(0.5, 0.2)):
    return VerdictRecord(goal_id=goal_id, accepted=True, reachable=True, region='A', T=0.5,
                         switching_times={'M1': [0.25], 'M2': [0.25]},
                         peak_velocity=[0.3, 0.2], violated=[], start=[0.0, 0.0],
                         target=list(target), trajectory=trajectory).to_dict()


def clock(stamp_ns):
    return cdr('rosgraph_msgs/msg/Clock', clock=STORE.types['builtin_interfaces/msg/Time'](
        sec=stamp_ns // 10**9, nanosec=stamp_ns % 10**9))


LOG0 = 1_700_000_000_000_000_000        # log time of the goal [ns]
START = 1_000_000_000                   # the motion's start in the arm's clock [ns]
STEP = 10_000_000


def write_run(path, goal_id='g1', velocity=(0.3, 0.2), finite_differences=False,
              earlier_motion=False, logged_late=0, end_state='done', end_index=49,
              statuses=True, result=False, namespace='', after=0, ramp=False,
              log_step_ns=1_000_000, joint2_angle=None):
    """
    Write a synthetic recorded run; return the path.

    Goal, verdict, trajectory, "moving" (stamped START), 50 joint states and
    clock messages stamped START + i STEP, then the end status (``end_state``
    stamped at state ``end_index``). ``logged_late``: that many of the last
    states are logged after the end status (a fast simulator). ``after``:
    that many states at 1.5 rad/s stamped after the end (the next motion).
    ``earlier_motion``: 5 states at 1.5 rad/s stamped before START, logged
    after the goal. ``statuses`` False: no status at all, the window comes
    from a result; ``result``: a result with the window's stamps. ``ramp``:
    the velocity grows from 0 to ``velocity`` over the 50 states. Messages are
    logged ``log_step_ns`` apart. ``joint2_angle``: the convention recorded
    in the metadata (none: a file from before the parameter).
    """
    qos = [fmt.qos_profile(depth=1000)]
    js = 'sensor_msgs/msg/JointState'
    string_type = 'std_msgs/msg/String'
    end_ns = START + end_index * STEP
    log = LOG0
    with mcap_io.BagWriter(path) as writer:
        def put(topic, type_name, data):
            nonlocal log
            log += log_step_ns
            writer.write(namespace + topic, type_name, log, data, qos)
        writer.add_metadata(mcap_io.PARAMETERS_RECORD,
                            mcap_io.parameters_record(PARAMETERS, ['joint1', 'joint2'],
                                                      joint2_angle))
        put('/twolink/goal', js, joint_state([0.5, 0.2], frame_id=goal_id))
        if earlier_motion:      # another goal still moving fast while this one waits
            for i in range(5):
                put('/joint_states', js, joint_state([0, 0], [1.5, 1.5],
                                                     stamp_ns=START - (5 - i) * STEP))
        put('/twolink/verdict', string_type, string(verdict(goal_id)))
        points = [STORE.types['trajectory_msgs/msg/JointTrajectoryPoint'](
            positions=np.array([0.0, 0.0]), velocities=np.array([], dtype=float),
            accelerations=np.array([], dtype=float), effort=np.array([], dtype=float),
            time_from_start=STORE.types['builtin_interfaces/msg/Duration'](sec=0, nanosec=0))]
        put('/twolink/trajectory', 'trajectory_msgs/msg/JointTrajectory',
            cdr('trajectory_msgs/msg/JointTrajectory', header=header(frame_id=goal_id),
                joint_names=['joint1', 'joint2'], points=points))
        if statuses:
            put('/twolink/status', string_type, string(StatusRecord(
                goal_id=goal_id, state='moving', stamp_ns=START).to_dict()))
        stream = []
        for i in range(50):
            stamp = START + i * STEP
            if ramp:
                speed = [v * i / 49 for v in velocity]
                position = [v * (i * 0.01) ** 2 / (2 * 0.49) for v in velocity]
            else:
                speed = list(velocity)
                position = [velocity[0] * i * 0.01, velocity[1] * i * 0.01]
            stream.append(('/joint_states', js, joint_state(
                position, [] if finite_differences else speed, stamp_ns=stamp)))
            stream.append(('/clock', 'rosgraph_msgs/msg/Clock', clock(stamp)))
        for i in range(after):
            stream.append(('/joint_states', js, joint_state(
                [0, 0], [1.5, 1.5], stamp_ns=end_ns + (i + 1) * STEP)))
        late = stream[len(stream) - 2 * logged_late - after:] if logged_late else []
        for message in stream[:len(stream) - len(late)]:
            put(*message)
        if statuses:
            put('/twolink/status', string_type, string(StatusRecord(
                goal_id=goal_id, state=end_state, stamp_ns=end_ns,
                final_position_error=[1e-4, 2e-4], final_velocity_error=[0.0, 1e-3],
                reason='preempted by g2' if end_state == 'preempted' else None).to_dict()))
        for message in late:
            put(*message)
        if result:
            put('/twolink/result', string_type, string({
                'goal_id': goal_id, 'outcome': 'succeeded' if end_state == 'done' else end_state,
                'start_stamp_ns': START, 'end_stamp_ns': end_ns}))
        writer.add_metadata(mcap_io.RUN_RECORD, {'goal_id': goal_id, 'end': end_state})
    return path


@pytest.mark.parametrize('type_name', [
    'sensor_msgs/msg/JointState', 'std_msgs/msg/String',
    'trajectory_msgs/msg/JointTrajectory', 'rosgraph_msgs/msg/Clock'])
def test_definition_is_rosbag2_format_and_matches_the_hash(type_name):
    text = fmt.message_definition(type_name)
    own = fmt.interface_file(type_name, '.msg').read_text()
    assert text.startswith(own)
    blocks = text.split('\n' + '=' * 80 + '\n')
    names = [block.split('\n', 1)[0] for block in blocks[1:]]
    assert all(name.startswith('MSG: ') for name in names)
    assert len(names) == len(set(names))          # each nested type once
    # rosbags parses the text independently; its RIHS01 hash of the parsed
    # definition equals the installed type hash only if every nested type is right.
    store = get_typestore(Stores.EMPTY)
    store.register(get_types_from_msg(text, type_name))
    assert store.hash_rihs01(type_name) == fmt.type_hash(type_name)
    assert fmt.type_hash(type_name).startswith('RIHS01_')


def test_trajectory_definition_nests_each_type_once_in_rosbag2_order():
    text = fmt.message_definition('trajectory_msgs/msg/JointTrajectory')
    names = [line for line in text.splitlines() if line.startswith('MSG: ')]
    assert names == ['MSG: std_msgs/Header', 'MSG: builtin_interfaces/Time',
                     'MSG: trajectory_msgs/JointTrajectoryPoint',
                     'MSG: builtin_interfaces/Duration']
    assert '\n\n' + '=' * 80 + '\nMSG: std_msgs/Header\n' in text


def test_unknown_type_raises():
    with pytest.raises(fmt.DefinitionError):
        fmt.message_definition('no_such_msgs/msg/Nothing')
    with pytest.raises(ImportError):
        fmt.message_class('std_msgs/msg/NoSuchType')
    assert fmt.type_name_of(fmt.message_class('std_msgs/msg/String')) == 'std_msgs/msg/String'


def test_qos_yaml_is_what_rosbag2_jazzy_writes():
    text = fmt.qos_yaml([fmt.qos_profile(depth=1000, deadline=fmt.DURATION_INFINITE)])
    assert text.splitlines()[:4] == ['- history: keep_last', '  depth: 1000',
                                     '  reliability: reliable', '  durability: volatile']
    assert yaml.safe_load(text)[0]['deadline'] == {'sec': 9223372036, 'nsec': 854775807}
    parsed = parse_qos(text)[0]                 # rosbags reads it as rosbag2 would
    assert parsed.depth == 1000 and parsed.reliability.name == 'RELIABLE'
    assert parsed.avoid_ros_namespace_conventions is False
    assert fmt.qos_yaml([]) == '[]'
    assert fmt.parse_qos_yaml(text)[0]['reliability'] == 'reliable'
    assert fmt.parse_qos_yaml(': : bad') == []


def hand_written_qos_yaml(profiles):
    """Emit the YAML as the recorder did before yaml.safe_dump (kept as the reference)."""
    if not profiles:
        return '[]'
    lines = []
    for profile in profiles:
        profile = fmt.qos_profile(**profile)
        first = True
        for key, value in profile.items():
            lead = '- ' if first else '  '
            first = False
            if isinstance(value, dict):
                lines.append(f'{lead}{key}:')
                lines.append(f'    sec: {int(value["sec"])}')
                lines.append(f'    nsec: {int(value["nsec"])}')
            elif isinstance(value, bool):
                lines.append(f'{lead}{key}: {"true" if value else "false"}')
            else:
                lines.append(f'{lead}{key}: {value}')
    return '\n'.join(lines)


DURATIONS = st.fixed_dictionaries({'sec': st.integers(0, 9223372036),
                                   'nsec': st.integers(0, 999_999_999)})
PROFILES = st.builds(
    fmt.qos_profile,
    reliability=st.sampled_from(['reliable', 'best_effort', 'system_default', 'unknown',
                                 'best_available']),
    durability=st.sampled_from(['volatile', 'transient_local', 'system_default', 'unknown',
                                'best_available']),
    history=st.sampled_from(['keep_last', 'keep_all', 'system_default', 'unknown']),
    depth=st.integers(0, 2**31), deadline=DURATIONS, lifespan=DURATIONS,
    liveliness=st.sampled_from(['automatic', 'manual_by_topic', 'system_default', 'unknown',
                                'best_available']),
    liveliness_lease_duration=DURATIONS, avoid_ros_namespace_conventions=st.booleans())


@given(st.lists(PROFILES, max_size=4))
@settings(max_examples=100, deadline=None)
def test_qos_yaml_from_safe_dump_is_byte_identical_to_the_hand_written_one(profiles):
    assert fmt.qos_yaml(profiles) == hand_written_qos_yaml(profiles)


def test_qos_of_an_rclpy_profile():
    from rclpy.qos import DurabilityPolicy, QoSProfile, ReliabilityPolicy
    from rclpy.duration import Duration
    profile = QoSProfile(depth=7, reliability=ReliabilityPolicy.BEST_EFFORT,
                         durability=DurabilityPolicy.TRANSIENT_LOCAL,
                         deadline=Duration(seconds=1, nanoseconds=5))
    values = fmt.qos_to_dict(profile)
    assert values['depth'] == 7 and values['reliability'] == 'best_effort'
    assert values['durability'] == 'transient_local'
    assert values['deadline'] == {'sec': 1, 'nsec': 5}
    assert parse_qos(fmt.qos_yaml([values]))[0].durability.name == 'TRANSIENT_LOCAL'


def marker_array(stamps):
    """Build a MarkerArray of one marker per stamp with the rosbags typestore."""
    types = STORE.types
    zero = types['builtin_interfaces/msg/Duration'](sec=0, nanosec=0)
    markers = [types['visualization_msgs/msg/Marker'](
        header=header(sec, nanosec, 'map'), ns='arm', id=i, type=0, action=0,
        pose=types['geometry_msgs/msg/Pose'](
            position=types['geometry_msgs/msg/Point'](x=0.0, y=0.0, z=0.0),
            orientation=types['geometry_msgs/msg/Quaternion'](x=0.0, y=0.0, z=0.0, w=1.0)),
        scale=types['geometry_msgs/msg/Vector3'](x=1.0, y=1.0, z=1.0),
        color=types['std_msgs/msg/ColorRGBA'](r=1.0, g=0.0, b=0.0, a=1.0), lifetime=zero,
        frame_locked=False, points=[], colors=[], texture_resource='',
        texture=types['sensor_msgs/msg/CompressedImage'](
            header=header(), format='', data=np.array([], dtype=np.uint8)),
        uv_coordinates=[], text='', mesh_resource='',
        mesh_file=types['visualization_msgs/msg/MeshFile'](
            filename='', data=np.array([], dtype=np.uint8)),
        mesh_use_embedded_materials=False)
        for i, (sec, nanosec) in enumerate(stamps)]
    return types['visualization_msgs/msg/MarkerArray'](markers=markers)


@pytest.mark.parametrize('little_endian', [True, False])
def test_stamps_read_from_cdr_bytes(little_endian):
    def raw(message, type_name):
        return bytes(STORE.serialize_cdr(message, type_name, little_endian=little_endian))
    js = STORE.deserialize_cdr(joint_state([1, 2], [3, 4], stamp_ns=7 * 10**9 + 123),
                               'sensor_msgs/msg/JointState')
    assert cdr_fields.stream_stamp('sensor_msgs/msg/JointState', raw(
        js, 'sensor_msgs/msg/JointState')) == 7 * 10**9 + 123
    time = STORE.types['builtin_interfaces/msg/Time'](sec=-2, nanosec=999_999_999)
    clock_message = STORE.types['rosgraph_msgs/msg/Clock'](clock=time)
    assert cdr_fields.stream_stamp('rosgraph_msgs/msg/Clock', raw(
        clock_message, 'rosgraph_msgs/msg/Clock')) == -2 * 10**9 + 999_999_999
    drawn = raw(marker_array([(5, 6), (8, 9)]), 'visualization_msgs/msg/MarkerArray')
    assert cdr_fields.stream_stamp('visualization_msgs/msg/MarkerArray', drawn) == 5 * 10**9 + 6
    empty = raw(marker_array([]), 'visualization_msgs/msg/MarkerArray')
    assert cdr_fields.stream_stamp('visualization_msgs/msg/MarkerArray', empty) is None
    assert cdr_fields.stream_stamp('sensor_msgs/msg/JointState', b'\0\1\0\0') is None
    assert cdr_fields.stream_stamp('std_msgs/msg/String', raw(
        STORE.types['std_msgs/msg/String'](data='x' * 20), 'std_msgs/msg/String')) is None


@pytest.mark.parametrize('goal_id, expected', [
    ('goal-3', 'goal-3'), ('../../etc/x', '_.._etc_x'), ('/abs/path', '_abs_path'),
    ('', 'unnamed'), (None, 'unnamed'), ('...', 'unnamed'), ('a b\n\0c', 'a_b__c'),
    ('ü', '_'), ('x' * 500, 'x' * mcap_io.MAX_GOAL_ID_LENGTH)])
def test_sanitize_goal_id(goal_id, expected):
    assert mcap_io.sanitize_goal_id(goal_id) == expected


def test_run_file_name_pattern():
    name = mcap_io.run_file_name('../x', 1_797_123_785_835_900_581)
    match = mcap_io.RUN_FILE_PATTERN.match(name)
    assert match and match['goal'] == '_x' and match['ms'] == '835'
    assert '/' not in name


def test_written_file_is_read_back_by_rosbags_and_passes_doctor(tmp_path):
    path = write_run(tmp_path / 'run.mcap', result=True)
    assert doctor_problems(path) == []
    with AnyReader([path]) as reader:
        topics = {c.topic: c for c in reader.connections}
        # every topic but the markers (a synthetic run has no visualizer)
        # (a synthetic run has no visualizer and no streamed target)
        assert {role_of(t) for t in topics} == (set(mcap_io.RECORDED_TOPICS)
                                                - {MARKERS_TOPIC, TARGET_TOPIC})
        for topic, connection in topics.items():
            assert connection.msgtype == mcap_io.RECORDED_TOPICS[role_of(topic)]
        assert topics['/joint_states'].msgcount == 50
        assert topics['/twolink/status'].msgcount == 2
        assert topics['/twolink/goal'].ext.offered_qos_profiles[0].depth == 1000
        decoded = [reader.deserialize(raw, c.msgtype)
                   for c, _, raw in reader.messages(connections=[topics['/joint_states']])]
        counts = {topic: c.msgcount for topic, c in topics.items()}
    assert [float(m.position[0]) for m in decoded] == pytest.approx(
        [0.3 * i * 0.01 for i in range(50)])
    info = mcap_io.read_topics(path)            # from the file's statistics
    assert {topic: t.count for topic, t in info.items()} == counts
    assert info['/clock'].type_hash == fmt.type_hash('rosgraph_msgs/msg/Clock')
    assert mcap_io.read_parameters(path)['max_velocity2'] == PARAMETERS.max_velocity2
    messages = mcap_io.read_messages(path, topics=['/twolink/verdict'])
    assert len(messages) == 1 and json.loads(messages[0].message.data)['goal_id'] == 'g1'


def test_writer_never_overwrites(tmp_path):
    path = write_run(tmp_path / 'run.mcap')
    with pytest.raises(FileExistsError):
        mcap_io.BagWriter(path)
    assert mcap_io.read_topics(path)['/joint_states'].count == 50


def recovered_count(broken, out):
    """Messages that replay --recover gets out of a copy of a file still being written."""
    return replay.recover(broken, out)


def test_flush_puts_the_open_chunk_on_disk(tmp_path):
    # a chunk far larger than the messages: without flush nothing but the header is on disk
    path = tmp_path / 'open.mcap'
    writer = mcap_io.BagWriter(path, chunk_size=10**8)
    for i in range(10):
        writer.write('/joint_states', 'sensor_msgs/msg/JointState', 1000 + i,
                     joint_state([i, 0], stamp_ns=i))
    assert writer.pending_since_ns == 1000
    (tmp_path / 'a.mcap').write_bytes(path.read_bytes())       # what a SIGKILL leaves
    with pytest.raises(mcap_io.McapFileError, match='only the MCAP header'):
        replay.recover(tmp_path / 'a.mcap', tmp_path / 'a-out.mcap')
    writer.flush()
    assert writer.pending_since_ns is None
    for i in range(10, 15):
        writer.write('/joint_states', 'sensor_msgs/msg/JointState', 1000 + i,
                     joint_state([i, 0], stamp_ns=i))
    (tmp_path / 'b.mcap').write_bytes(path.read_bytes())
    assert recovered_count(tmp_path / 'b.mcap', tmp_path / 'b-out.mcap') == 10
    writer.flush()
    (tmp_path / 'c.mcap').write_bytes(path.read_bytes())
    assert recovered_count(tmp_path / 'c.mcap', tmp_path / 'c-out.mcap') == 15
    positions = [m.message.position[0] for m in mcap_io.read_messages(tmp_path / 'c-out.mcap')]
    assert positions == list(range(15))
    writer.close()
    mcap_io.check_file(path)


def test_a_full_chunk_goes_to_disk_without_flush(tmp_path):
    path = tmp_path / 'small-chunks.mcap'
    writer = mcap_io.BagWriter(path, chunk_size=2048)
    for i in range(100):
        writer.write('/joint_states', 'sensor_msgs/msg/JointState', 1000 + i,
                     joint_state([i, 0], stamp_ns=i))
        if writer.pending_since_ns is None:     # that message closed a chunk
            (tmp_path / 'copy.mcap').unlink(missing_ok=True)
            (tmp_path / 'copy.mcap').write_bytes(path.read_bytes())
            last = i
    out = tmp_path / 'out.mcap'
    assert recovered_count(tmp_path / 'copy.mcap', out) == last + 1
    writer.close()

"""
mcap_io without ROS: definitions, hashes, QoS YAML, names, files, summaries, replay --summary.

The CDR bytes of the messages are made by the independent ``rosbags``
serialiser, and every file is read back by ``rosbags`` and checked by
``pymcap-cli doctor``.
"""

import json
from pathlib import Path
import subprocess
import sys

import numpy as np
import pytest
from rosbags.highlevel import AnyReader
from rosbags.rosbag2.metadata import parse_qos
from rosbags.typesys import get_types_from_msg, get_typestore, Stores
from twolink_reach_ros import mcap_io
from twolink_reach_ros.params import load_parameters
from twolink_reach_ros.topics import MARKERS_TOPIC, RESULT_TOPIC, role_of
import yaml

ROOT = Path(__file__).resolve().parents[1]
BIN = Path(sys.executable).parent
STORE = get_typestore(Stores.ROS2_JAZZY)
PARAMETERS = load_parameters(ROOT / 'config' / 'params.yaml')
#: The one finding pymcap-cli doctor reports for any file of the mcap Python writer
#: (an empty AttachmentIndex group is still given a SummaryOffset); not a defect.
DOCTOR_FALSE_POSITIVES = {'SUMMARY_OFFSET_WITHOUT_GROUP'}


def doctor_problems(path):
    """Errors and warnings of ``pymcap-cli doctor`` less the known false positive."""
    result = subprocess.run([str(BIN / 'pymcap-cli'), 'doctor', '--format', 'jsonl', str(path)],
                            capture_output=True, text=True, timeout=60)
    lines = [json.loads(line) for line in result.stdout.splitlines() if line.startswith('{')]
    summaries = [x for x in lines if x.get('type') == 'summary']
    assert summaries, f'no doctor summary: {result.stdout} {result.stderr}'
    assert summaries[0]['complete'] is True
    return [x for x in lines if x.get('type') == 'finding'
            and x['severity'] in ('error', 'warning')
            and x['code'] not in DOCTOR_FALSE_POSITIVES]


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
    return {'goal_id': goal_id, 'accepted': True, 'error': None, 'reachable': True,
            'region': 'A', 'T': 0.5, 'switching_times': [0.25], 'peak_velocity': [0.3, 0.2],
            'violated': [], 'start': [0.0, 0.0], 'target': list(target),
            'trajectory': trajectory}


def write_run(path, goal_id='g1', velocity=(0.3, 0.2), finite_differences=False,
              earlier_motion=False):
    """Write a synthetic recorded run: goal, verdict, trajectory, statuses, 50 states, clock."""
    t = 1_700_000_000_000_000_000
    step = 10_000_000
    qos = [mcap_io.qos_profile(depth=1000)]
    js = 'sensor_msgs/msg/JointState'
    string_type = 'std_msgs/msg/String'
    with mcap_io.BagWriter(path) as writer:
        writer.add_metadata(mcap_io.PARAMETERS_RECORD,
                            mcap_io.parameters_record(PARAMETERS, ['joint1', 'joint2']))
        writer.write('/twolink/goal', js, t, joint_state([0.5, 0.2], frame_id=goal_id), qos)
        if earlier_motion:   # another goal still moving fast while this one waits
            for i in range(5):
                writer.write('/joint_states', js, t + i, joint_state([0, 0], [1.5, 1.5]))
        writer.write('/twolink/verdict', string_type, t + step, string(verdict(goal_id)), qos)
        points = [STORE.types['trajectory_msgs/msg/JointTrajectoryPoint'](
            positions=np.array([0.0, 0.0]), velocities=np.array([], dtype=float),
            accelerations=np.array([], dtype=float), effort=np.array([], dtype=float),
            time_from_start=STORE.types['builtin_interfaces/msg/Duration'](sec=0, nanosec=0))]
        writer.write('/twolink/trajectory', 'trajectory_msgs/msg/JointTrajectory', t + step,
                     cdr('trajectory_msgs/msg/JointTrajectory', header=header(frame_id=goal_id),
                         joint_names=['joint1', 'joint2'], points=points), qos)
        writer.write('/twolink/status', string_type, t + 2 * step,
                     string({'goal_id': goal_id, 'state': 'moving'}), qos)
        for i in range(50):
            stamp = t + (3 + i) * step
            position = [velocity[0] * i * 0.01, velocity[1] * i * 0.01]
            writer.write('/joint_states', js, stamp, joint_state(
                position, [] if finite_differences else velocity, stamp_ns=i * step))
            writer.write('/clock', 'rosgraph_msgs/msg/Clock', stamp, cdr(
                'rosgraph_msgs/msg/Clock',
                clock=STORE.types['builtin_interfaces/msg/Time'](sec=0, nanosec=i * step)))
        writer.write('/twolink/status', string_type, t + 60 * step, string(
            {'goal_id': goal_id, 'state': 'done', 'final_position_error': [1e-4, -2e-4],
             'final_velocity_error': [0.0, 1e-3]}), qos)
        writer.add_metadata(mcap_io.RUN_RECORD, {'goal_id': goal_id, 'end': 'done'})
    return path


@pytest.mark.parametrize('type_name', [
    'sensor_msgs/msg/JointState', 'std_msgs/msg/String',
    'trajectory_msgs/msg/JointTrajectory', 'rosgraph_msgs/msg/Clock'])
def test_definition_is_rosbag2_format_and_matches_the_hash(type_name):
    text = mcap_io.message_definition(type_name)
    own = mcap_io.interface_file(type_name, '.msg').read_text()
    assert text.startswith(own)
    blocks = text.split('\n' + '=' * 80 + '\n')
    names = [block.split('\n', 1)[0] for block in blocks[1:]]
    assert all(name.startswith('MSG: ') for name in names)
    assert len(names) == len(set(names))          # each nested type once
    # rosbags parses the text independently; its RIHS01 hash of the parsed
    # definition equals the installed type hash only if every nested type is right.
    store = get_typestore(Stores.EMPTY)
    store.register(get_types_from_msg(text, type_name))
    assert store.hash_rihs01(type_name) == mcap_io.type_hash(type_name)
    assert mcap_io.type_hash(type_name).startswith('RIHS01_')


def test_trajectory_definition_nests_each_type_once_in_rosbag2_order():
    text = mcap_io.message_definition('trajectory_msgs/msg/JointTrajectory')
    names = [line for line in text.splitlines() if line.startswith('MSG: ')]
    assert names == ['MSG: std_msgs/Header', 'MSG: builtin_interfaces/Time',
                     'MSG: trajectory_msgs/JointTrajectoryPoint',
                     'MSG: builtin_interfaces/Duration']
    assert '\n\n' + '=' * 80 + '\nMSG: std_msgs/Header\n' in text


def test_unknown_type_raises():
    with pytest.raises(mcap_io.DefinitionError):
        mcap_io.message_definition('no_such_msgs/msg/Nothing')


def test_qos_yaml_is_what_rosbag2_jazzy_writes():
    text = mcap_io.qos_yaml([mcap_io.qos_profile(depth=1000, deadline=mcap_io.DURATION_INFINITE)])
    assert text.splitlines()[:4] == ['- history: keep_last', '  depth: 1000',
                                     '  reliability: reliable', '  durability: volatile']
    assert yaml.safe_load(text)[0]['deadline'] == {'sec': 9223372036, 'nsec': 854775807}
    parsed = parse_qos(text)[0]
    assert parsed.depth == 1000 and parsed.reliability.name == 'RELIABLE'
    assert parsed.avoid_ros_namespace_conventions is False
    assert mcap_io.qos_yaml([]) == '[]'
    assert mcap_io.parse_qos_yaml(text)[0]['reliability'] == 'reliable'
    assert mcap_io.parse_qos_yaml(': : bad') == []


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
    path = write_run(tmp_path / 'run.mcap')
    assert doctor_problems(path) == []
    with AnyReader([path]) as reader:
        topics = {c.topic: c for c in reader.connections}
        assert {role_of(t) for t in topics} == set(mcap_io.RECORDED_TOPICS) - {
            RESULT_TOPIC, MARKERS_TOPIC}
        for topic, connection in topics.items():
            assert connection.msgtype == mcap_io.RECORDED_TOPICS[role_of(topic)]
        assert topics['/joint_states'].msgcount == 50
        assert topics['/twolink/status'].msgcount == 2
        assert topics['/twolink/goal'].ext.offered_qos_profiles[0].depth == 1000
        decoded = [reader.deserialize(raw, c.msgtype)
                   for c, _, raw in reader.messages(connections=[topics['/joint_states']])]
    assert [float(m.position[0]) for m in decoded] == pytest.approx(
        [0.3 * i * 0.01 for i in range(50)])
    assert mcap_io.read_topics(path)['/clock'].type_hash == mcap_io.type_hash(
        'rosgraph_msgs/msg/Clock')
    assert mcap_io.read_parameters(path)['max_velocity2'] == PARAMETERS.max_velocity2
    messages = mcap_io.read_messages(path, topics=['/twolink/verdict'])
    assert len(messages) == 1 and json.loads(messages[0].message.data)['goal_id'] == 'g1'


def test_writer_never_overwrites(tmp_path):
    path = write_run(tmp_path / 'run.mcap')
    with pytest.raises(FileExistsError):
        mcap_io.BagWriter(path)
    assert mcap_io.read_topics(path)['/joint_states'].count == 50


def test_summary_of_a_run(tmp_path):
    result = mcap_io.summarize(write_run(tmp_path / 'run.mcap', goal_id='g7'))
    assert result['goal_id'] == 'g7'
    assert result['target'] == [0.5, 0.2]
    assert (result['reachable'], result['region'], result['T']) == (True, 'A', 0.5)
    assert result['done'] is True
    assert result['final_position_error'] == [1e-4, -2e-4]
    assert result['peak_velocity'] == pytest.approx([0.3, 0.2])
    assert result['limits'] == [PARAMETERS.max_velocity1, PARAMETERS.max_velocity2]
    assert result['within_limits'] is True
    assert result['topics']['/joint_states'] == 50
    text = mcap_io.format_summary(result)
    assert 'g7' in text and 'region=A' in text and 'within limits:   yes' in text


def test_summary_measures_only_its_own_motion_and_flags_excess(tmp_path):
    fast = write_run(tmp_path / 'fast.mcap', velocity=(0.5, 0.2), finite_differences=True,
                     earlier_motion=True)
    result = mcap_io.summarize(fast)
    # the 1.5 rad/s states of the earlier goal come before this goal's "moving"
    assert result['peak_velocity'] == pytest.approx([0.5, 0.2])
    assert result['within_limits'] is False     # 0.5 > max_velocity1 = 0.316
    assert result['velocity_ratio'][0] == pytest.approx(0.5 / PARAMETERS.max_velocity1)


def run_summary(path):
    return subprocess.run([str(BIN / 'replay'), '--summary', str(path)],
                          capture_output=True, text=True, timeout=60)


def test_replay_summary_command(tmp_path):
    path = write_run(tmp_path / 'run.mcap', goal_id='cli-1')
    result = run_summary(path)
    assert result.returncode == 0, result.stderr
    assert 'goal id:         cli-1' in result.stdout
    assert 'peak velocity:   [0.3, 0.2] rad/s' in result.stdout
    as_json = subprocess.run([str(BIN / 'replay'), '--summary', '--json', str(path)],
                             capture_output=True, text=True, timeout=60)
    assert json.loads(as_json.stdout)['region'] == 'A'


@pytest.mark.parametrize('kind, message', [
    ('missing', 'no such file'), ('empty', 'empty file'), ('garbage', 'not an MCAP file'),
    ('truncated', 'truncated MCAP file'), ('corrupt', 'unreadable MCAP file'),
    ('directory', 'not a regular file')])
def test_bad_files_give_one_line_and_exit_code_1(tmp_path, kind, message):
    good = write_run(tmp_path / 'good.mcap').read_bytes()
    path = tmp_path / f'{kind}.mcap'
    if kind == 'empty':
        path.write_bytes(b'')
    elif kind == 'garbage':
        path.write_bytes(b'this is not an mcap file at all\n' * 10)
    elif kind == 'truncated':
        path.write_bytes(good[:len(good) // 2])
    elif kind == 'corrupt':
        path.write_bytes(good[:len(good) // 2] + b'\0' * 64 + good[-8:])
    elif kind == 'directory':
        path.mkdir()
    with pytest.raises(mcap_io.McapFileError, match=message):
        mcap_io.summarize(path)
    result = run_summary(path)
    assert result.returncode == 1
    assert result.stdout == ''
    assert len(result.stderr.strip().splitlines()) == 1
    assert message in result.stderr and 'Traceback' not in result.stderr

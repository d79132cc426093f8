"""
The samples shipped in docs/ are what today's code writes: structure, not timings.

A run file of docs/runs/ is compared with a run that the recorder's own core
(``RecorderCore``, the code the node runs) records here from messages of every
kind: the same header, the same channels (schemas from the installed .msg
files, encodings, channel metadata, type hashes, QoS profile fields), the same
metadata records with the same keys, the same fields in each JSON record, and a
run of a motion holds every topic of a run. Every message must also decode as
today's installed type. ``docs/study.csv`` must have the columns and cases
``bench/study.py`` writes. ``tools/update-pictures --record-runs`` records the
runs again (and draws their pictures); test_demo.py compares them with a fresh
run of the real nodes.
"""

from dataclasses import fields
import importlib.util
import json
from pathlib import Path
import subprocess

from mcap.reader import make_reader
import pytest
from rclpy.serialization import deserialize_message, serialize_message
from rosgraph_msgs.msg import Clock
from sensor_msgs.msg import JointState
from std_msgs.msg import String
from trajectory_msgs.msg import JointTrajectory, JointTrajectoryPoint
from twolink_reach_ros.control.node_parameters import RECORDER
from twolink_reach_ros.control.topics import (CLOCK_TOPIC, GOAL_TOPIC, JOINT_STATES_TOPIC,
                                              MARKERS_TOPIC, RESULT_TOPIC, role_of,
                                              STATUS_TOPIC, TARGET_TOPIC, TOPIC_TYPES,
                                              TRAJECTORY_TOPIC, VERDICT_TOPIC)
from twolink_reach_ros.core.params import load_parameters
from twolink_reach_ros.core.records import ResultRecord, StatusRecord, VerdictRecord
from twolink_reach_ros.core.units import NS
from twolink_reach_ros.recording import mcap_io
from twolink_reach_ros.recording.recorder_core import RecorderCore
from twolink_reach_ros.recording.rosbag2_format import (message_class, parse_qos_yaml,
                                                        qos_to_dict)
from twolink_reach_ros.ros.recorder import SUBSCRIPTIONS
from visualization_msgs.msg import Marker, MarkerArray

ROOT = Path(__file__).resolve().parents[1]
RUNS = sorted((ROOT / 'docs' / 'runs').glob('*.mcap'))
#: The JSON records of the String topics.
RECORDS = {VERDICT_TOPIC: VerdictRecord, STATUS_TOPIC: StatusRecord,
           RESULT_TOPIC: ResultRecord}


def test_every_sample_under_docs_is_checked_here():
    """Pictures are checked by tools/update-pictures --check (test_pictures.py)."""
    shipped = subprocess.run(['git', 'ls-files', 'docs'], cwd=ROOT, capture_output=True,
                             text=True, check=True).stdout.split()
    samples = {name for name in shipped if not name.endswith(('.md', '.png'))}
    assert samples == {str(p.relative_to(ROOT)) for p in RUNS} | {'docs/study.csv'}
    assert RUNS


# -- run files ------------------------------------------------------------------

def _stamped(message, stamp_ns):
    message.header.stamp.sec, message.header.stamp.nanosec = divmod(stamp_ns, NS)
    return message


def record_fresh_run(directory, arm, joint2_angle):
    """Record one run of a motion with the recorder's core, a message of every kind."""
    settings = RECORDER.validate({**arm.as_dict(), 'joint2_angle': joint2_angle,
                                  'output_dir': str(directory)})
    names = {role: '/' + role for role in TOPIC_TYPES}
    offered = {role: [qos_to_dict(qos)] for role, (_, qos) in SUBSCRIPTIONS.items()}
    core = RecorderCore(settings, names, offered.__getitem__, lambda level, text: None)
    now = 1_800_000_000 * NS
    goal = _stamped(JointState(name=['joint1', 'joint2'], position=[0.1, 0.2]), 0)
    goal.header.frame_id = 'fresh'
    trajectory = JointTrajectory(joint_names=['joint1', 'joint2'], points=[
        JointTrajectoryPoint(positions=[0.0, 0.0]), JointTrajectoryPoint(positions=[0.1, 0.2])])
    trajectory.header.frame_id = 'fresh'
    start, end = 2 * NS, 3 * NS
    messages = [
        (GOAL_TOPIC, goal),
        (VERDICT_TOPIC, String(data=VerdictRecord(goal_id='fresh', accepted=True,
                                                  trajectory=True).to_json())),
        (TRAJECTORY_TOPIC, trajectory),
        (STATUS_TOPIC, String(data=StatusRecord(goal_id='fresh', state='moving',
                                                stamp_ns=start).to_json()))]
    for stamp in range(start, end + 1, NS // 10):
        marker = _stamped(Marker(), stamp)
        messages += [(JOINT_STATES_TOPIC, _stamped(JointState(name=['joint1', 'joint2'],
                                                              position=[0.0, 0.0]), stamp)),
                     (CLOCK_TOPIC, Clock(clock=marker.header.stamp)),
                     (MARKERS_TOPIC, MarkerArray(markers=[marker]))]
    messages += [
        (STATUS_TOPIC, String(data=StatusRecord(goal_id='fresh', state='done',
                                                stamp_ns=end).to_json())),
        (RESULT_TOPIC, String(data=ResultRecord(goal_id='fresh', outcome='succeeded',
                                                start_stamp_ns=start,
                                                end_stamp_ns=end).to_json()))]
    for role, message in messages:
        now += 10_000_000
        core.on_message(role, serialize_message(message), now)
        core.tick(now)
    core.finish(now + 5 * NS)
    path, = directory.glob('*_goal-fresh.mcap')
    return path


def structure(path):
    """
    Return what a run file is made of, without its timings and values.

    The header, then per topic role: message encoding, schema (name, encoding,
    text), channel metadata keys, type hash and the fields of its QoS
    profiles; the metadata records with their keys; the fields of the JSON
    records.
    """
    with open(path, 'rb') as stream:
        reader = make_reader(stream)
        header = reader.get_header()
        summary = reader.get_summary()
        metadata = {record.name: sorted(record.metadata) for record in reader.iter_metadata()}
        channels = {}
        for channel in summary.channels.values():
            schema = summary.schemas[channel.schema_id]
            channels[role_of(channel.topic)] = (
                channel.message_encoding, schema.name, schema.encoding,
                schema.data.decode('utf-8'), sorted(channel.metadata),
                channel.metadata.get('topic_type_hash'),
                [sorted(p) for p in parse_qos_yaml(channel.metadata.get(
                    'offered_qos_profiles', ''))][:1])
        keys = {}
        for _, channel, message in reader.iter_messages():
            role = role_of(channel.topic)
            if role in RECORDS:
                keys.setdefault(role, set()).update(json.loads(
                    deserialize_message(message.data, String).data))
    return {'header': (header.profile, header.library), 'channels': channels,
            'metadata': metadata, 'record fields': keys}


@pytest.fixture(scope='module')
def fresh(tmp_path_factory):
    """Return the structure of a run the recorder's core records today, for a sample's arm."""
    found = {}

    def of(sample):
        recorded = mcap_io.read_parameters(sample)
        arm = load_parameters(ROOT / 'config' / 'params.yaml')
        key = recorded.get('joint2_angle')
        if key not in found:
            found[key] = structure(record_fresh_run(tmp_path_factory.mktemp('fresh'), arm, key))
        return found[key]
    return of


@pytest.mark.parametrize('sample', RUNS, ids=[p.name for p in RUNS])
def test_a_shipped_run_is_what_the_recorder_writes_today(sample, fresh):
    expected, found = fresh(sample), structure(sample)
    assert found['header'] == expected['header']
    # a run of a motion holds every topic of a run (the streamed target is a stream's)
    assert sorted(found['channels']) == sorted(set(TOPIC_TYPES) - {TARGET_TOPIC})
    assert sorted(expected['channels']) == sorted(found['channels'])
    for role, channel in found['channels'].items():
        assert channel == expected['channels'][role], role
    assert found['metadata'] == expected['metadata']
    assert found['record fields'] == expected['record fields']
    # the record fields are those of the typed records, every one written
    assert found['record fields'] == {role: {f.name for f in fields(cls)}
                                      for role, cls in RECORDS.items()}


@pytest.mark.parametrize('sample', RUNS, ids=[p.name for p in RUNS])
def test_a_shipped_run_is_a_whole_run_of_the_shipped_arm(sample):
    """Every message decodes as today's type; the run is complete; the arm is params.yaml's."""
    from ros_harness import run_problems
    with open(sample, 'rb') as stream:
        for _, channel, message in make_reader(stream).iter_messages():
            deserialize_message(message.data, message_class(TOPIC_TYPES[role_of(
                channel.topic)]))
    missing, count, published = run_problems(sample)
    assert missing == [] and count == published > 0
    recorded = mcap_io.read_parameters(sample)
    arm = load_parameters(ROOT / 'config' / 'params.yaml')
    assert {k: recorded[k] for k in arm.as_dict()} == arm.as_dict()
    assert recorded['joint2_angle'] == arm.joint2_angle


# -- the study ------------------------------------------------------------------

def test_the_shipped_study_has_the_columns_and_cases_the_study_writes():
    spec = importlib.util.spec_from_file_location('study', ROOT / 'bench' / 'study.py')
    study = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(study)
    path = ROOT / 'docs' / 'study.csv'
    assert path.read_text().splitlines()[0] == ','.join(study.FIELDS)
    rows = study.read_rows(path)
    assert [(r['sweep'], r['com_offset'], r['mass_scale'], r['strategy']) for r in rows] == [
        (*case, strategy) for case in study.cases() for strategy in study.STRATEGIES] + [
        (*case, strategy) for case in study.full_cases() for strategy in study.FULL_STRATEGIES]
    exact = next(r for r in rows if r['sweep'] == 'com_offset' and r['com_offset'] == 0.0
                 and r['strategy'] == 'open loop')
    for row in rows:
        if row['total_time'] is not None:
            assert row['time_ratio'] == pytest.approx(row['total_time'] / exact['planned_T'])

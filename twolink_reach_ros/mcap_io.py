"""
Rosbag2-compatible MCAP files of the recorded runs: writing, reading, summaries.

No rclpy here: the recorder hands in the raw CDR bytes it received and the
QoS profiles as plain dicts; reading uses the independent ``rosbags`` reader
(messages) and the ``mcap`` reader (metadata records, channel metadata).

A file written here looks like one of ``ros2 bag record -s mcap`` (Jazzy):
profile ``ros2``; one schema per type, encoding ``ros2msg``, text built from
the installed ``.msg`` files the way rosbag2's LocalMessageDefinitionSource
does; channels with message encoding ``cdr`` and the metadata
``offered_qos_profiles`` (YAML, bag version 9 form) and ``topic_type_hash``
(RIHS01). On top of that, the metadata record ``twolink_parameters`` holds
the arm parameters and ``twolink_run`` what the recorder knows of the run.
"""

from collections import namedtuple
import datetime
import json
import math
import os
from pathlib import Path
import re
import sys

from mcap.reader import make_reader
from mcap.records import Channel, Message, Metadata, Schema
from mcap.stream_reader import StreamReader
from mcap.writer import CompressionType, Writer

from twolink_reach_ros.topics import (CLOCK_TOPIC, GOAL_TOPIC, JOINT_STATES_TOPIC,  # noqa: F401
                                      role_of, STATUS_TOPIC, TOPIC_TYPES, TRAJECTORY_TOPIC,
                                      VERDICT_TOPIC)

#: Names of the MCAP metadata records written by the recorder.
PARAMETERS_RECORD = 'twolink_parameters'
RUN_RECORD = 'twolink_run'

#: The topics of a run and their message types (the recorder subscribes to all).
RECORDED_TOPICS = TOPIC_TYPES

MCAP_MAGIC = b'\x89MCAP0\r\n'
LIBRARY = 'twolink_reach_ros recorder (mcap python)'
MAX_GOAL_ID_LENGTH = 64
#: rmw's RMW_DURATION_INFINITE as rosbag2 writes it.
DURATION_INFINITE = {'sec': 9223372036, 'nsec': 854775807}
DURATION_UNSPECIFIED = {'sec': 0, 'nsec': 0}

_PRIMITIVE_TYPES = frozenset((
    'bool', 'byte', 'char', 'float32', 'float64', 'int8', 'uint8', 'int16', 'uint16',
    'int32', 'uint32', 'int64', 'uint64', 'string', 'wstring'))
# The field types of a .msg text, as rosbag2 finds them ("pkg/Type" in "pkg/Type[] x").
_MSG_FIELD_TYPE = re.compile(r'(?:^|\n)\s*([a-zA-Z0-9_/]+)(?:\[[^\]]*\])?\s+')
_UNSAFE_ID_CHARACTERS = re.compile(r'[^A-Za-z0-9._-]')


class McapFileError(Exception):
    """A file that is not a readable MCAP recording; the text is one line for the user."""


class DefinitionError(LookupError):
    """A message type whose installed definition cannot be found."""


# ---------------------------------------------------------------------------
# Message definitions and type hashes of the installed interface packages


def _prefixes():
    """Install prefixes to search for ``share/<pkg>``: the ament ones, then this Python's."""
    prefixes = [p for p in os.environ.get('AMENT_PREFIX_PATH', '').split(os.pathsep) if p]
    for prefix in (sys.prefix, sys.base_prefix):
        if prefix not in prefixes:
            prefixes.append(prefix)
    return prefixes


def _split_type(type_name):
    """Return (package, namespace, name) of ``pkg/msg/Type`` or ``pkg/Type``."""
    parts = type_name.split('/')
    if len(parts) == 2:
        return parts[0], 'msg', parts[1]
    if len(parts) == 3:
        return tuple(parts)
    raise DefinitionError(f'not a message type name: {type_name!r}')


def interface_file(type_name, extension):
    """Path of the installed ``share/<pkg>/<ns>/<Type><extension>`` of a type."""
    package, namespace, name = _split_type(type_name)
    for prefix in _prefixes():
        path = Path(prefix) / 'share' / package / namespace / (name + extension)
        if path.is_file():
            return path
    raise DefinitionError(f'no installed {name}{extension} for {type_name} '
                          f'(searched the prefixes {_prefixes()})')


def _dependencies(text, package):
    """Return the non-primitive field types of a .msg text, sorted like rosbag2's std::set."""
    found = set()
    for match in _MSG_FIELD_TYPE.finditer(text):
        field_type = match.group(1)
        if field_type in _PRIMITIVE_TYPES:
            continue
        found.add(field_type if '/' in field_type else f'{package}/{field_type}')
    return sorted(found)


def message_definition(type_name):
    """
    Return the complete ``ros2msg`` definition of ``type_name`` as rosbag2 writes it.

    The top-level .msg text comes first; every type it depends on, recursively
    and each once, follows as a line of 80 ``=``, a line ``MSG: pkg/Type`` and
    its .msg text, in rosbag2's order (depth first, dependencies sorted).
    """
    seen = set()

    def text_of(name, depth):
        if depth <= 0:
            raise DefinitionError(f'definition of {type_name} nests too deeply')
        text = interface_file(name, '.msg').read_text(encoding='utf-8')
        result = text
        for dependency in _dependencies(text, _split_type(name)[0]):
            if dependency not in seen:
                seen.add(dependency)
                result += '\n' + '=' * 80 + '\nMSG: ' + dependency + '\n'
                result += text_of(dependency, depth - 1)
        return result

    return text_of(type_name, 50)


def type_hash(type_name):
    """Return the RIHS01 type hash of ``type_name`` from its installed ``.json``."""
    path = interface_file(type_name, '.json')
    full_name = '/'.join(_split_type(type_name))
    for entry in json.loads(path.read_text(encoding='utf-8')).get('type_hashes', []):
        if entry.get('type_name') == full_name:
            return entry['hash_string']
    raise DefinitionError(f'{path} has no type hash for {full_name}')


# ---------------------------------------------------------------------------
# QoS profiles in rosbag2's YAML


def qos_profile(reliability='reliable', durability='volatile', history='keep_last', depth=10,
                deadline=None, lifespan=None, liveliness='automatic',
                liveliness_lease_duration=None, avoid_ros_namespace_conventions=False):
    """Return a QoS profile as the dict :func:`qos_yaml` writes (durations: sec/nsec dicts)."""
    return {
        'history': history,
        'depth': int(depth),
        'reliability': reliability,
        'durability': durability,
        'deadline': dict(deadline or DURATION_UNSPECIFIED),
        'lifespan': dict(lifespan or DURATION_UNSPECIFIED),
        'liveliness': liveliness,
        'liveliness_lease_duration': dict(liveliness_lease_duration or DURATION_UNSPECIFIED),
        'avoid_ros_namespace_conventions': bool(avoid_ros_namespace_conventions),
    }


def qos_yaml(profiles):
    """Serialise QoS profile dicts as rosbag2 Jazzy's ``offered_qos_profiles`` YAML."""
    if not profiles:
        return '[]'
    lines = []
    for profile in profiles:
        profile = qos_profile(**profile)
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


def parse_qos_yaml(text):
    """Parse ``offered_qos_profiles`` YAML into a list of dicts (empty when unusable)."""
    import yaml
    try:
        profiles = yaml.safe_load(text) if text else []
    except yaml.YAMLError:
        return []
    return [p for p in profiles if isinstance(p, dict)] if isinstance(profiles, list) else []


# ---------------------------------------------------------------------------
# File names


def sanitize_goal_id(goal_id):
    """
    Make a goal id safe as part of a file name: only [A-Za-z0-9._-], bounded, no dots first.

    Every other character becomes ``_``; leading dots are dropped (no hidden
    files, no ``..``); the result has at most MAX_GOAL_ID_LENGTH characters and
    is ``unnamed`` when nothing is left.
    """
    text = _UNSAFE_ID_CHARACTERS.sub('_', str(goal_id if goal_id is not None else ''))
    text = text.lstrip('.')[:MAX_GOAL_ID_LENGTH].rstrip('.')
    return text or 'unnamed'


def run_file_name(goal_id, stamp_ns):
    """
    File name of a run: local date and time of its goal, then the sanitised goal id.

    For example ``20261213-101502.123_goal-3.mcap``.
    """
    moment = datetime.datetime.fromtimestamp(stamp_ns / 1e9)
    return (f'{moment:%Y%m%d-%H%M%S}.{moment.microsecond // 1000:03d}'
            f'_goal-{sanitize_goal_id(goal_id)}.mcap')


#: What a run file name looks like (the goal id is sanitised).
RUN_FILE_PATTERN = re.compile(
    r'^(?P<date>\d{8})-(?P<time>\d{6})\.(?P<ms>\d{3})_goal-(?P<goal>[A-Za-z0-9_-][A-Za-z0-9._-]*?)'
    r'(?:~(?P<n>\d+))?\.mcap$')


# ---------------------------------------------------------------------------
# Writing


class BagWriter:
    """
    One rosbag2-compatible MCAP file; channels are registered on first use.

    ``write(topic, type_name, log_time_ns, data, qos_profiles)`` stores the
    raw CDR bytes of one message with log_time = publish_time = the receive
    time. ``close()`` writes the summary and footer; it is safe to call twice.
    The file is created exclusively: an existing file is never overwritten.
    """

    def __init__(self, path, chunk_size=256 * 1024):
        self.path = Path(path)
        self._stream = open(self.path, 'xb')
        try:
            self._writer = Writer(self._stream, chunk_size=chunk_size,
                                  compression=CompressionType.ZSTD)
            self._writer.start(profile='ros2', library=LIBRARY)
        except Exception:
            self._stream.close()
            raise
        self._schemas = {}
        self._channels = {}
        self._sequences = {}
        self.message_count = 0
        self.closed = False

    def _schema_id(self, type_name):
        if type_name not in self._schemas:
            self._schemas[type_name] = self._writer.register_schema(
                name=type_name, encoding='ros2msg',
                data=message_definition(type_name).encode('utf-8'))
        return self._schemas[type_name]

    def add_topic(self, topic, type_name, qos_profiles=()):
        """Register ``topic`` (once) and return its channel id."""
        if topic not in self._channels:
            metadata = {'offered_qos_profiles': qos_yaml(list(qos_profiles)),
                        'topic_type_hash': type_hash(type_name)}
            self._channels[topic] = self._writer.register_channel(
                topic=topic, message_encoding='cdr',
                schema_id=self._schema_id(type_name), metadata=metadata)
            self._sequences[topic] = 0
        return self._channels[topic]

    def write(self, topic, type_name, log_time_ns, data, qos_profiles=()):
        """Write the raw CDR bytes of one message received at ``log_time_ns``."""
        channel = self.add_topic(topic, type_name, qos_profiles)
        self._writer.add_message(channel_id=channel, log_time=int(log_time_ns),
                                 publish_time=int(log_time_ns), data=bytes(data),
                                 sequence=self._sequences[topic])
        self._sequences[topic] += 1
        self.message_count += 1
        # the writer keeps the open chunk in memory and writes it out when it is
        # full: flushing then hands it to the OS, so a killed recorder leaves a
        # file readable up to its last complete chunk (nothing to do otherwise)
        self._stream.flush()

    def add_metadata(self, name, values):
        """Write an MCAP metadata record; keys and values become strings."""
        self._writer.add_metadata(name, {str(k): str(v) for k, v in values.items()})

    def close(self):
        """Write the summary and footer and close the file."""
        if self.closed:
            return
        self.closed = True
        try:
            self._writer.finish()
        finally:
            self._stream.close()

    def __enter__(self):
        return self

    def __exit__(self, *exc_info):
        self.close()


def parameters_record(parameters, joint_names=None):
    """Return the ``twolink_parameters`` record: parameter name -> repr of the value."""
    values = parameters.as_dict() if hasattr(parameters, 'as_dict') else dict(parameters)
    record = {name: repr(float(value)) for name, value in values.items()}
    if joint_names is not None:
        record['joint_names'] = json.dumps(list(joint_names))
    return record


# ---------------------------------------------------------------------------
# Reading

RecordedMessage = namedtuple('RecordedMessage', 'topic type_name log_time data message')
TopicSummary = namedtuple('TopicSummary', 'topic type_name count offered_qos_profiles type_hash')


def check_file(path):
    """Raise McapFileError (one clear line) unless ``path`` looks like a complete MCAP file."""
    path = Path(path)
    if not path.exists():
        raise McapFileError(f'{path}: no such file')
    if not path.is_file():
        raise McapFileError(f'{path}: not a regular file')
    try:
        size = path.stat().st_size
        with open(path, 'rb') as stream:
            head = stream.read(len(MCAP_MAGIC))
            if size >= 2 * len(MCAP_MAGIC):
                stream.seek(size - len(MCAP_MAGIC))
            tail = stream.read(len(MCAP_MAGIC))
    except OSError as error:
        raise McapFileError(f'{path}: cannot read: {error.strerror}') from None
    if size == 0:
        raise McapFileError(f'{path}: empty file, not an MCAP recording')
    if head != MCAP_MAGIC[:len(head)] or len(head) < len(MCAP_MAGIC):
        raise McapFileError(f'{path}: not an MCAP file (bad magic bytes)')
    if tail != MCAP_MAGIC or size < 2 * len(MCAP_MAGIC):
        raise McapFileError(
            f'{path}: truncated MCAP file (no footer): the writer was stopped before '
            'closing it')


def _wrap_errors(path, action):
    """Run ``action()``; turn any reader failure into a one-line McapFileError."""
    check_file(path)
    try:
        return action()
    except McapFileError:
        raise
    except Exception as error:  # noqa: B902 - mcap, rosbags and OS errors alike
        text = f'{type(error).__name__}: {error}'.splitlines() or ['']
        raise McapFileError(f'{path}: unreadable MCAP file: {text[0]}') from None


def read_metadata(path):
    """Return the MCAP metadata records of a file: name -> {key: value} (strings)."""
    def action():
        records = {}
        with open(path, 'rb') as stream:
            for record in make_reader(stream).iter_metadata():
                records[record.name] = dict(record.metadata)
        return records
    return _wrap_errors(path, action)


def read_parameters(path):
    """Return the recorded arm parameters as floats (and joint_names), or {} if none."""
    record = read_metadata(path).get(PARAMETERS_RECORD, {})
    values = {}
    for key, text in record.items():
        try:
            values[key] = json.loads(text) if key == 'joint_names' else float(text)
        except ValueError:
            continue
    return values


def read_topics(path):
    """Return topic -> TopicSummary(type_name, count, offered_qos_profiles, type_hash)."""
    def action():
        with open(path, 'rb') as stream:
            summary = make_reader(stream).get_summary()
        if summary is None:
            raise McapFileError(f'{path}: MCAP file without a summary section')
        counts = summary.statistics.channel_message_counts if summary.statistics else {}
        topics = {}
        for channel_id, channel in summary.channels.items():
            schema = summary.schemas.get(channel.schema_id)
            topics[channel.topic] = TopicSummary(
                channel.topic, schema.name if schema else '',
                counts.get(channel_id, 0),
                channel.metadata.get('offered_qos_profiles', ''),
                channel.metadata.get('topic_type_hash', ''))
        return topics
    return _wrap_errors(path, action)


def read_messages(path, topics=None, decode=True):
    """
    Return the messages of a file in log-time order, read with ``rosbags``.

    Each is a RecordedMessage(topic, type_name, log_time [ns], data [raw CDR
    bytes], message [the rosbags object, or None when ``decode`` is false]).
    The type definitions come from the file itself.
    """
    from rosbags.highlevel import AnyReader

    def action():
        result = []
        with AnyReader([Path(path)]) as reader:
            connections = [c for c in reader.connections
                           if topics is None or c.topic in topics]
            for connection, timestamp, raw in reader.messages(connections=connections):
                message = reader.deserialize(raw, connection.msgtype) if decode else None
                result.append(RecordedMessage(connection.topic, connection.msgtype,
                                              timestamp, bytes(raw), message))
        return result
    return _wrap_errors(path, action)


# ---------------------------------------------------------------------------
# Summary of a run


def _json_or_none(text):
    try:
        value = json.loads(text)
    except (TypeError, ValueError):
        return None
    return value if isinstance(value, dict) else None


def _peak_velocities(states, names):
    """Peak |velocity| per joint of recorded joint states (finite differences if empty)."""
    peaks = [0.0, 0.0]
    previous = None
    measured = False
    for log_time, message in states:
        order = list(message.name)
        try:
            index = [order.index(n) for n in names]
        except ValueError:
            index = [0, 1]
        if len(message.velocity) >= 2:
            values = [abs(float(message.velocity[i])) for i in index]
            measured = True
        elif len(message.position) >= 2:
            stamp = message.header.stamp.sec + message.header.stamp.nanosec * 1e-9
            position = [float(message.position[i]) for i in index]
            values = None
            if previous is not None and stamp > previous[0]:
                values = [abs(p - q) / (stamp - previous[0])
                          for p, q in zip(position, previous[1])]
            previous = (stamp, position)
            if values is None:
                continue
            measured = True
        else:
            continue
        peaks = [max(p, v) for p, v in zip(peaks, values)]
    return peaks if measured else None


def summarize(path, tolerance=1e-3):
    """
    Summarise one run file; return a dict (no ROS needed).

    Keys: ``file``, ``goal_id``, ``target`` (rad, joint order), ``verdict``
    (the verdict JSON of the goal, or None), ``reachable``, ``region``,
    ``T`` (s), ``status`` (the final status JSON, or None), ``done``,
    ``final_position_error``, ``final_velocity_error``, ``peak_velocity``
    (measured from /joint_states while the goal moved, rad/s), ``limits``
    (max_velocity1/2 from the metadata, or None), ``velocity_ratio``,
    ``within_limits`` (peak <= limit * (1 + tolerance); None when unknown),
    ``topics`` (topic -> count), ``duration`` (s), ``parameters`` and
    ``run`` (the ``twolink_run`` record). Raises McapFileError for an
    unusable file.
    """
    metadata = read_metadata(path)
    run = metadata.get(RUN_RECORD, {})
    parameters = read_parameters(path)
    messages = read_messages(path)
    names = parameters.get('joint_names') or ['joint1', 'joint2']

    goals = [m for m in messages if role_of(m.topic) == GOAL_TOPIC]
    verdicts = [(m.log_time, _json_or_none(m.message.data))
                for m in messages if role_of(m.topic) == VERDICT_TOPIC]
    statuses = [(m.log_time, _json_or_none(m.message.data))
                for m in messages if role_of(m.topic) == STATUS_TOPIC]
    goal_id = run.get('goal_id')
    if goal_id is None and verdicts and verdicts[0][1]:
        goal_id = verdicts[0][1].get('goal_id')
    if goal_id is None and goals:
        goal_id = goals[0].message.header.frame_id or None

    verdict = next((v for _, v in verdicts if v and v.get('goal_id') == goal_id), None)
    verdict_time = next((t for t, v in verdicts if v and v.get('goal_id') == goal_id), None)
    own = [(t, s) for t, s in statuses if s and s.get('goal_id') == goal_id]
    done = next(((t, s) for t, s in own if s.get('state') == 'done'), None)
    moving = next((t for t, s in own if s.get('state') == 'moving'), None)

    target = None
    if verdict and isinstance(verdict.get('target'), list):
        target = [float(x) for x in verdict['target']]
    elif goals:
        goal = goals[0].message
        by_name = dict(zip(list(goal.name), [float(x) for x in goal.position]))
        target = ([by_name[n] for n in names] if all(n in by_name for n in names)
                  else [float(x) for x in goal.position])

    start = moving if moving is not None else verdict_time
    end = done[0] if done else math.inf
    states = [(m.log_time, m.message) for m in messages if role_of(m.topic) == JOINT_STATES_TOPIC
              and (start is None or start <= m.log_time <= end)]
    peaks = _peak_velocities(states, names)
    limits = None
    if 'max_velocity1' in parameters and 'max_velocity2' in parameters:
        limits = [parameters['max_velocity1'], parameters['max_velocity2']]
    ratio = within = None
    if peaks is not None and limits is not None:
        ratio = [p / a for p, a in zip(peaks, limits)]
        within = all(p <= a * (1.0 + tolerance) for p, a in zip(peaks, limits))

    counts = {}
    for message in messages:
        counts[message.topic] = counts.get(message.topic, 0) + 1
    status = done[1] if done else (own[-1][1] if own else None)
    return {
        'file': str(path),
        'goal_id': goal_id,
        'target': target,
        'verdict': verdict,
        'accepted': verdict.get('accepted') if verdict else None,
        'reachable': verdict.get('reachable') if verdict else None,
        'region': verdict.get('region') if verdict else None,
        'T': verdict.get('T') if verdict else None,
        'status': status,
        'done': done is not None,
        'final_position_error': done[1].get('final_position_error') if done else None,
        'final_velocity_error': done[1].get('final_velocity_error') if done else None,
        'peak_velocity': peaks,
        'limits': limits,
        'velocity_ratio': ratio,
        'within_limits': within,
        'topics': counts,
        'duration': ((messages[-1].log_time - messages[0].log_time) * 1e-9
                     if messages else 0.0),
        'parameters': parameters,
        'run': run,
    }


def _fmt(values, unit=''):
    if values is None:
        return 'n/a'
    if isinstance(values, (list, tuple)):
        return '[' + ', '.join(_fmt(v) for v in values) + ']' + (f' {unit}' if unit else '')
    if isinstance(values, float):
        return f'{values:.6g}' + (f' {unit}' if unit else '')
    return str(values) + (f' {unit}' if unit else '')


def format_summary(summary):
    """Return the text ``replay --summary`` prints for a summary dict."""
    lines = [f'file:            {summary["file"]}',
             f'goal id:         {summary["goal_id"]}',
             f'target:          {_fmt(summary["target"], "rad")}']
    verdict = summary['verdict']
    if verdict is None:
        lines.append('verdict:         none recorded')
    else:
        lines.append(f'verdict:         accepted={verdict.get("accepted")} '
                     f'reachable={verdict.get("reachable")} region={verdict.get("region")}'
                     + (f' error={verdict.get("error")}' if verdict.get('error') else ''))
        lines.append(f'T:               {_fmt(summary["T"], "s")}')
    if summary['done']:
        lines.append(f'final error:     position {_fmt(summary["final_position_error"], "rad")},'
                     f' velocity {_fmt(summary["final_velocity_error"], "rad/s")}')
    else:
        lines.append('final error:     n/a (no "done" status recorded)')
    lines.append(f'peak velocity:   {_fmt(summary["peak_velocity"], "rad/s")} (measured)')
    lines.append(f'limits:          {_fmt(summary["limits"], "rad/s")}')
    if summary['within_limits'] is not None:
        lines.append(f'within limits:   {"yes" if summary["within_limits"] else "NO"} '
                     f'(ratio {_fmt(summary["velocity_ratio"])})')
    lines.append('topics:          ' + ', '.join(
        f'{t} {n}' for t, n in sorted(summary['topics'].items())))
    lines.append(f'duration:        {summary["duration"]:.3f} s'
                 + (f', ended by {summary["run"]["end"]}' if summary['run'].get('end') else ''))
    return '\n'.join(lines)


def recover(path, out_path):
    """
    Rewrite what is readable of a damaged run file into a valid MCAP file.

    A recorder killed in the middle of a run (SIGKILL, power loss) leaves a
    file without summary and footer; every chunk written before is intact.
    This reads the records in order up to the first damaged one and writes
    the schemas, channels (with their metadata), messages and metadata
    records again, with a summary. Returns the number of messages recovered.
    Raises McapFileError when not even the header can be read.
    """
    path, out_path = Path(path), Path(out_path)
    if not path.is_file():
        raise McapFileError(f'{path}: no such file')
    schemas, channels, messages, metadata = {}, {}, [], []
    with open(path, 'rb') as stream:
        try:
            for record in StreamReader(stream, skip_magic=False).records:
                if isinstance(record, Schema):
                    schemas[record.id] = record
                elif isinstance(record, Channel):
                    channels[record.id] = record
                elif isinstance(record, Message):
                    messages.append(record)
                elif isinstance(record, Metadata):
                    metadata.append(record)
        except Exception as error:  # noqa: B902 - the damage ends the readable part
            if not schemas and not messages:
                raise McapFileError(f'{path}: nothing readable ({error})') from None
    with open(out_path, 'xb') as stream:
        writer = Writer(stream, compression=CompressionType.ZSTD)
        writer.start(profile='ros2', library=LIBRARY)
        schema_ids = {old: writer.register_schema(name=s.name, encoding=s.encoding, data=s.data)
                      for old, s in schemas.items()}
        channel_ids = {}
        for old, channel in channels.items():
            if channel.schema_id in schema_ids:
                channel_ids[old] = writer.register_channel(
                    topic=channel.topic, message_encoding=channel.message_encoding,
                    schema_id=schema_ids[channel.schema_id], metadata=channel.metadata)
        count = 0
        for message in messages:
            if message.channel_id in channel_ids:
                writer.add_message(channel_id=channel_ids[message.channel_id],
                                   log_time=message.log_time, data=message.data,
                                   publish_time=message.publish_time,
                                   sequence=message.sequence)
                count += 1
        for record in metadata:
            writer.add_metadata(record.name, record.metadata)
        writer.add_metadata('twolink_recovered', {'from': str(path), 'messages': str(count)})
        writer.finish()
    return count

"""
Run files: rosbag2-compatible MCAP writing and reading (no rclpy).

The recorder hands in the raw CDR bytes it received and the QoS profiles as
plain dicts; what rosbag2 needs besides the messages (schemas, type hashes,
QoS YAML) comes from :mod:`rosbag2_format`. Reading uses the independent
``rosbags`` reader (messages) and the ``mcap`` reader (metadata records,
channels, statistics). The run summary is :func:`replay.summarize`.

A file written here looks like one of ``ros2 bag record -s mcap`` (Jazzy):
profile ``ros2``; one schema per type, encoding ``ros2msg``; channels with
message encoding ``cdr`` and the metadata ``offered_qos_profiles`` and
``topic_type_hash``. On top of that, the metadata record
``twolink_parameters`` holds the arm parameters and ``twolink_run`` what the
recorder knows of the run (written when the run is closed).
"""

import datetime
import fcntl
from functools import lru_cache
import json
import os
from pathlib import Path
import re
import time
from typing import (Any, BinaryIO, Callable, Iterable, Mapping, NamedTuple, Optional,
                    Protocol, TypeVar, Union)

from mcap.reader import make_reader
from mcap.writer import CompressionType, Writer

from twolink_reach_ros.control.topics import TOPIC_TYPES
from twolink_reach_ros.core.units import NS
from twolink_reach_ros.recording.rosbag2_format import (message_definition, qos_yaml,
                                                        QosProfile, type_hash)

#: A file's path, as text or as a Path.
PathLike = Union[str, 'os.PathLike[str]']
#: What an action returns (wrap_errors).
Result = TypeVar('Result')

#: Names of the MCAP metadata records written by the recorder.
PARAMETERS_RECORD = 'twolink_parameters'
RUN_RECORD = 'twolink_run'
#: The metadata record of an outside file (what belonged to no run), in place of RUN_RECORD.
OUTSIDE_RECORD = 'twolink_outside'

#: The topics of a run and their message types (the recorder subscribes to all).
RECORDED_TOPICS = TOPIC_TYPES

MCAP_MAGIC = b'\x89MCAP0\r\n'
LIBRARY = 'twolink_reach_ros recorder (mcap python)'
MAX_GOAL_ID_LENGTH = 64
_UNSAFE_ID_CHARACTERS = re.compile(r'[^A-Za-z0-9._-]')


class McapFileError(Exception):
    """A file that is not a readable MCAP recording; the text is one line for the user."""


# ---------------------------------------------------------------------------
# File names


def sanitize_goal_id(goal_id: object) -> str:
    """
    Make a goal id safe as part of a file name: only [A-Za-z0-9._-], bounded, no dots first.

    Every other character becomes ``_``; leading dots are dropped (no hidden
    files, no ``..``); the result has at most MAX_GOAL_ID_LENGTH characters and
    is ``unnamed`` when nothing is left.
    """
    text = _UNSAFE_ID_CHARACTERS.sub('_', str(goal_id if goal_id is not None else ''))
    text = text.lstrip('.')[:MAX_GOAL_ID_LENGTH].rstrip('.')
    return text or 'unnamed'


def run_file_name(goal_id: object, stamp_ns: int) -> str:
    """
    File name of a run: local date and time of its first message, then the sanitised goal id.

    For example ``20261213-101502.123_goal-3.mcap``.
    """
    moment = datetime.datetime.fromtimestamp(stamp_ns / NS)
    return (f'{moment:%Y%m%d-%H%M%S}.{moment.microsecond // 1000:03d}'
            f'_goal-{sanitize_goal_id(goal_id)}.mcap')


def outside_file_name(stamp_ns: int) -> str:
    """
    File name of an outside file: the local date and time of its first message.

    For example ``20261213-101502.123_outside.mcap``.
    """
    moment = datetime.datetime.fromtimestamp(stamp_ns / NS)
    return f'{moment:%Y%m%d-%H%M%S}.{moment.microsecond // 1000:03d}_outside.mcap'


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
    time. Messages collect in the open chunk, which goes to the file when it
    reaches ``chunk_size`` or at :meth:`flush`; a killed writer leaves every
    finished chunk readable (``replay --recover``). ``pending_since_ns`` is
    the log time of the oldest message not yet in the file (None when none).
    ``close()`` writes the summary and footer; it is safe to call twice.
    The file is created exclusively: an existing file is never overwritten.
    From its creation to its close the writer holds an exclusive advisory
    lock on it (:func:`fcntl.flock`), which tells a reader a file still
    being written from one whose writer was killed (the kernel drops the
    lock with the process): :func:`check_file`.
    """

    def __init__(self, path: PathLike, chunk_size: int = 256 * 1024) -> None:
        self.path = Path(path)
        self._stream = open(self.path, 'xb')
        _lock(self._stream)
        try:
            self._writer = Writer(self._stream, chunk_size=chunk_size,
                                  compression=CompressionType.ZSTD)
            self._writer.start(profile='ros2', library=LIBRARY)
            self._stream.flush()
        except Exception:
            self._stream.close()
            raise
        self._schemas: dict[str, int] = {}        # type name -> schema id
        self._channels: dict[str, int] = {}       # topic -> channel id
        self._sequences: dict[str, int] = {}      # topic -> its next sequence number
        self.message_count = 0
        self.pending_since_ns: Optional[int] = None
        self.closed = False

    def _schema_id(self, type_name: str) -> int:
        if type_name not in self._schemas:
            self._schemas[type_name] = self._writer.register_schema(
                name=type_name, encoding='ros2msg',
                data=message_definition(type_name).encode('utf-8'))
        return self._schemas[type_name]

    def add_topic(self, topic: str, type_name: str,
                  qos_profiles: Iterable[QosProfile] = ()) -> int:
        """Register ``topic`` (once) and return its channel id."""
        if topic not in self._channels:
            metadata = {'offered_qos_profiles': _qos_yaml(json.dumps(list(qos_profiles))),
                        'topic_type_hash': type_hash(type_name)}
            self._channels[topic] = self._writer.register_channel(
                topic=topic, message_encoding='cdr',
                schema_id=self._schema_id(type_name), metadata=metadata)
            self._sequences[topic] = 0
        return self._channels[topic]

    def write(self, topic: str, type_name: str, log_time_ns: int, data: bytes,
              qos_profiles: Iterable[QosProfile] = ()) -> None:
        """Write the raw CDR bytes of one message received at ``log_time_ns``."""
        channel = self.add_topic(topic, type_name, qos_profiles)
        log_time_ns = int(log_time_ns)
        position = self._stream.tell()
        self._writer.add_message(channel_id=channel, log_time=log_time_ns,
                                 publish_time=log_time_ns, data=bytes(data),
                                 sequence=self._sequences[topic])
        self._sequences[topic] += 1
        self.message_count += 1
        if self._stream.tell() != position:
            # the chunk was full and went out, this message with it: hand it to the OS
            self._stream.flush()
            self.pending_since_ns = None
        elif self.pending_since_ns is None or log_time_ns < self.pending_since_ns:
            self.pending_since_ns = log_time_ns

    @property
    def size(self) -> int:
        """Return the bytes written so far (the open chunk not counted)."""
        return self._stream.tell()

    def flush(self) -> None:
        """Close the open chunk and hand the file to the OS (a killed writer keeps it)."""
        if self.pending_since_ns is not None:
            self._writer.flush()
            self.pending_since_ns = None

    def add_metadata(self, name: str, values: Mapping[str, object]) -> None:
        """Write an MCAP metadata record; keys and values become strings."""
        self._writer.add_metadata(name, {str(k): str(v) for k, v in values.items()})
        self._stream.flush()

    def close(self) -> None:
        """Write the summary and footer and close the file."""
        if self.closed:
            return
        self.closed = True
        try:
            self._writer.finish()
        finally:
            self._stream.close()

    def __enter__(self) -> 'BagWriter':
        return self

    def __exit__(self, *exc_info: object) -> None:
        self.close()


#: How often a new file's writer tries to take its lock while a reader holds it for a moment.
LOCK_ATTEMPTS = 20
#: What replay says of a file without footer whose writer still holds it (BagWriter).
STILL_BEING_WRITTEN = ('still being written (the recorder has not closed it; try again or '
                       'use --recover)')
#: ... and of one whose writer is gone (killed, or it gave the file up).
WRITER_STOPPED = 'truncated MCAP file (no footer): the writer was stopped before closing it'


def _lock(stream: BinaryIO) -> bool:
    """
    Take the writer's exclusive lock on a file it has just created (see BagWriter).

    A reader that looks at the file at that instant holds a shared lock for a
    moment: try again, briefly. A file system without flock (some network
    ones) leaves the file unlocked: it then reads as stopped while written.
    """
    for _ in range(LOCK_ATTEMPTS):
        try:
            fcntl.flock(stream.fileno(), fcntl.LOCK_EX | fcntl.LOCK_NB)
            return True
        except BlockingIOError:
            time.sleep(0.001)
        except OSError:
            return False
    return False


def being_written(path: PathLike) -> 'bool | None':
    """
    Tell whether a writer holds ``path`` open (its BagWriter's lock), or None when unknown.

    The lock is advisory and the kernel's: it is dropped when the writer
    closes the file or its process ends, however it ends (SIGKILL too).
    """
    try:
        with open(path, 'rb') as stream:
            try:
                fcntl.flock(stream.fileno(), fcntl.LOCK_SH | fcntl.LOCK_NB)
            except BlockingIOError:
                return True
            except OSError:
                return None
            fcntl.flock(stream.fileno(), fcntl.LOCK_UN)
            return False
    except OSError:
        return None


@lru_cache(maxsize=256)
def _qos_yaml(profiles_json: str) -> str:
    """Return rosbag2's QoS YAML of profiles given as JSON (one YAML dump per set)."""
    return qos_yaml(json.loads(profiles_json))


class _Parameters(Protocol):
    """The arm's parameters (params.Arm): the physical ones by name."""

    def as_dict(self) -> Mapping[str, float]: ...


def parameters_record(parameters: Union[_Parameters, Mapping[str, float]],
                      joint_names: Optional[Iterable[str]] = None,
                      joint2_angle: Optional[str] = None) -> dict[str, str]:
    """Return the ``twolink_parameters`` record: parameter name -> repr of the value."""
    values = parameters.as_dict() if hasattr(parameters, 'as_dict') else dict(parameters)
    record = {name: repr(float(value)) for name, value in values.items()}
    if joint_names is not None:
        record['joint_names'] = json.dumps(list(joint_names))
    if joint2_angle is not None:
        record['joint2_angle'] = str(joint2_angle)
    return record


# ---------------------------------------------------------------------------
# Reading

class RecordedMessage(NamedTuple):
    """One message of a file (read_messages): log_time [ns], data its raw CDR bytes."""

    topic: str
    type_name: str
    log_time: int
    data: bytes
    message: Any            # the rosbags object of any message type, None when not decoded


class TopicSummary(NamedTuple):
    """One topic of a file (read_topics): its channel's schema, count and metadata."""

    topic: str
    type_name: str
    count: int      # type: ignore[assignment]  # the field, as ever, hides tuple.count
    offered_qos_profiles: str       # rosbag2's YAML
    type_hash: str


def check_file(path: PathLike) -> None:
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
        if being_written(path):         # the instant between its creation and its header
            raise McapFileError(f'{path}: {STILL_BEING_WRITTEN}')
        raise McapFileError(f'{path}: empty file, not an MCAP recording')
    if head != MCAP_MAGIC[:len(head)] or len(head) < len(MCAP_MAGIC):
        raise McapFileError(f'{path}: not an MCAP file (bad magic bytes)')
    if tail != MCAP_MAGIC or size < 2 * len(MCAP_MAGIC):
        if being_written(path):
            raise McapFileError(f'{path}: {STILL_BEING_WRITTEN}')
        raise McapFileError(f'{path}: {WRITER_STOPPED}')


def wrap_errors(path: PathLike, action: Callable[[], Result]) -> Result:
    """Run ``action()``; turn any reader failure into a one-line McapFileError."""
    check_file(path)
    try:
        return action()
    except McapFileError:
        raise
    except Exception as error:  # noqa: B902 - mcap, rosbags and OS errors alike
        text = f'{type(error).__name__}: {error}'.splitlines() or ['']
        raise McapFileError(f'{path}: unreadable MCAP file: {text[0]}') from None


def read_metadata(path: PathLike) -> dict[str, dict[str, str]]:
    """Return the MCAP metadata records of a file: name -> {key: value} (strings)."""
    def action() -> dict[str, dict[str, str]]:
        records = {}
        with open(path, 'rb') as stream:
            for record in make_reader(stream).iter_metadata():
                records[record.name] = dict(record.metadata)
        return records
    return wrap_errors(path, action)


def json_field(record: Mapping[str, str], key: str) -> dict[str, Any]:
    """Return the JSON object stored as text under ``key`` of a metadata record, or {}."""
    try:
        value = json.loads(record.get(key, '{}'))
    except ValueError:
        return {}
    return value if isinstance(value, dict) else {}


def read_parameters(path: PathLike) -> dict[str, Any]:
    """
    Return the recorded arm parameters as floats (joint_names, joint2_angle), or {}.

    Any: joint_names is what its JSON holds (a list of names as written),
    joint2_angle its text.
    """
    record = read_metadata(path).get(PARAMETERS_RECORD, {})
    values: dict[str, Any] = {}
    for key, text in record.items():
        if key == 'joint2_angle':
            values[key] = text
            continue
        try:
            values[key] = json.loads(text) if key == 'joint_names' else float(text)
        except ValueError:
            continue
    return values


def read_topics(path: PathLike) -> dict[str, TopicSummary]:
    """Return topic -> TopicSummary(type_name, count, offered_qos_profiles, type_hash)."""
    def action() -> dict[str, TopicSummary]:
        with open(path, 'rb') as stream:
            summary = make_reader(stream).get_summary()
        if summary is None:
            raise McapFileError(f'{path}: MCAP file without a summary section')
        counts = summary.statistics.channel_message_counts if summary.statistics else {}
        topics: dict[str, TopicSummary] = {}
        for channel_id, channel in summary.channels.items():
            schema = summary.schemas.get(channel.schema_id)
            topics[channel.topic] = TopicSummary(
                channel.topic, schema.name if schema else '',
                counts.get(channel_id, 0),
                channel.metadata.get('offered_qos_profiles', ''),
                channel.metadata.get('topic_type_hash', ''))
        return topics
    return wrap_errors(path, action)


def read_messages(path: PathLike, topics: Optional[Iterable[str]] = None,
                  decode: bool = True) -> list[RecordedMessage]:
    """
    Return the messages of a file in log-time order, read with ``rosbags``.

    Each is a RecordedMessage(topic, type_name, log_time [ns], data [raw CDR
    bytes], message [the rosbags object, or None when ``decode`` is false]).
    The type definitions come from the file itself.
    """
    from rosbags.highlevel import AnyReader

    def action() -> list[RecordedMessage]:
        result = []
        with AnyReader([Path(path)]) as reader:
            connections = [c for c in reader.connections
                           if topics is None or c.topic in topics]
            for connection, timestamp, raw in reader.messages(connections=connections):
                message = reader.deserialize(raw, connection.msgtype) if decode else None
                result.append(RecordedMessage(connection.topic, connection.msgtype,
                                              timestamp, bytes(raw), message))
        return result
    return wrap_errors(path, action)

"""
The few fields that routing needs, read from a message's CDR bytes (pure: no rclpy).

The recorder writes the serialized bytes it received, as rosbag2 does, and
routes each message by a handful of fields: the stamp of a stream message,
the header (stamp, frame_id) of a goal or a trajectory, a goal's positions,
the JSON text of a verdict, status or result. Decoding a whole message into
Python objects to read them (and encoding it again to write it) cost more
than everything else the recorder does per message, so these are read
straight from the bytes: XCDR1 as rmw_fastrtps writes it, a 4-byte
encapsulation header (0x0001 little-endian, 0x0000 big-endian) and then
every primitive aligned to its size, counted from the end of that header.

:func:`event_of` turns a message of a topic role into the router's event;
the recorder and the run-file reader (:mod:`run_file`) both use it, so a
file is cut and read by the same rules.
"""

import json
import struct
from typing import Any, Literal, Optional, overload

from twolink_reach_ros.control.topics import (GOAL_TOPIC, RESULT_TOPIC, STATUS_TOPIC,
                                              STREAM_TOPICS, TARGET_TOPIC, TOPIC_TYPES,
                                              TRAJECTORY_TOPIC, VERDICT_TOPIC)
from twolink_reach_ros.core.units import NS
from twolink_reach_ros.recording import router

#: The encapsulation header before the payload.
ENCAPSULATION = 4

#: A std_msgs/Header: its stamp [ns] and frame_id.
Header = tuple[int, str]
#: A sensor_msgs/JointState: stamp [ns], frame_id, names and positions ...
JointState = tuple[int, str, list[str], list[float]]
#: ... and with its velocities and efforts too.
FullJointState = tuple[int, str, list[str], list[float], list[float], list[float]]

#: Where the stamp (builtin_interfaces/Time: int32 sec, uint32 nanosec) of each stream
#: message type is: its offset in the payload, and the offset of a sequence length that
#: must not be 0 (the stamp is in the first element: a MarkerArray's first marker).
STREAM_STAMPS: dict[str, tuple[int, Optional[int]]] = {
    'sensor_msgs/msg/JointState': (0, None),
    'rosgraph_msgs/msg/Clock': (0, None),
    'visualization_msgs/msg/MarkerArray': (4, 0),
}


class CdrError(ValueError):
    """Bytes that are not the CDR of the expected message."""


class _Reader:
    """A cursor over a CDR payload: aligned primitives, strings and sequences."""

    def __init__(self, data: bytes) -> None:
        if len(data) < ENCAPSULATION or data[0] != 0 or data[1] not in (0, 1):
            raise CdrError('no CDR encapsulation header')
        self.data = data
        self.order = '<' if data[1] == 1 else '>'
        self.offset = 0             # in the payload

    def _take(self, size: int, count: int = 1, code: Optional[str] = None) -> tuple[Any, ...]:
        self.offset += -self.offset % size
        start = ENCAPSULATION + self.offset
        end = start + size * count
        if end > len(self.data):
            raise CdrError('message shorter than its fields')
        self.offset += size * count
        return struct.unpack_from(f'{self.order}{count}{code}', self.data, start)

    def uint32(self) -> int:
        value: int = self._take(4, code='I')[0]
        return value

    def int32(self) -> int:
        value: int = self._take(4, code='i')[0]
        return value

    def string(self) -> str:
        length = self.uint32()                  # with the terminating NUL
        start = ENCAPSULATION + self.offset
        if length == 0 or start + length > len(self.data):
            raise CdrError('string beyond the message')
        self.offset += length
        return bytes(self.data[start:start + length - 1]).decode('utf-8', 'replace')

    def strings(self) -> list[str]:
        return [self.string() for _ in range(self.uint32())]

    def doubles(self) -> list[float]:
        count = self.uint32()
        return list(self._take(8, count, 'd')) if count else []


def header(data: bytes) -> Header:
    """Return (stamp in ns, frame_id) of a message that starts with a std_msgs/Header."""
    reader = _Reader(data)
    sec, nanosec = reader.int32(), reader.uint32()
    return sec * NS + nanosec, reader.string()


@overload
def joint_state(data: bytes, everything: Literal[False] = False) -> JointState: ...


@overload
def joint_state(data: bytes, everything: Literal[True]) -> FullJointState: ...


def joint_state(data: bytes, everything: bool = False) -> JointState | FullJointState:
    """
    Return (stamp ns, frame_id, names, positions) of a sensor_msgs/JointState.

    With ``everything``, also its velocities and efforts: (stamp, frame_id,
    names, positions, velocities, efforts).
    """
    reader = _Reader(data)
    sec, nanosec = reader.int32(), reader.uint32()
    frame_id = reader.string()
    fields: JointState = (sec * NS + nanosec, frame_id, reader.strings(), reader.doubles())
    if everything:
        return fields + (reader.doubles(), reader.doubles())
    return fields


def string(data: bytes) -> str:
    """Return the text of a std_msgs/String."""
    return _Reader(data).string()


def stream_stamp(type_name: str, data: bytes) -> Optional[int]:
    """Return the stamp (ns) of a stream message from its CDR bytes, or None."""
    offset, length_at = STREAM_STAMPS.get(type_name, (None, None))
    if offset is None or len(data) < ENCAPSULATION + offset + 8:
        return None
    order = '<' if data[1] & 1 else '>'
    if length_at is not None and not struct.unpack_from(
            order + 'I', data, ENCAPSULATION + length_at)[0]:
        return None
    sec, nanosec = struct.unpack_from(order + 'iI', data, ENCAPSULATION + offset)
    stamp: int = sec * NS + nanosec
    return stamp


def _record(data: bytes) -> dict[str, object]:
    """Return the JSON object of a verdict, status or result message, or {} when unreadable."""
    try:
        values = json.loads(string(data))
    except (CdrError, ValueError):
        return {}
    return values if isinstance(values, dict) else {}


def _id(values: dict[str, object]) -> Optional[str]:
    goal_id = values.get('goal_id')
    return None if goal_id is None else str(goal_id)


def json_stamp(value: object) -> Optional[int]:
    """Return a JSON field as a stamp (integer ns), or None when it is no finite number."""
    if isinstance(value, bool) or not isinstance(value, (int, float)):
        return None
    if value != value or value in (float('inf'), float('-inf')):
        return None
    return int(value)


def json_target(value: object) -> Optional[tuple[float, ...]]:
    """Return a verdict's target as numbers: None when it is no list, () when not numbers."""
    if not isinstance(value, list):
        return None
    try:
        return tuple(float(x) for x in value)
    except (TypeError, ValueError, OverflowError):
        return ()


def event_of(role: str, data: bytes, now_ns: int,
             item: router.Item = None,   # type: ignore[assignment]  # see router.Item_co
             ) -> Optional[router.Event[router.Item]]:
    """
    Return the router event of the CDR bytes ``data`` of a topic role, or None.

    A verdict, status or result whose JSON cannot be read becomes an event
    without goal id, a stream message without a readable stamp one without
    stamp: the router puts them outside every run. A JSON stamp that is no
    finite number is None, a verdict's target that is no list of numbers ().
    None for a goal or a trajectory whose bytes cannot be read (the recorder
    keeps it outside too).
    """
    if role in STREAM_TOPICS:
        return router.Stream(now_ns, role, stream_stamp(TOPIC_TYPES[role], data), item)
    if role == GOAL_TOPIC:
        try:
            _, frame_id, names, positions = joint_state(data)
        except CdrError:
            return None
        return router.Goal(now_ns, frame_id, item, tuple(positions) or None)
    if role == TARGET_TOPIC:
        try:
            _, frame_id = header(data)
        except CdrError:
            return None
        return router.Target(now_ns, frame_id or None, item)
    if role == TRAJECTORY_TOPIC:
        try:
            stamp, frame_id = header(data)
        except CdrError:
            return None
        return router.Trajectory(now_ns, frame_id, stamp, item)
    if role not in (VERDICT_TOPIC, STATUS_TOPIC, RESULT_TOPIC):
        return None
    values = _record(data)
    goal_id = _id(values)
    if role == VERDICT_TOPIC:
        return router.Verdict(now_ns, goal_id, bool(values.get('trajectory')), item,
                              json_target(values.get('target')), bool(values.get('stream')),
                              values.get('plan') == 'stop')
    if role == STATUS_TOPIC:
        return router.Status(now_ns, goal_id, str(values.get('state', '')),
                             json_stamp(values.get('stamp_ns')), item)
    corrections = values.get('corrections')
    return router.Result(now_ns, goal_id, str(values.get('outcome', '')),
                         json_stamp(values.get('start_stamp_ns')),
                         json_stamp(values.get('end_stamp_ns')), item,
                         corrections if type(corrections) is int and corrections > 0 else 0)

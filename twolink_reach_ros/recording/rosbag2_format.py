"""
What a rosbag2 MCAP file must hold besides the messages (pure: no rclpy).

``ros2 bag`` (rosbag2_storage_mcap, Jazzy) reads a channel only with the
right schema text, type hash and QoS metadata, so this is all we keep of
rosbag2's format:

- message definitions: the ``ros2msg`` schema text of a type, built from the
  installed ``.msg`` files the way rosbag2's LocalMessageDefinitionSource
  does (the top-level text, then every nested type once, depth first);
- type hashes: the RIHS01 hash from the installed ``.json`` type description;
- QoS metadata: ``offered_qos_profiles`` in rosbag2's YAML (bag version 9).

Why not ``rosbags``' own (``Typestore.generate_msgdef``, ``hash_rihs01``),
which the package uses to read files: its typestore is a copy of Jazzy's
types, not the ones installed beside the nodes, and its definitions are
rebuilt without the .msg files' comments, where rosbag2 writes the files'
text. The tests check that rosbags parses our text to the installed hash.
(Reading the stamps and ids the recorder routes by from the bytes is
:mod:`cdr`'s job.)
"""

from functools import lru_cache
import importlib
import json
import os
from pathlib import Path
import re
import sys
from typing import Any, Iterable, Optional, Protocol, TypedDict

from twolink_reach_ros.core.units import NS
import yaml


class Duration(TypedDict):
    """A QoS duration as rosbag2 writes it."""

    sec: int
    nsec: int


class QosProfile(TypedDict):
    """A QoS profile as :func:`qos_yaml` writes it (the keys of rosbag2's YAML)."""

    history: str
    depth: int
    reliability: str
    durability: str
    deadline: Duration
    lifespan: Duration
    liveliness: str
    liveliness_lease_duration: Duration
    avoid_ros_namespace_conventions: bool


#: rmw's RMW_DURATION_INFINITE as rosbag2 writes it.
DURATION_INFINITE: Duration = {'sec': 9223372036, 'nsec': 854775807}
DURATION_UNSPECIFIED: Duration = {'sec': 0, 'nsec': 0}

_PRIMITIVE_TYPES = frozenset((
    'bool', 'byte', 'char', 'float32', 'float64', 'int8', 'uint8', 'int16', 'uint16',
    'int32', 'uint32', 'int64', 'uint64', 'string', 'wstring'))
# The field types of a .msg text, as rosbag2 finds them ("pkg/Type" in "pkg/Type[] x").
_MSG_FIELD_TYPE = re.compile(r'(?:^|\n)\s*([a-zA-Z0-9_/]+)(?:\[[^\]]*\])?\s+')


class DefinitionError(LookupError):
    """A message type whose installed definition cannot be found."""


def _prefixes() -> list[str]:
    """Install prefixes to search for ``share/<pkg>``: the ament ones, then this Python's."""
    prefixes = [p for p in os.environ.get('AMENT_PREFIX_PATH', '').split(os.pathsep) if p]
    for prefix in (sys.prefix, sys.base_prefix):
        if prefix not in prefixes:
            prefixes.append(prefix)
    return prefixes


def _split_type(type_name: str) -> tuple[str, str, str]:
    """Return (package, namespace, name) of ``pkg/msg/Type`` or ``pkg/Type``."""
    parts = type_name.split('/')
    if len(parts) == 2:
        return parts[0], 'msg', parts[1]
    if len(parts) == 3:
        return parts[0], parts[1], parts[2]
    raise DefinitionError(f'not a message type name: {type_name!r}')


def interface_file(type_name: str, extension: str) -> Path:
    """Path of the installed ``share/<pkg>/<ns>/<Type><extension>`` of a type."""
    package, namespace, name = _split_type(type_name)
    for prefix in _prefixes():
        path = Path(prefix) / 'share' / package / namespace / (name + extension)
        if path.is_file():
            return path
    raise DefinitionError(f'no installed {name}{extension} for {type_name} '
                          f'(searched the prefixes {_prefixes()})')


def _dependencies(text: str, package: str) -> list[str]:
    """Return the non-primitive field types of a .msg text, sorted like rosbag2's std::set."""
    found: set[str] = set()
    for match in _MSG_FIELD_TYPE.finditer(text):
        field_type = match.group(1)
        if field_type in _PRIMITIVE_TYPES:
            continue
        found.add(field_type if '/' in field_type else f'{package}/{field_type}')
    return sorted(found)


@lru_cache(maxsize=None)
def message_definition(type_name: str) -> str:
    """
    Return the complete ``ros2msg`` definition of ``type_name`` as rosbag2 writes it.

    The top-level .msg text comes first; every type it depends on, recursively
    and each once, follows as a line of 80 ``=``, a line ``MSG: pkg/Type`` and
    its .msg text, in rosbag2's order (depth first, dependencies sorted).
    """
    seen: set[str] = set()

    def text_of(name: str, depth: int) -> str:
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


@lru_cache(maxsize=None)
def type_hash(type_name: str) -> str:
    """Return the RIHS01 type hash of ``type_name`` from its installed ``.json``."""
    path = interface_file(type_name, '.json')
    full_name = '/'.join(_split_type(type_name))
    for entry in json.loads(path.read_text(encoding='utf-8')).get('type_hashes', []):
        if entry.get('type_name') == full_name:
            hash_string: str = entry['hash_string']
            return hash_string
    raise DefinitionError(f'{path} has no type hash for {full_name}')


def message_class(type_name: str) -> type[Any]:
    """Return the generated Python class of ``pkg/msg/Type`` (ImportError when not installed)."""
    package, namespace, name = _split_type(type_name)
    try:
        found: type[Any] = getattr(importlib.import_module(f'{package}.{namespace}'), name)
        return found
    except AttributeError:
        raise ImportError(f'{package}.{namespace} has no message {name}') from None


def type_name_of(message_class: type[Any]) -> str:
    """Return ``pkg/msg/Type`` of a generated message class."""
    module = message_class.__module__.split('.')
    return f'{module[0]}/{module[1]}/{message_class.__name__}'


# ---------------------------------------------------------------------------
# QoS profiles in rosbag2's YAML


def qos_profile(reliability: str = 'reliable', durability: str = 'volatile',
                history: str = 'keep_last', depth: int = 10,
                deadline: Optional[Duration] = None, lifespan: Optional[Duration] = None,
                liveliness: str = 'automatic',
                liveliness_lease_duration: Optional[Duration] = None,
                avoid_ros_namespace_conventions: bool = False) -> QosProfile:
    """Return a QoS profile as the dict :func:`qos_yaml` writes (durations: sec/nsec dicts)."""
    def duration(value: Optional[Duration]) -> Duration:
        value = value or DURATION_UNSPECIFIED
        return {'sec': int(value['sec']), 'nsec': int(value['nsec'])}
    return {
        'history': str(history),
        'depth': int(depth),
        'reliability': str(reliability),
        'durability': str(durability),
        'deadline': duration(deadline),
        'lifespan': duration(lifespan),
        'liveliness': str(liveliness),
        'liveliness_lease_duration': duration(liveliness_lease_duration),
        'avoid_ros_namespace_conventions': bool(avoid_ros_namespace_conventions),
    }


class _Policy(Protocol):
    """An rclpy QoS policy (an enum member): its name, lower-cased, is rosbag2's word."""

    @property
    def name(self) -> str: ...


class _RclpyDuration(Protocol):
    """An rclpy Duration."""

    @property
    def nanoseconds(self) -> int: ...


class RclpyQos(Protocol):
    """What :func:`qos_to_dict` reads of an rclpy QoSProfile (rclpy is not annotated)."""

    history: _Policy
    depth: int
    reliability: _Policy
    durability: _Policy
    deadline: _RclpyDuration
    lifespan: _RclpyDuration
    liveliness: _Policy
    liveliness_lease_duration: _RclpyDuration
    avoid_ros_namespace_conventions: bool


def qos_to_dict(profile: RclpyQos) -> QosProfile:
    """Convert an rclpy QoSProfile (any object with its attributes) to a qos_profile dict."""
    def duration(value: _RclpyDuration) -> Duration:
        sec, nsec = divmod(int(value.nanoseconds), NS)
        return {'sec': sec, 'nsec': nsec}
    return qos_profile(
        history=profile.history.name.lower(), depth=profile.depth,
        reliability=profile.reliability.name.lower(),
        durability=profile.durability.name.lower(),
        deadline=duration(profile.deadline), lifespan=duration(profile.lifespan),
        liveliness=profile.liveliness.name.lower(),
        liveliness_lease_duration=duration(profile.liveliness_lease_duration),
        avoid_ros_namespace_conventions=profile.avoid_ros_namespace_conventions)


def qos_yaml(profiles: Iterable[QosProfile]) -> str:
    """Serialise QoS profile dicts as rosbag2 Jazzy's ``offered_qos_profiles`` YAML."""
    text = yaml.safe_dump([qos_profile(**p) for p in profiles], sort_keys=False,
                          default_flow_style=False)
    return text.rstrip('\n')            # rosbag2's yaml-cpp emitter ends without a newline


def parse_qos_yaml(text: str) -> list[dict[str, Any]]:
    """Parse ``offered_qos_profiles`` YAML into a list of dicts (empty when unusable)."""
    try:
        profiles = yaml.safe_load(text) if text else []
    except yaml.YAMLError:
        return []
    return [p for p in profiles if isinstance(p, dict)] if isinstance(profiles, list) else []

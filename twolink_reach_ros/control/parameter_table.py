"""
Declarative parameter tables of the nodes, and their validation (pure: no ROS).

One :class:`Table` per node lists every parameter once (name, type, default,
description, unit, validator, read-only), in the manner of ros2_controllers'
``joint_trajectory_controller_parameters.yaml``. Everything else derives from
it:

- the declarations with their descriptors (ros_common.bind_parameters);
- the validation of a start-up or of a change as a whole: validate in the
  on-set callback, apply in the post-set callback, as demo_nodes_py's
  ``set_parameters_callback.py``;
- the check of the command line's ``-p`` and ``--params-file`` values before
  rcl merges them. rcl silently drops an override whose type differs from the
  file's, and ignores a name that the node does not declare (a misspelling);
- the tables of docs/parameters.md.
"""

from collections.abc import Callable, Collection, Iterable, Iterator, Mapping, Sequence
from dataclasses import dataclass, field, make_dataclass
import enum
import math
from typing import Any, cast, Final, Generic, TypeAlias, TypeVar

from twolink_reach_ros.core.conventions import CONVENTIONS
from twolink_reach_ros.core.params import (Arm, check_known, COM_OFFSET, ParameterError,
                                           PARAMETERS, read_parameter_file)
import yaml

#: The type of an entry's values: float for a double, list[str] for a string_array...
T = TypeVar('T')


class Required(enum.Enum):
    """The type of :data:`REQUIRED`: a default that says the value must be given."""

    REQUIRED = 'required'


#: The value of ``Entry.default`` of a parameter that has none (it must be given).
REQUIRED: Final = Required.REQUIRED

#: A validator: (parameter name, value of the entry's type) -> the value; it raises
#: ParameterError naming the parameter.
Validator: TypeAlias = Callable[[str, T], T]


class MissingParameters(ParameterError):
    """Parameters without a default that were not given: ``names``."""

    def __init__(self, names: Sequence[str]) -> None:
        super().__init__(f'missing parameter(s) {", ".join(names)}')
        self.names = list(names)


#: The parameter types, as ROS 2 names them.
TYPES = ('double', 'integer', 'bool', 'string', 'double_array', 'string_array')


def _type_name(value: object) -> str:
    if isinstance(value, bool):
        return 'bool'
    if isinstance(value, int):
        return 'integer'
    if isinstance(value, float):
        return 'double'
    if isinstance(value, str):
        return 'string'
    if isinstance(value, (list, tuple)):
        return 'array'
    return type(value).__name__


def coerce(kind: str, name: str, value: object) -> object:
    """
    Return ``value`` as a value of ROS type ``kind``, or raise ParameterError.

    An integer is accepted for a double (YAML ``1`` means 1.0); a bool is
    never a number; arrays are lists of their element type.
    """
    def number(item: object) -> float:
        if isinstance(item, bool) or not isinstance(item, (int, float)):
            raise ParameterError(f'{name} must be a double, got {item!r} ({_type_name(item)})')
        return float(item)
    if kind == 'double':
        return number(value)
    if kind == 'integer':
        if isinstance(value, bool) or not isinstance(value, int):
            if isinstance(value, float) and value.is_integer():
                return int(value)
            raise ParameterError(f'{name} must be an integer, got {value!r} '
                                 f'({_type_name(value)})')
        return int(value)
    if kind == 'bool':
        if not isinstance(value, bool):
            raise ParameterError(f'{name} must be a bool, got {value!r} ({_type_name(value)})')
        return value
    if kind == 'string':
        if not isinstance(value, str):
            raise ParameterError(f'{name} must be a string, got {value!r} '
                                 f'({_type_name(value)})')
        return value
    if kind in ('double_array', 'string_array'):
        if isinstance(value, (str, bytes)) or not isinstance(value, Iterable):
            raise ParameterError(f'{name} must be a list, got {value!r} ({_type_name(value)})')
        items = list(value)
        if kind == 'double_array':
            return [number(item) for item in items]
        if not all(isinstance(item, str) for item in items):
            raise ParameterError(f'{name} must be a list of strings, got {items!r}')
        return items
    raise ValueError(f'unknown parameter type {kind!r}')


# -- validators: value (already of the entry's type) -> value, or ParameterError

def positive(name: str, value: float) -> float:
    if not math.isfinite(value) or value <= 0.0:
        raise ParameterError(f'{name} must be finite and positive, got {value!r}')
    return value


def non_negative(name: str, value: float) -> float:
    if not math.isfinite(value) or value < 0.0:
        raise ParameterError(f'{name} must be finite and >= 0, got {value!r}')
    return value


def fraction(name: str, value: float) -> float:
    if not math.isfinite(value) or not 0.0 <= value < 1.0:
        raise ParameterError(f'{name} must be in [0, 1), got {value!r}')
    return value


def positive_integer(name: str, value: int) -> int:
    if value <= 0:
        raise ParameterError(f'{name} must be a positive integer, got {value!r}')
    return value


def non_negative_integer(name: str, value: int) -> int:
    if value < 0:
        raise ParameterError(f'{name} must be an integer >= 0, got {value!r}')
    return value


def pair(check: Validator[T]) -> Validator[list[T]]:
    """Return a validator of a list of two values, each checked by ``check``."""
    def validate(name: str, value: list[T]) -> list[T]:
        if len(value) != 2:
            raise ParameterError(f'{name} must list 2 values (one per joint), got {value!r}')
        return [check(f'{name}[{i}]', v) for i, v in enumerate(value)]
    return validate


def finite(name: str, value: float) -> float:
    if not math.isfinite(value):
        raise ParameterError(f'{name} must be finite, got {value!r}')
    return value


def joint_names(name: str, value: list[str]) -> list[str]:
    if len(value) != 2:
        raise ParameterError(f'{name} must list 2 names, got {value!r}')
    if not all(value) or value[0] == value[1]:
        raise ParameterError(f'{name} must be 2 distinct non-empty names, got {value!r}')
    return list(value)


@dataclass(frozen=True)
class Entry(Generic[T]):
    """
    One parameter of a node's table, whose values are of type ``T``.

    ``name``, ROS ``type`` (see TYPES), ``default`` (REQUIRED when it must
    be given), ``description``, ``unit``, ``validator`` (name, value ->
    value; raises ParameterError), ``read_only`` and, for a string with a
    fixed set of values, ``choices``.
    """

    name: str
    type: str  # noqa: A003 - the name of the YAML key in ros2_controllers' tables
    default: T | Required
    description: str
    unit: str = ''
    validator: Validator[T] | None = None
    read_only: bool = False
    choices: tuple[str, ...] = ()

    def check(self, value: object) -> T:
        """Return ``value`` coerced to the entry's type and validated."""
        # coerce returns a value of the ROS type ``type``, whose Python type is T
        checked = cast(T, coerce(self.type, self.name, value))
        if self.choices and checked not in self.choices:
            raise ParameterError(f'{self.name} must be one of {list(self.choices)}, '
                                 f'got {checked!r}')
        if self.validator is not None:
            checked = self.validator(self.name, checked)
        return checked

    def text(self) -> str:
        """Return the description with unit and choices, as ``ros2 param describe`` shows it."""
        text = self.description
        if self.choices:
            text += ' One of: ' + ', '.join(self.choices) + '.'
        if self.unit:
            text += f' [{self.unit}]'
        if self.read_only:
            text += ' (read-only: set at start-up)'
        return text


#: The arm's parameters, shared by every node: the eight of (2.1), (2.4), (2.5),
#: com_offset (the full model's; 0: the paper's), the joint names and the angle
#: convention of joint 2.
ARM_ENTRIES: tuple[Entry[Any], ...] = tuple(
    Entry(name, 'double', REQUIRED, text, unit, positive)
    for name, (unit, text) in PARAMETERS.items()) + (
    Entry(COM_OFFSET[0], 'double', 0.0, COM_OFFSET[2], COM_OFFSET[1], finite),
    Entry('joint_names', 'string_array', ['joint1', 'joint2'],
          'Names of the two joints, link 1 first.', '', joint_names, read_only=True),
    Entry('joint2_angle', 'string', CONVENTIONS[0],
          'How joint 2 is measured in every message: relative (q2 = phi2 - phi1, as a URDF '
          'joint, an encoder and ros2_control do) or absolute (phi2 of the paper, from the '
          'x axis). The velocity limits always bound the absolute angular velocities of '
          'the links, as in the paper.', '', None, read_only=True, choices=CONVENTIONS),
)


@dataclass(frozen=True)
class Table:
    """
    The parameter table of one node: its entries, and how they make settings.

    :meth:`validate` turns a complete mapping of values into the node's
    settings: a frozen dataclass with one attribute per entry, plus ``arm``
    (the validated :class:`params.Arm`) when the table holds the
    arm's entries. ``combine``, when given, checks the settings as a whole
    (a relation between parameters) and raises ParameterError. The settings
    class is made from the entries at run time, so mypy does not know its
    attributes: settings are typed ``Any``.
    """

    node: str
    entries: tuple[Entry[Any], ...]
    combine: Callable[[Any], None] | None = None
    settings_class: type = field(init=False, repr=False, compare=False)

    def __post_init__(self) -> None:
        names = [e.name for e in self.entries]
        if len(set(names)) != len(names):
            raise ValueError(f'{self.node}: duplicated parameter names in {names}')
        fields: list[tuple[str, type]] = [(name, object) for name in names]
        if self.has_arm:
            fields.append(('arm', object))
        cls = make_dataclass(f'{self.node.title().replace("_", "")}Settings', fields,
                             frozen=True)
        object.__setattr__(self, 'settings_class', cls)

    @property
    def has_arm(self) -> bool:
        return all(name in self.names for name in PARAMETERS)

    @property
    def names(self) -> list[str]:
        return [e.name for e in self.entries]

    def entry(self, name: str) -> Entry[Any]:
        for item in self.entries:
            if item.name == name:
                return item
        raise KeyError(name)

    def defaults(self) -> dict[str, object]:
        """Return the default of every entry that has one."""
        return {e.name: e.default for e in self.entries if e.default is not REQUIRED}

    def validate(self, values: Mapping[str, object]) -> Any:
        """Return the settings of a complete mapping of values; ParameterError if invalid."""
        missing = [e.name for e in self.entries
                   if values.get(e.name, e.default) is REQUIRED or
                   (e.default is REQUIRED and values.get(e.name) is None)]
        if missing:
            raise MissingParameters(missing)
        checked: dict[str, object] = {}
        for item in self.entries:
            checked[item.name] = item.check(values.get(item.name, item.default))
        if self.has_arm:
            checked['arm'] = Arm.from_mapping(checked)
        settings = self.settings_class(**checked)
        if self.combine is not None:
            self.combine(settings)
        return settings

    def markdown(self, names: Collection[str] | None = None) -> str:
        """Return the docs table of this node (or of ``names``): type, default, meaning."""
        lines = ['| parameter | type | default | meaning |', '| --- | --- | --- | --- |']
        for item in self.entries:
            if names is not None and item.name not in names:
                continue
            default = 'required' if item.default is REQUIRED else f'`{_format(item.default)}`'
            text = item.text().replace('|', '\\|')
            lines.append(f'| `{item.name}` | {item.type} | {default} | {text} |')
        return '\n'.join(lines)

    # -- the command line, before rcl merges it

    def check_arguments(self, args: Sequence[str] | None, node_name: str | None = None) -> None:
        """
        Check the ``-p`` and ``--params-file`` values of a command line.

        Every value given for one of this table's parameters must have its
        type: rcl merges a file and ``-p`` and silently keeps the first of
        two values of different types, so a wrong ``-p`` would be lost.
        Every name must be known (params.check_known): rcl ignores a value
        that no node declares, so a misspelt name would leave the default.
        In a section read by every node (``/**``) a name is known when a node
        of the package declares it; in this node's own section and in a
        ``-p`` it must be one of this table's. Unreadable or malformed
        parameter files are errors too. Raises ParameterError with one line
        naming the parameter or the file.
        """
        node_name = node_name or self.node
        for source, values in ros_argument_values(args, node_name, self.names):
            for name, value in values.items():
                if name in self.names:
                    try:
                        self.entry(name).check(value)
                    except ParameterError as error:
                        raise ParameterError(f'{error} (from {source})') from None


def _format(value: object) -> str:
    if isinstance(value, bool):
        return 'true' if value else 'false'
    if isinstance(value, list):
        return '[' + ', '.join(_format(v) for v in value) + ']'
    return str(value)


def _ros_arguments(args: Sequence[str] | None) -> Iterator[tuple[int, str]]:
    """Yield (index, argument) of the arguments inside ``--ros-args`` (up to ``--``)."""
    inside = False
    for i, arg in enumerate(args or []):
        if arg == '--ros-args':
            inside = True
        elif arg == '--':
            inside = False
        elif inside:
            yield i, arg


def parameter_files(args: Sequence[str] | None) -> list[str]:
    """Return the paths of the ``--params-file`` arguments of a command line."""
    items = list(args or [])
    return [items[i + 1] for i, arg in _ros_arguments(items)
            if arg == '--params-file' and i + 1 < len(items)]


def missing_advice(args: Sequence[str] | None) -> str:
    """
    Return how to give the missing parameters of a node started with ``args``.

    Without a parameter file: pass one. With one: say that it lacks them
    (telling to pass the file the user did pass would be wrong).
    """
    files = parameter_files(args)
    if files:
        return f'not in {", ".join(files)} (nor given with -p)'
    return 'pass them with --ros-args --params-file config/params.yaml'


def ros_argument_values(args: Sequence[str] | None, node_name: str,
                        own: Collection[str] | None = None
                        ) -> Iterator[tuple[str, dict[str, object]]]:
    """
    Yield (source, {name: value}) for each ``--params-file`` and ``-p`` of ``args``.

    Only the arguments inside ``--ros-args`` (up to ``--``) count; ``-p``
    values are parsed as YAML, as rcl does; ``-p node:name:=value`` applies
    to that node only. The names are checked (params.check_known; ``own``:
    the node's names): a file's by params.read_parameter_file, a ``-p``'s
    against ``own``.
    """
    items = list(args or [])
    skip: set[int] = set()
    for i, arg in _ros_arguments(items):
        if i in skip or i + 1 >= len(items):
            continue
        if arg == '--params-file':
            skip.add(i + 1)
            path = items[i + 1]
            yield f'parameter file {path}', read_parameter_file(path, node_name, own)
        elif arg in ('-p', '--param'):
            skip.add(i + 1)
            text = items[i + 1]
            if ':=' not in text:
                raise ParameterError(f'-p {text}: expected name:=value')
            name, value_text = text.split(':=', 1)
            node = node_name
            if ':' in name:
                node, name = name.rsplit(':', 1)
            if node.strip('/').split('/')[-1] == node_name:
                if own is not None:
                    check_known([name], f'(from -p {text})', node_name, own)
                try:
                    value = yaml.safe_load(value_text) if value_text else ''
                except yaml.YAMLError:
                    value = value_text
                yield f'-p {text}', {name: value}


def node_name_of(args: Sequence[str] | None, default: str) -> str:
    """Return the node name after ``-r __node:=name`` (or ``__name``), else ``default``."""
    items = list(args or [])
    name = default
    for i, arg in enumerate(items[:-1]):
        if arg in ('-r', '--remap'):
            rule = items[i + 1]
            for key in ('__node:=', '__name:='):
                if rule.startswith(key):
                    name = rule[len(key):]
    return name

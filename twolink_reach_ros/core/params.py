"""
Physical parameters of the arm and the dimensionless scaling (2.6).

The names of the fields are the ROS parameter names of the nodes and the keys
of the parameter files. All values are SI: metres, kilograms, kg m^2, N m and
rad/s. Everything below the ROS boundary works in the dimensionless variables
of (2.6); this module is the only place that converts.
"""

from dataclasses import dataclass, field, replace
import difflib
import math
import os
import sys
from typing import Any, Collection, Iterable, Mapping, Self

from twolink_reach_ros.core.conventions import CONVENTIONS
from twolink_reach_ros.core.parameter_names import NODE_PARAMETERS
import yaml

#: Parameter name -> (unit, description); the order is the paper's.
PARAMETERS = {
    'link_length': ('m', 'Length L of each link (|O1O2| = |O2O3|).'),
    'link2_mass': ('kg', 'Mass m2 of the second link.'),
    'inertia1': ('kg m^2', 'Moment of inertia I1 of link 1 about joint O1.'),
    'inertia2': ('kg m^2', 'Moment of inertia I2 of link 2 about joint O2.'),
    'max_torque1': ('N m', 'Torque limit M1^0 of drive 1: |M1| <= M1^0 (2.4).'),
    'max_torque2': ('N m', 'Torque limit M2^0 of drive 2: |M2| <= M2^0 (2.4).'),
    'max_velocity1': ('rad/s', 'Angular-velocity limit a1 of link 1 (2.5).'),
    'max_velocity2': ('rad/s', 'Angular-velocity limit a2 of link 2 (2.5).'),
}

#: The arm's parameter that the paper's model leaves out (its name, unit and description):
#: optional, 0.0 (link 2 balanced, (2.1)) when not given.
COM_OFFSET = ('com_offset', 'm',
              'Centre of mass of link 2 along the link from joint O2 (either sign; |d| < '
              "sqrt(I2 / m2)): 0 is the paper's balanced link 2, (2.1); otherwise every plan "
              "is the full model's (Coriolis and centrifugal terms).")


class ParameterError(ValueError):
    """A parameter value or a parameter file that cannot be used."""


def _number(name: str, value: Any) -> float:
    # (Any: a value of a file or a caller, of any type; float() decides)
    if isinstance(value, bool):
        raise ParameterError(f'{name} must be a number, got {value!r}')
    try:
        return float(value)
    except (TypeError, ValueError):
        raise ParameterError(f'{name} must be a number, got {value!r}') from None


def check_non_negative(name: str, value: object) -> float:
    """Return ``value`` as a finite float >= 0, or raise ParameterError naming ``name``."""
    number = _number(name, value)
    if not math.isfinite(number) or number < 0.0:
        raise ParameterError(f'{name} must be finite and >= 0, got {value!r}')
    return number


def check_com_offset(d: object, inertia2: float, link2_mass: float,
                     name: str = COM_OFFSET[0]) -> float:
    """
    Return the centre-of-mass offset ``d`` [m] as a float, or raise ParameterError.

    The one rule: finite, and I2 - m2 d^2 > 0 (the inertia of link 2 about its
    centre of mass, with I2 about joint O2, must be positive).
    """
    value = _number(name, d)
    if not math.isfinite(value):
        raise ParameterError(f'{name} must be finite [m], got {d!r}')
    if not inertia2 - link2_mass * value * value > 0.0:
        raise ParameterError(
            f'{name} = {value!r} m puts the centre of mass of link 2 too far from joint O2: '
            f'I2 - m2 d^2 must be positive, so |{name}| < sqrt(I2 / m2) = '
            f'{math.sqrt(inertia2 / link2_mass):.9g} m')
    return value


def check_positive(name: str, value: object) -> float:
    """Return ``value`` as a float, or raise ParameterError naming ``name``."""
    number = _number(name, value)
    if not math.isfinite(number) or number <= 0.0:
        raise ParameterError(f'{name} must be finite and positive, got {value!r}')
    return number


@dataclass(frozen=True)
class Arm:
    """
    The eight physical parameters, validated, with their dimensionless form.

    Dimensionless quantities (2.6), with the primes of the paper dropped:
    ``I1 = I1 / (m2 L^2)``, ``I2 = I2 / (m2 L^2)``, ``M = M1^0 / M2^0``,
    ``a_i = a_i * time_scale`` and times divided by ``time_scale``
    ``= sqrt(m2 L^2 / M2^0)`` seconds. ``J = I1 + 1`` is the dimensionless
    inertia of link 1 with the mass of link 2 at its tip.

    ``joint2_angle`` says how joint 2 is measured in the numbers given to and
    returned by :func:`planner.plan_goal` and :func:`planner.plan_stop_answer`
    (and the public API, ``twolink_reach_ros.plan``): 'absolute', the paper's
    phi2 (the default of this constructor), or 'relative', q2 = phi2 - phi1 as
    a URDF joint measures it (conventions.py). :func:`load_parameters` takes
    it from the file, as the nodes do. The other modules of the core take the
    paper's phi whatever it says.

    ``com_offset`` d [m] is where link 2's centre of mass lies along the link
    from joint O2 (either sign, |d| < sqrt(I2 / m2): I2 - m2 d^2 > 0,
    :func:`check_com_offset`). 0.0, the default, is the paper's balanced link
    2, whose dynamics are (2.1); otherwise :func:`planner.plan_goal` and
    :func:`planner.plan_stop_answer` plan the full model (:mod:`full_planner`).

    Equality and hashing see all ten: the default here ('absolute') differs
    from a parameter file's ('relative'), and two arms that take the same
    numbers to different places are not the same answer to ``plan``.
    :meth:`as_dict` holds the nine physical values.
    """

    link_length: float
    link2_mass: float
    inertia1: float
    inertia2: float
    max_torque1: float
    max_torque2: float
    max_velocity1: float
    max_velocity2: float
    joint2_angle: str = 'absolute'
    com_offset: float = 0.0
    time_scale: float = field(init=False, repr=False, compare=False)
    I1: float = field(init=False, repr=False, compare=False)
    I2: float = field(init=False, repr=False, compare=False)
    J: float = field(init=False, repr=False, compare=False)
    M: float = field(init=False, repr=False, compare=False)
    a1: float = field(init=False, repr=False, compare=False)
    a2: float = field(init=False, repr=False, compare=False)
    #: (I1 + m2 L^2), the physical inertia of link 1 in (2.1)
    inertia_psi: float = field(init=False, repr=False, compare=False)

    def __post_init__(self) -> None:
        for name in PARAMETERS:
            object.__setattr__(self, name, check_positive(name, getattr(self, name)))
        if self.joint2_angle not in CONVENTIONS:
            raise ParameterError(f'joint2_angle must be one of {list(CONVENTIONS)}, '
                                 f'got {self.joint2_angle!r}')
        object.__setattr__(self, 'com_offset', check_com_offset(
            self.com_offset, self.inertia2, self.link2_mass))
        m2l2 = self.link2_mass * self.link_length ** 2
        time_scale = math.sqrt(m2l2 / self.max_torque2)          # (2.6)
        derived = {
            'time_scale': time_scale,
            'I1': self.inertia1 / m2l2,
            'I2': self.inertia2 / m2l2,
            'J': self.inertia1 / m2l2 + 1.0,
            'M': self.max_torque1 / self.max_torque2,
            'a1': self.max_velocity1 * time_scale,
            'a2': self.max_velocity2 * time_scale,
            'inertia_psi': self.inertia1 + m2l2,
        }
        for name, value in derived.items():
            object.__setattr__(self, name, value)
        if not all(math.isfinite(v) and v > 0.0 for v in derived.values()):
            raise ParameterError(
                'the parameters overflow or underflow the dimensionless form (2.6): '
                f'{self.as_dict()}')

    def as_dict(self) -> dict[str, float]:
        """Return the nine physical parameters by name (SI units): PARAMETERS', com_offset."""
        values = {name: getattr(self, name) for name in PARAMETERS}
        values[COM_OFFSET[0]] = self.com_offset
        return values

    def replace(self, **changes: Any) -> Self:
        """Return a copy with some parameters changed (validated again)."""
        # (Any: values of any type, which __post_init__ checks)
        unknown = set(changes) - set(PARAMETERS) - {'joint2_angle', COM_OFFSET[0]}
        if unknown:
            raise ParameterError(f'unknown parameter(s): {sorted(unknown)}')
        return replace(self, **changes)

    @classmethod
    def from_file(cls, path: 'str | os.PathLike[str]', node_name: 'str | None' = None
                  ) -> 'Arm':
        """Read the arm of a ROS 2 parameter file, its joint2_angle included (load_parameters)."""
        return load_parameters(path, node_name)

    @classmethod
    def from_mapping(cls, mapping: Mapping[str, Any]) -> Self:
        """
        Build from a mapping holding every name of PARAMETERS (extra keys are ignored).

        ``com_offset`` is taken when the mapping has it (else 0.0).
        ``joint2_angle`` is one of the keys ignored: the result takes the
        paper's angles, as the nodes' cores do (they convert at the ROS
        boundary); :func:`load_parameters` reads a file's convention. (Any:
        the values of a file or of ROS parameters, checked here.)
        """
        missing = [name for name in PARAMETERS if name not in mapping]
        if missing:
            raise ParameterError(f'missing parameter(s): {", ".join(missing)}')
        values = {name: mapping[name] for name in PARAMETERS}
        if COM_OFFSET[0] in mapping:
            values[COM_OFFSET[0]] = mapping[COM_OFFSET[0]]
        return cls(**values)

    @classmethod
    def from_dimensionless(cls, I1: float, I2: float, M: float, a1: float, a2: float,
                           link_length: float = 1.0, link2_mass: float = 1.0,
                           max_torque2: float = 1.0) -> Self:
        """Build physical parameters that have the given dimensionless form (2.6)."""
        m2l2 = link2_mass * link_length ** 2
        time_scale = math.sqrt(m2l2 / max_torque2)
        return cls(link_length=link_length, link2_mass=link2_mass,
                   inertia1=I1 * m2l2, inertia2=I2 * m2l2,
                   max_torque1=M * max_torque2, max_torque2=max_torque2,
                   max_velocity1=a1 / time_scale, max_velocity2=a2 / time_scale)

    # Conversions between physical and dimensionless quantities (2.6).
    def time_to_dimensionless(self, seconds: float) -> float:
        return seconds / self.time_scale

    def time_to_seconds(self, t: float) -> float:
        return t * self.time_scale

    def velocity_to_dimensionless(self, rad_per_s: float) -> float:
        return rad_per_s * self.time_scale

    def velocity_to_physical(self, w: float) -> float:
        return w / self.time_scale

    def acceleration_to_physical(self, w_dot: float) -> float:
        return w_dot / self.time_scale ** 2

    def torque1_to_physical(self, m1: float) -> float:
        return m1 * self.max_torque2

    def torque2_to_physical(self, m2: float) -> float:
        return m2 * self.max_torque2


#: What the server does with a target outside R(M*) (parameter outside_domain): here, a
#: layer below the planners, so that the parameter tables need none of their imports.
OUTSIDE_DOMAIN_MODES = ('velocity_limited', 'reject')

#: The parameters that rclpy declares on every node besides the nodes' own (rcl's).
RCL_PARAMETERS = ('use_sim_time', 'start_type_description_service')


def read_sections(path: 'str | os.PathLike[str]') -> 'dict[str, dict[str, object]]':
    """
    Return the sections of a ROS 2 parameter file: {section key: its ros__parameters}.

    Raises ParameterError, one line naming the file, for a file that cannot
    be read, is not UTF-8 or not YAML, or has a section without a
    ``ros__parameters`` mapping.
    """
    try:
        with open(path, 'rb') as stream:
            raw = stream.read()
    except OSError as error:
        raise ParameterError(f'cannot read parameter file {path}: '
                             f'{error.strerror or error}') from None
    try:
        document = yaml.safe_load(raw.decode('utf-8'))
    except UnicodeDecodeError:
        raise ParameterError(f'parameter file {path} is not UTF-8 text') from None
    except yaml.YAMLError as error:
        raise ParameterError(f'parameter file {path} is not valid YAML: '
                             f'{_yaml_problem(error)}') from None
    if not isinstance(document, dict):
        raise ParameterError(f'parameter file {path} must map node names to ros__parameters')
    sections: dict[str, dict[str, object]] = {}
    for key, body in document.items():
        if not isinstance(body, dict) or not isinstance(body.get('ros__parameters'), dict):
            raise ParameterError(
                f'parameter file {path}: section {key!r} has no ros__parameters mapping')
        sections[str(key)] = body['ros__parameters']
    return sections


def _yaml_problem(error: yaml.YAMLError) -> str:
    """Return a YAML error in one line: what, and where."""
    problem = getattr(error, 'problem', None)
    mark = getattr(error, 'problem_mark', None)
    if problem and mark is not None:
        return f'{problem} (line {mark.line + 1}, column {mark.column + 1})'
    lines = str(error).splitlines()
    return lines[0] if lines else 'syntax error'


def section_node(key: str) -> 'str | None':
    """
    Return the node a parameter file's section is for, or None for a section of every node.

    ``/**``, ``/*`` and ``/ns/**`` are read by every node (of that
    namespace); ``reach_server``, ``/ns/reach_server`` and ``/**/reach_server``
    by the node of that name. Namespaces are not told apart here: rcl
    applies the values, and these checks only need to know whose names a
    section holds.
    """
    last = str(key).strip('/').split('/')[-1]
    return None if last in ('*', '**') else last


def parameter_names(values: 'dict[str, object]', prefix: str = '') -> 'list[str]':
    """Return the names a ros__parameters mapping sets: nested mappings joined by dots, as rcl."""
    names: list[str] = []
    for key, value in values.items():
        name = f'{prefix}{key}'
        if isinstance(value, dict) and value:
            names += parameter_names(value, name + '.')
        else:
            names.append(name)
    return names


def _unknown(name: str, node: 'str | None', own: 'Collection[str]') -> str:
    """Describe a name that ``node`` (None: every node) does not declare, with the nearest."""
    owners = [other for other, names in NODE_PARAMETERS.items() if name in names]
    if node is not None and owners:
        return f'{name} (a parameter of {", ".join(owners)}, not of {node})'
    near = difflib.get_close_matches(name, sorted(set(own) | set(RCL_PARAMETERS)), n=1)
    if near:
        return f'{name} (did you mean {near[0]}?)'
    if node is None:
        return f'{name} (no node of twolink_reach_ros has such a parameter)'
    return f'{name} ({node} has no such parameter)'


def check_known(names: 'Iterable[str]', where: str, node: 'str | None' = None,
                own: 'Collection[str] | None' = None) -> None:
    """
    Raise ParameterError naming every name of ``names`` that the nodes would ignore.

    ``node`` None: the names of a section that every node reads (``/**``);
    a name is unknown when no node of the package declares it (a parameter
    of another node of the package is not a misspelling: one file serves
    them all). With ``node``: names given to that node alone (its own
    section, its ``-p``), unknown when that node does not declare them;
    ``own`` its names (default: :data:`NODE_PARAMETERS` of ``node``). rcl's
    own parameters (:data:`RCL_PARAMETERS`) are known to every node. Each
    unknown name comes with the nearest known one (difflib) or, in a
    node's own section, the node it belongs to. ``where`` ends the message
    (the section and the file, or the ``-p`` argument).
    """
    if own is None:
        own = (NODE_PARAMETERS.get(node, ()) if node is not None else
               {name for names in NODE_PARAMETERS.values() for name in names})
    known = set(own) | set(RCL_PARAMETERS)
    unknown = [_unknown(name, node, own) for name in names if name not in known]
    if unknown:
        plural = 's' if len(unknown) > 1 else ''
        raise ParameterError(f'unknown parameter{plural} {", ".join(unknown)} {where}')


def read_parameter_file(path: 'str | os.PathLike[str]', node_name: 'str | None' = None,
                        own: 'Collection[str] | None' = None) -> 'dict[str, object]':
    """
    Read the ``ros__parameters`` of a ROS 2 parameter file as a plain dict.

    The file is the one the nodes take with ``--ros-args --params-file``.
    Parameters of the sections for every node (``/**``, see
    :func:`section_node`) apply first; those of a section for ``node_name``
    (when given and present) override them. Without ``node_name`` a file
    with a single node section is accepted too.

    A key the nodes would ignore is an error (:func:`check_known`), so that
    a misspelt ``joint2_angel`` does not leave joint 2 in the default
    convention. Checked: the sections that apply to ``node_name`` (``own``:
    its names, when its node is renamed), or without ``node_name`` every
    section for every node and for a node of the package (the file as
    the package's nodes will read it); sections for other nodes are theirs.
    """
    sections = read_sections(path)
    shared = [key for key in sections if section_node(key) is None]
    named = [key for key in sections if section_node(key) is not None]
    for key in shared + named:
        node = section_node(key)
        where = f'in section {key} of {path}'
        if node is None:
            check_known(parameter_names(sections[key]), where)
        elif node_name is not None and node == node_name:
            if own is not None or node in NODE_PARAMETERS:
                check_known(parameter_names(sections[key]), where, node, own)
        elif node_name is None and node in NODE_PARAMETERS:
            check_known(parameter_names(sections[key]), where, node)
    merged: dict[str, object] = {}
    for key in shared:
        merged.update(sections[key])
    if node_name is not None:
        for key in named:
            if section_node(key) == node_name:
                merged.update(sections[key])
    elif not shared and len(named) == 1:
        merged.update(sections[named[0]])
    elif not shared:
        raise ParameterError(
            f'parameter file {path} has sections {named} but no /** section')
    return merged


def write_output(text: str, path: 'str | None' = None) -> None:
    """Write a generated file to ``path``, or to standard output without one."""
    if path:
        with open(path, 'w', encoding='utf-8') as stream:
            stream.write(text)
    else:
        sys.stdout.write(text)


def load_parameters(path: 'str | os.PathLike[str]', node_name: 'str | None' = None) -> Arm:
    """
    Read and validate the arm of a ROS 2 parameter file, with its joint convention.

    ``joint2_angle`` is the file's, 'relative' when the file has none, as
    the nodes read the same file: the same file and the same numbers mean
    the same target in the nodes, on the command line and in
    :func:`planner.plan_goal`.
    """
    values = read_parameter_file(path, node_name)
    try:
        arm = Arm.from_mapping(values)
        convention: Any = values.get('joint2_angle', CONVENTIONS[0])    # Arm checks it
        return replace(arm, joint2_angle=convention)
    except ParameterError as error:
        raise ParameterError(f'{path}: {error}') from None

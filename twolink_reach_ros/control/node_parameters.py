"""
The parameter table of every node, in one place (pure: no ROS).

Each node declares, validates and applies exactly these entries through
``ros_common.bind_parameters``; the tables of docs/parameters.md are generated
from them (``tools/update-readme``; ``python -m twolink_reach_ros.control.node_parameters``
prints them) and a test keeps the page equal to that output.
"""

from collections.abc import Iterable
import sys

from twolink_reach_ros.control.parameter_table import (ARM_ENTRIES, Entry, finite, fraction,
                                                       non_negative, non_negative_integer, pair,
                                                       positive, positive_integer, Table)
from twolink_reach_ros.control.topics import (JOINT_STATES_TOPIC, MARKERS_TOPIC, RESULT_TOPIC,
                                              role_of, STATUS_TOPIC, TRAJECTORY_TOPIC,
                                              VERDICT_TOPIC)
from twolink_reach_ros.core import tolerances
from twolink_reach_ros.core.params import OUTSIDE_DOMAIN_MODES, ParameterError

#: What the server does with a goal that arrives while the arm moves.
ON_BUSY_MODES = ('preempt', 'queue', 'reject')

SERVER = Table('reach_server', ARM_ENTRIES + (
    Entry('sample_period', 'double', 0.0,
          'Spacing of the trajectory samples between the switching instants; 0 sends only '
          'the switching instants, t = 0 and T (with positions, velocities and accelerations '
          "JTC's quintic spline follows the plan exactly). A controller that interpolates "
          'positions linearly needs samples: at most sqrt(8 e / a) apart for a position error '
          'e under the largest joint acceleration a, and a longer preempt_lead for the '
          'longer message.', 's', non_negative),
    Entry('on_busy', 'string', 'preempt',
          'A goal while the arm moves: preempt (planned from the exact state of the running '
          'plan at now + preempt_lead, which ends there), queue (planned from the previous '
          'target at once, verdict at once, executed next) or reject (error verdict).', '',
          None, choices=ON_BUSY_MODES),
    Entry('preempt_lead', 'double', 0.05,
          "A preempting goal or a stop switches this long after now (in the arm's clock), "
          'so that its trajectory arrives before it starts.', 's', positive),
    Entry('target_period', 'double', 0.01,
          'A streamed target (twolink/target) is planned at most this often; targets that '
          'come faster wait, and only the latest of them is planned.', 's', positive),
    Entry('outside_domain', 'string', 'velocity_limited',
          'A target outside R(M*): velocity_limited (publish the time-optimal trajectory '
          'within the velocity limits) or reject (the paper: verdict only).', '', None,
          choices=OUTSIDE_DOMAIN_MODES),
    Entry('max_trajectory_points', 'integer', 200000,
          'Largest number of points of a trajectory; a longer motion gets an error '
          'verdict.', '', positive_integer),
    Entry('rest_velocity', 'double', 1e-3,
          'Largest |joint velocity| that counts as rest.', 'rad/s', positive),
    Entry('joint_state_timeout', 'double', 1.0,
          'Joint states older than this are stale: goals get an error verdict.', 's',
          positive),
    Entry('goal_tolerance', 'double_array', [tolerances.GOAL_TOLERANCE] * 2,
          'A motion succeeds when every joint ends within this of its target (per joint, '
          'as JTC constraints.<joint>.goal).', 'rad', pair(positive)),
    Entry('stopped_velocity_tolerance', 'double', tolerances.STOPPED_VELOCITY_TOLERANCE,
          'A joint slower than this counts as stopped (JTC '
          'constraints.stopped_velocity_tolerance).', 'rad/s', positive),
    Entry('goal_time_tolerance', 'double', tolerances.GOAL_TIME_TOLERANCE,
          'A motion not at rest within goal_tolerance this long after its planned end is '
          'aborted (JTC constraints.goal_time).', 's', non_negative),
    Entry('trajectory_effort', 'bool', False,
          "Send the torques of the plan in the points' effort field (only for a controller "
          'with an effort command interface; JTC refuses effort otherwise).'),
    Entry('torque_margin', 'double', 0.0,
          'Plan with (1 - torque_margin) times the torque limits, so that feedback keeps '
          'some authority; the verdict gives the longer duration as planned_T.', '', fraction),
    Entry('max_corrections', 'integer', 2,
          'When a plan is over with the arm outside goal_tolerance or not at rest, the goal '
          'is planned again from the measured state (a stop still moving brakes again), at '
          'most this often (0 disables).', '', non_negative_integer),
))

SIMULATOR = Table('simulator', ARM_ENTRIES + (
    Entry('publish_rate', 'double', 100.0,
          'Rate of joint_states and clock, in simulated time while moving.', 'Hz', positive),
    Entry('real_time_factor', 'double', 1.0,
          'Simulated seconds per wall second while moving; 0 runs each motion as fast as '
          'possible (steps of 1/publish_rate simulated seconds).', '', non_negative),
    Entry('initial_positions', 'double_array', [0.0, 0.0],
          'Start configuration of the arm, joint_names order, in the joint2_angle '
          'convention.', 'rad', pair(finite), read_only=True),
    Entry('trajectory_start_tolerance', 'double', tolerances.TRAJECTORY_START_TOLERANCE,
          'A trajectory whose first point is farther than this (any joint) from where the '
          'arm was at its start instant (the running trajectory then, for a start in the '
          'past) is refused: status aborted, naming the distance.', 'rad', positive),
    Entry('controller', 'string', 'feedforward',
          'How the torques follow a trajectory: feedforward (its efforts, or the inverse '
          'dynamics of its accelerations) or pd (plus kp (q_d - q) + kd (dq_d - dq) on the '
          'joint angles, clipped to the torque limits, as a JTC with an effort interface and '
          'PID gains; it holds the last point after the end).', '', None,
          choices=('feedforward', 'pd')),
    Entry('kp', 'double_array', [10.0, 100.0],
          'Proportional gains of the pd controller, per joint (the defaults, from '
          'bench/tune_gains.py, suit the arm of the paper: a soft joint 1, about 0.9 rad/s, and '
          'a stiff joint 2, about 5.5 rad/s).', 'N m/rad', pair(non_negative)),
    Entry('kd', 'double_array', [90.0, 40.0],
          'Derivative gains of the pd controller, per joint (the defaults: a strong velocity '
          'loop on joint 1, so that an arm heavier than the model lags where the plan brakes at '
          'the torque limit instead of overshooting; joint 2 near critical damping).',
          'N m s/rad', pair(non_negative)),
    Entry('plant_com_offset', 'double', 0.0,
          'Model error: centre of mass of link 2 off the joint-2 axis along the link (0: '
          'statically balanced, the exact model (2.1)).', 'm', finite, read_only=True),
    Entry('plant_mass_scale', 'double', 1.0,
          'Model error: factor on the mass m2 of link 2.', '', positive, read_only=True),
    Entry('plant_inertia_scale', 'double', 1.0,
          'Model error: factor on the inertias I1 and I2.', '', positive, read_only=True),
    Entry('plant_viscous_friction', 'double_array', [0.0, 0.0],
          'Viscous friction [b1, b2] on the joint velocities.', 'N m s/rad',
          pair(non_negative), read_only=True),
    Entry('torque_noise', 'double', 0.0,
          'Standard deviation of a disturbance added to each applied torque, drawn anew '
          'every integration step.', 'N m', non_negative, read_only=True),
    Entry('position_noise', 'double', 0.0,
          'Standard deviation of the noise of the published positions.', 'rad',
          non_negative, read_only=True),
    Entry('noise_seed', 'integer', 0,
          'Seed of both noises (the same seed repeats a run).', '', non_negative_integer,
          read_only=True),
    Entry('integration_step', 'double', 1e-3,
          'Fixed step of the fourth-order integration of an imperfect plant and of the pd '
          'controller (the exact plant in feedforward is integrated exactly).', 's', positive,
          read_only=True),
))

RECORDER = Table('recorder', ARM_ENTRIES + (
    Entry('output_dir', 'string', 'runs/',
          'Directory of the run files (created when missing); a run file is named '
          '<YYYYmmdd-HHMMSS.mmm>_goal-<goal id>.mcap. One that cannot be used stops the '
          'recorder at start-up; later, runs are not recorded (each one logged) until it '
          'works again.'),
    Entry('verdict_timeout', 'double', 3.0,
          'A run whose goal got nothing else (no verdict, trajectory, status or result) '
          'after this is closed, under its frame_id or unnamed-N.', 's', positive),
    Entry('close_delay', 'double', 0.5,
          'An ended run stays open this long for the messages of its motion still on their '
          'way (joint states and clock stamped up to its end, its result).', 's',
          non_negative),
    Entry('max_run_duration', 'double', 600.0,
          'A run still open after this is closed.', 's', positive),
    Entry('chunk_size', 'integer', 262144,
          'Largest MCAP chunk (uncompressed); a chunk is closed earlier at flush_period.',
          'bytes', positive_integer),
    Entry('flush_period', 'double', 1.0,
          'A killed recorder loses at most the messages received in the last flush_period: '
          "a run file's open MCAP chunk is written out 10 ms before its oldest message is "
          'that old (one chunk per flush_period of a continuous stream), and at each goal, '
          'verdict, status and result of a run.', 's', positive),
    Entry('outside_file_size', 'integer', 64 * 1024 * 1024,
          'What belongs to no run (joint states at rest between motions, unreadable '
          'messages) goes to the outside file <YYYYmmdd-HHMMSS.mmm>_outside.mcap; a new one '
          'is started once it holds this many bytes.', 'bytes', positive_integer),
    Entry('outside_file_duration', 'double', 3600.0,
          'A new outside file is started once the current one is this old.', 's', positive),
))

VISUALIZER = Table('visualizer', ARM_ENTRIES + (
    Entry('link2_length', 'double', 0.0,
          'Length of link 2 as drawn (only for drawing: the model has equal links); 0 '
          'draws it link_length long.', 'm', non_negative),
    Entry('max_rate', 'double', 30.0,
          "Most marker arrays per second of the arm's clock: a joint state stamped closer "
          'than 1 / max_rate to the last drawn one is skipped.', 'Hz', positive),
    Entry('refused_ghost_time', 'double', 2.0,
          "How long a refused goal's red ghost stays (its result comes at once), in the "
          "arm's clock; 0 deletes it with the result like every other ghost.", 's',
          non_negative),
    Entry('ghost_timeout', 'double', 10.0,
          "A goal whose result has not come this long after its planned end (in the arm's "
          'clock: a lost message) is no longer drawn.', 's', positive),
))

#: The topics the bridge serves by default.
BRIDGE_TOPICS = [JOINT_STATES_TOPIC, MARKERS_TOPIC, VERDICT_TOPIC, STATUS_TOPIC,
                 RESULT_TOPIC, TRAJECTORY_TOPIC]


def port_number(name: str, value: int) -> int:
    if not 0 <= value <= 65535:
        raise ParameterError(f'{name} must be a TCP port in 0..65535, got {value!r}')
    return value


def known_topics(name: str, value: list[str]) -> list[str]:
    if not value:
        raise ParameterError(f'{name} must list at least one topic')
    unknown = [topic for topic in value if role_of(topic) is None]
    if unknown:
        raise ParameterError(f'{name}: {unknown} are not topics of the system '
                             '(their message types are unknown)')
    if len(set(value)) != len(value):
        raise ParameterError(f'{name} lists a topic twice: {value!r}')
    return list(value)


def host_address(name: str, value: str) -> str:
    if not value or any(c.isspace() for c in value):
        raise ParameterError(f'{name} must be a host address, got {value!r}')
    return value


BRIDGE = Table('bridge', ARM_ENTRIES + (
    Entry('port', 'integer', 8765,
          'TCP port of the Foxglove WebSocket server; 0 picks a free one (logged).', '',
          port_number, read_only=True),
    Entry('address', 'string', '127.0.0.1',
          'Address the server binds: loopback by default, so only this machine can '
          'connect; 0.0.0.0 serves every interface.', '', host_address, read_only=True),
    Entry('topics', 'string_array', BRIDGE_TOPICS,
          'Topics served, relative (resolved in the namespace) or absolute; each must end '
          'with a topic of the system, whose type it takes.', '', known_topics,
          read_only=True),
))

#: Every node's table, by node name.
TABLES = {table.node: table for table in (SERVER, SIMULATOR, RECORDER, VISUALIZER, BRIDGE)}


def readme_tables() -> str:
    """Return the Markdown of every node's parameter table, as docs/parameters.md shows it."""
    arm = {e.name for e in ARM_ENTRIES}
    parts = [f'## Every node\n\n{SERVER.markdown(arm)}']
    for table in TABLES.values():
        own = [e.name for e in table.entries if e.name not in arm]
        parts.append(f'## `{table.node}`\n\n{table.markdown(own)}')
    return '\n\n'.join(parts)


#: The module core/parameter_names.py, as :func:`names_module` writes it.
NAMES_MODULE = 'twolink_reach_ros/core/parameter_names.py'


def names_module() -> str:
    """
    Return the text of core/parameter_names.py: every node's parameter names, from TABLES.

    The core reads parameter files below the tables' layer (params.py); this
    generated copy of the names lets it tell a misspelt key from another
    node's parameter. tools/update-readme writes it, and a test keeps it
    equal to this output.
    """
    lines = [
        '"""',
        "The names of every node's parameters (generated from control/node_parameters.py).",
        '',
        "The nodes' tables are the home of every parameter; this copy of their names",
        "lets the core's parameter-file reader (params.py), a layer below the tables,",
        "tell a misspelt key from another node's parameter. Do not edit: run",
        'tools/update-readme (a test fails when this file is not what it writes).',
        '"""',
        '',
        "#: the names of the arm's parameters, which every node has",
    ]

    def names(start: str, items: Iterable[str]) -> list[str]:
        """Return lines of a tuple's quoted names, 99 characters at most."""
        result: list[str] = []
        line = start
        for name in items:
            item = f" '{name}',"
            if len(line) + len(item) > 99:
                result.append(line)
                line = start
            line += item
        return result + [line]
    arm = [e.name for e in ARM_ENTRIES]
    lines += ['ARM: tuple[str, ...] = ('] + names('   ', arm) + [')', '']
    lines += ["#: node name -> the names of its parameters, in its table's order",
              'NODE_PARAMETERS: dict[str, tuple[str, ...]] = {']
    for table in TABLES.values():
        assert table.names[:len(arm)] == arm, table.node
        lines += [f"    '{table.node}': ARM + ("] + names('       ', table.names[len(arm):])
        lines.append('    ),')
    lines.append('}')
    return '\n'.join(lines) + '\n'


if __name__ == '__main__':
    sys.stdout.write(readme_tables() + '\n')

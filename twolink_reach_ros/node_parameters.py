"""
The parameter table of every node, in one place (pure: no ROS).

Each node declares, validates and applies exactly these entries through
``ros_common.bind_parameters``; the README's parameter tables are generated
from them (``python -m twolink_reach_ros.node_parameters``) and a test keeps
the README equal to that output.
"""

import sys

from twolink_reach_ros import tolerances
from twolink_reach_ros.parameter_table import (ARM_ENTRIES, Entry, finite, fraction,
                                               non_negative, non_negative_integer, pair,
                                               positive, positive_integer, Table)
from twolink_reach_ros.planner import OUTSIDE_DOMAIN_MODES

#: What the server does with a goal that arrives while the arm moves.
ON_BUSY_MODES = ('preempt', 'queue', 'reject')

SERVER = Table('reach_server', ARM_ENTRIES + (
    Entry('sample_period', 'double', 0.01,
          'Spacing of the trajectory samples between the switching instants; 0 sends only '
          'the switching instants, t = 0 and T.', 's', non_negative),
    Entry('on_busy', 'string', 'queue',
          'A goal while the arm moves: preempt (planned from the exact state of the running '
          'plan at now + preempt_lead, which ends there), queue (planned from the previous '
          'target at once, verdict at once, executed next) or reject (error verdict).', '',
          None, choices=ON_BUSY_MODES),
    Entry('preempt_lead', 'double', 0.05,
          "A preempting goal or a stop switches this long after now (in the arm's clock), "
          'so that its trajectory arrives before it starts.', 's', positive),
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
          'some authority; the verdict reports the planned T.', '', fraction),
    Entry('max_corrections', 'integer', 2,
          'A motion that ends at rest outside goal_tolerance is planned again from the '
          'measured state, at most this often (0 disables).', '', non_negative_integer),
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
          'A trajectory whose desired position at its start instant is farther than this '
          'from the simulated state (any joint) is refused: status aborted, naming the '
          'distance.', 'rad', positive),
    Entry('controller', 'string', 'feedforward',
          'How the torques follow a trajectory: feedforward (its efforts, or the inverse '
          'dynamics of its accelerations) or pd (plus kp (q_d - q) + kd (dq_d - dq) on the '
          'joint angles, clipped to the torque limits, as a JTC with an effort interface and '
          'PID gains; it holds the last point after the end).', '', None,
          choices=('feedforward', 'pd')),
    Entry('kp', 'double_array', [20.0, 10.0],
          'Proportional gains of the pd controller, per joint (the defaults suit the arm of '
          'the paper: about 1.2 and 1.7 rad/s).', 'N m/rad', pair(non_negative)),
    Entry('kd', 'double_array', [30.0, 10.0],
          'Derivative gains of the pd controller, per joint (near critical damping for the '
          'arm of the paper).', 'N m s/rad', pair(non_negative)),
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
          '<YYYYmmdd-HHMMSS.mmm>_goal-<goal id>.mcap.'),
    Entry('verdict_timeout', 'double', 3.0,
          'A goal without a verdict after this is written under its own frame_id (or '
          'unnamed-N).', 's', positive),
    Entry('close_delay', 'double', 0.5,
          'An ended run waits this long for joint states and clock stamped up to its end '
          'that are still on their way.', 's', non_negative),
    Entry('max_run_duration', 'double', 600.0,
          'A run still open after this is closed.', 's', positive),
    Entry('chunk_size', 'integer', 262144,
          'MCAP chunk size: a killed recorder loses at most the chunk being filled.',
          'bytes', positive_integer),
))

#: Every node's table, by node name.
TABLES = {table.node: table for table in (SERVER, SIMULATOR, RECORDER)}


def readme_tables():
    """Return the Markdown of every node's parameter table, as the README shows it."""
    arm = {e.name for e in ARM_ENTRIES}
    parts = [f'#### every node\n\n{SERVER.markdown(arm)}']
    for table in TABLES.values():
        own = [e.name for e in table.entries if e.name not in arm]
        parts.append(f'#### `{table.node}`\n\n{table.markdown(own)}')
    return '\n\n'.join(parts)


if __name__ == '__main__':
    sys.stdout.write(readme_tables() + '\n')

"""
The parameter table of every node, in one place (pure: no ROS).

Each node declares, validates and applies exactly these entries through
``ros_common.bind_parameters``; the README's parameter tables are generated
from them (``python -m twolink_reach_ros.node_parameters``) and a test keeps
the README equal to that output.
"""

import sys

from twolink_reach_ros import tolerances
from twolink_reach_ros.parameter_table import (ARM_ENTRIES, Entry, finite, non_negative, pair,
                                               positive, positive_integer, Table)
from twolink_reach_ros.planner import OUTSIDE_DOMAIN_MODES

#: What the server does with a goal that arrives while the arm moves.
ON_BUSY_MODES = ('queue', 'reject')

SERVER = Table('reach_server', ARM_ENTRIES + (
    Entry('sample_period', 'double', 0.01,
          'Spacing of the trajectory samples between the switching instants; 0 sends only '
          'the switching instants, t = 0 and T.', 's', non_negative),
    Entry('on_busy', 'string', 'queue',
          'A goal while the arm moves: queue (planned from the previous target at once, '
          'verdict at once, executed next) or reject (error verdict).', '', None,
          choices=ON_BUSY_MODES),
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
    Entry('motion_timeout', 'double', 30.0,
          'A motion not done after T plus this is given up.', 's', positive),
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
          'A trajectory whose first point is farther than this from the simulated state '
          '(any joint) is refused: status aborted, naming the distance.', 'rad', positive),
))

RECORDER = Table('recorder', ARM_ENTRIES + (
    Entry('output_dir', 'string', 'runs/',
          'Directory of the run files (created when missing); a run file is named '
          '<YYYYmmdd-HHMMSS.mmm>_goal-<goal id>.mcap.'),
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
          "A run's open MCAP chunk is written out at least this often, and at each goal, "
          'verdict, status and result of the run: a killed recorder loses at most the last '
          'flush_period of one run.', 's', positive),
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

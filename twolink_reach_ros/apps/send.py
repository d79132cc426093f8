"""
``twolink_reach send``: one goal to a running reach_server, its verdict (and result) as JSON.

    twolink_reach send PHI1 PHI2 [--id ID] [--params FILE] [--wait verdict|result]
                       [--timeout S] [--ros-args ...]

The target is in the server's joint2_angle convention (``relative`` for
config/params.yaml). It waits until the server (and every recorder) can hear
it, publishes the goal once, keeps it until every reader acknowledged it
(:class:`twolink_reach_ros.ros.client.ReachClient`), prints the verdict as
one JSON line and, with ``--wait result``, the result as a second one.

Exit code: 0 when the goal was accepted (with ``--wait result``: and
succeeded), 1 when it was refused (or did not succeed), 2 on wrong usage, an
unreadable parameter file, no server, or no verdict (or result) in time.
"""

import os
import sys

from twolink_reach_ros.core.params import ParameterError, read_parameter_file

#: What ``--wait`` takes.
WAITS = ('verdict', 'result')


#: What ``twolink_reach --help`` says of it.
HELP = 'send one goal to a running reach_server; print its verdict (and result) as JSON'


def add_arguments(send):
    """Add the arguments of ``send`` to its parser."""
    send.add_argument('target', nargs=2, type=float, metavar='PHI',
                      help="target configuration PHI1 PHI2 (rad, in the server's "
                           'joint2_angle convention)')
    send.add_argument('--id', dest='goal_id', default=None,
                      help='goal id (header.frame_id; default: goal-<random>-1); names the '
                           "recorder's file")
    send.add_argument('--params', default=None, metavar='FILE',
                      help='ROS 2 parameter file of the arm: its joint_names (default '
                           'joint1, joint2)')
    send.add_argument('--wait', choices=WAITS, default='verdict',
                      help='wait for the verdict only (default) or also for the result')
    send.add_argument('--timeout', type=float, default=10.0, metavar='S',
                      help='seconds to wait for the server, for the verdict and (from the '
                           "motion's planned end) for the result (default 10)")
    send.set_defaults(ros_args=())


def _joint_names(path):
    if path is None:
        return ('joint1', 'joint2')
    values = read_parameter_file(path)
    names = values.get('joint_names', ['joint1', 'joint2'])
    if (not isinstance(names, (list, tuple)) or len(names) != 2
            or not all(isinstance(n, str) and n for n in names)):
        raise ParameterError(f'{path}: joint_names must be two names, not {names!r}')
    return tuple(names)


def run(parser, args):
    """Send the goal of ``args``; return the exit code (see the module docstring)."""
    ros_args = list(args.ros_args)
    if not args.timeout > 0:
        parser.error('--timeout must be positive')
    try:
        joint_names = _joint_names(args.params)
    except (ParameterError, OSError, ValueError) as error:
        print(f'twolink_reach: {error}', file=sys.stderr)
        return 2
    from twolink_reach_ros.ros.client import ClientError, ReachClient
    client = None
    try:
        client = ReachClient.create(args=['twolink_reach', *ros_args], joint_names=joint_names)
        code = _send(client, args)
    except (ClientError, ValueError) as error:   # ValueError: an id twice, a bad target
        print(f'twolink_reach: {error}', file=sys.stderr)
        code = 2
    if client is not None and not client.close():
        sys.stdout.flush()
        os._exit(code)          # Fast DDS hung leaving the graph: the answer is out
    return code


def _send(client, args):
    verdict = client.send(args.target, args.goal_id, timeout=args.timeout)
    print(verdict.to_json(), flush=True)
    if not verdict.accepted:
        return 1
    if args.wait == 'verdict':
        return 0
    planned = float(verdict.planned_T or 0.0)
    result = client.result(verdict.goal_id, timeout=planned + args.timeout)
    print(result.to_json(), flush=True)
    return 0 if result.outcome == 'succeeded' else 1

"""
``twolink_reach send``: one goal to a running reach_server, its answers as JSON lines.

    twolink_reach send PHI1 PHI2 [--id ID] [--params FILE]
                       [--wait verdict|result|recorded] [--timeout S] [--ros-args ...]

The target is in the server's joint2_angle convention (``relative`` for
config/params.yaml), and is checked at once as ``twolink_reach plan``
checks it. It waits until the server and every recorder can hear it (with
``--wait recorded``, at least one recorder) and the arm publishes its joint
states. Then it publishes the goal once and keeps it until every reader
acknowledged it (:class:`twolink_reach_ros.ros.client.ReachClient`). It
prints the verdict as one JSON line; with ``--wait result`` the result as a
second one; with ``--wait recorded`` the result and then each recorder's
announcement of the closed run file (its ``path``).

``--timeout S``: the server (the arm, a recorder) and the verdict must come within
S seconds of the client joining the graph, the result within S seconds of
the plan's end (planned_T after the verdict), each recording within S
seconds of the result.

Exit code: 0 when the goal was accepted (with ``--wait result``: and
succeeded; with ``--wait recorded``: and its run is on disk), 1 when it was
refused (or did not succeed), 2 on wrong usage, a bad target, an unreadable
parameter file, no server (arm, recorder), no answer in time or a run the
recorder could not write, 130 on Ctrl-C (SIGINT), whenever it comes: also
when SIGINT was inherited as ignored, as in rclpy's nodes
(docs/command-line.md says why).
"""

import argparse
import math
import os
import signal
import sys
from types import FrameType
from typing import NoReturn, Optional, TYPE_CHECKING

from twolink_reach_ros.apps.ctrl_c import exit_interrupted
from twolink_reach_ros.core.params import ParameterError, read_parameter_file

if TYPE_CHECKING:
    from twolink_reach_ros.ros.client import ReachClient

#: What ``--wait`` takes.
WAITS = ('verdict', 'result', 'recorded')
#: The exit code of a Ctrl-C (SIGINT), as a shell reports a process it ended.
INTERRUPTED = 128 + signal.SIGINT

#: What ``twolink_reach --help`` says of it.
HELP = ('send one goal to a running reach_server; print its verdict (and result, and run '
        'file) as JSON')


def add_arguments(send: argparse.ArgumentParser) -> None:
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
                      help='wait for the verdict only (default), also for the result, or also '
                           "for the recorder's word that the run file is closed (its path)")
    send.add_argument('--timeout', type=float, default=10.0, metavar='S',
                      help='seconds for the server (and recorder) and the verdict, from the '
                           "client's start; for the result, from the motion's planned end; for "
                           'the run file, from the result (default 10)')
    send.set_defaults(ros_args=())


def _joint_names(path: Optional[str]) -> tuple[str, str]:
    if path is None:
        return ('joint1', 'joint2')
    values = read_parameter_file(path)
    names = values.get('joint_names', ['joint1', 'joint2'])
    if (not isinstance(names, (list, tuple)) or len(names) != 2
            or not all(isinstance(n, str) and n for n in names)):
        raise ParameterError(f'{path}: joint_names must be two names, not {names!r}')
    return names[0], names[1]


class Interrupts:
    """
    SIGINT while ``send`` runs: the first one raises KeyboardInterrupt, later ones are noted.

    Installed whatever the inherited disposition was (SIG_IGN included). Once
    :meth:`disarm` is called (the work is done, the client is leaving the
    graph) no SIGINT raises any more: it is only noted in
    :attr:`interrupted`, so that the node is always destroyed whole and the
    exit code is still 130.
    """

    def __init__(self) -> None:
        self.armed = True
        self.interrupted = False
        signal.signal(signal.SIGINT, self._handle)

    def _handle(self, signum: int, frame: Optional[FrameType]) -> None:
        self.interrupted = True
        if self.armed:
            self.armed = False          # once: the clean-up must not be interrupted
            raise KeyboardInterrupt

    def disarm(self) -> None:
        """From now on a SIGINT is noted, not raised."""
        self.armed = False


def run(parser: argparse.ArgumentParser, args: argparse.Namespace) -> int:
    """Send the goal of ``args``; return the exit code (see the module docstring)."""
    ros_args = list(args.ros_args)
    if not (args.timeout > 0 and math.isfinite(args.timeout)):
        parser.error('--timeout must be positive and finite')
    # while numpy and rclpy load, a KeyboardInterrupt raised inside an extension's import
    # comes out as an ImportError: nothing is started yet, so a SIGINT ends the process now
    signal.signal(signal.SIGINT, exit_interrupted)
    from twolink_reach_ros.core.relay import check_configuration, TargetError
    try:
        check_configuration('target', args.target)      # the one check of plan, at once
        joint_names = _joint_names(args.params)
    except (TargetError, ParameterError, OSError, ValueError) as error:
        print(f'twolink_reach: {error}', file=sys.stderr)
        return 2
    from twolink_reach_ros.ros.client import ClientError, ReachClient
    from rclpy.signals import SignalHandlerOptions
    interrupts = Interrupts()
    client = None
    try:
        # rclpy's own handlers would shut the context down under the client (and,
        # for SIGTERM, leave it hanging): SIGINT is ours, SIGTERM ends the process
        client = ReachClient.create(args=['twolink_reach', *ros_args], joint_names=joint_names,
                                    signal_handlers=SignalHandlerOptions.NO)
        code = _send(client, args)
        interrupts.disarm()
    except KeyboardInterrupt:
        code = INTERRUPTED
    except (ClientError, ValueError) as error:   # ValueError: an id twice
        interrupts.disarm()
        print(f'twolink_reach: {error}', file=sys.stderr)
        code = 2
    if client is not None:
        client.close()          # (False: Fast DDS hung leaving the graph; the answer is out)
    _exit(INTERRUPTED if interrupts.interrupted else code)


def _exit(code: int) -> NoReturn:
    """
    End the process now, with ``code``.

    Python's own exit would restore SIGINT's default action and then tear
    down the interpreter and Fast DDS's static objects for a while: a Ctrl-C
    then would kill the process (status -2, not 130), and a hung teardown
    would hold it. Everything of the command is done and closed here.
    """
    for stream in (sys.stdout, sys.stderr):
        try:
            stream.flush()
        except (OSError, ValueError):
            pass                # a closed pipe: nothing more to say
    os._exit(code)


def _say_unheard(client: 'ReachClient', goal_id: object) -> None:
    """Say on stderr which recorders came into the graph only after the goal was sent."""
    late = client.unheard_recorders(goal_id)
    if late:
        print(f'twolink_reach: {", ".join(late)} found only after goal {goal_id} was sent: '
              'not recorded there', file=sys.stderr, flush=True)


def _send(client: 'ReachClient', args: argparse.Namespace) -> int:
    verdict = client.send(args.target, args.goal_id, timeout=args.timeout,
                          recorder=args.wait == 'recorded', arm=True)
    print(verdict.to_json(), flush=True)
    if args.wait == 'verdict' or (not verdict.accepted and args.wait == 'result'):
        _say_unheard(client, verdict.goal_id)
        return 0 if verdict.accepted else 1
    planned = float(verdict.planned_T or 0.0)
    result = client.result(verdict.goal_id, timeout=planned + args.timeout)
    print(result.to_json(), flush=True)
    code = 0 if verdict.accepted and result.outcome == 'succeeded' else 1
    _say_unheard(client, verdict.goal_id)
    if args.wait == 'result':
        return code
    failed = []
    for record in client.recorded(verdict.goal_id, timeout=args.timeout):
        print(record.to_json(), flush=True)
        if record.error is not None:
            failed.append(f'{record.recorder} did not record goal {record.goal_id} whole: '
                          f'{record.error}')
    if failed:
        print('twolink_reach: ' + '; '.join(failed), file=sys.stderr)
        return 2
    return code

"""
The ``twolink_reach`` command line (also ``python -m twolink_reach_ros``): no ROS.

``plan`` prints one verdict record (JSON) per target, the single-target
answer ``plan_goal(...).record()``; ``plan --batch`` plans a CSV of targets
(batch_table reads it, batch_records writes the answers, batch_run runs the
chunks, in worker processes when it is long); ``stop`` the minimum-time
stop; ``domain`` draws R(M*), and with ``--com-offset`` R_d(M*) of the
full model beside it. Numbers are in the parameter file's
``joint2_angle``. Whatever stops a command is one line on stderr and exit
code 2.

Each subcommand is one entry of :data:`SUBCOMMANDS`: its name, its help, a
function that adds its arguments and one that runs it (given the
subcommand's own parser, whose ``error`` prints the subcommand's usage). ``send`` (:mod:`send`)
is the one that needs ROS: it sends a goal to a running server, and takes
``--ros-args`` after its own arguments.
"""

import argparse
import io
import os
import signal
import sys
from typing import Callable, Sequence

from twolink_reach_ros.apps import send
from twolink_reach_ros.apps.batch_records import CSV_COLUMNS, FORMATS
from twolink_reach_ros.apps.errors import CommandError   # also replay's
from twolink_reach_ros.core.params import Arm, load_parameters
from twolink_reach_ros.core.relay import TargetError

#: What --params says, in every subcommand.
PARAMS_HELP = ('ROS 2 parameter file (/**: ros__parameters: {...}), the one the nodes read; '
               'its joint2_angle says how joint 2 is measured in the numbers given and '
               'printed (relative when absent)')
#: The times of a verdict record, as docs/glossary.md names them.
TIMES_HELP = ("Times in the record: T = T* (the paper's minimum time under the torque "
              'limits alone; from a moving start, T_unconstrained), time_optimal_T = T_v '
              '(the minimum time under the torque and velocity limits), planned_T (the '
              'duration of the plan in segments).')


# ---------------------------------------------------------------------------
# Pictures

def check_picture_path(path: str) -> str:
    """Refuse, before any work, a picture that cannot be written; return the path."""
    folder = os.path.dirname(os.path.abspath(path))
    if not os.path.isdir(folder):
        raise CommandError(f'cannot write {path}: no directory {folder}')
    if os.path.isdir(path):
        raise CommandError(f'cannot write {path}: it is a directory')
    if not os.access(folder, os.W_OK):
        raise CommandError(f'cannot write {path}: permission denied')
    from matplotlib.backend_bases import FigureCanvasBase     # after the cheap checks
    supported = FigureCanvasBase.get_supported_filetypes()
    extension = os.path.splitext(path)[1].lstrip('.').lower()
    if extension not in supported:
        kinds = ', '.join(sorted(supported))
        what = f'format {extension!r}' if extension else 'no format (no file extension)'
        raise CommandError(f'{path}: unknown picture {what}; use one of {kinds}')
    return path


def save_picture(draw: Callable[[], object], path: str) -> None:
    try:
        draw()
    except OSError as error:
        raise CommandError(f'cannot write {path}: {error.strerror or error}') from None


# ---------------------------------------------------------------------------
# The subcommands

def _load(path: str) -> Arm:
    """Return the arm of a parameter file, its joint2_angle honoured."""
    try:
        return load_parameters(path)
    except ValueError as error:                    # ParameterError, and YAML's own
        raise CommandError(str(error)) from None


def _plan_arguments(plan: argparse.ArgumentParser) -> None:
    plan.add_argument('--params', required=True, help=PARAMS_HELP)
    plan.add_argument('target', nargs='*', type=float, metavar='PHI',
                      help='target configuration PHI1 PHI2 (rad)')
    plan.add_argument('--start', nargs=2, type=float, default=(0.0, 0.0),
                      metavar=('PHI1_0', 'PHI2_0'), help='start configuration (rad)')
    plan.add_argument('--start-velocity', nargs=2, type=float, default=(0.0, 0.0),
                      metavar=('W1', 'W2'), help='start joint velocities (rad/s): plan '
                      'from a moving start')
    plan.add_argument('--batch', metavar='FILE.csv',
                      help='CSV with header start1,start2,target1,target2 (rad) and '
                           'optionally start_velocity1,start_velocity2 (rad/s); '
                           '"-" reads standard input')
    plan.add_argument('--format', choices=FORMATS, default='json',
                      help='of --batch: JSON lines, one full record per row (default), or '
                           'CSV with the scalar fields (columns: ' + ','.join(CSV_COLUMNS) + ')')
    plan.add_argument('--jobs', type=int, default=None, metavar='N',
                      help='processes planning a long --batch (default: the usable CPUs)')
    plan.add_argument('--gamma', type=int, choices=(0, 1), default=0,
                      help="regime of the two-switching relay (3.4)/(3.7) (the paper's model "
                           'only: 0 with a com_offset)')
    plan.add_argument('--plot', metavar='FILE.png',
                      help='draw the motion: torques, velocities with their limits and '
                           'positions against time, relay and velocity-limited plans')


def _plan(parser: argparse.ArgumentParser, args: argparse.Namespace) -> int:
    from twolink_reach_ros.core.planner import GoalPlan, plan_goal
    if args.batch is not None:
        if args.target:
            parser.error('give either a target or --batch, not both')
        if args.plot:
            parser.error('--plot draws one target; it does not go with --batch')
        if args.jobs is not None and args.jobs < 1:
            parser.error('--jobs must be at least 1')
        from twolink_reach_ros.apps.batch_run import run_batch, usable_cpus
        parameters = _load(args.params)
        run_batch(parameters, args.batch, args.format, args.gamma, args.jobs or usable_cpus(),
                  convention=parameters.joint2_angle)
        return 0
    if len(args.target) != 2:
        parser.error('plan needs a target PHI1 PHI2 (rad) or --batch FILE.csv')
    if args.format != 'json':
        parser.error('--format csv is for --batch')
    parameters = _load(args.params)
    if args.plot:
        if parameters.com_offset != 0.0:
            raise CommandError("--plot draws the paper's model's plans (com_offset 0); the file "
                               f'says com_offset {parameters.com_offset!r} m')
        check_picture_path(args.plot)
    try:
        answer = plan_goal(parameters, args.start, args.target, args.gamma,
                           start_velocity=args.start_velocity)
    except TargetError as error:
        raise CommandError(str(error)) from None
    print(answer.record().to_json())          # in the file's joint2_angle, as given
    sys.stdout.flush()
    if args.plot:
        from twolink_reach_ros.viz.pictures import draw_motion, draw_plans
        assert isinstance(answer, GoalPlan)         # (com_offset 0: checked above)
        verdict, limited = answer.verdict, answer.velocity_limited
        if verdict is None or limited is None:      # both None from a moving start
            draw = (lambda: draw_plans([(answer.chosen, 'from a moving start')], args.plot))
        else:
            draw = (lambda: draw_motion(verdict.plan, limited, args.plot))
        save_picture(draw, args.plot)
    return 0


def _stop_arguments(stop: argparse.ArgumentParser) -> None:
    stop.add_argument('--params', required=True, help=PARAMS_HELP)
    stop.add_argument('--start', nargs=2, type=float, required=True,
                      metavar=('PHI1_0', 'PHI2_0'), help='configuration (rad)')
    stop.add_argument('--start-velocity', nargs=2, type=float, required=True,
                      metavar=('W1', 'W2'), help='joint velocities (rad/s)')


def _stop(parser: argparse.ArgumentParser, args: argparse.Namespace) -> int:
    from twolink_reach_ros.core.planner import plan_stop_answer
    parameters = _load(args.params)
    try:
        answer = plan_stop_answer(parameters, args.start, args.start_velocity)
    except TargetError as error:
        raise CommandError(str(error)) from None
    print(answer.record().to_json())
    return 0


def _domain_arguments(domain: argparse.ArgumentParser) -> None:
    domain.add_argument('--params', required=True, help=PARAMS_HELP)
    domain.add_argument('--out', required=True, metavar='FILE.png', help='output picture')
    domain.add_argument('--com-offset', type=float, metavar='D',
                        help="link 2's centre of mass off joint 2's axis along the link (m, "
                             'either sign, |D| < sqrt(inertia2 / link2_mass); default the '
                             "file's com_offset): if not 0, draw R_d(M*), the full model's "
                             'counterpart of R(M*), beside R(M*)')
    domain.add_argument('--grid', type=int, metavar='N',
                        help='with --com-offset: targets per axis at which R_d(M*) is '
                             'evaluated (default 41)')
    domain.add_argument('--start', nargs=2, type=float, metavar=('PHI1_0', 'PHI2_0'),
                        help="with --com-offset: the start configuration (rad, in the file's "
                             'joint2_angle; default 0 0): R_d(M*) depends on the angle '
                             'between the links there')


def _domain(parser: argparse.ArgumentParser, args: argparse.Namespace) -> int:
    if args.grid is not None and args.grid < 2:
        parser.error('--grid must be at least 2')
    parameters = _load(args.params)
    # the file's com_offset unless --com-offset gives one: R_d(M*) beside R(M*) when not 0
    com_offset = args.com_offset
    if com_offset is None and parameters.com_offset != 0.0:
        com_offset = parameters.com_offset
    if args.grid is not None and com_offset is None:
        parser.error('--grid goes with a com_offset (--com-offset, or in the file)')
    if args.start is not None and com_offset is None:
        parser.error('--start goes with a com_offset (--com-offset, or in the file): '
                     'R(M*) is the same from every start')
    start = (0.0, 0.0)
    if com_offset is not None:
        from twolink_reach_ros.core.conventions import to_paper
        from twolink_reach_ros.core.full_planner import check_com_offset
        from twolink_reach_ros.core.relay import check_configuration
        try:
            com_offset = check_com_offset(parameters, com_offset)
            if args.start is not None:
                start = to_paper(check_configuration('start', args.start),
                                 parameters.joint2_angle)
        except TargetError as error:
            raise CommandError(str(error)) from None
    check_picture_path(args.out)
    from twolink_reach_ros.viz import pictures
    if com_offset is None or com_offset == 0.0:          # the balanced arm: R(M*) alone
        save_picture(lambda: pictures.draw_domain(parameters, args.out), args.out)
    else:
        grid = args.grid or pictures.FULL_DOMAIN_GRID
        save_picture(lambda: pictures.draw_full_domain(parameters, com_offset, args.out, grid,
                                                       start=start), args.out)
    print(args.out)
    return 0


#: Runs a subcommand, given its own parser and the arguments; returns the exit code.
Run = Callable[[argparse.ArgumentParser, argparse.Namespace], int]
#: The subcommands: (name, help, add its arguments, run it -> exit code).
SUBCOMMANDS: list[tuple[str, str, Callable[[argparse.ArgumentParser], None], Run]] = [
    ('plan', 'verdict and plan for one target or a batch, as JSON (or CSV)', _plan_arguments,
     _plan),
    ('stop', 'the minimum-time stop from a moving state, as JSON', _stop_arguments, _stop),
    ('domain', 'draw R(M*) like Fig. 4 / Fig. 5 of the paper (with --com-offset, R_d(M*) of '
     'the full model beside it)', _domain_arguments, _domain),
    ('send', send.HELP, send.add_arguments, send.run),
]


def build_parser() -> argparse.ArgumentParser:
    """Return the parser of every subcommand of :data:`SUBCOMMANDS`."""
    parser = argparse.ArgumentParser(
        prog='twolink_reach',
        description='Time-optimal controls of a two-link arm and their reachable domain '
                    'R(M*) under angular-velocity limits (SI units, rad). ' + TIMES_HELP)
    sub = parser.add_subparsers(dest='command', required=True)
    for name, help_text, add_arguments, run in SUBCOMMANDS:
        command = sub.add_parser(name, help=help_text, description=help_text + '. ' +
                                 TIMES_HELP if name in ('plan', 'stop') else help_text)
        add_arguments(command)
        # the subcommand's own parser: errors found after parsing print its usage
        command.set_defaults(run=run, parser=command)
    return parser


def main(argv: Sequence[str] | None = None) -> int:
    """Run the command line; return its exit code."""
    argv = list(sys.argv[1:] if argv is None else argv)
    ros_args = []
    if '--ros-args' in argv:                # send's remaps, namespace, ...
        ros_args = argv[argv.index('--ros-args'):]
        argv = argv[:argv.index('--ros-args')]
    parser = build_parser()
    args = parser.parse_args(argv)
    if ros_args:
        if args.command != 'send':
            args.parser.error('--ros-args goes with send only')
        args.ros_args = ros_args
    run: Run = args.run
    try:
        return run(args.parser, args)
    except CommandError as error:
        message = ' '.join(str(error).split())            # always one line
        print(f'twolink_reach: {message}', file=sys.stderr)
        return 2
    except BrokenPipeError:
        return closed_pipe_status()
    except KeyboardInterrupt:
        return 128 + signal.SIGINT


def closed_pipe_status() -> int:
    """
    End quietly after the reader has gone (``| head``), as other Unix tools do.

    Points stdout at /dev/null, so that the flush at exit does not fail
    again, and returns the status a shell reports for SIGPIPE (141).
    """
    try:
        devnull = os.open(os.devnull, os.O_WRONLY)
        os.dup2(devnull, sys.stdout.fileno())
        os.close(devnull)
    except (OSError, ValueError, io.UnsupportedOperation):
        pass
    return 128 + signal.SIGPIPE


if __name__ == '__main__':
    sys.exit(main())

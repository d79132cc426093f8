"""The ``twolink_reach`` command line: verdicts, batches and pictures, no ROS."""

import argparse
import csv
import json
import sys

from twolink_reach_ros.params import load_parameters, ParameterError
from twolink_reach_ros.planner import plan_goal
from twolink_reach_ros.records import VerdictRecord
from twolink_reach_ros.relay import TargetError

BATCH_COLUMNS = ('start1', 'start2', 'target1', 'target2')


def verdict_record(parameters, start, target, gamma=0):
    """Return the JSON-ready verdict of one target (start and target in rad)."""
    return plan_goal(parameters, start, target, gamma).record().to_dict()


def batch_records(parameters, stream, gamma=0):
    """Yield one record per CSV row; a malformed row yields an ``error`` record."""
    reader = csv.DictReader(stream)
    header = [name.strip() for name in (reader.fieldnames or [])]
    missing = [name for name in BATCH_COLUMNS if name not in header]
    if missing:
        raise ValueError(f'the CSV header must hold {",".join(BATCH_COLUMNS)}; '
                         f'missing {",".join(missing)}')
    reader.fieldnames = header
    for row_number, row in enumerate(reader, start=1):
        try:
            values = [row.get(name) for name in BATCH_COLUMNS]
            if any(v is None for v in values):
                raise TargetError('row has fewer columns than the header')
            numbers = []
            for name, value in zip(BATCH_COLUMNS, values):
                try:
                    numbers.append(float(value))
                except ValueError:
                    raise TargetError(f'{name} is not a number: {value!r}') from None
            record = verdict_record(parameters, numbers[:2], numbers[2:], gamma)
        except TargetError as error:
            record = VerdictRecord(error=str(error)).to_dict()
        record['row'] = row_number
        yield record


def build_parser():
    parser = argparse.ArgumentParser(
        prog='twolink_reach',
        description='Time-optimal relay controls of a two-link arm and their reachable '
                    'domain R(M*) under angular-velocity limits (SI units, rad).')
    sub = parser.add_subparsers(dest='command', required=True)
    plan = sub.add_parser('plan', help='verdict and relay plan for targets, as JSON')
    plan.add_argument('--params', required=True,
                      help='ROS 2 parameter file (/**: ros__parameters: {...})')
    plan.add_argument('target', nargs='*', type=float, metavar='PHI',
                      help='target configuration PHI1 PHI2 (rad)')
    plan.add_argument('--start', nargs=2, type=float, default=(0.0, 0.0),
                      metavar=('PHI1_0', 'PHI2_0'), help='start configuration (rad)')
    plan.add_argument('--batch', metavar='FILE.csv',
                      help='CSV with header start1,start2,target1,target2 (rad); '
                           '"-" reads standard input')
    plan.add_argument('--gamma', type=int, choices=(0, 1), default=0,
                      help='regime of the two-switching relay (3.4)/(3.7)')
    plan.add_argument('--plot', metavar='FILE.png',
                      help='draw the motion: torques, velocities with their limits and '
                           'positions against time, relay and velocity-limited plans')
    domain = sub.add_parser('domain', help='draw R(M*) like Fig. 4 / Fig. 5')
    domain.add_argument('--params', required=True, help='ROS 2 parameter file')
    domain.add_argument('--out', required=True, metavar='FILE.png', help='output picture')
    return parser


def main(argv=None):
    parser = build_parser()
    args = parser.parse_args(argv)
    try:
        parameters = load_parameters(args.params)
    except ParameterError as error:
        print(f'twolink_reach: {error}', file=sys.stderr)
        return 2
    if args.command == 'domain':
        from twolink_reach_ros.pictures import draw_domain
        draw_domain(parameters, args.out)
        print(args.out)
        return 0
    if args.batch is not None:
        if args.target:
            parser.error('give either a target or --batch, not both')
        try:
            stream = sys.stdin if args.batch == '-' else open(args.batch, newline='',
                                                              encoding='utf-8')
        except OSError as error:
            print(f'twolink_reach: cannot read {args.batch}: {error.strerror}', file=sys.stderr)
            return 2
        with stream:
            try:
                for record in batch_records(parameters, stream, args.gamma):
                    print(json.dumps(record))
            except (ValueError, csv.Error) as error:
                print(f'twolink_reach: {args.batch}: {error}', file=sys.stderr)
                return 2
        return 0
    if len(args.target) != 2:
        parser.error('plan needs a target PHI1 PHI2 (rad) or --batch FILE.csv')
    try:
        answer = plan_goal(parameters, args.start, args.target, args.gamma)
    except TargetError as error:
        print(f'twolink_reach: {error}', file=sys.stderr)
        return 2
    print(answer.record().to_json())
    if args.plot:
        from twolink_reach_ros.pictures import draw_motion
        draw_motion(answer.verdict.plan, answer.velocity_limited, args.plot)
    return 0


if __name__ == '__main__':
    sys.exit(main())

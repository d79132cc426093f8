"""
Benchmark of the command line's batch planning, end to end (``make bench``).

Writes CSV files of rows (start at the origin, targets uniform in a box) and
times ``twolink_reach plan --batch FILE`` as a process, from its start to its
exit, for JSON lines and ``--format csv``, output to /dev/null. Rows: a box
around R(M*) (1.5 times its extent, as the tests' ``domain_box``) and one
four times as large, mostly outside R(M*). Also counts, for each box, the
rows outside R(M*) and those that need T_v (T* not attainable within the
velocity limits), and the share of those on an arc of the reachable set
(the planner's arc solve, costlier than a face).

Prints a table in Markdown, to paste into docs/benchmarks.md.
"""

import argparse
from pathlib import Path
import subprocess
import sys
import tempfile
import time

import numpy as np
import numpy.typing as npt

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT))

from twolink_reach_ros.apps.batch_run import usable_cpus  # noqa: E402
from twolink_reach_ros.core.batch import ARC, planner_times  # noqa: E402
from twolink_reach_ros.core.domain import batch_verdict, boundary  # noqa: E402
from twolink_reach_ros.core.params import Arm, load_parameters  # noqa: E402

EXE = Path(sys.executable).with_name('twolink_reach')


def domain_box(parameters):
    """Half-widths (rad) of a box around R(M*), half again as large as its extent."""
    _, points, _, _ = boundary(parameters, 720)
    return 1.5 * np.abs(points).max(axis=0)


def write_rows(path, targets):
    with open(path, 'w') as stream:
        stream.write('start1,start2,target1,target2\n')
        np.savetxt(stream, np.column_stack([np.zeros_like(targets), targets]),
                   delimiter=',', fmt='%.17g')


def shares(parameters: Arm, targets: npt.NDArray[np.float64]
           ) -> tuple[float, float, float]:
    """Return the shares of rows outside R(M*), needing T_v, and on an arc."""
    x, y = targets[:, 0], targets[:, 1]
    zeros = np.zeros_like(x)
    relay = batch_verdict(parameters, x, y)
    outside = np.flatnonzero(~relay.reachable)
    times = planner_times(parameters, zeros[outside], zeros[outside], x[outside], y[outside])
    count = len(x)
    return (outside.size / count, float((~times.min_time_attainable).sum()) / count,
            float((times.critical == ARC).sum()) / count)


def time_cli(params, path, output_format, jobs):
    """Wall time (s) of one run of the command line as a process."""
    start = time.perf_counter()
    with open('/dev/null', 'w') as sink:
        subprocess.run([str(EXE), 'plan', '--params', str(params), '--batch', str(path),
                        '--format', output_format, '--jobs', str(jobs)], stdout=sink,
                       check=True)
    return time.perf_counter() - start


def main(argv=None):
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[1])
    parser.add_argument('--params', default=str(ROOT / 'config' / 'params.yaml'))
    # make bench stays within a few minutes on 2 cores: 1,000,000 rows as JSON lines
    # took minutes; pass --rows 100000 1000000 --json-rows 1000000 for the full table
    parser.add_argument('--rows', type=int, nargs='+', default=[10_000, 100_000])
    parser.add_argument('--formats', nargs='+', default=['csv', 'json'],
                        choices=('csv', 'json'))
    parser.add_argument('--jobs', type=int, nargs='+', default=None,
                        help='worker processes to time CSV with (default: 1 and the usable '
                             'CPUs); JSON lines with the most of them')
    parser.add_argument('--json-rows', type=int, default=10_000,
                        help='the most rows to time as JSON lines (0: all sizes)')
    args = parser.parse_args(argv)
    p = load_parameters(args.params)
    jobs = args.jobs or sorted({1, usable_cpus()})
    rng = np.random.default_rng(0)
    box = domain_box(p)
    table = []
    with tempfile.TemporaryDirectory() as folder:
        for scale, name in ((1.0, 'around R(M*)'), (4.0, 'mostly outside')):
            for rows in args.rows:
                targets = rng.uniform(-scale * box, scale * box, (rows, 2))
                path = Path(folder) / f'{rows}.csv'
                write_rows(path, targets)
                outside, slower, arc = shares(p, targets)
                for output_format in args.formats:
                    if output_format == 'json' and (
                            scale != 1.0 or args.json_rows and rows > args.json_rows):
                        continue
                    # JSON lines plan outside R(M*) target by target: timed with all jobs
                    for n in (jobs if output_format == 'csv' else jobs[-1:]):
                        seconds = time_cli(args.params, path, output_format, n)
                        table.append((f'{rows:,}', name, output_format, n, f'{seconds:.2f} s',
                                      f'{rows / seconds:,.0f}', f'{outside:.1%}',
                                      f'{slower:.1%}', f'{arc:.1%}'))
                        print(' | '.join(map(str, table[-1])), file=sys.stderr)
    print(f'parameters: {args.params}; box around R(M*): |phi1^T| <= {box[0]:.3g}, '
          f'|phi2^T| <= {box[1]:.3g} rad (mostly outside: 4x); output to /dev/null')
    print('| rows | targets | format | jobs | time | rows/s | outside R(M*) | need T_v '
          '| on an arc |')
    print('| --- | --- | --- | --- | --- | --- | --- | --- | --- |')
    for line in table:
        print('| ' + ' | '.join(map(str, line)) + ' |')
    return 0


if __name__ == '__main__':
    sys.exit(main())

"""
Sweep a grid of targets with the command line's batch and summarise the answers.

    .venv/bin/python examples/sweep_grid.py [N]

Writes an N x N grid of targets from rest at (0, 0) (rad, joint 2 relative,
as config/params.yaml measures it) to a CSV file, runs
``twolink_reach plan --batch FILE --format csv`` on it (numpy, vectorised: a
million rows take seconds) and reads the answers back: how many targets lie
in R(M*), and how much longer than T* the time within the velocity limits
(T_v) is at most.
"""

import csv
import io
from pathlib import Path
import shutil
import subprocess
import sys
import tempfile

import numpy as np

ROOT = Path(__file__).resolve().parents[1]


def twolink_reach():
    """Return the command line tool: beside this Python (a .venv), else on PATH."""
    beside = Path(sys.executable).with_name('twolink_reach')
    return str(beside) if beside.exists() else shutil.which('twolink_reach')


def main(argv):
    n = int(argv[1]) if len(argv) > 1 else 41
    q1, q2 = np.meshgrid(np.linspace(-3.0, 3.0, n), np.linspace(-6.0, 6.0, n))
    with tempfile.TemporaryDirectory() as folder:
        grid = Path(folder) / 'grid.csv'
        lines = ['start1,start2,target1,target2'] + [
            f'0,0,{a!r},{b!r}' for a, b in zip(q1.ravel().tolist(), q2.ravel().tolist())]
        grid.write_text('\n'.join(lines) + '\n')
        done = subprocess.run([twolink_reach(), 'plan', '--params',
                               str(ROOT / 'config' / 'params.yaml'), '--batch', str(grid),
                               '--format', 'csv'], capture_output=True, text=True, check=True)
    rows = list(csv.DictReader(io.StringIO(done.stdout)))
    inside = sum(row['reachable'] == 'true' for row in rows)
    moving = [row for row in rows if float(row['T']) > 0.0]
    ratio = max(float(row['time_optimal_T']) / float(row['T']) for row in moving)
    worst = max(moving, key=lambda row: float(row['time_optimal_T']) / float(row['T']))
    line = lines[int(worst['row']) - 1]           # a row is its line in the file
    print(f'{len(rows)} targets: {inside} in R(M*) ({inside / len(rows):.1%}), '
          f'the relay breaks a velocity limit at the other {len(rows) - inside}')
    print(f'largest T_v / T* = {ratio:.3f}, at target {line.split(",")[2:]} '
          f'({worst["plan"]}, violated {worst["violated"] or "none"})')
    return 0


if __name__ == '__main__':
    sys.exit(main(sys.argv))

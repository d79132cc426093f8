"""
Benchmark of the nodes at rest (``make bench``): the CPU they take with no goal.

reach_server, simulator and recorder start together at their defaults
(``config/params.yaml``, real time, joint states and clock at 100 Hz), and
nothing is sent to them: the CPU each takes then, user + sys time of its
process (/proc/<pid>/stat) over ``--seconds`` of wall time after
``--settle`` s of start-up, is what every arm costs before it does anything.
``--against REV`` runs the same nodes of another commit (``git archive``
into a temporary directory, first on PYTHONPATH) in rounds alternating with
today's, so that both see the same machine. Prints a Markdown table: the
median of the rounds, in percent of one core.
"""

import argparse
import os
from pathlib import Path
import signal
import statistics
import subprocess
import sys
import tempfile
import time

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT / 'bench'))
os.environ['ROS_AUTOMATIC_DISCOVERY_RANGE'] = 'LOCALHOST'
os.environ.setdefault('ROS_DOMAIN_ID', str(170 + os.getpid() % 50))

from bench_recording import cpu_seconds, machine  # noqa: E402

NODES = ('reach_server', 'simulator', 'recorder')
PARAMS = ROOT / 'config' / 'params.yaml'


def tree_of(rev):
    """Return a temporary directory holding the package of commit ``rev``."""
    tree = Path(tempfile.mkdtemp(prefix=f'twolink-{rev}-'))
    # (the compiled kernels are not in it: its planner runs as Python, idle at rest)
    archive = subprocess.run(['git', '-C', str(ROOT), 'archive', rev, 'twolink_reach_ros'],
                             capture_output=True, check=True, timeout=60)
    subprocess.run(['tar', '-x', '-C', str(tree)], input=archive.stdout, check=True, timeout=60)
    return tree


def one_round(tree, settle, seconds):
    """Start the three nodes (of ``tree``, else today's); return node -> % of a core at rest."""
    env = dict(os.environ)
    if tree is not None:
        env['PYTHONPATH'] = str(tree)
    output_dir = tempfile.mkdtemp(prefix='twolink-idle-')
    processes = {}
    try:
        for name in NODES:
            command = [sys.executable, '-c',
                       f'from twolink_reach_ros.ros.{name} import main; main()',
                       '--ros-args', '--params-file', str(PARAMS)]
            if name == 'recorder':
                command += ['-p', f'output_dir:={output_dir}']
            # (python -c puts the working directory first on sys.path: the tree's own)
            processes[name] = subprocess.Popen(command, env=env, cwd=str(tree or ROOT),
                                               stdout=subprocess.DEVNULL,
                                               stderr=subprocess.DEVNULL)
        time.sleep(settle)
        start = {name: cpu_seconds(p.pid) for name, p in processes.items()}
        began = time.monotonic()
        time.sleep(seconds)
        used = {name: cpu_seconds(p.pid) - start[name] for name, p in processes.items()}
        wall = time.monotonic() - began
        for name, process in processes.items():
            if process.poll() is not None:
                raise RuntimeError(f'{name} exited with {process.returncode}')
        return {name: 100.0 * used[name] / wall for name in NODES}
    finally:
        for process in processes.values():
            process.send_signal(signal.SIGINT)
        for process in processes.values():
            try:
                process.wait(10)
            except subprocess.TimeoutExpired:
                process.kill()
                process.wait()


def main():
    """Run the rounds; print the table."""
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[1])
    parser.add_argument('--rounds', type=int, default=3)
    parser.add_argument('--settle', type=float, default=5.0)
    parser.add_argument('--seconds', type=float, default=15.0)
    parser.add_argument('--against', metavar='REV', help='a commit to measure in turns')
    args = parser.parse_args()
    print(f'Measured {machine()}.')
    variants = {'today': None}
    if args.against:
        variants[args.against] = tree = tree_of(args.against)
        check = subprocess.run([sys.executable, '-c', 'import twolink_reach_ros.ros.recorder '
                                'as r; print(r.__file__)'], capture_output=True, text=True,
                               cwd=str(tree), timeout=60)
        if not check.stdout.startswith(str(tree)):
            sys.exit(f'the nodes of {args.against} do not import from {tree}: '
                     f'{check.stdout.strip() or check.stderr.strip()[-200:]}')
    found = {label: [] for label in variants}
    for _ in range(args.rounds):
        for label, tree in variants.items():
            found[label].append(one_round(tree, args.settle, args.seconds))
    labels = list(variants)
    print()
    print('| node, at rest (% of one core, median of '
          f'{args.rounds} x {args.seconds:g} s) | ' + ' | '.join(labels) + ' |')
    print('| --- |' + ' --- |' * len(labels))
    for name in NODES + ('all three',):
        cells = []
        for label in labels:
            values = [sum(r.values()) if name == 'all three' else r[name]
                      for r in found[label]]
            cells.append(f'{statistics.median(values):.1f} % '
                         f'({", ".join(f"{v:.1f}" for v in values)})')
        print(f'| {name} | ' + ' | '.join(cells) + ' |')


if __name__ == '__main__':
    main()

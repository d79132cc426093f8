"""
The system across hosts and through loss (``make bench-network``, root only).

For each loss rate (0, 5, 20, 40 % of the UDP packets) and topology (one host:
every node in one network namespace, DDS over its loopback; two hosts:
reach_server in one namespace, simulator, recorder and the operator in
another, joined by a veth pair), fresh hosts and nodes run one workload: a
burst of goals queued back to back (on_busy queue) and executed in real time
by the fast arm of the tests, among them large trajectories (test/net_harness.py).
Prints a Markdown table: verdicts (unique / expected), motions done at their
target, recorded joint states of the motions (recorded / published by the
simulator), goal-to-verdict latency, and the promises that broke. Exits 1 when
a promise broke at 0, 5 or 20 % (40 % is measured, not promised).
"""

import argparse
import json
from pathlib import Path
import sys
import tempfile

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT / 'test'))

from net_harness import burst_plan, run_case, unavailable  # noqa: E402

PROMISED = (0, 5, 20)


def row(figures, broken):
    latency = ('-' if figures['latency_median'] is None else
               f'{figures["latency_median"] * 1e3:.1f} / {figures["latency_p99"] * 1e3:.0f} ms')
    host = {'one': 'one host', 'two': 'two hosts'}[figures['topology']]
    setting = '' if figures.get('note') is None else f' ({figures["note"]})'
    dropped = (f'{100.0 * figures["udp_dropped"] / figures["udp_frames"]:.1f} %'
               if figures['udp_frames'] else '-')
    return (f'| {figures["loss"]} % | {host}{setting} | {dropped} | '
            f'{figures["unique_verdicts"]}/{figures["goals"]} | '
            f'{figures["motions_done"]}/{figures["accepted_motions"]} | '
            f'{figures.get("files_complete", "-")}/{figures["goals"]} | '
            f'{figures.get("joint_states_recorded", "-")}/'
            f'{figures.get("joint_states_published", "-")} | {latency} | '
            f'{"; ".join(broken[:3]) or "none"}{" ..." if len(broken) > 3 else ""} |')


def main(argv=None):
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[1])
    parser.add_argument('--goals', type=int, default=10)
    parser.add_argument('--losses', default='0,5,20,40')
    parser.add_argument('--topologies', default='one,two')
    parser.add_argument('--extra', action='store_true', default=True,
                        help='also two hosts at 20 %% with 64 kB datagrams, and at '
                             'real_time_factor 0')
    parser.add_argument('--no-extra', dest='extra', action='store_false')
    parser.add_argument('--json', help='write every case as JSON to this file')
    args = parser.parse_args(argv)
    reason = unavailable()
    if reason:
        print(f'bench_network: skipped: {reason}')
        return 0
    # every 5th goal goes 15 rad away or back: 6.2 s, 621 points, 45 kB
    goals = burst_plan(args.goals, long_every=5, long_distance=15.0)
    cases = [{'topology': t, 'loss': int(p)} for p in args.losses.split(',')
             for t in args.topologies.split(',')]
    if args.extra:
        cases += [{'topology': 'two', 'loss': 20, 'transports': 'UDPv4',
                   'note': 'datagrams up to 64 kB'},
                  {'topology': 'two', 'loss': 20, 'rtf': 0.0, 'note': 'real_time_factor 0'}]
    rows, results = [], []
    for case in cases:
        note = case.pop('note', None)
        with tempfile.TemporaryDirectory(prefix='twolink-net-') as workdir:
            figures, broken, logs = run_case(workdir=workdir, goals=goals, mode='burst',
                                             rtf=case.pop('rtf', 1.0), timeout=150.0,
                                             **case)
        figures['note'] = note
        results.append({'figures': figures, 'broken': broken})
        rows.append(row(figures, broken))
        print(rows[-1], file=sys.stderr, flush=True)
    print('| loss | topology | UDP frames dropped (measured) | verdicts (unique/expected) | '
          'motions done | files complete | joint states recorded/published | '
          'goal to verdict (median / p99) | broken promises |')
    print('| --- | --- | --- | --- | --- | --- | --- | --- | --- |')
    for line in rows:
        print(line)
    if args.json:
        Path(args.json).write_text(json.dumps(results, indent=1))
    failed = [r for r in results if r['broken'] and r['figures']['loss'] in PROMISED
              and r['figures']['note'] is None]
    return 1 if failed else 0


if __name__ == '__main__':
    sys.exit(main())

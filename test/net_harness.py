"""
The system across hosts and through loss: network namespaces of our own (tools/netns-hosts).

:class:`Network` builds one host (a namespace with only its loopback) or two
(two namespaces joined by a veth pair, 10.213.0.1/24 and 10.213.0.2/24),
optionally drops a share of the UDP packets with nftables, starts the nodes on
their hosts with their own ROS_DOMAIN_ID, DDS over UDPv4 only (no shared
memory, so the loss reaches DDS) and discovery SUBNET across two hosts
(LOCALHOST on one), runs the operator (test/net_client.py) on the arm's host
and tears everything down on exit, also when a check failed. Nothing can leave
those namespaces: they have no route to anything but each other.

Layout: reach_server on host ``a``; simulator, recorder and the operator on
host ``b`` (on one host all of them on ``h``). :func:`evaluate` turns the
operator's report and the recorder's files into the figures of docs/network.md.
"""

import json
import os
from pathlib import Path
import statistics
import subprocess
import sys
import time

sys.path.insert(0, str(Path(__file__).resolve().parent))
from parameter_sets import HEAVY  # noqa: E402
from ros_harness import node_command, NodeProcess, ROOT, run_problems  # noqa: E402
import yaml  # noqa: E402

TOOL = ROOT / 'tools' / 'netns-hosts'
CLIENT = Path(__file__).resolve().with_name('net_client.py')


#: FASTDDS_BUILTIN_TRANSPORTS of each topology: UDPv4 only (no shared memory: the loss
#: must reach DDS); across the link, datagrams of at most 1400 bytes, so that DDS cuts a
#: large sample into fragments that each fit one Ethernet frame: a lost frame then costs
#: one fragment, where a datagram of Fast DDS's default 64 kB is cut by IP into 44 frames
#: and lost whole with any of them (at 20 % loss 0.8^44: it never gets across).
TRANSPORTS = {'one': 'UDPv4', 'two': 'UDPv4?max_msg_size=1400B'}


def unavailable():
    """Return why network namespaces cannot be used here, or '' when they can."""
    if os.geteuid() != 0:
        return 'needs root: network namespaces, veth pairs and nftables'
    try:
        check = subprocess.run([str(TOOL), 'check'], capture_output=True, text=True,
                               timeout=30)
    except (OSError, subprocess.TimeoutExpired) as error:
        return f'tools/netns-hosts check failed: {error}'
    if check.returncode != 0:
        return (check.stderr.strip() or 'tools/netns-hosts check failed').splitlines()[-1]
    return ''


def heavy_params(directory):
    """Write the fast arm of the tests (motions of about a second) as a parameter file."""
    path = Path(directory) / 'heavy.yaml'
    values = dict(HEAVY.as_dict(), joint2_angle='absolute')
    path.write_text(yaml.safe_dump({'/**': {'ros__parameters': values}}))
    return path


class Network:
    """One or two test hosts, their loss, their nodes; a context manager that cleans up."""

    count = 0

    def __init__(self, topology, loss, workdir, domain_id=None, name=None, transports=None):
        assert topology in ('one', 'two'), topology
        self.transports = transports or TRANSPORTS[topology]
        Network.count += 1
        self.topology = topology
        self.loss = int(loss)
        self.workdir = Path(workdir)
        self.name = name or f'tl{os.getpid() % 100000}n{Network.count}'
        self.domain_id = domain_id if domain_id is not None else (
            150 + (os.getpid() + Network.count) % 80)
        self.processes = []
        self.up = False
        self.role_env = {}          # role -> extra environment of its processes

    # -- hosts -------------------------------------------------------------------

    def host(self, role):
        """Return the host letter of a role: 'server' or 'arm' (simulator, recorder, operator)."""
        if self.topology == 'one':
            return 'h'
        return 'a' if role == 'server' else 'b'

    def env(self, **extra):
        """Return the environment of a process on a test host."""
        env = dict(os.environ, ROS_DOMAIN_ID=str(self.domain_id),
                   ROS_AUTOMATIC_DISCOVERY_RANGE='LOCALHOST' if self.topology == 'one'
                   else 'SUBNET',
                   FASTDDS_BUILTIN_TRANSPORTS=self.transports, RCUTILS_LOGGING_BUFFERED_STREAM='0',
                   PYTHONUNBUFFERED='1')
        env.pop('ROS_STATIC_PEERS', None)
        env.update({k: str(v) for k, v in extra.items()})
        return env

    def _tool(self, *args):
        subprocess.run([str(TOOL), *args], check=True, capture_output=True, text=True,
                       timeout=120)

    def __enter__(self):
        self.workdir.mkdir(parents=True, exist_ok=True)
        try:
            if self.topology == 'one':
                self._tool('up1', self.name)
            else:
                self._tool('up', self.name)
            self.up = True
            self.set_loss(self.loss)
        except BaseException:
            self.close()
            raise
        return self

    def __exit__(self, *exc):
        self.close()
        return False

    def set_loss(self, percent):
        """Drop ``percent`` % of the UDP packets on the network (see tools/netns-hosts)."""
        self.loss = int(percent)
        self._tool('loss', self.name, str(self.loss))

    def loss_counters(self):
        """Return (UDP frames seen, dropped) by the loss rules so far, all hosts together."""
        out = subprocess.run([str(TOOL), 'stats', self.name], capture_output=True, text=True,
                             timeout=30).stdout
        seen = dropped = 0
        for line in out.splitlines():
            _, a, b = line.split()
            seen, dropped = seen + int(a), dropped + int(b)
        return seen, dropped

    # -- processes ---------------------------------------------------------------

    def start(self, role, command, **env):
        """Start ``command`` on the host of ``role``; return its NodeProcess."""
        return self.start_on(self.host(role), command, **dict(self.role_env.get(role, {}),
                                                              **env))

    def start_on(self, host, command, **env):
        """Start ``command`` on host ``host`` (a letter); return its NodeProcess."""
        wrapped = [str(TOOL), 'exec', self.name, host, *command]
        process = NodeProcess(wrapped, env=self.env(**env), cwd=str(self.workdir))
        self.processes.append(process)
        return process

    def serve(self, goals, workdir, env, timeout=60.0):
        """Run the operator with ``goals`` (back to back); return evaluate()'s figures, broken."""
        plan = {'goals': goals, 'mode': 'burst', 'timeout': timeout, 'goal_subscribers': 1,
                'ready_timeout': 60.0}
        report = self.run_operator(plan, timeout + 90.0, **env)
        return evaluate(report, goals)

    def start_system(self, params, server_args=(), simulator_args=(), recorder=True):
        """Start reach_server, simulator and (by default) recorder on their hosts."""
        self.server = self.start('server', node_command('reach_server', *server_args,
                                                        params_file=params))
        self.simulator = self.start('arm', node_command('simulator', *simulator_args,
                                                        params_file=params))
        self.output_dir = self.workdir / 'runs'
        self.recorder = None
        if recorder:
            self.recorder = self.start('arm', node_command(
                'recorder', f'output_dir:={self.output_dir}', params_file=params))

    def run_operator(self, plan, timeout, **env):
        """Run the operator with ``plan`` on the arm's host; return its report."""
        plan_path = self.workdir / f'plan-{len(self.processes)}.json'
        report_path = plan_path.with_name(plan_path.name.replace('plan', 'report'))
        plan_path.write_text(json.dumps(plan))
        operator = self.start('arm', [sys.executable, str(CLIENT), str(plan_path),
                                      str(report_path)], **env)
        try:
            operator.process.wait(timeout)
        except subprocess.TimeoutExpired:
            pass
        operator.stop()
        if not report_path.exists():
            raise AssertionError('the operator wrote no report:\n' + operator.output()[-3000:])
        return json.loads(report_path.read_text())

    def stop_nodes(self):
        """Stop every process (SIGINT, as Ctrl-C; the recorder closes its files)."""
        codes = {}
        for process in reversed(self.processes):
            if process.process.poll() is None or not process.log.closed:
                codes[Path(process.command[4]).name] = process.stop()
        return codes

    def close(self):
        try:
            self.stop_nodes()
        finally:
            if self.up:
                subprocess.run([str(TOOL), 'down', self.name], capture_output=True,
                               timeout=60)
                self.up = False

    def logs(self):
        return '\n'.join(f'--- {" ".join(p.command[3:5])}\n{p.output()[-4000:]}'
                         for p in self.processes)


# -- the workloads -------------------------------------------------------------

def burst_plan(count, long_every=0, prefix='g', long_distance=30.0):
    """
    Goals back to back (on_busy queue executes them in order), absolute phi of HEAVY.

    The arm alternates between two configurations about a radian apart
    (motions of 0.55 s, 56 trajectory points, 4 kB); every ``long_every``-th
    goal instead goes ``long_distance`` rad away and back (30 rad: 12.2 s,
    1221 points, 88 kB): a large trajectory, which DDS sends in fragments.
    """
    goals = []
    here = (0.0, 0.0)
    for i in range(count):
        if long_every and i % long_every == long_every - 1:
            target = ((here[0] + long_distance, here[1] - long_distance)
                      if here[0] < long_distance / 2 else (0.0, 0.0))
        else:
            target = (0.8, -0.6) if here == (0.0, 0.0) else (0.0, 0.0)
        goals.append([f'{prefix}-{i}', list(target)])
        here = target
    return goals


# -- the figures ---------------------------------------------------------------

def percentile(values, q):
    ordered = sorted(values)
    return ordered[min(len(ordered) - 1, int(round(q / 100.0 * (len(ordered) - 1))))]


def evaluate(report, goals, output_dir=None, tolerance=1e-3):
    """
    Return the figures of one run and the broken promises (a list of lines).

    Every goal exactly one verdict; every accepted motion (a verdict with a
    trajectory) a result 'succeeded', its 'done' within ``tolerance`` of the
    target; every goal a recorded file with its goal and verdict, and for a
    motion its trajectory, its 'moving' and 'done' statuses and every joint
    state stamped within [moving stamp, done stamp]: as many as the
    simulator's joint_states_published in its 'done' status.
    """
    ids = [goal_id for goal_id, _ in goals]
    sent = {goal_id: t for goal_id, _, t in report['goals']}
    broken = []
    if report.get('error'):
        broken.append(f'operator: {report["error"]}')
    verdicts = {}
    for v in report['verdicts']:
        verdicts.setdefault(v.get('goal_id'), []).append(v)
    arrival = {}
    for kind, goal_id, t in report['arrivals']:
        arrival.setdefault((kind, goal_id), t)
    results = {}
    for r in report['results']:
        results.setdefault(r.get('goal_id'), []).append(r)
    done = {}
    for s in report['statuses']:
        if s.get('state') == 'done':
            done.setdefault(s['goal_id'], []).append(s)
    unique = sum(1 for i in ids if len(verdicts.get(i, ())) == 1)
    for i in ids:
        if len(verdicts.get(i, ())) != 1:
            broken.append(f'{i}: {len(verdicts.get(i, ()))} verdicts')
        if len(results.get(i, ())) != 1:
            broken.append(f'{i}: {len(results.get(i, ()))} results')
    refused = [f'{i}: {verdicts[i][0]["error"]}' for i in ids
               if verdicts.get(i) and not verdicts[i][0]['accepted']]
    broken += refused
    moving = [i for i in ids if verdicts.get(i) and verdicts[i][0]['trajectory']]
    motions_done = 0
    for i in moving:
        result = (results.get(i) or [{}])[0]
        status = (done.get(i) or [None])[0]
        if (result.get('outcome') == 'succeeded' and status is not None
                and max(status['final_position_error']) <= tolerance):
            motions_done += 1
        else:
            broken.append(f'{i}: result {result.get("outcome")} '
                          f'({result.get("reason")}), done status {status is not None}')
    latencies = [arrival[('verdict', i)] - sent[i] for i in ids
                 if ('verdict', i) in arrival and i in sent]
    figures = {
        'goals': len(ids), 'verdicts': sum(len(verdicts.get(i, ())) for i in ids),
        'unique_verdicts': unique, 'accepted_motions': len(moving),
        'motions_done': motions_done,
        'latency_median': statistics.median(latencies) if latencies else None,
        'latency_p99': percentile(latencies, 99) if latencies else None,
    }
    if output_dir is not None:
        figures.update(_recorded(ids, moving, done, Path(output_dir), broken))
    return figures, broken


def _recorded(ids, moving, done, output_dir, broken):
    files = {}
    for path in sorted(output_dir.glob('*.mcap')):
        goal_id = path.stem.split('_goal-', 1)[-1].split('~')[0]
        files.setdefault(goal_id, []).append(path)
    complete = recorded = published = 0
    for i in ids:
        paths = files.get(i, [])
        if len(paths) != 1:
            broken.append(f'{i}: {len(paths)} recorded files')
            continue
        try:
            expected = (done.get(i) or [{}])[0].get('joint_states_published')
            missing, count, expected = run_problems(paths[0], motion=i in moving,
                                                    published=expected)
        except Exception as error:  # noqa: B902 - an unreadable file is a broken promise
            broken.append(f'{i}: {paths[0].name} unreadable: {error}')
            continue
        recorded += count
        published += expected
        if missing:
            broken.append(f'{i}: {paths[0].name} lacks ' + ', '.join(missing))
        else:
            complete += 1
    return {'files_complete': complete, 'joint_states_recorded': recorded,
            'joint_states_published': published}


def run_case(topology, loss, workdir, goals, mode='burst', rtf=1.0, timeout=120.0,
             recorder=True, server_args=('on_busy:=queue',), name=None,
             transports=None):
    """Run one case on fresh hosts; return (figures, broken promises, network logs)."""
    workdir = Path(workdir)
    started = time.monotonic()
    with Network(topology, loss, workdir, name=name, transports=transports) as network:
        params = heavy_params(workdir)
        network.start_system(params, server_args=server_args,
                             simulator_args=(f'real_time_factor:={rtf}',), recorder=recorder)
        plan = {'goals': goals, 'mode': mode, 'timeout': timeout,
                'goal_subscribers': 2 if recorder else 1, 'ready_timeout': 60.0,
                'recorder_dir': str(network.output_dir) if recorder else None}
        report = network.run_operator(plan, timeout=timeout + 90.0)
        seen, dropped = network.loss_counters()
        codes = network.stop_nodes()
        logs = network.logs()
    figures, broken = evaluate(report, goals, network.output_dir if recorder else None)
    figures.update(topology=topology, loss=loss, mode=mode, rtf=rtf,
                   transports=transports or TRANSPORTS[topology],
                   udp_frames=seen, udp_dropped=dropped,
                   ready_after=report.get('ready_after'), probes=report.get('probes'),
                   wall=time.monotonic() - started, exit_codes=codes)
    if any(code != 0 for code in codes.values()):
        broken.append(f'exit codes {codes}')
    return figures, broken, logs

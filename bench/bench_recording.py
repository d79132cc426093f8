"""
Benchmark of delivery and recording over DDS on loopback (``make bench``): issue 19's claims.

- a burst of goals back to back (10 000): every goal exactly one verdict and
  one result, and one run file each;
- the recorder's CPU per message: the recorder of commit c03517c (before
  the byte-level rewrite: it deserialized every event message into Python
  objects) and today's, side by side on the same messages (/joint_states at
  1 kHz in real time and a few goals): user + sys CPU time of the process
  (/proc/<pid>/stat) over the messages it received and wrote in the window;
- chunks: the same goals at real_time_factor 1 and 0, bytes per message
  and chunks per run file (the MCAP summary), against the bound "one chunk
  per flush_period plus one per goal, verdict, status and result";
- rates real arms publish (100 Hz, 500 Hz, 1 kHz, 2 kHz) for 60 s of real
  time, with server, simulator, visualizer, recorder and one CPU hog
  (a busy loop): joint states recorded against the simulator's count of the
  motion (``joint_states_published`` of its "done").

Every node is a real process; this process is only a client. Prints
Markdown tables; --quick gives a short run of each part for iterating.
"""

import argparse
from collections import Counter
from contextlib import contextmanager
import datetime
import os
from pathlib import Path
import platform
import shutil
import subprocess
import sys
import tempfile
import time

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT / 'test'))
sys.path.insert(0, str(ROOT))
os.environ['ROS_AUTOMATIC_DISCOVERY_RANGE'] = 'LOCALHOST'
os.environ.setdefault('ROS_DOMAIN_ID', str(120 + os.getpid() % 50))

from mcap.reader import make_reader  # noqa: E402
from ros_harness import (ensure_rclpy, Listener, node_command, NodeProcess,  # noqa: E402
                         run_problems)
from test_delivery import complete_files, goal_files, wait_for_files  # noqa: E402

#: The recorder before the byte-level rewrite (issue 19): raw subscriptions, stamps of the
#: stream topics read from the bytes, every event message deserialized into Python.
BEFORE = 'c03517c'
#: link 1 cruises at max_velocity1 (config/paper_case_a.yaml) [rad/s]: a motion of
#: about S s is a target S * CRUISE rad away in phi1 (phi2 stays).
CRUISE = 0.31622776601683794
#: The recorder's defaults (control/node_parameters.py RECORDER) the bounds are checked with.
FLUSH_PERIOD = 1.0
#: The topics whose messages close a run file's chunk (recording/recorder_core.py).
CLOSING = ('/twolink/goal', '/twolink/verdict', '/twolink/status', '/twolink/result')


def machine():
    """Return one line naming the date, the machine and its load."""
    model = platform.processor() or platform.machine()
    try:
        for line in Path('/proc/cpuinfo').read_text().splitlines():
            if line.startswith('model name'):
                model = line.split(':', 1)[1].strip()
                break
    except OSError:
        pass
    load = ', '.join(f'{x:.2f}' for x in os.getloadavg())
    return (f'{datetime.datetime.now().astimezone():%Y-%m-%d %H:%M %Z}, {model}, '
            f'{os.cpu_count()} cores, load average {load} at the start, Python '
            f'{platform.python_version()}')


def cpu_seconds(pid):
    """Return the user + sys CPU time of a process [s] (/proc/<pid>/stat, fields 14 and 15)."""
    fields = Path(f'/proc/{pid}/stat').read_text().rsplit(')', 1)[1].split()
    return (int(fields[11]) + int(fields[12])) / os.sysconf('SC_CLK_TCK')


def summary_of(path):
    """Return the MCAP summary of a closed file (None when it has none)."""
    with open(path, 'rb') as stream:
        return make_reader(stream).get_summary()


def log_times(directory, start_ns, end_ns):
    """Count the messages of every file in ``directory`` received within [start, end]."""
    count = 0
    for path in Path(directory).glob('*.mcap'):
        with open(path, 'rb') as stream:
            for _, _, message in make_reader(stream).iter_messages():
                count += start_ns <= message.log_time <= end_ns
    return count


def closed(directory, pattern):
    """Return the files of ``directory`` matching ``pattern`` that have their summary."""
    found = []
    for path in Path(directory).glob(pattern):
        try:
            if summary_of(path) is not None:
                found.append(path)
        except Exception:  # noqa: B902 - still being written
            pass
    return found


def wait_closed(directory, pattern, timeout):
    """Wait until a file matching ``pattern`` is closed; return it or None."""
    deadline = time.monotonic() + timeout
    while time.monotonic() < deadline:
        found = closed(directory, pattern)
        if found:
            return found[0]
        time.sleep(0.2)
    return None


def ready(listener, directories, timeout=30.0):
    """
    Wait until the server answers and every recorder of ``directories`` has recorded a probe.

    This client does not subscribe to the joint states (it would be one more
    Python process taking every one): it probes with goals to (0, 0), where
    the simulator starts (a zero-length motion), each with a new id, until
    every recorder has closed the probe's file with more than its goal in it.
    """
    deadline = time.monotonic() + timeout
    for attempt in range(1000):
        goal_id = f'probe-{attempt}'
        try:
            listener.client.send((0.0, 0.0), goal_id, timeout=10.0)
            listener.client.result(goal_id, timeout=10.0)
        except Exception:  # noqa: B902 - NoVerdict, NoResult: discovery under way
            pass
        for _ in range(25):
            files = [closed(d, f'*_goal-{goal_id}.mcap') for d in directories]
            if all(f and summary_of(f[0]).statistics.message_count > 2 for f in files):
                return
            time.sleep(0.2)
        if time.monotonic() > deadline:
            raise AssertionError(f'the recorders did not record a probe in {timeout} s')


def idle(pid, timeout=60.0, period=0.5):
    """Wait until a process uses under 5 % of a core for two periods; return its CPU [s]."""
    deadline = time.monotonic() + timeout
    last, quiet = cpu_seconds(pid), 0
    while time.monotonic() < deadline and quiet < 2:
        time.sleep(period)
        now = cpu_seconds(pid)
        quiet = quiet + 1 if now - last < 0.05 * period else 0
        last = now
    return last


class Nodes:
    """The package's nodes as processes (config/paper_case_a.yaml), stopped like Ctrl-C."""

    def __init__(self):
        self.processes = []
        self.problems = []

    def start(self, executable, *ros_args, **options):
        process = NodeProcess(node_command(executable, *ros_args), **options)
        self.processes.append(process)
        return process

    def add(self, process):
        self.processes.append(process)
        return process

    def stop(self):
        """Stop every node; note those that did not exit 0 (the tables are printed anyway)."""
        for process in self.processes:
            code = process.stop()
            if code != 0:
                tail = process.output().strip().splitlines()[-1:]
                self.problems.append(f'{Path(process.command[0]).name} exited {code}; its '
                                     f'last line: {tail[0] if tail else "(none)"}')


@contextmanager
def nodes_running(problems):
    """Yield a :class:`Nodes`; stop them all at the end, their problems noted."""
    nodes = Nodes()
    try:
        yield nodes
    finally:
        nodes.stop()
        problems.extend(nodes.problems)


# -- a burst --------------------------------------------------------------------------


def burst(count, output_dir, problems):
    """
    Publish ``count`` goals back to back; count verdicts, results and run files.

    As test_delivery_load.py's burst: the server refuses to queue (on_busy:
    reject), every goal is the arm's rest position (a zero-length motion), the
    package's client publishes them as fast as the keep-all writer lets it.
    """
    ensure_rclpy()
    ids = [f'b{i}' for i in range(count)]
    wanted = set(ids)
    with nodes_running(problems) as nodes:
        nodes.start('reach_server', 'on_busy:=reject')
        nodes.start('simulator', 'real_time_factor:=0.0')
        nodes.start('recorder', f'output_dir:={output_dir}')
        listener = Listener('bench_recording_burst')
        try:
            listener.wait_for_system(recorder_dir=output_dir)
            here = listener.rest_position()
            started = time.monotonic()
            for goal_id in ids:
                listener.client.publish(here, goal_id, timeout=60.0)
            sent = time.monotonic() - started
            acked = listener.client.wait_acked(120.0)
            try:
                listener.wait_for(lambda: len(listener.client.results.keys() & wanted) == count,
                                  timeout=60.0 + 0.05 * count, what='every result of the burst')
            except AssertionError as error:
                problems.append(str(error))
            answered = time.monotonic() - started
            files = wait_for_files(output_dir, ids, timeout=60.0 + 0.1 * count)
            written = time.monotonic() - started
            time.sleep(1.0)                 # duplicates, if any, would come now
            verdicts, results = listener.answers(ids)
        finally:
            listener.close()
    twice = sum(1 for g, paths in goal_files(output_dir).items() if len(paths) > 1)
    whole, unreadable = complete_files(output_dir, files)
    counts = Counter(verdicts)
    once = sum(1 for n in counts.values() if n == 1)
    return [
        (f'burst of {count} goals back to back (on_busy: reject): published',
         f'in {sent:.1f} s, every reader acknowledged: {acked}'),
        ('burst: goals with exactly one verdict',
         f'{once} of {count} ({count - len(set(verdicts))} without, '
         f'{len(verdicts) - len(set(verdicts))} duplicates); all answered after '
         f'{answered:.1f} s'),
        ('burst: goals with exactly one result',
         f'{len(set(results))} of {count} ({len(results) - len(set(results))} duplicates)'),
        ('burst: run files',
         f'{len(files)} of {count} closed after {written:.1f} s, {twice} goals with two files'),
        ('burst: complete run files (goal, verdict, result; a motion\'s trajectory, "moving" '
         'and its end)', f'{whole} of {count}; {unreadable} files of the directory unreadable')]


# -- CPU per message: before and after ------------------------------------------------


def old_recorder(output_dir, problems):
    """
    Return the command and environment of the recorder of commit BEFORE, or None.

    ``git archive`` puts that commit's package and config in a temporary
    directory; the recorder runs from there (PYTHONPATH first, before the
    editable install of today's package), named recorder_<commit> so that
    the graph has two recorders.
    """
    tree = Path(tempfile.mkdtemp(prefix=f'twolink-{BEFORE}-'))
    try:
        archive = subprocess.run(['git', '-C', str(ROOT), 'archive', BEFORE, 'twolink_reach_ros',
                                  'config'], capture_output=True, check=True, timeout=60)
        subprocess.run(['tar', '-x', '-C', str(tree)], input=archive.stdout, check=True,
                       timeout=60)
    except (OSError, subprocess.SubprocessError) as error:
        problems.append(f'git archive {BEFORE}: {error}')
        return None
    env = dict(os.environ, PYTHONPATH=str(tree))
    check = subprocess.run([sys.executable, '-c', 'import twolink_reach_ros.recorder as r; '
                            'print(r.__file__)'], capture_output=True, text=True, env=env,
                           cwd=str(tree), timeout=60)
    if check.returncode != 0 or not check.stdout.startswith(str(tree)):
        problems.append(f'the recorder of {BEFORE} does not import: '
                        f'{(check.stderr or check.stdout).strip().splitlines()[-1:]}')
        return None
    command = [sys.executable, '-c', 'from twolink_reach_ros.recorder import main; main()',
               '--ros-args', '-r', f'__node:=recorder_{BEFORE}',
               '--params-file', str(tree / 'config' / 'paper_case_a.yaml'),
               '-p', f'output_dir:={output_dir}']
    return command, env, tree


def cpu_per_message(seconds, rate, output_dir, problems):
    """
    Run both recorders on the same messages; return the table rows.

    Server and simulator (real time, ``rate`` Hz joint states), both
    recorders, this client; the window starts when both have recorded a
    probe and ends when both have closed the file of the last goal: a
    motion of ``seconds`` s, then two short ones.
    """
    ensure_rclpy()
    before = old_recorder(Path(output_dir) / 'before', problems)
    after_dir = Path(output_dir) / 'after'
    name = f'/joint_states at {rate:g} Hz, a motion of {seconds:g} s and two short ones'
    goals = [('cpu-long', (CRUISE * seconds, 0.0)), ('cpu-a', (CRUISE * seconds + 0.3, 0.2)),
             ('cpu-b', (CRUISE * seconds, 0.0))]
    with nodes_running(problems) as nodes:
        publishers = [nodes.start('reach_server', 'max_trajectory_points:=10000000'),
                      nodes.start('simulator', 'real_time_factor:=1.0', f'publish_rate:={rate}')]
        recorders = {'after': nodes.start('recorder', f'output_dir:={after_dir}')}
        if before is not None:
            recorders['before'] = nodes.add(NodeProcess(before[0], env=before[1],
                                                        cwd=str(before[2])))
        listener = Listener('bench_recording_cpu', joint_states=False)
        directories = {'after': after_dir, 'before': Path(output_dir) / 'before'}
        try:
            listener.wait_for_graph('/twolink/goal', subscribers=1 + len(recorders))
            ready(listener, [directories[k] for k in recorders])
            time.sleep(1.0)
            start_ns = time.time_ns()
            cpu0 = {k: cpu_seconds(p.process.pid) for k, p in recorders.items()}
            for goal_id, target in goals:
                listener.client.send(target, goal_id, timeout=20.0)
                listener.client.result(goal_id, timeout=seconds * 3 + 30)
            # the stream ends with the simulator: each recorder has taken and written
            # all it was sent once it is idle
            for process in publishers:
                process.stop()
            sent_ns = time.time_ns()
            cpu1 = {k: idle(p.process.pid) for k, p in recorders.items()}
            end_ns = time.time_ns()
        finally:
            listener.close()
    rows = []
    # what both subscriptions were sent: today's recorder writes every message it takes
    # (the outside file too), stamped with the time DDS received it
    received = log_times(after_dir, start_ns, end_ns)
    per = {}
    for key, label in (('before', f'recorder of {BEFORE} (event messages deserialized)'),
                       ('after', 'recorder today (bytes as received)')):
        if key not in recorders:
            rows.append((f'CPU per message, {label}',
                         f'skipped: the recorder of {BEFORE} cannot run here (below)'))
            continue
        written = log_times(directories[key], start_ns, end_ns)
        cpu = cpu1[key] - cpu0[key]
        per[key] = cpu / max(received, 1)
        rows.append((f'CPU per message, {label}',
                     f'{per[key] * 1e6:.0f} us: {cpu:.2f} s user+sys for the {received} '
                     f'messages sent in {(sent_ns - start_ns) * 1e-9:.1f} s (until idle, '
                     f'{(end_ns - sent_ns) * 1e-9:.1f} s after the last); {written} written'))
    if len(per) == 2:
        rows.append(('CPU per message, before / after',
                     f'{per["before"] / per["after"]:.2f}x ({name})'))
    return rows


# -- chunks at real time and at real_time_factor 0 ------------------------------------


def chunk_run(real_time_factor, goals, output_dir, problems):
    """
    Run ``goals`` one after another; return the summaries of their run files.

    Returns [(path, chunks, messages, bytes, allowed chunks, span)]: allowed
    is issue 19's bound, one chunk per flush_period of the file's receive
    times (and one more) plus one per goal, verdict, status and result
    message in it; span the seconds between its first and last receive time.
    """
    ensure_rclpy()
    with nodes_running(problems) as nodes:
        nodes.start('reach_server')
        nodes.start('simulator', f'real_time_factor:={real_time_factor}')
        nodes.start('recorder', f'output_dir:={output_dir}')
        listener = Listener(f'bench_recording_chunks_{int(real_time_factor)}')
        try:
            listener.wait_for_system(recorder_dir=output_dir)
            for goal_id, target in goals:
                listener.client.send(target, goal_id, timeout=20.0)
                listener.client.result(goal_id, timeout=60.0)
            files = wait_for_files(output_dir, [g for g, _ in goals], timeout=30.0)
        finally:
            listener.close()
    found = []
    for goal_id, _ in goals:
        if goal_id not in files:
            problems.append(f'real_time_factor {real_time_factor:g}: no run file of {goal_id}')
            continue
        path = files[goal_id]
        summary = summary_of(path)
        stats = summary.statistics
        topics = {channel.id: channel.topic for channel in summary.channels.values()}
        events = sum(n for channel, n in stats.channel_message_counts.items()
                     if topics[channel] in CLOSING)
        span = (stats.message_end_time - stats.message_start_time) * 1e-9
        allowed = int(span // FLUSH_PERIOD) + 1 + events
        found.append((path, stats.chunk_count, stats.message_count, path.stat().st_size,
                      allowed, span))
    return found


def chunks(goals, output_dir, problems):
    """Return the rows of the chunk comparison: the same goals at real time and fast."""
    rows = []
    per_message = {}
    for rtf in (1.0, 0.0):
        found = chunk_run(rtf, goals, Path(output_dir) / f'rtf{rtf:g}', problems)
        if not found:
            continue
        messages = sum(f[2] for f in found)
        size = sum(f[3] for f in found)
        per_message[rtf] = size / messages
        over = [f[1] - f[4] for f in found if f[1] > f[4]]
        rows.append((
            f'real_time_factor {rtf:g}: {len(found)} run files of the same {len(goals)} goals',
            f'{per_message[rtf]:.1f} bytes per message ({size} bytes, {messages} messages); '
            'chunks per file ' + ', '.join(f'{f[1]} in {f[5]:.1f} s' for f in found)
            + '; the bound (one per flush_period, one more, one per goal, verdict, status '
            'and result): ' + ', '.join(str(f[4]) for f in found)
            + (f'; {len(over)} files over it by up to {max(over)}' if over else
               '; none over it')))
    if len(per_message) == 2:
        rows.append(('bytes per message, real time / real_time_factor 0 (issue 19: at most '
                     '1.2x)', f'{per_message[1.0] / per_message[0.0]:.2f}x'))
    return rows


# -- the rates of real arms, with a CPU hog ---------------------------------------------


def at_rate(rate, seconds, output_dir, problems):
    """
    Record one motion of about ``seconds`` s at ``rate`` Hz joint states, beside a CPU hog.

    Server, simulator (real time), visualizer, recorder, this client (goals,
    verdicts and results only) and a busy loop in a process of its own.
    Returns (recorded, published, the motion's duration, the recorder's CPU
    share) or None when the run did not complete.
    """
    ensure_rclpy()
    goal_id = f'rate-{rate:g}'
    hog = subprocess.Popen([sys.executable, '-c', 'while True: pass'])
    try:
        with nodes_running(problems) as nodes:
            nodes.start('reach_server', 'max_trajectory_points:=10000000')
            nodes.start('simulator', 'real_time_factor:=1.0', f'publish_rate:={rate}')
            nodes.start('visualizer')
            recorder = nodes.start('recorder', f'output_dir:={output_dir}')
            listener = Listener(f'bench_recording_rate_{int(rate)}', joint_states=False)
            try:
                ready(listener, [output_dir])
                cpu0, wall0 = cpu_seconds(recorder.process.pid), time.monotonic()
                listener.client.send((CRUISE * seconds, 0.0), goal_id, timeout=20.0)
                listener.client.result(goal_id, timeout=seconds * 3 + 30)
                share = ((cpu_seconds(recorder.process.pid) - cpu0)
                         / (time.monotonic() - wall0))
                files = wait_for_files(output_dir, [goal_id], timeout=30.0)
            except AssertionError as error:
                problems.append(f'{rate:g} Hz: {error}')
                return None
            finally:
                listener.close()
    finally:
        hog.kill()
        hog.wait()
    if goal_id not in files:
        problems.append(f'{rate:g} Hz: no run file of {goal_id}')
        return None
    missing, recorded, published = run_problems(files[goal_id])
    problems.extend(f'{rate:g} Hz: {m}' for m in missing if not m.startswith('joint states'))
    from twolink_reach_ros.recording.run_file import read_run
    states = {s.state: s.stamp_ns for s in read_run(files[goal_id]).statuses}
    duration = (states.get('done', 0) - states.get('moving', 0)) * 1e-9
    return recorded, published, duration, share


def rates(rates_hz, seconds, output_dir, problems):
    """Print the table of the rates: one motion of ``seconds`` s at each."""
    print(f'| /joint_states, one motion of about {seconds:g} s, real time, with server, '
          'simulator, visualizer, recorder and one CPU hog | recorded | '
          'published | lost | published per s | recorder CPU |')
    print('| --- | --- | --- | --- | --- | --- |')
    for rate in rates_hz:
        found = at_rate(rate, seconds, Path(output_dir) / f'{rate:g}Hz', problems)
        if found is None:
            print(f'| {rate:g} Hz | lost: the run did not complete (below) | | | | |')
            continue
        recorded, published, duration, share = found
        print(f'| {rate:g} Hz for {duration:.1f} s | {recorded} | {published} | '
              f'{published - recorded} | {published / max(duration, 1e-9):.0f} | '
              f'{share * 100:.0f} % |', flush=True)


def table(rows):
    print('| measure | value |')
    print('| --- | --- |')
    for name, value in rows:
        print(f'| {name} | {value} |')
    print(flush=True)


def main(argv=None):
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[1])
    parser.add_argument('--quick', action='store_true',
                        help='a short run of each part (500 goals, 5 s motions) to iterate')
    parser.add_argument('--burst-goals', type=int, help='default 10000 (--quick: 500)')
    parser.add_argument('--cpu-seconds', type=float, help='default 20 (--quick: 5)')
    parser.add_argument('--rate-seconds', type=float, help='default 60 (--quick: 5)')
    parser.add_argument('--rates', type=float, nargs='+', default=[100.0, 500.0, 1000.0,
                                                                   2000.0])
    parser.add_argument('--parts', nargs='+', default=['burst', 'cpu', 'chunks', 'rates'],
                        choices=['burst', 'cpu', 'chunks', 'rates'])
    parser.add_argument('--keep', action='store_true', help='keep the recorded files')
    args = parser.parse_args(argv)
    quick = args.quick
    burst_goals = args.burst_goals or (500 if quick else 10000)
    cpu_s = args.cpu_seconds or (5.0 if quick else 20.0)
    rate_s = args.rate_seconds or (5.0 if quick else 60.0)
    output_dir = Path(tempfile.mkdtemp(prefix='twolink-bench-recording-'))
    problems = []
    began = time.perf_counter()
    print(f'bench_recording ({"--quick" if quick else "full run"}): {machine()}\n', flush=True)

    def progress(part):
        print(f'bench_recording: {part} done after {time.perf_counter() - began:.0f} s',
              file=sys.stderr, flush=True)
    if 'burst' in args.parts:
        table(burst(burst_goals, output_dir / 'burst', problems))
        progress('the burst')
    if 'cpu' in args.parts:
        table(cpu_per_message(cpu_s, 1000.0, output_dir / 'cpu', problems))
        progress('CPU per message')
    if 'chunks' in args.parts:
        goals = [('chunk-0', (1.0, -0.5)), ('chunk-1', (0.0, 0.0)), ('chunk-2', (0.5, 0.5))]
        table(chunks(goals, output_dir / 'chunks', problems))
        progress('chunks')
    if 'rates' in args.parts:
        rates(args.rates, rate_s, output_dir / 'rates', problems)
        progress('the rates')
    if problems:
        print(f'\n{len(problems)} problems (waits timed out, nodes not stopping cleanly):')
        for line in problems[:20]:
            print(f'- {line}')
    if args.keep:
        print(f'\nthe files: {output_dir}')
    else:
        shutil.rmtree(output_dir, ignore_errors=True)
    return 0


if __name__ == '__main__':
    sys.exit(main())

"""
The ``twolink_reach`` command line: verdicts, batches and pictures, no ROS.

``plan`` with one target prints the single-target answer,
``plan_goal(...).record()``. ``plan --batch`` reads a CSV with numpy and
plans its rows in chunks with :mod:`batch` (vectorised): JSON lines carry
the same record per row (plus ``row``), ``--format csv`` the scalar fields
only, for sweeps of millions of rows. A row that cannot be planned becomes
an error record; whatever stops the whole command is one line on stderr and
exit code 2.
"""

import argparse
from collections import deque
import csv
from dataclasses import fields
import io
import json
import math
import multiprocessing
import os
from pathlib import Path
import signal
import sys
import time

import numpy as np

from twolink_reach_ros.core.batch import relay_batch, velocity_limited_times
from twolink_reach_ros.core.domain import LIMIT_NAMES
from twolink_reach_ros.core.moving_start import check_start_velocity
from twolink_reach_ros.core.params import load_parameters
from twolink_reach_ros.core.planner import plan_goal, plan_stop_answer
from twolink_reach_ros.core.records import VerdictRecord
from twolink_reach_ros.core.relay import check_configuration, MAX_ANGLE, REGION_NAMES, TargetError
from twolink_reach_ros.core.velocity_limited import plan_velocity_limited

BATCH_COLUMNS = ('start1', 'start2', 'target1', 'target2')
#: Optional batch columns, zero when absent.
VELOCITY_COLUMNS = ('start_velocity1', 'start_velocity2')
#: The columns of ``--format csv``: the scalar fields of VerdictRecord, pairs
#: flattened, ``violated`` as names joined by ';'.
CSV_COLUMNS = ('row', 'error', 'reachable', 'region', 'alpha', 'k', 'T', 'peak_velocity1',
               'peak_velocity2', 'violated', 'time_optimal_T', 'min_time_attainable', 'plan')
FORMATS = ('json', 'csv')
#: Rows planned together; JSON rows are slower (each carries its full plan).
CHUNK_ROWS = {'json': 2048, 'csv': 65536}
#: The record of one row as ``VerdictRecord(...).to_dict()`` orders it.
_RECORD_DEFAULTS = {item.name: item.default for item in fields(VerdictRecord)}


class CommandError(Exception):
    """What stops the command: one line on stderr, exit code 2."""


# ---------------------------------------------------------------------------
# Reading a batch

class Rows:
    """
    One chunk of batch rows.

    ``number`` (1-based data row numbers), ``values`` (n x 6: start1,
    start2, target1, target2, start_velocity1, start_velocity2, NaN where
    unreadable) and ``errors`` ({index: message}).
    """

    __slots__ = ('number', 'values', 'errors')

    def __init__(self, number, values, errors):
        self.number = number
        self.values = values
        self.errors = errors


class BatchTable:
    """
    A CSV batch, decoded: its header, the columns read and ignored, and its rows.

    ``chunks(size)`` yields :class:`Rows`. Without quotes and lone carriage
    returns (every numeric CSV) the rows are the non-empty lines, read with
    numpy's loadtxt a chunk at a time; a chunk that loadtxt refuses, and a
    file with quotes, is read field by field with Python's csv rules (the
    same values and messages, only slower).
    """

    def __init__(self, text, name):
        if text.startswith('\ufeff'):
            text = text[1:]
        self.name = name
        if '\r' in text:
            text = text.replace('\r\n', '\n')
        self.simple = '"' not in text and '\r' not in text
        if self.simple:
            header_line, _, body = text.partition('\n')
            header = header_line.split(',') if header_line else []
            self.lines = body.split('\n')
            self.reader = None
        else:
            self.reader = csv.reader(io.StringIO(text, newline=''))
            header = self._next_record(self.reader) or []
        header = [name.strip() for name in header]
        missing = [column for column in BATCH_COLUMNS if column not in header]
        if missing:
            raise CommandError(f'{name}: the CSV header must hold {",".join(BATCH_COLUMNS)}; '
                               f'missing {",".join(missing)}')
        wanted = BATCH_COLUMNS + VELOCITY_COLUMNS
        for column in wanted:
            if header.count(column) > 1:
                raise CommandError(f'{name}: column {column} appears twice in the header')
        self.columns = [column for column in wanted if column in header]
        self.indices = [header.index(column) for column in self.columns]
        self.ignored = [column for column in header if column not in wanted]
        self.line_count = len(self.lines) - self.lines.count('') if self.simple else 0

    def _next_record(self, reader):
        try:
            return next(reader)
        except StopIteration:
            return None
        except csv.Error as error:
            raise CommandError(f'{self.name}: line {reader.line_num}: {error}') from None

    def _parse_fields(self, record):
        """Return (values, None) or (None, message) for one record (a list of fields)."""
        if max(self.indices) >= len(record):
            return None, 'row has fewer columns than the header'
        values = []
        for column, index in zip(self.columns, self.indices):
            value = record[index]
            try:
                values.append(float(value))
            except ValueError:
                return None, f'{column} is not a number: {value!r}'
        return values, None

    def _rows(self, first, records):
        """Rows numbered from ``first`` from records (lists of fields), by Python's rules."""
        values = np.full((len(records), 6), np.nan)
        errors = {}
        width = len(self.columns)
        for i, record in enumerate(records):
            numbers, message = self._parse_fields(record)
            if message is None:
                values[i, :width] = numbers
            else:
                errors[i] = message
        if width == 4:
            values[:, 4:] = 0.0
        return Rows(np.arange(first, first + len(records)), values, errors)

    def tasks(self, size):
        """
        Yield the rows in pieces of at most ``size``, to be read by :meth:`rows`.

        A plain file gives (lo, hi, first): its lines lo:hi, the first of
        their rows numbered ``first`` (a worker process reads them from its
        copy of the table); a file with quotes gives Rows read here.
        """
        first = 1
        if not self.simple:
            batch = []
            while True:
                record = self._next_record(self.reader)
                if record is not None and not record:
                    continue                           # the csv module skips empty rows
                if record is not None:
                    batch.append(record)
                if batch and (record is None or len(batch) == size):
                    yield self._rows(first, batch)
                    first += len(batch)
                    batch = []
                if record is None:
                    return
        for lo in range(0, len(self.lines), size):
            hi = min(lo + size, len(self.lines))
            count = hi - lo - self.lines[lo:hi].count('')
            if count:
                yield lo, hi, first
                first += count

    def rows(self, task):
        """Return the Rows of a piece of :meth:`tasks`."""
        if isinstance(task, Rows):
            return task
        lo, hi, first = task
        lines = [line for line in self.lines[lo:hi] if line]
        rows = self._loadtxt(first, lines)
        if rows is None:
            rows = self._rows(first, [line.split(',') for line in lines])
        return rows

    def _loadtxt(self, first, lines):
        """Read plain lines with numpy; None when it refuses some (then Python reads them)."""
        try:
            values = np.loadtxt(lines, delimiter=',', usecols=self.indices, comments=None,
                                dtype=float, ndmin=2, encoding=None)
        except ValueError:
            return None
        if values.shape != (len(lines), len(self.columns)):
            return None
        if len(self.columns) == 4:
            values = np.hstack([values, np.zeros((len(lines), 2))])
        return Rows(np.arange(first, first + len(lines)), values, {})


def read_batch_text(source):
    """Return the text of a batch file ('-' is standard input), UTF-8 with or without BOM."""
    try:
        if source == '-':
            data = sys.stdin.buffer.read()
        else:
            with open(source, 'rb') as stream:
                data = stream.read()
    except OSError as error:
        raise CommandError(f'cannot read {source}: {error.strerror or error}') from None
    try:
        return data.decode('utf-8')
    except UnicodeDecodeError as error:
        raise CommandError(f'{source} is not UTF-8 text (byte {error.start + 1})') from None


# ---------------------------------------------------------------------------
# Planning the rows

def to_paper_columns(values, convention):
    """Return the batch columns (n x 6) in the paper's angles (a new array)."""
    paper = np.array(values, dtype=float)
    if convention == 'relative':
        paper[:, 1] += paper[:, 0]
        paper[:, 3] += paper[:, 2]
        paper[:, 5] += paper[:, 4]
    return paper


def _row_errors(parameters, rows, convention='absolute'):
    """
    Add the messages of rows that cannot be planned; return the plannable indices.

    Returns (at rest, moving): the rows planned together and those planned
    one by one from their moving start.
    """
    values = rows.values
    paper = to_paper_columns(values, convention)
    positions = values[:, :4]
    bad = np.flatnonzero(~(np.abs(positions) <= MAX_ANGLE).all(axis=1))
    for i in bad.tolist():
        if i in rows.errors:
            continue
        try:
            # the single-target path's own checks, for its messages
            check_configuration('start', values[i, :2].tolist())
            check_configuration('target', values[i, 2:4].tolist())
        except TargetError as error:
            rows.errors[i] = str(error)
    velocities = values[:, 4:]
    moving = np.flatnonzero(~(velocities == 0.0).all(axis=1))
    for i in moving.tolist():
        if i in rows.errors:
            continue
        v = velocities[i].tolist()
        try:
            check_configuration('start_velocity', v, 'rad/s', math.inf)
        except TargetError as error:
            rows.errors[i] = str(error)
            continue
        try:
            check_start_velocity(parameters, paper[i, 4:].tolist())
        except TargetError as error:
            rows.errors[i] = str(error)
    good = np.ones(len(values), dtype=bool)
    good[list(rows.errors)] = False
    at_rest = good & (velocities == 0.0).all(axis=1)
    return np.flatnonzero(at_rest), np.flatnonzero(good & ~at_rest)


def _violated_names(relay):
    return np.array(['', LIMIT_NAMES[0], LIMIT_NAMES[1], ';'.join(LIMIT_NAMES)],
                    dtype=object)[relay.violated1.astype(int) + 2 * relay.violated2.astype(int)]


def _error_record(message, row, convention='absolute'):
    record = VerdictRecord(error=message, joint2_angle=convention).to_dict()
    record['row'] = row
    return record


def _dumps(values):
    """JSON of one record, as json.dumps(VerdictRecord(**values).to_dict()) writes it."""
    record = dict(_RECORD_DEFAULTS)
    record.update(values)
    try:
        return json.dumps(record, allow_nan=False)
    except ValueError:                             # JSON has no NaN: the record's nulls
        row = values.pop('row')
        record = VerdictRecord(**values).to_dict()
        record['row'] = row
        return json.dumps(record)


def _moving_record(parameters, row, convention, gamma):
    """Return the record (a dict) of one batch row from a moving start."""
    given = row.tolist()
    arm = parameters.replace(joint2_angle=convention)      # the row's numbers, as given
    answer = plan_goal(arm, given[:2], given[2:4], gamma, start_velocity=given[4:])
    return answer.record().to_dict()


def json_records(parameters, rows, gamma=0, convention='absolute'):
    """
    Yield (row, values) for every row of a chunk, in order.

    ``values`` are the fields of the row's VerdictRecord plus ``row``, equal to
    ``plan_goal(...).record()``'s: the relay's fields from :func:`batch.relay_batch`,
    and outside R(M*) the velocity-limited plan of the per-target planner
    (the record carries its segments).
    """
    good, moving = _row_errors(parameters, rows, convention)
    given = rows.values[good]
    v = to_paper_columns(given, convention)
    relay = relay_batch(parameters, v[:, 0], v[:, 1], v[:, 2], v[:, 3], gamma)
    planned = {}
    for i in moving.tolist():
        try:
            planned[i] = _moving_record(parameters, rows.values[i], convention, gamma)
        except TargetError as error:
            rows.errors[i] = str(error)
    columns = zip(good.tolist(), given[:, :4].tolist(), v[:, :4].tolist(),
                  relay.reachable.tolist(),
                  relay.region.tolist(), relay.alpha.tolist(), relay.k.tolist(),
                  relay.T.tolist(), relay.peak_velocity1.tolist(),
                  relay.peak_velocity2.tolist(), relay.violated1.tolist(),
                  relay.violated2.tolist())
    for j, (i, (s1, s2, g1, g2), (p1, p2, t1, t2), reachable, region, alpha, k, T, w1, w2,
            bad1, bad2) in enumerate(columns):
        switching, torques, segments = relay.plan_fields(j)
        values = {
            'accepted': True, 'joint2_angle': convention, 'start': [s1, s2],
            'start_velocity': [0.0, 0.0], 'target': [g1, g2], 'reachable': reachable,
            'region': REGION_NAMES[region], 'alpha': alpha, 'k': None if k < 0 else k,
            'T': T, 'switching_times': switching, 'torques': torques,
            'peak_velocity': [w1, w2],
            'violated': [name for name, bad in zip(LIMIT_NAMES, (bad1, bad2)) if bad],
            'T_unconstrained': T}
        if reachable:
            values.update(time_optimal_T=T, min_time_attainable=True, plan='relay', planned_T=T,
                          switching_count=len(switching['M1']) + len(switching['M2']),
                          segments=segments)
        else:
            chosen = plan_velocity_limited(parameters, (p1, p2), (t1, t2))
            motion = chosen.motion
            values.update(time_optimal_T=chosen.T,
                          min_time_attainable=chosen.min_time_attainable,
                          plan='velocity_limited', planned_T=motion.T,
                          switching_count=len(chosen.switching_times['M1'])
                          + len(chosen.switching_times['M2']),
                          segments=motion.segments())
        planned[i] = values
    for i, row in enumerate(rows.number.tolist()):
        if i in planned:
            values = planned[i]
            values['row'] = row
            yield row, values
        else:
            yield row, None


def json_lines(parameters, rows, gamma=0, convention='absolute'):
    """Return the JSON lines of a chunk (one record per row, with ``row``)."""
    lines = []
    for i, (row, values) in enumerate(json_records(parameters, rows, gamma, convention)):
        if values is None:
            lines.append(json.dumps(_error_record(rows.errors[i], row, convention)))
        else:
            lines.append(_dumps(values))
    return lines


def _float_texts(values):
    """Return repr() of every float of an array (as one repr of a list: faster)."""
    if not len(values):
        return []
    return repr(values.tolist())[1:-1].split(', ')


def _csv_moving(parameters, rows, moving, convention, gamma):
    """Return {index: CSV line} of the rows from a moving start (planned one by one)."""
    lines = {}
    for i in moving.tolist():
        try:
            r = _moving_record(parameters, rows.values[i], convention, gamma)
        except TargetError as error:
            rows.errors[i] = str(error)
            continue
        flag = 'true' if r['min_time_attainable'] else 'false'
        lines[i] = (f'{rows.number[i]},,,,,,{r["T"]!r},,,,{r["time_optimal_T"]!r},{flag},'
                    'moving_start')
    return lines


def csv_lines(parameters, rows, gamma=0, convention='absolute'):
    """Return the CSV lines of a chunk (CSV_COLUMNS, no header)."""
    good, moving = _row_errors(parameters, rows, convention)
    v = to_paper_columns(rows.values[good], convention)
    by_row = _csv_moving(parameters, rows, moving, convention, gamma)
    relay = relay_batch(parameters, v[:, 0], v[:, 1], v[:, 2], v[:, 3], gamma)
    T_text = _float_texts(relay.T)
    optimal_text = list(T_text)
    attainable = relay.reachable.copy()
    outside = np.flatnonzero(~relay.reachable)
    if outside.size:
        times = velocity_limited_times(parameters, v[outside, 0], v[outside, 1],
                                       v[outside, 2], v[outside, 3])
        attainable[outside] = times.min_time_attainable
        slower = ~times.min_time_attainable
        # where T* is attainable T_v = T*: the text of T, exactly
        for i, value in zip(outside[slower].tolist(), times.T[slower].tolist()):
            optimal_text[i] = repr(value)
    flags = np.array(['false', 'true'], dtype=object)
    columns = zip(rows.number[good].tolist(), flags[relay.reachable.astype(int)].tolist(),
                  np.array(REGION_NAMES, dtype=object)[relay.region].tolist(),
                  relay.alpha.tolist(),
                  np.array(['', '0', '1'], dtype=object)[relay.k + 1].tolist(), T_text,
                  _float_texts(relay.peak_velocity1), _float_texts(relay.peak_velocity2),
                  _violated_names(relay).tolist(), optimal_text,
                  flags[attainable.astype(int)].tolist(),
                  np.array(['velocity_limited', 'relay'],
                           dtype=object)[relay.reachable.astype(int)].tolist())
    lines = [f'{r},,{a},{b},{c},{d},{e},{f},{g},{h},{i},{j},{k}'
             for r, a, b, c, d, e, f, g, h, i, j, k in columns]
    if rows.errors or by_row:
        out = [None] * len(rows.number)
        for i, line in zip(good.tolist(), lines):
            out[i] = line
        for i, line in by_row.items():
            out[i] = line
        blank = ',' * (len(CSV_COLUMNS) - 2)
        for i, message in rows.errors.items():
            quoted = '"' + message.replace('"', '""') + '"'
            out[i] = f'{rows.number[i]},{quoted}{blank}'
        lines = out
    return lines


def batch_records(parameters, stream, gamma=0, convention='absolute'):
    """Yield one record (a dict with ``row``) per CSV row of a text stream, in order."""
    table = BatchTable(stream.read(), '<stream>')
    for task in table.tasks(CHUNK_ROWS['json']):
        rows = table.rows(task)
        for i, (row, values) in enumerate(json_records(parameters, rows, gamma, convention)):
            if values is None:
                yield _error_record(rows.errors[i], row, convention)
            else:
                record = dict(_RECORD_DEFAULTS)
                record.update(values)
                yield record


class Progress:
    """
    Rows done, on stderr when it is a terminal, for long batches only.

    Nothing shows before ``delay`` seconds have passed; then the count is
    redrawn at most five times a second and erased at the end.
    """

    def __init__(self, total, stream=None, delay=1.0):
        self.stream = sys.stderr if stream is None else stream
        self.total = max(total, 1)
        self.done = 0
        self.shown = False
        try:
            self.active = self.stream.isatty()
        except (AttributeError, ValueError):
            self.active = False
        self.next = time.monotonic() + delay

    def add(self, count):
        self.done += count
        if self.active and time.monotonic() >= self.next:
            self.next = time.monotonic() + 0.2
            share = min(self.done / self.total, 1.0)
            self.stream.write(f'\rtwolink_reach: {self.done} of {self.total} rows ({share:.0%})')
            self.stream.flush()
            self.shown = True

    def close(self):
        if self.shown:
            self.stream.write('\r\x1b[K')
            self.stream.flush()


#: What a worker process plans: (table, parameters, format, gamma), set when it starts.
_JOB = None


def _start_method():
    """
    Return how to start the batch workers: fork, unless this process runs threads.

    A fork copies the table for free; but a forked child of a process with
    threads (DDS threads of an rclpy user, say) can deadlock on a lock one
    of them held, so such a process starts its workers from a fork server.
    """
    methods = multiprocessing.get_all_start_methods()
    try:
        status = Path('/proc/self/status').read_text()
        threads = int(next(line.split()[1] for line in status.splitlines()
                           if line.startswith('Threads:')))
    except (OSError, StopIteration, ValueError):
        threads = 2                 # unknown: take the safe way
    if threads == 1 and 'fork' in methods:
        return 'fork'
    return 'forkserver' if 'forkserver' in methods else 'spawn'


def _start_worker(job):
    global _JOB
    _JOB = job
    signal.signal(signal.SIGINT, signal.SIG_IGN)   # the parent stops the pool


def _plan_task(task, job=None):
    """Plan one piece of the batch; return (its output text, its row count)."""
    table, parameters, output_format, gamma, convention = job or _JOB
    rows = table.rows(task)
    write = csv_lines if output_format == 'csv' else json_lines
    return '\n'.join(write(parameters, rows, gamma, convention)) + '\n', len(rows.number)


def usable_cpus():
    """Return how many CPUs this process may run on."""
    try:
        return len(os.sched_getaffinity(0))
    except (AttributeError, OSError):
        return os.cpu_count() or 1


def run_batch(parameters, source, output_format='json', gamma=0, jobs=1, out=None,
              chunk_rows=None, progress=None, convention='absolute'):
    """
    Plan every row of the batch file ``source``; write the answers to ``out``.

    With ``jobs`` > 1 and more than one chunk of rows, worker processes
    (forked, or from a fork server in a process with threads: see
    :func:`_start_method`; each with the table) plan the chunks and this process writes
    them in order, at most two chunks per worker ahead. ``progress`` is a
    :class:`Progress` (by default on stderr).
    """
    out = out or sys.stdout
    table = BatchTable(read_batch_text(source), source)
    if table.ignored:
        print(f'twolink_reach: {source}: ignoring column(s) {", ".join(table.ignored)}',
              file=sys.stderr)
    if output_format == 'csv':
        out.write(','.join(CSV_COLUMNS) + '\n')
    size = chunk_rows or CHUNK_ROWS[output_format]
    job = (table, parameters, output_format, gamma, convention)
    progress = progress or Progress(table.line_count)
    progress.total = max(table.line_count, 1)
    try:
        if jobs > 1 and table.simple and len(table.lines) > size:
            context = multiprocessing.get_context(_start_method())
            if context.get_start_method() == 'forkserver':
                # the server imports the planners once; each worker is a fork of it
                context.set_forkserver_preload([__name__])
            with context.Pool(jobs, _start_worker, (job,)) as pool:
                pending = deque()
                for task in table.tasks(size):
                    pending.append(pool.apply_async(_plan_task, (task,)))
                    if len(pending) >= 2 * jobs:
                        _emit(out, progress, pending.popleft().get())
                while pending:
                    _emit(out, progress, pending.popleft().get())
        else:
            for task in table.tasks(size):
                _emit(out, progress, _plan_task(task, job))
    finally:
        progress.close()


def _emit(out, progress, result):
    text, count = result
    out.write(text)
    progress.add(count)


# ---------------------------------------------------------------------------
# Pictures

def check_picture_path(path):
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


def save_picture(draw, path):
    try:
        draw()
    except OSError as error:
        raise CommandError(f'cannot write {path}: {error.strerror or error}') from None


# ---------------------------------------------------------------------------
# The command line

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
                      help='regime of the two-switching relay (3.4)/(3.7)')
    plan.add_argument('--plot', metavar='FILE.png',
                      help='draw the motion: torques, velocities with their limits and '
                           'positions against time, relay and velocity-limited plans')
    stop = sub.add_parser('stop', help='the minimum-time stop from a moving state, as JSON')
    stop.add_argument('--params', required=True, help='ROS 2 parameter file')
    stop.add_argument('--start', nargs=2, type=float, required=True,
                      metavar=('PHI1_0', 'PHI2_0'), help='configuration (rad)')
    stop.add_argument('--start-velocity', nargs=2, type=float, required=True,
                      metavar=('W1', 'W2'), help='joint velocities (rad/s)')
    domain = sub.add_parser('domain', help='draw R(M*) like Fig. 4 / Fig. 5')
    domain.add_argument('--params', required=True, help='ROS 2 parameter file')
    domain.add_argument('--out', required=True, metavar='FILE.png', help='output picture')
    return parser


def _load(path):
    """Return (ArmParameters, joint2_angle) of a parameter file, its convention honoured."""
    try:
        parameters = load_parameters(path)
    except ValueError as error:                    # ParameterError, and YAML's own
        raise CommandError(str(error)) from None
    return parameters, parameters.joint2_angle


def _plan(parser, args):
    if args.batch is not None:
        if args.target:
            parser.error('give either a target or --batch, not both')
        if args.plot:
            parser.error('--plot draws one target; it does not go with --batch')
        if args.jobs is not None and args.jobs < 1:
            parser.error('--jobs must be at least 1')
        parameters, convention = _load(args.params)
        run_batch(parameters, args.batch, args.format, args.gamma, args.jobs or usable_cpus(),
                  convention=convention)
        return 0
    if len(args.target) != 2:
        parser.error('plan needs a target PHI1 PHI2 (rad) or --batch FILE.csv')
    if args.format != 'json':
        parser.error('--format csv is for --batch')
    parameters, convention = _load(args.params)
    if args.plot:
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
        if answer.verdict is None:
            draw = (lambda: draw_plans([(answer.chosen, 'from a moving start')], args.plot))
        else:
            draw = (lambda: draw_motion(answer.verdict.plan, answer.velocity_limited,
                                        args.plot))
        save_picture(draw, args.plot)
    return 0


def _stop(parser, args):
    parameters, convention = _load(args.params)
    try:
        answer = plan_stop_answer(parameters, args.start, args.start_velocity)
    except TargetError as error:
        raise CommandError(str(error)) from None
    print(answer.record().to_json())
    return 0


def _domain(parser, args):
    parameters, _ = _load(args.params)
    check_picture_path(args.out)
    from twolink_reach_ros.viz.pictures import draw_domain
    save_picture(lambda: draw_domain(parameters, args.out), args.out)
    print(args.out)
    return 0


def main(argv=None):
    """Run the command line; return its exit code."""
    parser = build_parser()
    args = parser.parse_args(argv)
    try:
        return {'plan': _plan, 'stop': _stop, 'domain': _domain}[args.command](parser, args)
    except CommandError as error:
        message = ' '.join(str(error).split())            # always one line
        print(f'twolink_reach: {message}', file=sys.stderr)
        return 2
    except BrokenPipeError:
        return closed_pipe_status()
    except KeyboardInterrupt:
        return 128 + signal.SIGINT


def closed_pipe_status():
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

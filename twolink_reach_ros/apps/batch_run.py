"""
Running a batch: its chunks in order, in worker processes when it is long, with progress.

:func:`run_batch` reads the file (batch_table), plans its chunks and writes
their answers (batch_records) in order. The progress line is tqdm's, on
stderr when it is a terminal and the batch takes more than a second.
"""

from collections import deque
import multiprocessing
import os
from pathlib import Path
import signal
import sys

from twolink_reach_ros.apps.batch_records import CSV_COLUMNS, csv_lines, json_lines
from twolink_reach_ros.apps.batch_table import BatchTable, read_batch_text

#: Rows planned together; JSON rows are slower (each carries its full plan).
CHUNK_ROWS = {'json': 2048, 'csv': 65536}


def progress_line(total, stream=None, delay=1.0, interval=0.2):
    """
    Return tqdm's progress line of ``total`` rows on ``stream`` (stderr).

    As a Unix tool should: shown only when the stream is a terminal
    (``disable=None``), only once the batch has run ``delay`` seconds, redrawn
    at most every ``interval`` seconds, and erased at the end (``leave=False``).
    """
    from tqdm import tqdm
    return tqdm(total=max(total, 1), file=stream or sys.stderr, desc='twolink_reach',
                unit=' rows', delay=delay, mininterval=interval, leave=False, disable=None)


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
    tqdm progress line (by default :func:`progress_line` on stderr).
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
    if progress is None:
        progress = progress_line(table.line_count)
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
    progress.update(count)

"""
Running a batch: its chunks in order, in worker processes when it is long, with progress.

:func:`run_batch` reads the file (batch_table), plans its chunks and writes
their answers (batch_records) in order. The progress line is tqdm's, on
stderr when it is a terminal and the batch takes more than a second.
"""

from __future__ import annotations

from collections import deque
import multiprocessing
from multiprocessing.pool import AsyncResult
import os
from pathlib import Path
import signal
import sys
from typing import Protocol, TextIO

from twolink_reach_ros.apps.batch_records import CSV_COLUMNS, csv_lines, json_lines
from twolink_reach_ros.apps.batch_table import BatchTable, read_batch_text, Task
from twolink_reach_ros.core.params import Arm

#: Rows planned together; JSON rows are slower (each carries its full plan).
CHUNK_ROWS = {'json': 2048, 'csv': 65536}


class Progress(Protocol):
    """What :func:`run_batch` needs of a progress line: tqdm's ``update`` and ``close``."""

    def update(self, n: float = 1) -> object:
        """Count ``n`` more rows done."""

    def close(self) -> None:
        """Erase the line: the batch is done."""


def progress_line(total: int, stream: TextIO | None = None, delay: float = 1.0,
                  interval: float = 0.2) -> Progress:
    """
    Return tqdm's progress line of ``total`` rows on ``stream`` (stderr).

    As a Unix tool should: shown only when the stream is a terminal
    (``disable=None``), only once the batch has run ``delay`` seconds, redrawn
    at most every ``interval`` seconds, and erased at the end (``leave=False``).
    """
    from tqdm import tqdm          # type: ignore[import-untyped]  # tqdm has no annotations
    line: Progress = tqdm(total=max(total, 1), file=stream or sys.stderr, desc='twolink_reach',
                          unit=' rows', delay=delay, mininterval=interval, leave=False,
                          disable=None)
    return line


#: What a worker process plans: (table, parameters, format, gamma, convention).
Job = tuple[BatchTable, Arm, str, int, str]
#: The job of this worker process, set when it starts.
_JOB: Job | None = None


def _start_method() -> str:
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


def _start_worker(job: Job) -> None:
    global _JOB
    _JOB = job
    signal.signal(signal.SIGINT, signal.SIG_IGN)   # the parent stops the pool


def _plan_task(task: Task, job: Job | None = None) -> tuple[str, int]:
    """Plan one piece of the batch; return (its output text, its row count)."""
    job = job or _JOB
    assert job is not None, 'a worker plans the job it was started with'
    table, parameters, output_format, gamma, convention = job
    rows = table.rows(task)
    write = csv_lines if output_format == 'csv' else json_lines
    return '\n'.join(write(parameters, rows, gamma, convention)) + '\n', len(rows.number)


def usable_cpus() -> int:
    """Return how many CPUs this process may run on."""
    try:
        return len(os.sched_getaffinity(0))
    except (AttributeError, OSError):
        return os.cpu_count() or 1


def run_batch(parameters: Arm, source: str, output_format: str = 'json', gamma: int = 0,
              jobs: int = 1, out: TextIO | None = None, chunk_rows: int | None = None,
              progress: Progress | None = None, convention: str = 'absolute') -> None:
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
    job: Job = (table, parameters, output_format, gamma, convention)
    if progress is None:
        progress = progress_line(table.line_count)
    try:
        if jobs > 1 and table.simple and len(table.lines) > size:
            context = multiprocessing.get_context(_start_method())
            if context.get_start_method() == 'forkserver':
                # the server imports the planners once; each worker is a fork of it
                context.set_forkserver_preload([__name__])
            with context.Pool(jobs, _start_worker, (job,)) as pool:
                pending: deque[AsyncResult[tuple[str, int]]] = deque()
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


def _emit(out: TextIO, progress: Progress, result: tuple[str, int]) -> None:
    text, count = result
    out.write(text)
    progress.update(count)

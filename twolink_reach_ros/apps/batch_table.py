"""
Reading a batch of ``twolink_reach plan --batch``: a CSV file, decoded into rows (no ROS).

A header names the columns (start1, start2, target1, target2 and optionally
start_velocity1, start_velocity2); extra columns are ignored. Plain numeric
files are read with numpy a chunk at a time; files with quotes, and chunks
numpy refuses, by Python's csv rules, with the same values and messages.
"""

from __future__ import annotations

import csv
import io
import sys
from typing import Iterator, TYPE_CHECKING

import numpy as np
import numpy.typing as npt

from twolink_reach_ros.apps.errors import CommandError

if TYPE_CHECKING:
    import _csv

BATCH_COLUMNS = ('start1', 'start2', 'target1', 'target2')
#: Optional batch columns, zero when absent.
VELOCITY_COLUMNS = ('start_velocity1', 'start_velocity2')


class Rows:
    """
    One chunk of batch rows.

    ``number`` (each row's line in the file, as an editor or a spreadsheet
    numbers it: the header is line 1, blank lines count), ``values`` (n x 6: start1,
    start2, target1, target2, start_velocity1, start_velocity2, NaN where
    unreadable) and ``errors`` ({index: message}).
    """

    __slots__ = ('number', 'values', 'errors')

    def __init__(self, number: npt.NDArray[np.int64], values: npt.NDArray[np.float64],
                 errors: dict[int, str]) -> None:
        self.number = number
        self.values = values
        self.errors = errors


#: A piece of a batch (:meth:`BatchTable.tasks`): lines (lo, hi) of a plain file, else Rows.
Task = tuple[int, int] | Rows


class BatchTable:
    """
    A CSV batch, decoded: its header, the columns read and ignored, and its rows.

    :meth:`tasks` and :meth:`rows` give its :class:`Rows`, each numbered by
    its line in the file. Without quotes and lone carriage returns (every
    numeric CSV) the rows are the non-empty lines, read with
    numpy's loadtxt a chunk at a time; a chunk that loadtxt refuses, and a
    file with quotes, is read field by field with Python's csv rules (the
    same values and messages, only slower).
    """

    def __init__(self, text: str, name: str) -> None:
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
            self.reader: _csv.Reader | None = None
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

    def _next_record(self, reader: _csv.Reader) -> list[str] | None:
        try:
            return next(reader)
        except StopIteration:
            return None
        except csv.Error as error:
            raise CommandError(f'{self.name}: line {reader.line_num}: {error}') from None

    def _parse_fields(self, record: list[str]
                      ) -> tuple[list[float], None] | tuple[None, str]:
        """Return (values, None) or (None, message) for one record (a list of fields)."""
        if max(self.indices) >= len(record):
            return None, 'row has fewer columns than the header'
        values: list[float] = []
        for column, index in zip(self.columns, self.indices):
            value = record[index]
            try:
                values.append(float(value))
            except ValueError:
                return None, f'{column} is not a number: {value!r}'
        return values, None

    def _rows(self, numbers: list[int], records: list[list[str]]) -> Rows:
        """Rows (their lines ``numbers``) from records (lists of fields), by Python's rules."""
        values = np.full((len(records), 6), np.nan)
        errors: dict[int, str] = {}
        width = len(self.columns)
        for i, record in enumerate(records):
            fields, message = self._parse_fields(record)
            if message is None:
                values[i, :width] = fields
            else:
                errors[i] = message
        if width == 4:
            values[:, 4:] = 0.0
        return Rows(np.array(numbers, dtype=np.int64), values, errors)

    def tasks(self, size: int) -> Iterator[Task]:
        """
        Yield the rows in pieces of at most ``size``, to be read by :meth:`rows`.

        A plain file gives (lo, hi): the lines lo:hi after the header (a
        worker process reads them from its copy of the table); a file with
        quotes gives Rows read here. Blank lines are no rows, but they are
        lines: the rows after them keep the numbers of their own lines.
        """
        reader = self.reader                           # None: a plain file
        if reader is not None:
            batch, numbers = [], []
            line = reader.line_num                     # the header's last line
            while True:
                record = self._next_record(reader)
                if record is not None and not record:
                    line = reader.line_num
                    continue                           # the csv module skips empty rows
                if record is not None:
                    batch.append(record)
                    numbers.append(line + 1)           # a record starts on the next line
                    line = reader.line_num
                if batch and (record is None or len(batch) == size):
                    yield self._rows(numbers, batch)
                    batch, numbers = [], []
                if record is None:
                    return
        for lo in range(0, len(self.lines), size):
            hi = min(lo + size, len(self.lines))
            if hi - lo > self.lines[lo:hi].count(''):
                yield lo, hi

    def rows(self, task: Task) -> Rows:
        """Return the Rows of a piece of :meth:`tasks`."""
        if isinstance(task, Rows):
            return task
        lo, hi = task
        numbers = [lo + 2 + i for i, line in enumerate(self.lines[lo:hi]) if line]
        lines = [line for line in self.lines[lo:hi] if line]
        rows = self._loadtxt(numbers, lines)
        if rows is None:
            rows = self._rows(numbers, [line.split(',') for line in lines])
        return rows

    def _loadtxt(self, numbers: list[int], lines: list[str]) -> Rows | None:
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
        return Rows(np.array(numbers, dtype=np.int64), values, {})


def read_batch_text(source: str) -> str:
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

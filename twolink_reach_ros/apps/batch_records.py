"""
The answers of a batch: one verdict record per row, as JSON lines or CSV (no ROS).

:func:`json_lines` writes, per row, the record of the single-target path,
``plan_goal(...).record()``, plus ``row``: the relay's fields from the
verdict of the row (domain.verdict), outside R(M*) the velocity-limited
plan of the per-target planner. :func:`csv_lines` writes the scalar fields
(``CSV_COLUMNS``) of the same rows, vectorised throughout
(domain.batch_verdict, batch.planner_times), for sweeps of millions of
rows. A row that cannot be planned is an error record.
"""

from dataclasses import fields
import json
import math
from typing import Any, Iterator, Sequence, TextIO

import numpy as np
import numpy.typing as npt

from twolink_reach_ros.apps.batch_table import BATCH_COLUMNS, BatchTable, Rows, VELOCITY_COLUMNS
from twolink_reach_ros.core import tolerances
from twolink_reach_ros.core.batch import planner_times
from twolink_reach_ros.core.domain import batch_verdict, BatchVerdict, LIMIT_NAMES, verdict
from twolink_reach_ros.core.moving_start import check_start_velocity
from twolink_reach_ros.core.params import Arm
from twolink_reach_ros.core.planner import plan_goal
from twolink_reach_ros.core.records import VerdictRecord
from twolink_reach_ros.core.relay import MAX_ANGLE, REGION_NAMES, TargetError
from twolink_reach_ros.core.velocity_limited import plan_velocity_limited

#: The columns of ``--format csv``: the scalar fields of VerdictRecord, pairs
#: flattened, ``violated`` as names joined by ';'.
CSV_COLUMNS = ('row', 'error', 'reachable', 'region', 'alpha', 'k', 'T', 'peak_velocity1',
               'peak_velocity2', 'violated', 'time_optimal_T', 'min_time_attainable', 'plan')
FORMATS = ('json', 'csv')
#: Row indices of a chunk (numpy's flatnonzero).
Indices = npt.NDArray[np.intp]
#: The record of one row as ``VerdictRecord(...).to_dict()`` orders it.
_RECORD_DEFAULTS = {item.name: item.default for item in fields(VerdictRecord)}


def to_paper_columns(values: npt.ArrayLike, convention: str) -> npt.NDArray[np.float64]:
    """Return the batch columns (n x 6) in the paper's angles (a new array)."""
    paper = np.array(values, dtype=float)
    if convention == 'relative':
        paper[:, 1] += paper[:, 0]
        paper[:, 3] += paper[:, 2]
        paper[:, 5] += paper[:, 4]
    return paper


def _row_errors(parameters: Arm, rows: Rows, convention: str = 'absolute'
                ) -> tuple[Indices, Indices]:
    """
    Add the messages of rows that cannot be planned; return the plannable indices.

    Returns (at rest, moving): the rows planned together and those planned
    one by one from their moving start. With the arm's com_offset not zero
    every row is planned one by one (the full model: plan_goal's answer).
    """
    together, single = _split_rows(parameters, rows, convention)
    if parameters.com_offset != 0.0:
        return together[:0], np.union1d(together, single)
    return together, single


def _split_rows(parameters: Arm, rows: Rows, convention: str) -> tuple[Indices, Indices]:
    """Add the messages of rows that cannot be planned; return (at rest, moving)."""
    values = rows.values
    paper = to_paper_columns(values, convention)
    positions = values[:, :4]
    bad = np.flatnonzero(~(np.abs(positions) <= MAX_ANGLE).all(axis=1))
    for i in bad.tolist():
        if i not in rows.errors:
            problem = _column_problem(BATCH_COLUMNS, values[i, :4].tolist(), 'rad', MAX_ANGLE)
            assert problem is not None, 'a position of the row is beyond MAX_ANGLE or NaN'
            rows.errors[i] = problem
    velocities = values[:, 4:]
    moving = np.flatnonzero(~(velocities == 0.0).all(axis=1))
    for i in moving.tolist():
        if i in rows.errors:
            continue
        problem = _column_problem(VELOCITY_COLUMNS, velocities[i].tolist(), 'rad/s', math.inf)
        if problem:
            rows.errors[i] = problem
            continue
        try:
            check_start_velocity(parameters, paper[i, 4:].tolist())
        except TargetError as error:
            rows.errors[i] = f'{_beyond_columns(parameters, paper[i, 4:], convention)}: {error}'
    good = np.ones(len(values), dtype=bool)
    good[list(rows.errors)] = False
    at_rest = good & (velocities == 0.0).all(axis=1)
    return np.flatnonzero(at_rest), np.flatnonzero(good & ~at_rest)


def _column_problem(columns: Sequence[str], values: Sequence[float], unit: str,
                    limit: float) -> str | None:
    """Return why the values of these columns cannot be planned, naming the column, or None."""
    for column, value in zip(columns, values):
        if not math.isfinite(value):
            return f'{column} must be finite, got {value!r}'
        if abs(value) > limit:
            return (f'{column} = {value!r} {unit} is beyond the {limit:g} {unit} this planner '
                    'accepts')
    return None


def _beyond_columns(parameters: Arm, velocity: npt.NDArray[np.float64], convention: str
                    ) -> str:
    """Name the columns of the first link velocity (paper's phi') beyond its limit."""
    limits = (parameters.max_velocity1, parameters.max_velocity2)
    link = next((j for j in (0, 1)
                 if abs(velocity[j]) > limits[j] * (1.0 + tolerances.START_VELOCITY)), 0)
    if link == 0 or convention == 'absolute':
        return VELOCITY_COLUMNS[link]
    return ','.join(VELOCITY_COLUMNS)         # phi2' = q1' + q2': both columns


def _violated_names(relay: BatchVerdict) -> npt.NDArray[np.object_]:
    """Return the ``violated`` column of each row: the names of its limits joined by ';'."""
    names = np.array(['', LIMIT_NAMES[0], LIMIT_NAMES[1], ';'.join(LIMIT_NAMES)], dtype=object)
    return np.asarray(names[relay.violated1.astype(int) + 2 * relay.violated2.astype(int)],
                      dtype=object)


def _error_record(message: str, row: int, convention: str = 'absolute') -> dict[str, Any]:
    record = VerdictRecord(error=message, joint2_angle=convention).to_dict()
    record['row'] = row
    return record


def _dumps(values: dict[str, Any]) -> str:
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


def _moving_record(parameters: Arm, row: npt.NDArray[np.float64], convention: str,
                   gamma: int) -> dict[str, Any]:
    """Return the record (a dict) of one batch row planned alone (a moving start, com_offset)."""
    given = row.tolist()
    arm = parameters.replace(joint2_angle=convention)      # the row's numbers, as given
    answer = plan_goal(arm, given[:2], given[2:4], gamma, start_velocity=given[4:])
    return answer.record().to_dict()


def json_records(parameters: Arm, rows: Rows, gamma: int = 0,
                 convention: str = 'absolute') -> Iterator[tuple[int, dict[str, Any] | None]]:
    """
    Yield (row, values) for every row of a chunk, in order (values None: an error).

    ``values`` are the fields of the row's VerdictRecord plus ``row``, equal to
    ``plan_goal(...).record()``'s: the relay's fields from the row's
    verdict (domain.verdict), and outside R(M*) the velocity-limited plan of
    the per-target planner (the record carries its segments).
    """
    good, moving = _row_errors(parameters, rows, convention)
    given = rows.values[good]
    v = to_paper_columns(given, convention)
    planned: dict[int, dict[str, Any]] = {}
    for i in moving.tolist():
        try:
            planned[i] = _moving_record(parameters, rows.values[i], convention, gamma)
        except TargetError as error:
            rows.errors[i] = str(error)
    columns = zip(good.tolist(), given[:, :4].tolist(), v[:, :4].tolist())
    for i, (s1, s2, g1, g2), (p1, p2, t1, t2) in columns:
        answer = verdict(parameters, (p1, p2), (t1, t2), gamma)
        relay = answer.plan
        switching = {key: list(times) for key, times in relay.switching_times.items()}
        values = {
            'accepted': True, 'joint2_angle': convention, 'start': [s1, s2],
            'start_velocity': [0.0, 0.0], 'target': [g1, g2], 'reachable': answer.reachable,
            'region': relay.region, 'alpha': relay.alpha, 'k': relay.k, 'T': relay.T,
            'switching_times': switching,
            'torques': {key: list(torques) for key, torques in relay.torque_values.items()},
            'peak_velocity': list(answer.peak_velocity), 'violated': list(answer.violated),
            'T_unconstrained': relay.T}
        if answer.reachable:
            values.update(time_optimal_T=relay.T, min_time_attainable=True, plan='relay',
                          planned_T=relay.motion.T,
                          switching_count=len(switching['M1']) + len(switching['M2']),
                          segments=relay.motion.segments())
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


def json_lines(parameters: Arm, rows: Rows, gamma: int = 0,
               convention: str = 'absolute') -> list[str]:
    """Return the JSON lines of a chunk (one record per row, with ``row``)."""
    lines = []
    for i, (row, values) in enumerate(json_records(parameters, rows, gamma, convention)):
        if values is None:
            lines.append(json.dumps(_error_record(rows.errors[i], row, convention)))
        else:
            lines.append(_dumps(values))
    return lines


def _float_texts(values: npt.NDArray[np.float64]) -> list[str]:
    """Return repr() of every float of an array (as one repr of a list: faster)."""
    if not len(values):
        return []
    return repr(values.tolist())[1:-1].split(', ')


def _csv_moving(parameters: Arm, rows: Rows, moving: Indices, convention: str,
                gamma: int) -> dict[int, str]:
    """Return {index: CSV line} of the rows from a moving start (planned one by one)."""
    lines = {}
    for i in moving.tolist():
        try:
            r = _moving_record(parameters, rows.values[i], convention, gamma)
        except TargetError as error:
            rows.errors[i] = str(error)
            continue
        attainable = r['min_time_attainable']
        flag = '' if attainable is None else 'true' if attainable else 'false'
        T = '' if r['T'] is None else repr(r['T'])         # (the full model's: null)
        lines[i] = (f'{rows.number[i]},,,,,,{T},,,,{r["time_optimal_T"]!r},{flag},'
                    f'{r["plan"]}')
    return lines


def csv_lines(parameters: Arm, rows: Rows, gamma: int = 0,
              convention: str = 'absolute') -> list[str]:
    """Return the CSV lines of a chunk (CSV_COLUMNS, no header)."""
    good, moving = _row_errors(parameters, rows, convention)
    v = to_paper_columns(rows.values[good], convention)
    by_row = _csv_moving(parameters, rows, moving, convention, gamma)
    relay = batch_verdict(parameters, v[:, 2], v[:, 3], v[:, 0], v[:, 1], gamma)
    T_text = _float_texts(relay.T)
    optimal_text = list(T_text)
    attainable = relay.reachable.copy()
    outside = np.flatnonzero(~relay.reachable)
    if outside.size:
        # the planner's T_v, as json_records (plan_velocity_limited) has it
        times = planner_times(parameters, v[outside, 0], v[outside, 1], v[outside, 2],
                              v[outside, 3])
        attainable[outside] = times.min_time_attainable
        for i, text in zip(outside.tolist(), _float_texts(times.T)):
            optimal_text[i] = text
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
        # every row in its place: planned together, from a moving start, or an error
        placed = dict(zip(good.tolist(), lines))
        placed.update(by_row)
        blank = ',' * (len(CSV_COLUMNS) - 2)
        for i, message in rows.errors.items():
            quoted = '"' + message.replace('"', '""') + '"'
            placed[i] = f'{rows.number[i]},{quoted}{blank}'
        lines = [placed[i] for i in range(len(rows.number))]
    return lines


def batch_records(parameters: Arm, stream: TextIO, gamma: int = 0,
                  convention: str = 'absolute') -> Iterator[dict[str, Any]]:
    """Yield one record (a dict with ``row``) per CSV row of a text stream, in order."""
    table = BatchTable(stream.read(), '<stream>')
    for task in table.tasks(2048):
        rows = table.rows(task)
        for i, (row, values) in enumerate(json_records(parameters, rows, gamma, convention)):
            if values is None:
                yield _error_record(rows.errors[i], row, convention)
            else:
                record = dict(_RECORD_DEFAULTS)
                record.update(values)
                yield record

"""
The twolink_reach command line: a few runs as a real process, the rest through main().

Batch answers are compared with the single-target path, plan_goal(...).record(),
an independent route (no expected value comes from the batch code itself).
"""

import csv
import io
import json
import os
from pathlib import Path
import random
import subprocess
import sys

from hypothesis import given, settings, strategies as st
import numpy as np
from parameter_sets import ALL, CASE_A, domain_box
import pytest

from twolink_reach_ros.apps.batch_records import (batch_records, CSV_COLUMNS, csv_lines,
                                                  json_lines)
from twolink_reach_ros.apps.batch_run import progress_line, run_batch
from twolink_reach_ros.apps.batch_table import BatchTable
from twolink_reach_ros.apps.cli import main
from twolink_reach_ros.core.domain import verdict
from twolink_reach_ros.core.planner import plan_goal

ROOT = Path(__file__).resolve().parents[1]
CASE_A_FILE = ROOT / 'config' / 'paper_case_a.yaml'
EXE = Path(sys.executable).with_name('twolink_reach')
FIELDS = {'reachable', 'region', 'T', 'switching_times', 'peak_velocity', 'violated',
          'time_optimal_T', 'min_time_attainable', 'plan', 'switching_count'}
HEADER = 'start1,start2,target1,target2'


def run(*args, stdin=None):
    return subprocess.run([str(EXE), *map(str, args)], capture_output=True, text=True,
                          input=stdin, timeout=60)


def call(capsys, *args):
    """Run main() in this process; return (exit code, stdout, stderr)."""
    code = main([str(a) for a in args])
    out, err = capsys.readouterr()
    return code, out, err


def expected_record(start, target, row, gamma=0):
    """Return the single-target path's record of a row, as the batch must write it."""
    record = plan_goal(CASE_A, start, target, gamma).record().to_dict()
    record['row'] = row
    return record


def random_rows(count, seed, spread=(-2.0, 1.0)):
    """Return starts and targets (rad) around R(M*) of case (A), inside and outside it."""
    rng = np.random.default_rng(seed)
    box = domain_box(CASE_A)
    start = rng.uniform(-1.0, 1.0, (count, 2))
    target = start + rng.uniform(-box, box, (count, 2)) * np.exp(rng.uniform(*spread, count))[
        :, None]
    return start, target


def write_rows(path, start, target, header=HEADER, extra=''):
    lines = [header] + [f'{s[0]!r},{s[1]!r},{t[0]!r},{t[1]!r}{extra}'
                        for s, t in zip(start.tolist(), target.tolist())]
    path.write_text('\n'.join(lines) + '\n')
    return path


# -- as a process ------------------------------------------------------------

def test_plan_prints_one_json_verdict():
    done = run('plan', '--params', CASE_A_FILE, '0.5', '-0.25', '--start', '0.1', '0.2')
    assert done.returncode == 0, done.stderr
    record = json.loads(done.stdout)
    assert FIELDS <= set(record)
    expected = verdict(CASE_A, (0.1, 0.2), (0.5, -0.25))
    assert record['reachable'] == expected.reachable
    assert record['region'] == expected.plan.region
    assert record['T'] == pytest.approx(expected.plan.T, rel=1e-15)
    assert record['switching_times']['M2'] == pytest.approx(
        list(expected.plan.switching_times['M2']))
    assert record['start'] == [0.1, 0.2] and record['target'] == [0.5, -0.25]


def test_module_entry_point_is_the_same_tool():
    done = subprocess.run([sys.executable, '-m', 'twolink_reach_ros', 'plan', '--params',
                           str(CASE_A_FILE), '3', '3'], capture_output=True, text=True,
                          timeout=60)
    record = json.loads(done.stdout)
    assert record['reachable'] is False
    assert set(record['violated']) <= {'max_velocity1', 'max_velocity2'}
    assert record['violated']


def test_batch_from_stdin_as_a_process():
    done = run('plan', '--params', CASE_A_FILE, '--batch', '-',
               stdin=f'{HEADER}\n0,0,0.1,0.1\n')
    assert done.returncode == 0 and done.stderr == ''
    assert json.loads(done.stdout)['reachable'] is True


def test_a_closed_pipe_ends_the_batch_quietly(tmp_path):
    # `twolink_reach plan --batch big.csv | head -c 200`: no message, the SIGPIPE status
    start, target = random_rows(6000, 1, spread=(-3.0, -2.0))      # in R(M*): quick rows
    path = write_rows(tmp_path / 'many.csv', start, target)
    for output_format, codes in (('json', {141}), ('csv', {0, 141})):
        process = subprocess.Popen([str(EXE), 'plan', '--params', str(CASE_A_FILE),
                                    '--batch', str(path), '--format', output_format,
                                    '--jobs', '1'], stdout=subprocess.PIPE,
                                   stderr=subprocess.PIPE)
        head = process.stdout.read(200)
        process.stdout.close()
        error = process.stderr.read()
        # JSON comes in chunks of rows: the next one finds the pipe closed; the CSV of
        # these rows is one write, which may all have gone before the reader left
        assert process.wait(timeout=60) in codes
        assert len(head) == 200 and error == b''


# -- through main() ------------------------------------------------------------

def test_plot_of_one_motion(tmp_path, capsys):
    out = tmp_path / 'motion.png'
    code, stdout, stderr = call(capsys, 'plan', '--params', CASE_A_FILE, '2', '-2', '--plot',
                                out)
    assert code == 0, stderr
    record = json.loads(stdout)
    assert record['plan'] == 'velocity_limited' and record['time_optimal_T'] > record['T']
    assert out.read_bytes()[:4] == b'\x89PNG'


# `twolink_reach domain` draws docs/domain.png in test_pictures' currency check, and with
# --com-offset docs/domain-com-offset.png

def test_domain_with_a_com_offset_draws_the_full_models_verdicts(tmp_path, capsys):
    from matplotlib.collections import QuadMesh
    from matplotlib.figure import Figure
    from twolink_reach_ros.core.full_domain import domain_grid, relay_full
    figures = []
    save = Figure.savefig

    def keep(figure, *args, **kwargs):
        figures.append(figure)
        return save(figure, *args, **kwargs)
    out = tmp_path / 'full.png'
    d = 0.3
    # a file in the joint angles: the start's q2 is phi2 - phi1
    params = tmp_path / 'relative.yaml'
    params.write_text(CASE_A_FILE.read_text().replace('joint2_angle: absolute',
                                                      'joint2_angle: relative'))
    start = (0.4, 1.1)                        # phi of the joint angles (0.4, 0.7)
    with pytest.MonkeyPatch.context() as patch:
        patch.setattr(Figure, 'savefig', keep)
        code, stdout, stderr = call(capsys, 'domain', '--params', params, '--com-offset',
                                    d, '--grid', 7, '--start', 0.4, 0.7, '--out', out)
    assert code == 0, stderr
    assert stdout.strip() == str(out) and out.read_bytes()[:4] == b'\x89PNG'
    balanced, full = figures[0].axes[:2]
    assert 'absolute' in balanced.get_ylabel() and 'R_d' in full.get_title()
    assert 'varphi_1^0$ = 0.7 rad' in full.get_title()      # phi2 - phi1 = q2 at the start
    assert full.get_xlabel() == balanced.get_xlabel()
    mesh, = [c for c in full.collections if isinstance(c, QuadMesh)]
    corners = mesh.get_coordinates()
    centres = (corners[:-1, :-1] + corners[1:, 1:]) / 2
    codes = np.asarray(mesh.get_array()).reshape(centres.shape[:2])
    assert codes.shape == (7, 7)
    # the cells are the grid's verdicts (0 in R_d(M*), 1 a limit broken, 2 no relay found)
    grid = domain_grid(CASE_A, d, centres[0, :, 0].tolist(), centres[:, 0, 1].tolist(), start)
    np.testing.assert_array_equal(codes, np.where(grid['in_domain'], 0,
                                                  np.where(grid['exists'], 1, 2)))
    # and each target's alone, in R_d(M*) or not (Newton from a neighbour's relay may find
    # one where the continuation alone does not: both are outside)
    differs = 0
    for row in range(7):
        for column in range(7):
            target = tuple(float(v) + s for v, s in zip(centres[row, column], start))
            alone = relay_full(CASE_A, d, target, start)
            assert (codes[row, column] == 0) == alone.in_domain, (target, alone)
            differs += alone.in_domain != verdict(CASE_A, start, target).reachable
    # both verdicts occur, and the full model's differ from R(M*) somewhere
    assert {0, 1} <= set(codes.ravel().tolist()) and differs > 0


def test_domain_draws_r_d_beside_r_when_the_file_has_a_com_offset(tmp_path, capsys):
    from matplotlib.figure import Figure
    figures = []
    save = Figure.savefig

    def keep(figure, *args, **kwargs):
        figures.append(figure)
        return save(figure, *args, **kwargs)
    text = CASE_A_FILE.read_text()
    assert 'com_offset: 0.0' in text
    params = tmp_path / 'offset.yaml'
    params.write_text(text.replace('com_offset: 0.0', 'com_offset: 0.3'))
    out = tmp_path / 'full.png'
    with pytest.MonkeyPatch.context() as patch:
        patch.setattr(Figure, 'savefig', keep)
        code, _, stderr = call(capsys, 'domain', '--params', params, '--grid', 2, '--out', out)
    assert code == 0, stderr
    titles = [axes.get_title() for axes in figures[0].axes]
    assert any('R_d' in title for title in titles)
    # and --com-offset 0 draws R(M*) alone, whatever the file says
    figures.clear()
    with pytest.MonkeyPatch.context() as patch:
        patch.setattr(Figure, 'savefig', keep)
        code, _, stderr = call(capsys, 'domain', '--params', params, '--com-offset', 0,
                               '--out', out)
    assert code == 0, stderr
    assert not any('R_d' in axes.get_title() for axes in figures[0].axes)


# -- errors: one line on stderr, exit code 2, nothing on stdout ----------------

def garbage_file(tmp_path):
    data = random.Random(7).randbytes(300)
    with pytest.raises(UnicodeDecodeError):
        data.decode('utf-8')
    path = tmp_path / 'garbage'
    path.write_bytes(data)
    return path


@pytest.mark.parametrize('case, message', [
    ('params_garbage', 'not UTF-8'),
    ('params_bad_date', 'month must be in 1..12'),
    ('params_invalid', 'max_torque2 must be finite and positive'),
    ('params_bad_yaml', 'not valid YAML'),
    ('params_misspelt', 'unknown parameter joint2_angel (did you mean joint2_angle?) in '
                        'section /** of'),
    ('params_wrong_node', 'unknown parameter publish_rate (a parameter of simulator, not of '
                          'reach_server) in section reach_server of'),
    ('stop_misspelt', 'unknown parameter joint2_angel'),
    ('domain_misspelt', 'unknown parameter joint2_angel'),
    ('plot_no_directory', 'cannot write /nonexistent/x.png'),
    ('plot_unknown_format', "unknown picture format 'xyz'"),
    ('domain_no_directory', 'cannot write /nonexistent/x.png'),
    ('domain_unknown_format', "unknown picture format 'xyz'"),
    ('domain_no_extension', 'no file extension'),
    ('domain_com_offset_nan', 'com_offset must be finite'),
    ('domain_com_offset_too_far', 'I2 - m2 d^2 must be positive'),
    ('domain_start_not_finite', 'start'),
    ('batch_garbage', 'is not UTF-8 text (byte'),
    ('batch_missing', 'cannot read'),
    ('batch_no_columns', 'missing start1'),
    ('batch_empty', 'missing start1'),
    ('batch_some_columns', 'missing start2,target2'),
    ('batch_twice', 'column target1 appears twice'),
    ('target_not_finite', 'finite'),
])
def test_errors_are_one_line_with_exit_code_2(tmp_path, capsys, case, message):
    def csv_file(text):
        path = tmp_path / f'batch{len(text)}.csv'
        path.write_text(text)
        return path
    params = tmp_path / 'p.yaml'
    good = CASE_A_FILE.read_text()
    params.write_text({
        'params_bad_date': good.replace('link_length: 1.0', 'link_length: 2001-13-45'),
        'params_invalid': good.replace('max_torque2: 1.0', 'max_torque2: 0.0'),
        'params_bad_yaml': good + '\n  - [unclosed\n',
        'params_wrong_node': good + 'reach_server:\n  ros__parameters:\n    publish_rate: 5\n',
    }.get(case, good.replace('joint2_angle:', 'joint2_angel:') if 'misspelt' in case
          else good))
    if case == 'params_garbage':
        params = garbage_file(tmp_path)
    args = {
        'plot_no_directory': ('plan', '--params', params, '2', '-2', '--plot',
                              '/nonexistent/x.png'),
        'plot_unknown_format': ('plan', '--params', params, '2', '-2', '--plot',
                                tmp_path / 'x.xyz'),
        'domain_no_directory': ('domain', '--params', params, '--out', '/nonexistent/x.png'),
        'domain_unknown_format': ('domain', '--params', params, '--out', tmp_path / 'x.xyz'),
        'domain_no_extension': ('domain', '--params', params, '--out', tmp_path / 'x'),
        'domain_com_offset_nan': ('domain', '--params', params, '--out', tmp_path / 'x.png',
                                  '--com-offset', 'nan'),
        'domain_com_offset_too_far': ('domain', '--params', params, '--out',
                                      tmp_path / 'x.png', '--com-offset', '-0.6'),
        'domain_start_not_finite': ('domain', '--params', params, '--out', tmp_path / 'x.png',
                                    '--com-offset', '0.1', '--start', 'inf', '0'),
        'batch_garbage': ('plan', '--params', params, '--batch', garbage_file(tmp_path)),
        'batch_missing': ('plan', '--params', params, '--batch', '/nonexistent/x.csv'),
        'batch_no_columns': ('plan', '--params', params, '--batch', csv_file('a,b\n1,2\n')),
        'batch_empty': ('plan', '--params', params, '--batch', csv_file('')),
        'batch_some_columns': ('plan', '--params', params, '--batch',
                               csv_file('start1,target1\n1,2\n')),
        'batch_twice': ('plan', '--params', params, '--batch',
                        csv_file(HEADER + ',target1\n0,0,1,1,1\n')),
        'target_not_finite': ('plan', '--params', params, 'nan', '1'),
        'stop_misspelt': ('stop', '--params', params, '--start', '0', '0', '--start-velocity',
                          '0.1', '0'),
        'domain_misspelt': ('domain', '--params', params, '--out', tmp_path / 'x.png'),
    }.get(case, ('plan', '--params', params, '0.5', '0.5'))
    code, out, err = call(capsys, *args)
    assert code == 2
    assert out == ''
    assert err.count('\n') == 1 and err.startswith('twolink_reach: '), err
    assert message in err
    assert not list(tmp_path.glob('x.*'))


@pytest.mark.parametrize('args, message', [
    (('plan', '--params', CASE_A_FILE, '1', '1', '--batch', 'x.csv'),
     'give either a target or --batch'),
    (('plan', '--params', CASE_A_FILE, '--batch', 'x.csv', '--plot', 'x.png'), '--plot draws'),
    (('plan', '--params', CASE_A_FILE, '--batch', 'x.csv', '--jobs', '0'), '--jobs must be'),
    (('plan', '--params', CASE_A_FILE, '1'), 'plan needs a target'),
    (('plan', '--params', CASE_A_FILE, '1', '1', '--format', 'csv'), '--format csv is for'),
    (('stop', '--params', CASE_A_FILE, '--start', '0', '0', '--start-velocity', '0', '0',
      '--ros-args', '-r', '__ns:=/x'), '--ros-args goes with send only'),
    (('send', '1', '1', '--timeout', '0'), '--timeout must be positive'),
    (('domain', '--params', CASE_A_FILE, '--out', 'x.png', '--grid', '9'),
     '--grid goes with a com_offset'),
    (('domain', '--params', CASE_A_FILE, '--out', 'x.png', '--start', '0', '1'),
     '--start goes with a com_offset'),
    (('domain', '--params', CASE_A_FILE, '--out', 'x.png', '--com-offset', '0.1', '--grid',
      '1'), '--grid must be at least 2'),
])
def test_errors_found_after_parsing_print_the_subcommand_s_usage(capsys, args, message):
    """Not the top-level usage (twolink_reach [-h] {plan,...}), which does not show the option."""
    with pytest.raises(SystemExit) as stop:
        main([str(a) for a in args])
    err = capsys.readouterr().err
    assert stop.value.code == 2
    assert err.startswith(f'usage: twolink_reach {args[0]} '), err
    assert f'\ntwolink_reach {args[0]}: error: {message}' in err, err


# -- batches -----------------------------------------------------------------

def test_batch_keeps_order_and_reports_bad_rows(tmp_path, capsys):
    rows = [HEADER, '0,0,0.5,0.3', '0,0,abc,1', '1,1,1.2,0.9', '', '0,0,nan,0', '0,0,1',
            '0,0,5,5', '0,0,1e16,0', '0,inf,1,1']
    path = tmp_path / 'targets.csv'
    path.write_text('\n'.join(rows) + '\n')
    code, out, err = call(capsys, 'plan', '--params', CASE_A_FILE, '--batch', path)
    assert code == 0 and err == ''
    records = [json.loads(line) for line in out.splitlines()]
    # each row is numbered by its line, as a user counts them: the header is line 1, and
    # the blank line 6 is no row but still a line (once rows after it were renumbered)
    assert [r['row'] for r in records] == [2, 3, 4, 6, 7, 8, 9, 10]
    assert [rows[r['row'] - 1] for r in records] == [row for row in rows[1:] if row]
    assert records[0] == expected_record((0, 0), (0.5, 0.3), 2)
    assert records[1]['error'] == "target1 is not a number: 'abc'"
    assert records[2] == expected_record((1, 1), (1.2, 0.9), 4)
    assert records[5] == expected_record((0, 0), (5, 5), 8)
    # what cannot be planned is named by its column, as in the file
    assert records[3]['error'] == 'target1 must be finite, got nan'
    assert records[6]['error'] == \
        'target1 = 1e+16 rad is beyond the 1e+15 rad this planner accepts'
    assert records[7]['error'] == 'start2 must be finite, got inf'
    for record in (records[3], records[6], records[7]):
        assert record['accepted'] is False and record['reachable'] is None
    assert 'columns' in records[4]['error']


@pytest.mark.parametrize('gamma', (0, 1))
def test_batch_json_lines_are_the_single_target_records(tmp_path, capsys, gamma):
    start, target = random_rows(150, 2 + gamma)
    start[:5] = 0.0
    target[:5] = [[0.0, 0.0], [0.3, -0.3 * CASE_A.J / (CASE_A.I2 * (CASE_A.M + 1))],
                  [0.4, 0.4 * CASE_A.J / (CASE_A.I2 * (CASE_A.M - 1))], [3.0, 3.0],
                  [-2.0, 14.0]]
    path = write_rows(tmp_path / 'rows.csv', start, target)
    code, out, err = call(capsys, 'plan', '--params', CASE_A_FILE, '--batch', path,
                          '--gamma', gamma)
    assert code == 0 and err == ''
    lines = out.splitlines()
    assert len(lines) == len(target)
    plans = set()
    for i, line in enumerate(lines):
        record = json.loads(line)
        assert record == expected_record(start[i], target[i], i + 2, gamma)
        assert list(record) == list(expected_record(start[i], target[i], i + 2, gamma))
        plans.add((record['plan'], record['min_time_attainable'], record['region']))
    # rows in R(M*), outside it with T* attainable and not, on every region
    assert {p[:2] for p in plans} == {('relay', True), ('velocity_limited', True),
                                      ('velocity_limited', False)}
    assert {p[2] for p in plans} == {'Phi0', 'Phi1', 'Phi2'}


def test_batch_csv_has_the_single_target_values(tmp_path, capsys):
    start, target = random_rows(300, 4)
    path = write_rows(tmp_path / 'rows.csv', start, target)
    with path.open('a') as stream:
        stream.write('0,0,x,1\n')
    code, out, err = call(capsys, 'plan', '--params', CASE_A_FILE, '--batch', path,
                          '--format', 'csv')
    assert code == 0 and err == ''
    table = list(csv.DictReader(io.StringIO(out)))
    assert list(table[0]) == list(CSV_COLUMNS)
    assert len(table) == len(target) + 1
    for i, row in enumerate(table[:-1]):
        record = expected_record(start[i], target[i], i + 2)
        assert row['row'] == str(i + 2) and row['error'] == ''
        for name in ('reachable', 'min_time_attainable'):
            assert row[name] == json.dumps(record[name])
        for name in ('region', 'plan'):
            assert row[name] == record[name]
        assert row['alpha'] == str(record['alpha'])
        assert row['k'] == ('' if record['k'] is None else str(record['k']))
        assert row['violated'] == ';'.join(record['violated'])
        assert float(row['T']) == record['T']
        assert [float(row['peak_velocity1']), float(row['peak_velocity2'])] == \
            record['peak_velocity']
        assert float(row['time_optimal_T']) == pytest.approx(record['time_optimal_T'],
                                                             rel=1e-9)
        if record['min_time_attainable']:
            assert row['time_optimal_T'] == row['T']
    assert table[-1]['row'] == str(len(target) + 2)
    assert table[-1]['error'] == "target1 is not a number: 'x'"
    assert all(table[-1][name] == '' for name in CSV_COLUMNS[2:])


def test_bom_quotes_and_extra_columns(tmp_path, capsys):
    start, target = random_rows(40, 5)
    plain = write_rows(tmp_path / 'plain.csv', start, target)
    code, reference, err = call(capsys, 'plan', '--params', CASE_A_FILE, '--batch', plain)
    assert code == 0 and err == ''
    # a UTF-8 BOM (Excel), Windows line ends, extra columns before and after, quotes
    lines = ['note,' + HEADER + ',"weight, kg"'] + [
        f'"a, ""b""",{s[0]!r},"{s[1]!r}",{t[0]!r},{t[1]!r},1'
        for s, t in zip(start.tolist(), target.tolist())]
    messy = tmp_path / 'messy.csv'
    messy.write_bytes(b'\xef\xbb\xbf' + '\r\n'.join(lines).encode() + b'\r\n')
    code, out, err = call(capsys, 'plan', '--params', CASE_A_FILE, '--batch', messy)
    assert code == 0 and out == reference
    assert err == f'twolink_reach: {messy}: ignoring column(s) note, weight, kg\n'
    # without quotes numpy reads the rows; extra columns are said once, not per chunk
    unquoted = tmp_path / 'unquoted.csv'
    unquoted.write_bytes(b'\xef\xbb\xbf' + '\r\n'.join(
        [HEADER + ',note'] + [f'{s[0]!r},{s[1]!r},{t[0]!r},{t[1]!r},x' for s, t in
                              zip(start.tolist(), target.tolist())]).encode() + b'\r\n')
    text = io.StringIO()
    run_batch(CASE_A, str(unquoted), out=text, chunk_rows=7)
    assert text.getvalue() == reference
    assert capsys.readouterr().err == f'twolink_reach: {unquoted}: ignoring column(s) note\n'


def test_start_velocity_columns(tmp_path, capsys):
    header = HEADER + ',start_velocity1,start_velocity2'
    rows = [header, '0,0,0.5,0.3,0,0', '0,0,3,3,0.0,-0', '0,0,0.5,0.3,0.1,0',
            f'0,0,0.5,0.3,0,{CASE_A.max_velocity2 * 1.01!r}', '0,0,0.5,0.3,nan,0',
            '0,0,0.5,0.3,0', '0,0,0.5,0.3,fast,0']
    path = tmp_path / 'moving.csv'
    path.write_text('\n'.join(rows) + '\n')
    code, out, err = call(capsys, 'plan', '--params', CASE_A_FILE, '--batch', path)
    assert code == 0 and err == ''
    records = [json.loads(line) for line in out.splitlines()]
    assert records[0] == expected_record((0, 0), (0.5, 0.3), 2)
    assert records[1] == expected_record((0, 0), (3, 3), 3)
    moving = plan_goal(CASE_A, (0, 0), (0.5, 0.3), start_velocity=(0.1, 0.0))
    assert records[2] == dict(moving.record('absolute').to_dict(), row=4)
    assert records[2]['plan'] == 'moving_start' and records[2]['reachable'] is None
    assert records[3]['error'].startswith('start_velocity2: ') and \
        'beyond the limit a2' in records[3]['error']
    assert records[4]['error'] == 'start_velocity1 must be finite, got nan'
    assert records[5]['error'] == 'row has fewer columns than the header'
    assert records[6]['error'] == "start_velocity1 is not a number: 'fast'"
    assert [r['row'] for r in records] == list(range(2, 9))


def test_worker_processes_write_what_one_process_writes(tmp_path, capsys):
    start, target = random_rows(500, 6)
    path = write_rows(tmp_path / 'rows.csv', start, target)
    with path.open('a') as stream:
        stream.write('0,0,1\n\n0,0,0.2,0.1\n')
    for output_format in ('json', 'csv'):
        outputs = []
        for jobs, chunk_rows in ((1, None), (1, 37), (2, 37)):
            text = io.StringIO()
            run_batch(CASE_A, str(path), output_format, jobs=jobs, out=text,
                      chunk_rows=chunk_rows)
            outputs.append(text.getvalue())
        assert outputs[0] == outputs[1] == outputs[2]
        assert outputs[0].count('\n') == 502 + (output_format == 'csv')
    assert capsys.readouterr().err == ''


class Terminal(io.StringIO):
    """A stderr that says it is a terminal."""

    def isatty(self):
        return True


def test_progress_only_on_a_terminal_and_after_a_delay(tmp_path):
    start, target = random_rows(300, 7, spread=(-3.0, -2.0))
    path = write_rows(tmp_path / 'rows.csv', start, target)
    shown = Terminal()
    run_batch(CASE_A, str(path), 'csv', out=io.StringIO(), chunk_rows=50,
              progress=progress_line(300, shown, delay=0.0, interval=0.0))
    lines = shown.getvalue().split('\r')
    assert any(line.startswith('twolink_reach:') and '300/300' in line for line in lines)
    assert lines[-1].strip() == ''                      # erased at the end
    for stream, delay in ((Terminal(), 60.0), (io.StringIO(), 0.0)):
        run_batch(CASE_A, str(path), 'csv', out=io.StringIO(), chunk_rows=50,
                  progress=progress_line(300, stream, delay=delay, interval=0.0))
        assert stream.getvalue() == ''


CELLS = st.one_of(st.floats(allow_nan=True, allow_infinity=True).map(repr),
                  st.text(alphabet='0123456789.-eE,"x \t_', max_size=8), st.just(''),
                  st.sampled_from(['inf', '-nan', ' 1', '1_0', '١', '1e400', '+.5']))


@settings(max_examples=200, deadline=None)
@given(rows=st.lists(st.lists(CELLS, min_size=0, max_size=6), max_size=8))
def test_batch_rows_never_crash_the_batch(rows):
    text = HEADER + '\n' + '\n'.join(','.join(r) for r in rows) + '\n'
    records = list(batch_records(CASE_A, io.StringIO(text)))
    # one record per data row the CSV reader sees, each a verdict or an error
    assert len(records) == sum(1 for r in csv.reader(io.StringIO(text, newline='')) if r) - 1
    numbers = [record['row'] for record in records]
    assert numbers == sorted(set(numbers)) and all(2 <= n <= len(rows) + 1 for n in numbers)
    if '"' not in text:                 # one line per row: the row is its line
        assert numbers == [n for n, line in enumerate(text.split('\n'), 1) if line][1:]
    for record in records:
        assert (record['error'] is None) == (record['reachable'] is not None)


@settings(max_examples=150, deadline=None)
@given(rows=st.lists(st.lists(CELLS.filter(lambda c: ',' not in c and '"' not in c),
                              min_size=3, max_size=6).map(','.join).filter(bool),
                     min_size=1, max_size=6))
def test_numpy_reads_a_chunk_as_python_reads_it(rows):
    # loadtxt either refuses the chunk or reads exactly what float() reads
    table = BatchTable(HEADER + ',x\n' + '\n'.join(rows), 'rows')
    numbers = list(range(2, len(rows) + 2))
    fast = table._loadtxt(numbers, rows)
    slow = table._rows(numbers, [row.split(',') for row in rows])
    if fast is not None:
        assert slow.errors == {}
        np.testing.assert_array_equal(fast.values, slow.values)
    assert list(table.tasks(100)) == [(0, len(rows))]


def test_no_traceback_for_a_row_of_every_kind():
    # extreme and odd rows are error records or verdicts, never an exception
    text = '\n'.join([HEADER, '0,0,1e15,-1e15', '0,0,5e-324,0', '-1e15,1e15,1e15,-1e15',
                      '0,0,1e-300,1e-300', '"0","0","1","1"', '0,0,"1,5",1']) + '\n'
    records = list(batch_records(CASE_A, io.StringIO(text)))
    assert [r['row'] for r in records] == [2, 3, 4, 5, 6, 7]
    assert records[4] == expected_record((0, 0), (1, 1), 6)
    assert records[5]['error'] == "target1 is not a number: '1,5'"
    for record, (s, t) in zip(records[:4], [((0, 0), (1e15, -1e15)), ((0, 0), (5e-324, 0)),
                                            ((-1e15, 1e15), (1e15, -1e15)),
                                            ((0, 0), (1e-300, 1e-300))]):
        assert record['error'] is None
        assert record['time_optimal_T'] == pytest.approx(
            plan_goal(CASE_A, s, t).record().time_optimal_T, rel=1e-9)


def test_a_moving_start_and_the_stop_from_the_command_line(capsys):
    code, out, err = call(capsys, 'plan', '--params', CASE_A_FILE, '0.5', '0.3',
                          '--start-velocity', '0.1', '-0.2')
    assert code == 0, err
    record = json.loads(out)
    assert record['plan'] == 'moving_start' and record['start_velocity'] == [0.1, -0.2]
    paper_fields = ('reachable', 'region', 'alpha', 'k', 'switching_times', 'peak_velocity')
    assert all(record[name] is None for name in paper_fields)
    assert record['T'] == record['T_unconstrained'] <= record['time_optimal_T']
    assert record['segments'][0][0] == 0.0
    code, out, err = call(capsys, 'stop', '--params', CASE_A_FILE, '--start', '0.2', '0.1',
                          '--start-velocity', '0.1', '-0.2')
    assert code == 0, err
    stop = json.loads(out)
    # braking along a straight line in the velocity plane: the arm ends at v0 T / 2
    T = stop['time_optimal_T']
    assert stop['plan'] == 'stop' and stop['target'] == pytest.approx(
        [0.2 + 0.1 * T / 2, 0.1 - 0.2 * T / 2], abs=1e-12)
    code, out, err = call(capsys, 'stop', '--params', CASE_A_FILE, '--start', '0', '0',
                          '--start-velocity', '5', '0')
    assert code == 2 and 'beyond the limit' in err and len(err.splitlines()) == 1


def test_the_joint2_angle_of_the_parameter_file_is_the_convention_of_the_numbers(
        tmp_path, capsys):
    relative = tmp_path / 'relative.yaml'
    relative.write_text(CASE_A_FILE.read_text().replace('joint2_angle: absolute',
                                                        'joint2_angle: relative'))
    # the same physical target: phi = (0.5, 0.8) is q = (0.5, 0.3)
    _, out, _ = call(capsys, 'plan', '--params', CASE_A_FILE, '0.5', '0.8')
    _, out_relative, _ = call(capsys, 'plan', '--params', relative, '0.5', '0.3')
    a, r = json.loads(out), json.loads(out_relative)
    assert (a['region'], a['T'], a['segments']) == (r['region'], r['T'], r['segments'])
    assert r['target'] == [0.5, 0.3] and r['joint2_angle'] == 'relative'
    path = tmp_path / 'rows.csv'
    path.write_text(HEADER + '\n0,0,0.5,0.3\n')
    _, out_batch, _ = call(capsys, 'plan', '--params', relative, '--batch', path)
    assert json.loads(out_batch) == dict(r, row=2)


def _both_formats(capsys, path):
    """Return the JSON records and the CSV rows of one batch file, by row."""
    outputs = []
    for output_format in ('json', 'csv'):
        code, out, err = call(capsys, 'plan', '--params', CASE_A_FILE, '--batch', path,
                              '--format', output_format, '--jobs', '1')
        assert code == 0 and err == ''
        outputs.append(out)
    records = [json.loads(line) for line in outputs[0].splitlines()]
    return records, list(csv.DictReader(io.StringIO(outputs[1])))


def _numbers_differ(records, table):
    """Return (row, field, JSON, CSV) where the two formats print a row's times differently."""
    differ = []
    for record, row in zip(records, table):
        for name in ('T', 'time_optimal_T', 'min_time_attainable'):
            value = record[name]
            text = ('true' if value else 'false') if isinstance(value, bool) else repr(value)
            if text != row[name]:
                differ.append((record['row'], name, value, row[name]))
    return differ


def test_json_and_csv_print_the_same_time_on_a_face(tmp_path, capsys):
    # far targets, where one velocity limit binds all along (a face of the reachable
    # set): (0, 0) -> (1e6, 1e6) printed time_optimal_T 3162279.065625117 in JSON and
    # 3162279.0656251176 in CSV
    far = [(1e6, 1e6), (1e6, 0.0), (0.0, 1e6), (-3e5, 1e6), (2e4, -7e4), (-55.5, -1.0)]
    path = tmp_path / 'far.csv'
    path.write_text(HEADER + '\n' + ''.join(f'0,0,{a!r},{b!r}\n' for a, b in far))
    records, table = _both_formats(capsys, path)
    assert len(records) == len(table) == len(far)
    assert _numbers_differ(records, table) == []


def test_json_and_csv_print_the_same_time_everywhere(tmp_path, capsys):
    # on faces, on arcs and where T* is attainable (issue 20 point 7): both formats take
    # T_v from the one planner, core/minimum_time.py
    start, target = random_rows(400, 11)
    records, table = _both_formats(capsys, write_rows(tmp_path / 'rows.csv', start, target))
    assert len(records) == len(table) == 400
    kinds = {(r['plan'], r['min_time_attainable']) for r in records}
    assert kinds == {('relay', True), ('velocity_limited', True), ('velocity_limited', False)}
    assert _numbers_differ(records, table) == []


@pytest.mark.parametrize('name', sorted(ALL))
def test_csv_lines_print_the_json_lines_times_for_every_arm(name):
    # M = 2 (the paper's), 0.67 and 3.9: where M is not a power of two the planner's T
    # can be T* to rounding but not T* itself, and it may then take the relay (T*)
    p = ALL[name]
    start, target = random_rows(300, 12)
    box = domain_box(p) / domain_box(CASE_A)
    text = '\n'.join([HEADER] + [f'{a!r},{b!r},{c!r},{d!r}' for (a, b), (c, d) in
                                 zip(start.tolist(), (start + (target - start) * box).tolist())])
    table = BatchTable(text + '\n', 'rows')
    task = next(iter(table.tasks(1000)))
    records = [json.loads(line) for line in json_lines(p, table.rows(task))]
    rows = list(csv.DictReader(io.StringIO('\n'.join([','.join(CSV_COLUMNS)]
                                                     + csv_lines(p, table.rows(task))))))
    assert len(records) == len(rows) == 300
    assert not all(r['min_time_attainable'] for r in records)
    assert _numbers_differ(records, rows) == []


@pytest.mark.parametrize('target, message', [
    (('nan', '0.2'), 'target[0] must be finite, got nan'),
    (('0.8', 'inf'), 'target[1] must be finite, got inf'),
    (('1e300', '0.2'), 'target[0] = 1e+300 rad is beyond the 1e+15 rad this planner accepts')])
def test_send_checks_its_target_at_once_as_plan_does(capsys, target, message):
    # the same check and words as plan's, before any ROS: an invalid ROS_DOMAIN_ID would
    # stop rclpy at once, and the process never gets there
    code, out, err = call(capsys, 'plan', '--params', CASE_A_FILE, *target)
    assert (code, out, err) == (2, '', f'twolink_reach: {message}\n')
    code, out, err = call(capsys, 'send', *target)
    assert (code, out, err) == (2, '', f'twolink_reach: {message}\n')
    done = subprocess.run([str(EXE), 'send', *target, '--wait', 'recorded'],
                          capture_output=True, text=True, timeout=60,
                          env=dict(os.environ, ROS_DOMAIN_ID='not a number'))
    assert (done.returncode, done.stdout, done.stderr) == (2, '', f'twolink_reach: {message}\n')

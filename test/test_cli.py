"""The twolink_reach command line, run as a real process."""

import io
import json
from pathlib import Path
import subprocess
import sys

from hypothesis import given, settings, strategies as st
from parameter_sets import CASE_A
import pytest

from twolink_reach_ros.cli import batch_records
from twolink_reach_ros.domain import verdict

ROOT = Path(__file__).resolve().parents[1]
CASE_A_FILE = ROOT / 'config' / 'paper_case_a.yaml'
EXE = Path(sys.executable).with_name('twolink_reach')
FIELDS = {'reachable', 'region', 'T', 'switching_times', 'peak_velocity', 'violated',
          'time_optimal_T', 'min_time_attainable', 'plan', 'switching_count'}


def run(*args, stdin=None):
    return subprocess.run([str(EXE), *map(str, args)], capture_output=True, text=True,
                          input=stdin, timeout=60)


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


def test_batch_keeps_order_and_reports_bad_rows(tmp_path):
    rows = ['start1,start2,target1,target2', '0,0,0.5,0.3', '0,0,abc,1', '1,1,1.2,0.9',
            '0,0,nan,0', '0,0,1', '0,0,5,5']
    path = tmp_path / 'targets.csv'
    path.write_text('\n'.join(rows) + '\n')
    done = run('plan', '--params', CASE_A_FILE, '--batch', path)
    assert done.returncode == 0, done.stderr
    records = [json.loads(line) for line in done.stdout.splitlines()]
    assert [r['row'] for r in records] == [1, 2, 3, 4, 5, 6]
    assert records[0]['error'] is None and records[0]['reachable'] is True
    assert 'target1' in records[1]['error']
    assert records[2]['target'] == [1.2, 0.9]
    assert 'finite' in records[3]['error']
    assert 'columns' in records[4]['error']
    assert records[5]['reachable'] is False


def test_batch_from_stdin():
    done = run('plan', '--params', CASE_A_FILE, '--batch', '-',
               stdin='start1,start2,target1,target2\n0,0,0.1,0.1\n')
    assert json.loads(done.stdout)['reachable'] is True


@pytest.mark.parametrize('text, message', [
    ('a,b\n1,2\n', 'missing start1'),
    ('', 'missing start1'),
])
def test_unusable_batch_is_an_error(tmp_path, text, message):
    path = tmp_path / 'bad.csv'
    path.write_text(text)
    done = run('plan', '--params', CASE_A_FILE, '--batch', path)
    assert done.returncode != 0 and message in done.stderr


def test_missing_batch_file():
    done = run('plan', '--params', CASE_A_FILE, '--batch', '/nonexistent/x.csv')
    assert done.returncode != 0 and 'cannot read' in done.stderr


def test_invalid_parameter_file_is_a_clear_error(tmp_path):
    path = tmp_path / 'p.yaml'
    path.write_text(CASE_A_FILE.read_text().replace('max_torque2: 1.0', 'max_torque2: 0.0'))
    done = run('plan', '--params', path, '1', '1')
    assert done.returncode == 2
    assert 'max_torque2 must be finite and positive' in done.stderr
    assert 'Traceback' not in done.stderr


def test_non_finite_target_is_an_error():
    done = run('plan', '--params', CASE_A_FILE, 'nan', '1')
    assert done.returncode == 2 and 'finite' in done.stderr


def test_plot_of_one_motion(tmp_path):
    out = tmp_path / 'motion.png'
    done = run('plan', '--params', CASE_A_FILE, '2', '-2', '--plot', out)
    assert done.returncode == 0, done.stderr
    record = json.loads(done.stdout)
    assert record['plan'] == 'velocity_limited' and record['time_optimal_T'] > record['T']
    assert out.read_bytes()[:4] == b'\x89PNG'


def test_domain_picture(tmp_path):
    out = tmp_path / 'domain.png'
    done = run('domain', '--params', CASE_A_FILE, '--out', out)
    assert done.returncode == 0, done.stderr
    assert out.read_bytes()[:8] == b'\x89PNG\r\n\x1a\n'


CELLS = st.one_of(st.floats(allow_nan=True, allow_infinity=True).map(repr),
                  st.text(alphabet='0123456789.-eE,"x ', max_size=8), st.just(''))


@settings(max_examples=200, deadline=None)
@given(rows=st.lists(st.lists(CELLS, min_size=0, max_size=6), max_size=8))
def test_batch_rows_never_crash_the_batch(rows):
    text = 'start1,start2,target1,target2\n' + '\n'.join(','.join(r) for r in rows) + '\n'
    records = list(batch_records(CASE_A, io.StringIO(text)))
    # one record per data row the CSV reader sees, each a verdict or an error
    for number, record in enumerate(records, start=1):
        assert record['row'] == number
        assert (record['error'] is None) == (record['reachable'] is not None)

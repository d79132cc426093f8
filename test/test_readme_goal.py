"""
The README's "Send a goal" block, run as it is written, twice in one directory.

The lines between ``<!-- goal:begin -->`` and ``<!-- goal:end -->`` run
verbatim in bash, twice in one shell (as a user pastes them twice into a
terminal: job control on), in a temporary directory that holds the clone's
``.venv`` and ``config``, in the test's own ROS_DOMAIN_ID (the block keeps
a domain that is set). Real nodes, a real recorder: each round's ``send``
must print its verdict, result and run file, and each round's ``replay
--summary`` must show that round's run, complete.
"""

import json
import os
from pathlib import Path
import signal
import subprocess
import sys

import pytest
from ros_harness import ROOT, run_problems
from test_colcon import readme_commands

pytestmark = pytest.mark.ros

VENV = Path(sys.executable).parent.parent


def end_session(session):
    """SIGKILL every process left in a session (the shell's background jobs, own groups)."""
    for stat in Path('/proc').glob('[0-9]*/stat'):
        try:
            fields = stat.read_text().rpartition(')')[2].split()
        except OSError:
            continue
        if int(fields[3]) == session:               # field 6 of proc(5): the session id
            try:
                os.kill(int(stat.parent.name), signal.SIGKILL)
            except OSError:
                pass


def rounds_of(output):
    """Split the block's output into rounds: ([JSON lines], {summary field: value})."""
    rounds = []
    for line in output.splitlines():
        if line.startswith('{'):
            if not rounds or rounds[-1][1]:
                rounds.append(([], {}))
            rounds[-1][0].append(json.loads(line))
        elif ':' in line and rounds:
            key, _, value = line.partition(':')
            rounds[-1][1].setdefault(key.strip(), value.strip())
    return rounds


def test_the_readme_goal_block_runs_as_written_twice_in_one_directory(tmp_path):
    block = readme_commands('goal')
    assert any('--wait recorded' in line for line in block)
    (tmp_path / '.venv').symlink_to(VENV)
    (tmp_path / 'config').symlink_to(ROOT / 'config')
    script = '\n'.join(['set -m', *block, *block]) + '\n'
    shell = subprocess.Popen(['bash', '-c', script], cwd=tmp_path, stdout=subprocess.PIPE,
                             stderr=subprocess.PIPE, text=True, start_new_session=True)
    try:
        stdout, stderr = shell.communicate(timeout=240)
    finally:
        end_session(shell.pid)          # the nodes of a round that did not end, if any
    done = subprocess.CompletedProcess(shell.args, shell.returncode, stdout, stderr)
    assert done.returncode == 0, (done.stdout, done.stderr[-4000:])
    assert 'Traceback' not in done.stderr and 'still being written' not in done.stderr
    rounds = rounds_of(done.stdout)
    assert len(rounds) == 2, done.stdout
    ids = []
    for (verdict, result, recorded), summary in rounds:
        goal_id = verdict['goal_id']
        ids.append(goal_id)
        assert verdict['accepted'] and result['outcome'] == 'succeeded'
        assert result['goal_id'] == recorded['goal_id'] == summary['goal id'] == goal_id
        assert (recorded['kind'], recorded['error'], recorded['outcome']) == (
            'goal', None, 'succeeded')
        path = Path(recorded['path'])
        assert path == (tmp_path / summary['file']).absolute() and path.parent == (
            tmp_path / 'runs')
        assert summary['outcome'] == 'succeeded'
        assert run_problems(path)[0] == []
    assert ids[0] != ids[1]
    files = sorted(p.name for p in (tmp_path / 'runs').glob('*_goal-*.mcap'))
    assert len(files) == 2 and all(any(name.endswith(f'_goal-{i}.mcap') for name in files)
                                   for i in ids)

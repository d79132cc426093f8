"""
``twolink_reach send`` from fresh processes: no recorder, a timeout too short, Ctrl-C.

A reach_server and a simulator at real time (a motion of 5.3 s, so that a
send waits for its result long enough to be interrupted there), no
recorder. Every send is a new process, as a user starts it; Ctrl-C is
SIGINT, sent at moments spread over its life (loading, rclpy's start,
discovery, the wait for the result), also to a process that inherited
SIGINT as ignored (``trap '' INT`` in the shell that starts it).
"""

import json
from pathlib import Path
import random
import signal
import subprocess
import time

import pytest
from ros_harness import BIN, node_command, NodeProcess, ROOT, running_system

from twolink_reach_ros.ros import ros_common

pytestmark = pytest.mark.ros

PARAMS = ROOT / 'config' / 'params.yaml'
#: When SIGINT comes, in seconds after the tool's code started to run (Python's own start
#: comes before, a fifth of a second: a SIGINT then is Python's, outside the tool): the
#: tool's loading, rclpy's start, discovery (a new client needs 1.5 s at least), later.
MOMENTS = (0.0, 0.2, 0.5, 1.0, 1.5, 2.5)


@pytest.fixture(scope='module')
def system():
    with running_system('send_test', simulator_args=('real_time_factor:=1.0',),
                        params_file=PARAMS) as listener:
        yield listener


def send(*args, timeout=60):
    """Run ``twolink_reach send ARGS`` to the end; return (exit code, stdout, stderr, s)."""
    start = time.monotonic()
    done = subprocess.run([str(BIN / 'twolink_reach'), 'send', *map(str, args),
                           '--params', str(PARAMS)],
                          capture_output=True, text=True, timeout=timeout)
    return done.returncode, done.stdout, done.stderr, time.monotonic() - start


def test_no_recorder_is_said_before_the_goal_is_sent(system):
    code, out, err, _ = send(0.1, 0.1, '--id', 'unrecorded', '--wait', 'recorded',
                             '--timeout', '3')
    ended = time.time()
    assert (code, out) == (2, ''), err
    assert err.endswith('no recorder (no node subscribes to /twolink/goal and announces on '
                        '/twolink/recorded) within 3 s; the goal was not sent\n'), err
    # it says what it waits for once the server is ready (the log line's wall time), and
    # gives up at the deadline, 3 s from its discovery's start: not after a motion
    ready = [float(line.split('] [')[1]) for line in err.splitlines()
             if 'the server is ready; waiting for a recorder' in line]
    assert len(ready) == 1, err
    assert ended - ready[0] < 3 + ros_common.LEAVE_LIMIT
    time.sleep(1.0)
    with system.lock:
        assert [v for v in system.verdicts if v['goal_id'] == 'unrecorded'] == []


def test_a_timeout_too_short_for_discovery_says_so(system):
    code, out, err, _ = send(0.1, 0.1, '--timeout', '0.5')
    assert (code, out) == (2, ''), err
    assert 'is too short for discovery: a new client needs 1.5 s or more' in err, err
    assert len(err.strip().splitlines()) == 1


def test_a_recorder_found_after_the_goal_was_sent_is_named(system, tmp_path):
    """
    A recorder that comes into the graph during a motion did not hear its goal: send says so.

    The send (``--wait result``) goes out with no recorder in the graph; a
    recorder starts once the verdict is out, and the client finds it
    during the motion (seconds at real time).
    """
    target = (-0.6 if system.rest_position()[0] > 0.0 else 0.6, 0.1)
    process = subprocess.Popen(
        [str(BIN / 'twolink_reach'), 'send', *map(str, target), '--id', 'heard-late',
         '--params', str(PARAMS), '--wait', 'result', '--timeout', '20'],
        stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True)
    recorder = None
    try:
        verdict = json.loads(process.stdout.readline())
        assert verdict['goal_id'] == 'heard-late' and verdict['accepted'], verdict
        assert verdict['planned_T'] > 2.0, verdict      # (time for the client to find it)
        recorder = NodeProcess(node_command('recorder', f'output_dir:={tmp_path}',
                                            params_file=PARAMS))
        out, err = process.communicate(timeout=60)
    finally:
        if process.poll() is None:
            process.kill()
            process.wait()
        if recorder is not None:
            assert recorder.stop() == 0, recorder.output()
    assert process.returncode == 0, err
    assert json.loads(out.splitlines()[-1])['outcome'] == 'succeeded'
    assert err.strip().splitlines()[-1] == ('twolink_reach: /recorder found only after goal '
                                            'heard-late was sent: not recorded there'), err


def test_a_send_with_no_recorder_coming_says_nothing_of_recorders(system):
    code, out, err, _ = send(0.1, -0.1, '--id', 'no-late', '--wait', 'result', '--timeout', '20')
    assert code == 0, err
    assert 'found only after' not in err, err


def started(process, timeout=30.0):
    """
    Wait until the tool's own code runs in ``process`` (then it loads numpy, for the CLI).

    Before that, Python starts (its site module, the virtual environment's
    .pth files): a SIGINT there ends Python as Python does ("Fatal Python
    error: init_import_site"), before any line of the tool.
    """
    deadline = time.monotonic() + timeout
    maps = Path(f'/proc/{process.pid}/maps')
    while time.monotonic() < deadline:
        try:
            if 'numpy' in maps.read_text():
                return
        except OSError:
            pass
        time.sleep(0.005)
    raise AssertionError('the tool did not start')


def interrupted(number, delay=None, after_verdict=False, ignored=False, goal_id='',
                joint1=0.0):
    """Start a send, SIGINT it after ``delay`` s (or once its verdict is out); return all."""
    # the other side of where joint 1 is now (``joint1``, rad): the arm is never near there
    # already (an interrupted send whose goal never went out left it where it was), and the
    # motion takes seconds (at least 2.9 s on the paper's arm)
    side = -1.0 if joint1 > 0.0 else 1.0
    target = (side * (0.3 + 0.05 * (number % 20)), 0.1)
    command = [str(BIN / 'twolink_reach'), 'send', *map(str, target), '--id', goal_id,
               '--params', str(PARAMS), '--wait', 'result', '--timeout', '20']
    if ignored:                         # as a shell's `trap '' INT` leaves it to a child
        command = ['bash', '-c', "trap '' INT; exec \"$@\"", 'bash', *command]
    process = subprocess.Popen(command, stdout=subprocess.PIPE, stderr=subprocess.PIPE,
                               text=True)
    try:
        if after_verdict:
            verdict = json.loads(process.stdout.readline())     # now it waits for the result
            assert verdict['goal_id'] == goal_id and verdict['accepted'], verdict
            time.sleep(random.uniform(0.0, 0.5))
        else:
            started(process)
            time.sleep(delay)
        process.send_signal(signal.SIGINT)
        sent = time.monotonic()
        out, err = process.communicate(timeout=30)
        return process.returncode, err, time.monotonic() - sent
    finally:
        if process.poll() is None:
            process.kill()
            process.wait()


@pytest.mark.parametrize('rounds', [1, pytest.param(5, marks=pytest.mark.load)])
@pytest.mark.parametrize('ignored', [False, True], ids=['sigint', 'sigint-inherited-ignored'])
def test_ctrl_c_exits_130_at_every_moment(system, ignored, rounds):
    """In make test every other moment (both modes: all); in make test-load 5 rounds of all."""
    moments = MOMENTS if rounds > 1 else MOMENTS[int(ignored)::2]
    cases = [(delay, False) for delay in moments] + [(None, True)] * (1 + (rounds > 1))
    cases *= rounds
    random.shuffle(cases)
    for number, (delay, after_verdict) in enumerate(cases):
        goal_id = f'ctrl-c-{int(ignored)}-{rounds}-{number}'
        with system.lock:
            joint1 = system.joint_states[-1].position[0] if system.joint_states else 0.0
        code, err, took = interrupted(number + 100 * ignored + 1000 * rounds, delay,
                                      after_verdict, ignored, goal_id, joint1)
        moment = 'after the verdict' if after_verdict else f'{delay} s after the start'
        assert code == 130, (moment, code, err)
        assert 'Traceback' not in err and 'terminate called' not in err, (moment, err)
        assert took < 10, (moment, took)

"""
replay without ROS: --summary (joint states by stamp, as the recorder routes them) and --recover.

Most runs call replay.main() in this process; the entry point, its ROS
arguments and a closed pipe are tried as a real process.

The files are written by test_mcap_io's ``write_run`` (CDR bytes from the
independent ``rosbags`` serialiser); the expected numbers come from how the
file was made, never from a summary.
"""

from dataclasses import fields
import json
import struct
import subprocess
import sys

import pytest
from test_mcap_io import BIN, joint_state, PARAMETERS, START, STEP, write_run
from twolink_reach_ros.apps import replay
from twolink_reach_ros.apps.errors import CommandError
from twolink_reach_ros.recording import mcap_io
from twolink_reach_ros.recording.run_summary import MotionWindow


def run_replay(*args):
    """Run the replay tool as a process (its entry point, ROS arguments, exit status)."""
    return subprocess.run([str(BIN / 'replay'), *map(str, args)], capture_output=True,
                          text=True, timeout=60)


def call(capsys, *args):
    """Run replay's main() in this process; return (exit code, stdout, stderr)."""
    try:
        code = replay.main([str(a) for a in args])
    except SystemExit as stop:              # argparse's usage errors
        code = stop.code
    out, err = capsys.readouterr()
    return code, out, err


def test_summary_of_a_run(tmp_path):
    result = replay.summarize(write_run(tmp_path / 'run.mcap', goal_id='g7'))
    assert result.goal_id == 'g7'
    assert result.target == (0.5, 0.2)
    assert (result.reachable, result.region, result.T) == (True, 'A', 0.5)
    assert result.done is True and result.outcome == 'succeeded'
    assert result.preempted is False
    assert result.final_position_error == (1e-4, 2e-4)
    assert result.peak_velocity == pytest.approx([0.3, 0.2])
    assert result.limits == (PARAMETERS.max_velocity1, PARAMETERS.max_velocity2)
    assert result.within_limits is True
    assert result.motion == MotionWindow(START, START + 49 * STEP)
    assert result.joint_states == 50
    assert result.topics == {'/twolink/goal': 1, '/twolink/verdict': 1,
                             '/twolink/trajectory': 1, '/twolink/status': 2,
                             '/joint_states': 50, '/clock': 50}
    # --json: every field, the records as their JSON objects
    as_json = json.loads(json.dumps(result.to_dict()))
    assert list(as_json) == [f.name for f in fields(result)]
    assert as_json['motion'] == {'start_stamp_ns': START, 'end_stamp_ns': START + 49 * STEP}
    assert as_json['target'] == [0.5, 0.2] and as_json['verdict']['region'] == 'A'
    text = replay.format_summary(result)
    assert 'g7' in text and 'region=A' in text and 'within limits:   yes' in text
    assert 'outcome:         succeeded' in text


def test_joint_states_logged_after_done_still_count(tmp_path):
    # real_time_factor 0: most joint states of the motion are logged after "done";
    # the fastest part is at the end here, so leaving them out under-reports the peak
    path = write_run(tmp_path / 'late.mcap', velocity=(0.2, 0.1), logged_late=40, ramp=True)
    result = replay.summarize(path)
    assert result.joint_states == 50
    assert result.peak_velocity == pytest.approx([0.2, 0.1])
    assert mcap_io.read_topics(path)['/joint_states'].count == 50


@pytest.mark.parametrize('convention, peak', [('relative', [0.3, 0.1]),
                                              ('absolute', [0.3, 0.2]), (None, [0.3, 0.2])])
def test_peaks_are_the_links_absolute_velocities(tmp_path, convention, peak):
    # q2' = -0.2 with q1' = 0.3: link 2 turns at phi2' = 0.1 rad/s when joint 2 is relative
    path = write_run(tmp_path / 'run.mcap', velocity=(0.3, -0.2), joint2_angle=convention)
    assert replay.summarize(path).peak_velocity == pytest.approx(peak)


def test_only_the_states_of_its_own_motion_count(tmp_path):
    # 5 states of an earlier, faster motion logged after this goal, and 10 of the next
    # motion logged before the end status: their stamps are outside the window
    fast = write_run(tmp_path / 'fast.mcap', velocity=(0.5, 0.2), finite_differences=True,
                     earlier_motion=True, after=10, logged_late=5)
    result = replay.summarize(fast)
    assert result.joint_states == 50
    assert result.peak_velocity == pytest.approx([0.5, 0.2])
    assert result.within_limits is False     # 0.5 > max_velocity1 = 0.316
    assert result.velocity_ratio[0] == pytest.approx(0.5 / PARAMETERS.max_velocity1)
    assert result.topics['/joint_states'] == 65


def test_a_preempted_run(tmp_path, capsys):
    # preempted at state 30: the later states are the preempting goal's, at 1.5 rad/s
    path = write_run(tmp_path / 'preempted.mcap', end_state='preempted', end_index=30,
                     after=5)
    result = replay.summarize(path)
    assert result.outcome == 'preempted' and result.preempted is True
    assert result.done is False
    assert result.motion.end_stamp_ns == START + 30 * STEP
    assert result.joint_states == 31
    assert result.peak_velocity == pytest.approx([0.3, 0.2])
    code, out, err = call(capsys, '--summary', path)
    assert code == 0, err
    assert 'outcome:         preempted (preempted by g2)' in out


def test_a_run_framed_by_its_result_only(tmp_path):
    # a foreign arm publishes no status: the server's result gives the window
    path = write_run(tmp_path / 'foreign.mcap', statuses=False, result=True, end_index=20)
    result = replay.summarize(path)
    assert result.outcome == 'succeeded' and result.status is None
    assert result.motion == MotionWindow(START, START + 20 * STEP)
    assert result.joint_states == 21


def test_a_namespaced_recording(tmp_path):
    path = write_run(tmp_path / 'left.mcap', goal_id='l1', namespace='/left')
    result = replay.summarize(path)
    assert result.goal_id == 'l1' and result.joint_states == 50
    assert set(result.topics) == {'/left/twolink/goal', '/left/twolink/verdict',
                                  '/left/twolink/trajectory', '/left/twolink/status',
                                  '/left/joint_states', '/left/clock'}


def test_replay_summary_command(tmp_path, capsys):
    path = write_run(tmp_path / 'run.mcap', goal_id='cli-1')
    result = run_replay('--summary', path, '--ros-args', '-r', '__ns:=/elsewhere')
    assert result.returncode == 0, result.stderr
    assert 'goal id:         cli-1' in result.stdout
    assert 'peak velocity:   [0.3, 0.2] rad/s' in result.stdout
    assert "motion:          1.000 s to 1.490 s of the arm's clock, 50 joint states" in \
        result.stdout
    code, out, _ = call(capsys, '--summary', '--json', path)
    assert code == 0 and json.loads(out)['region'] == 'A'
    code, _, err = call(capsys, '--summary', path, '--ros-args', '-p')
    assert code == 2 and len(err.strip().splitlines()) == 1


@pytest.mark.parametrize('kind, message', [
    ('missing', 'no such file'), ('empty', 'empty file'), ('garbage', 'not an MCAP file'),
    ('truncated', 'truncated MCAP file'), ('corrupt', 'unreadable MCAP file'),
    ('directory', 'not a regular file')])
def test_bad_files_give_one_line_and_exit_code_1(tmp_path, capsys, kind, message):
    good = write_run(tmp_path / 'good.mcap').read_bytes()
    path = tmp_path / f'{kind}.mcap'
    if kind == 'empty':
        path.write_bytes(b'')
    elif kind == 'garbage':
        path.write_bytes(b'this is not an mcap file at all\n' * 10)
    elif kind == 'truncated':
        path.write_bytes(good[:len(good) // 2])
    elif kind == 'corrupt':
        path.write_bytes(good[:len(good) // 2] + b'\0' * 64 + good[-8:])
    elif kind == 'directory':
        path.mkdir()
    with pytest.raises(mcap_io.McapFileError, match=message):
        replay.summarize(path)
    code, out, err = call(capsys, '--summary', path)
    assert code == 1
    assert out == ''
    assert len(err.strip().splitlines()) == 1
    assert message in err and 'Traceback' not in err


def test_recover_a_cut_file_and_say_why_when_nothing_is_left(tmp_path, capsys):
    whole = write_run(tmp_path / 'whole.mcap').read_bytes()
    header_end = whole.index(b'twolink_parameters') - 9   # the metadata record's opcode
    cases = {'header': whole[:header_end], 'empty': b'', 'garbage': b'x' * 100}
    for name, data in cases.items():
        (tmp_path / f'{name}.mcap').write_bytes(data)
    code, out, err = call(capsys, tmp_path / 'header.mcap', '--recover', tmp_path / 'out.mcap')
    assert code == 1 and out == ''
    assert err.strip() == (
        f'replay: error: {tmp_path / "header.mcap"}: nothing to recover: only the MCAP '
        f'header ({header_end} bytes) reached the disk: the writer was stopped before its '
        'first chunk of messages')
    assert not (tmp_path / 'out.mcap').exists()
    with pytest.raises(mcap_io.McapFileError, match='the file is empty'):
        replay.recover(tmp_path / 'empty.mcap', tmp_path / 'out.mcap')
    with pytest.raises(mcap_io.McapFileError, match='not an MCAP file'):
        replay.recover(tmp_path / 'garbage.mcap', tmp_path / 'out.mcap')
    # without data end, summary and footer (what a killed writer leaves): all 105 are back
    footer = len(whole) - 8 - 29            # opcode, length, 2 offsets, crc; then the magic
    summary_start = struct.unpack_from('<Q', whole, footer + 9)[0]
    cut = tmp_path / 'cut.mcap'
    cut.write_bytes(whole[:summary_start - 13])     # the DataEnd record is 13 bytes
    code, out, err = call(capsys, cut, '--recover', tmp_path / 'back.mcap')
    assert code == 0, err
    assert out.strip() == f'recovered 105 messages into {tmp_path / "back.mcap"}'
    assert [(m.topic, m.data) for m in mcap_io.read_messages(tmp_path / 'back.mcap')] == [
        (m.topic, m.data) for m in mcap_io.read_messages(tmp_path / 'whole.mcap')]
    code, _, err = call(capsys, cut, '--recover', tmp_path / 'back.mcap')
    assert code == 1 and 'not overwritten' in err


def test_plot_command_draws_the_run_and_refuses_an_unwritable_output(tmp_path, capsys):
    path = write_run(tmp_path / 'run.mcap', goal_id='g7')
    code, _, err = call(capsys, '--plot', path, tmp_path / 'run.png')
    assert code == 0, err
    assert (tmp_path / 'run.png').read_bytes()[:4] == b'\x89PNG'
    assert call(capsys, '--plot', path)[0] == 2          # OUT.png is missing
    code, _, err = call(capsys, '--plot', path, '/nonexistent/run.png')
    assert code == 2
    assert err.startswith('replay: error:') and len(err.splitlines()) == 1
    assert 'Traceback' not in err


def test_a_closed_pipe_ends_the_summary_quietly_with_the_sigpipe_status(tmp_path):
    # `replay --summary FILE | head -0`: no message, and 141 as twolink_reach (and a shell) says
    path = write_run(tmp_path / 'run.mcap', goal_id='pipe')
    for extra in ((), ('--json',)):
        process = subprocess.Popen([str(BIN / 'replay'), '--summary', *extra, str(path)],
                                   stdout=subprocess.PIPE, stderr=subprocess.PIPE)
        process.stdout.close()                  # the reader has gone before any output
        error = process.stderr.read()
        assert process.wait(timeout=60) == 141 and error == b'', error


WRITER = """
import sys, time
from twolink_reach_ros.recording import mcap_io
writer = mcap_io.BagWriter(sys.argv[1])
for k in range(3):
    writer.write('/twolink/goal', 'sensor_msgs/msg/JointState', 10**9 + k,
                 bytes.fromhex(sys.argv[2]))
writer.flush()                  # one complete chunk on disk, no summary, no footer
print('written', flush=True)
time.sleep(120)
"""


def test_a_file_still_being_written_is_told_from_one_whose_writer_was_killed(tmp_path, capsys):
    path = tmp_path / 'open.mcap'
    writer = subprocess.Popen([sys.executable, '-c', WRITER, str(path),
                               joint_state((0.1, 0.2), frame_id='g').hex()],
                              stdout=subprocess.PIPE, text=True)
    try:
        assert writer.stdout.readline() == 'written\n'
        assert mcap_io.being_written(path) is True
        code, out, err = call(capsys, '--summary', path)
        assert (code, out) == (1, '')
        assert err == (f'replay: error: {path}: still being written (the recorder has not '
                       'closed it; try again or use --recover)\n')
    finally:
        writer.kill()                       # as SIGKILL leaves it: no summary, no footer
        writer.wait(timeout=60)
    assert mcap_io.being_written(path) is False
    code, out, err = call(capsys, '--summary', path)
    assert code == 1 and err == (f'replay: error: {path}: truncated MCAP file (no footer): '
                                 'the writer was stopped before closing it\n')
    code, out, err = call(capsys, path, '--recover', tmp_path / 'back.mcap')
    assert (code, out.strip()) == (0, f'recovered 3 messages into {tmp_path / "back.mcap"}')


def test_a_writer_in_this_process_holds_its_file_until_it_closes_it(tmp_path):
    path = tmp_path / 'run.mcap'
    with mcap_io.BagWriter(path) as writer:
        writer.write('/twolink/goal', 'sensor_msgs/msg/JointState', 1, joint_state((0.0, 0.0)))
        writer.flush()
        with pytest.raises(mcap_io.McapFileError, match='still being written'):
            mcap_io.check_file(path)
    assert mcap_io.being_written(path) is False
    mcap_io.check_file(path)                # closed: complete


def test_an_unknown_topic_is_an_error_that_names_the_file_s_topics(tmp_path, capsys):
    path = write_run(tmp_path / 'run.mcap', goal_id='t')
    topics = ', '.join(sorted(mcap_io.read_topics(path)))
    for topic in ('/nope', 'nope', '/twolink/goals'):
        code, out, err = call(capsys, path, '--topic', '/twolink/goal', '--topic', topic)
        assert (code, out) == (2, '')
        assert err.startswith(f"replay: error: {path} has no topic '{topic}'")
        assert err.endswith(f'; its topics: {topics}\n') and len(err.splitlines()) == 1
    # without its slash a name is resolved as ROS resolves it: in the root namespace, or in
    # the one --ros-args gives
    assert replay.resolve_topics(path, ['twolink/goal', '/clock']) == ['/twolink/goal', '/clock']
    left = write_run(tmp_path / 'left.mcap', namespace='/left')
    assert replay.resolve_topics(left, ['twolink/goal'], ['-r', '__ns:=/left']) == [
        '/left/twolink/goal']
    with pytest.raises(CommandError, match=r"no topic 'twolink/goal' \(/twolink/goal\)"):
        replay.resolve_topics(left, ['twolink/goal'])

"""The reach_server alone, in reject mode, its parameters at run time; a node that hangs."""

import signal
import subprocess
import sys
import time

import pytest
from ros_harness import (ensure_rclpy, get_parameter, Listener, node_command, NodeProcess,
                         set_parameter)

from twolink_reach_ros.ros import ros_common

pytestmark = pytest.mark.ros


def test_goal_before_any_joint_state_gets_an_error_verdict():
    ensure_rclpy()
    server = NodeProcess(node_command('reach_server'))
    listener = Listener('lonely_test')
    try:
        listener.wait_for_graph('/twolink/goal', subscribers=1)
        listener.wait_for_graph('/twolink/verdict', publishers=1)
        time.sleep(0.5)
        listener.send_goal((0.1, 0.1), goal_id='early')
        listener.wait_for(lambda: listener.verdicts, what='verdict')
        record = listener.verdicts[0]
        assert record['accepted'] is False and 'no joint state' in record['error']
        assert record['goal_id'] == 'early' and record['trajectory'] is False
        # the refused goal is logged once (the core's Log; the node adds none)
        lines = [line for line in server.output().splitlines() if 'goal early:' in line]
        assert len(lines) == 1 and 'no joint state' in lines[0], server.output()
        # invalid changes at run time are refused with a reason, the old value kept
        result = set_parameter(listener, 'reach_server', 'max_velocity1', -2.0)
        assert not result.successful and 'max_velocity1' in result.reason
        assert get_parameter(listener, 'reach_server', 'max_velocity1') == \
            pytest.approx(0.31622776601683794)
        result = set_parameter(listener, 'reach_server', 'on_busy', 'sometimes')
        assert not result.successful and 'on_busy' in result.reason
        assert get_parameter(listener, 'reach_server', 'on_busy') == 'preempt'
        assert set_parameter(listener, 'reach_server', 'max_velocity1', 0.5).successful
        assert get_parameter(listener, 'reach_server', 'max_velocity1') == 0.5
        # SIGUSR1 (what the demo and NodeProcess send before they kill a node that
        # hangs): the stacks of every thread in the log, and the node serves on
        server.process.send_signal(ros_common.STACKS_SIGNAL)
        listener.wait_for(lambda: 'most recent call first' in server.output(), timeout=10,
                          what='the stacks')
        assert 'in spin' in server.output() and 'Traceback' not in server.output()
        listener.send_goal((0.1, 0.1), goal_id='after-stacks')
        assert 'no joint state' in listener.verdict_of('after-stacks')['error']
    finally:
        listener.close()
        assert server.stop() == 0


def test_reject_mode_refuses_goals_while_moving():
    ensure_rclpy()
    server = NodeProcess(node_command('reach_server', 'on_busy:=reject'))
    simulator = NodeProcess(node_command('simulator', 'real_time_factor:=1.0'))
    listener = Listener('reject_test')
    try:
        listener.wait_for_system()
        listener.send_goal((0.5, 0.3), goal_id='slow')       # T = 3.9 s in real time
        listener.wait_for(lambda: any(s['goal_id'] == 'slow' for s in listener.statuses))
        listener.send_goal((0.0, 0.0), goal_id='meanwhile')
        first, second = listener.verdict_of('slow'), listener.verdict_of('meanwhile')
        assert first['accepted'] and first['trajectory']
        assert second['goal_id'] == 'meanwhile' and second['accepted'] is False
        assert 'moving' in second['error']
        assert not [t for t in listener.trajectories if t.header.frame_id == 'meanwhile']
    finally:
        listener.close()
        assert (server.stop(), simulator.stop()) == (0, 0)


def test_simulator_restart_mid_motion():
    ensure_rclpy()
    server = NodeProcess(node_command('reach_server'))
    simulator = NodeProcess(node_command('simulator', 'real_time_factor:=1.0'))
    listener = Listener('restart_test')
    replacement = None
    try:
        listener.wait_for_system()
        listener.send_goal((0.8, 1.0), goal_id='interrupted')          # T = 5.3 s
        listener.wait_for(lambda: any(s['goal_id'] == 'interrupted'
                                      for s in listener.statuses))
        time.sleep(0.5)
        assert simulator.stop() == 0
        time.sleep(1.5)                                                   # > joint_state_timeout
        listener.send_goal((0.1, 0.1), goal_id='while-down')
        record = listener.verdict_of('while-down')
        assert record['accepted'] is False and 'stale' in record['error']
        # a fresh simulator at rest: the server serves again, from the fresh state
        replacement = NodeProcess(node_command('simulator', 'real_time_factor:=0.0'))
        listener.wait_for(lambda: listener.joint_states
                          and listener.joint_states[-1].position[0] == 0.0, timeout=20)
        deadline = time.monotonic() + 20
        for attempt in range(100):
            goal_id = f'after-restart-{attempt}'
            listener.send_goal((0.3, 0.2), goal_id=goal_id)
            record = listener.verdict_of(goal_id)
            if record['accepted'] or time.monotonic() > deadline:
                break
            time.sleep(0.3)
        assert record['accepted'] and record['start'] == [0.0, 0.0]
        listener.wait_for(lambda: any(s['goal_id'] == goal_id and s['state'] == 'done'
                                      for s in listener.statuses), timeout=20)
    finally:
        listener.close()
        codes = [server.stop()] + ([replacement.stop()] if replacement is not None else [])
        assert codes == [0] * len(codes), server.output()


def test_a_node_that_hangs_is_killed_after_printing_its_stacks(tmp_path):
    # a stand-in that hangs as a node would: Ctrl-C ignored, the stacks on SIGUSR1
    script = ('import faulthandler, signal, sys, time\n'
              f'faulthandler.register({int(ros_common.STACKS_SIGNAL)}, all_threads=True)\n'
              'signal.signal(signal.SIGINT, signal.SIG_IGN)\n'
              'def stuck_in_shutdown():\n'
              '    time.sleep(60)\n'
              'print("ready", flush=True)\n'
              'stuck_in_shutdown()\n')
    log = tmp_path / 'node.log'
    with open(log, 'w') as out:
        process = subprocess.Popen([sys.executable, '-c', script], stdout=out,
                                   stderr=subprocess.STDOUT)
        deadline = time.monotonic() + 20
        while 'ready' not in log.read_text():
            assert time.monotonic() < deadline and process.poll() is None
            time.sleep(0.02)
        process.send_signal(signal.SIGINT)
        assert ros_common.kill_hung(process) == -signal.SIGKILL
    assert 'in stuck_in_shutdown' in log.read_text()

"""
The server drives an arm it knows nothing of, as it would drive a joint_trajectory_controller.

The arm (test/foreign_arm.py) is written without any of the package's
modules: it takes only JointTrajectory messages on its own topic, refuses
what a position-interface JTC refuses (effort included), interpolates as JTC
does and publishes joint_states, nothing else: no status, no clock. The
server learns every outcome from the joint states alone.
"""

from pathlib import Path
import sys
import time

from parameter_sets import HEAVY
import pytest
from ros_harness import BIN, ensure_rclpy, Listener, NodeProcess, set_parameter
import yaml

pytestmark = pytest.mark.ros

HERE = Path(__file__).resolve().parent
TOPIC = '/arm_controller/joint_trajectory'
JOINTS = ('shoulder', 'elbow')


@pytest.fixture(scope='module')
def arm(tmp_path_factory):
    params = tmp_path_factory.mktemp('foreign') / 'heavy.yaml'
    values = dict(HEAVY.as_dict(), joint_names=list(JOINTS), joint2_angle='relative',
                  on_busy='queue')
    params.write_text(yaml.safe_dump({'/**': {'ros__parameters': values}}))
    ensure_rclpy()
    server = NodeProcess([str(BIN / 'reach_server'), '--ros-args', '--params-file',
                          str(params), '-r', f'twolink/trajectory:={TOPIC}'])
    foreign = NodeProcess([sys.executable, str(HERE / 'foreign_arm.py'), TOPIC, *JOINTS])
    listener = Listener('foreign_arm_test', joint_states=True)
    try:
        listener.wait_for_graph('/twolink/goal', subscribers=1)
        listener.wait_for_graph(TOPIC, subscribers=1, publishers=1)
        listener.wait_for(lambda: len(listener.joint_states) > 5, what='joint states')
        # the server has the arm's joint states, and the probe's motion (none) is over
        listener.result_of(listener.probe_server(names=JOINTS))
        yield listener
    finally:
        listener.close()
        codes = (server.stop(), foreign.stop())
        assert codes[0] == 0, server.output()
        assert 'refused' not in foreign.output(), foreign.output()


def settle(listener, goal_id, position):
    """Send a goal and return its result."""
    listener.send_goal(position, names=JOINTS, goal_id=goal_id)
    return listener.result_of(goal_id, timeout=20.0)


def test_queued_goals_succeed_on_a_foreign_arm(arm):
    targets = [(0.4, -0.3), (0.9, 0.2), (0.1, 0.6)]
    for number, target in enumerate(targets):
        arm.send_goal(target, names=JOINTS, goal_id=f'queued-{number}')
    for number, target in enumerate(targets):
        verdict = arm.verdict_of(f'queued-{number}')
        assert verdict['accepted'] and verdict['joint2_angle'] == 'relative', verdict
        result = arm.result_of(f'queued-{number}')
        assert result['outcome'] == 'succeeded', result
        assert max(result['final_position_error']) <= 1e-3
        # measured from the send (a foreign arm gives no start hint) to the state at rest:
        # delivery and detection under a busy machine take tenths of a second
        assert result['duration'] == pytest.approx(verdict['planned_T'], abs=0.3)
    # the trajectories met JTC's rules: no effort, last velocities zero, names the arm's
    with arm.lock:
        sent = [t for t in arm.trajectories if t.header.frame_id.startswith('queued-')]
    assert not sent        # the listener is not on the controller's topic
    final = arm.joint_states[-1]
    assert list(final.name) == list(JOINTS)
    assert final.position[0] == pytest.approx(targets[-1][0], abs=1e-3)


def test_a_preempted_goal_on_a_foreign_arm(arm):
    pytest.importorskip('twolink_reach_ros.core.moving_start')
    assert set_parameter(arm, 'reach_server', 'on_busy', 'preempt').successful
    arm.send_goal((1.5, -0.8), names=JOINTS, goal_id='long')
    arm.verdict_of('long')
    time.sleep(0.2)
    arm.send_goal((1.0, 0.0), names=JOINTS, goal_id='instead')
    first, second = arm.result_of('long'), arm.result_of('instead')
    assert first['outcome'] == 'preempted' and second['outcome'] == 'succeeded', (first, second)
    verdict = arm.verdict_of('instead')
    assert verdict['preempts'] == 'long' and any(verdict['start_velocity'])

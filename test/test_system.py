"""
End to end: reach_server and simulator as separate processes over real DDS.

The test process only publishes goals and listens; every expectation is
computed from the pure core or from the message rules of the issue.
"""

import math
import time

import numpy as np
from parameter_sets import CASE_A
import pytest
from ros_harness import running_system, set_parameter

from twolink_reach_ros.core.domain import verdict
from twolink_reach_ros.core.velocity_limited import plan_velocity_limited

pytestmark = pytest.mark.ros

P = CASE_A            # config/params.yaml holds the paper's case (A)
SAMPLE_PERIOD = 0.01


@pytest.fixture(scope='module')
def system():
    with running_system('system_test', 'trajectory_effort:=true', 'on_busy:=queue',
                        f'sample_period:={SAMPLE_PERIOD}') as listener:
        yield listener


def run_goal(listener, target, goal_id, names=('joint1', 'joint2'), done=True):
    """Send a goal; wait for its verdict (and its 'done' when a trajectory comes)."""
    listener.send_goal(target, names=names, goal_id=goal_id)
    record = listener.verdict_of(goal_id)
    if done and record['trajectory']:
        listener.wait_for(lambda: any(s['goal_id'] == goal_id and s['state'] == 'done'
                                      for s in listener.statuses), timeout=30,
                          what=f'{goal_id} done')
    return record


def trajectory_of(listener, goal_id):
    with listener.lock:
        found = [t for t in listener.trajectories if t.header.frame_id == goal_id]
    assert len(found) == 1
    return found[0]


def point_times(trajectory):
    return np.array([p.time_from_start.sec + 1e-9 * p.time_from_start.nanosec
                     for p in trajectory.points])


def hermite(p0, v0, p1, v1, h, s):
    """Cubic Hermite interpolation at s in [0, h], as joint_trajectory_controller."""
    u = s / h
    h00 = 2 * u ** 3 - 3 * u ** 2 + 1
    h10 = u ** 3 - 2 * u ** 2 + u
    h01 = -2 * u ** 3 + 3 * u ** 2
    h11 = u ** 3 - u ** 2
    return h00 * p0 + h10 * h * v0 + h01 * p1 + h11 * h * v1


@pytest.mark.parametrize('displacement, region', [
    ((0.5, 0.3), 'Phi1'), ((-0.3, 6.0), 'Phi2'), ((0.4, -3.0), 'Phi2'),
    ((-0.8, -1.0), 'Phi1')])
def test_reachable_goal_is_planned_executed_and_reached(system, displacement, region):
    start = system.rest_position()
    target = (start[0] + displacement[0], start[1] + displacement[1])
    goal_id = f'reach-{region}-{displacement[0]}'
    record = run_goal(system, target, goal_id)
    expected = verdict(P, start, target)
    assert expected.plan.region == region and expected.reachable
    # the verdict is the core's
    assert record['accepted'] and record['error'] is None and record['trajectory'], record
    assert record['goal_id'] == goal_id
    assert record['region'] == region and record['reachable'] is True
    assert record['T'] == pytest.approx(expected.plan.T, rel=1e-9)
    assert record['switching_times']['M1'] == pytest.approx(
        list(expected.plan.switching_times['M1']), rel=1e-9)
    assert record['peak_velocity'] == pytest.approx(list(expected.peak_velocity), rel=1e-9)
    assert record['start'] == pytest.approx(list(start), abs=1e-6)
    assert record['target'] == list(target)

    trajectory = trajectory_of(system, goal_id)
    assert list(trajectory.joint_names) == ['joint1', 'joint2']
    times = point_times(trajectory)
    assert times[0] == 0.0 and np.all(np.diff(times) > 0)
    # the points of the plan the server made, from the start it measured (the test's
    # own reading of the arm at rest may differ from it by the arm's drift, 1e-6 rad)
    assert times[-1] == pytest.approx(record['planned_T'], abs=1e-9)
    switches = [*record['switching_times']['M1'], *record['switching_times']['M2']]
    for s in switches:
        assert np.abs(times - s).min() < 1e-9           # a point at every switching
    assert np.diff(times).max() <= SAMPLE_PERIOD + 1e-9   # and every sample period
    plan = verdict(P, record['start'], target).plan.motion
    positions = np.array([p.positions for p in trajectory.points])
    velocities = np.array([p.velocities for p in trajectory.points])
    efforts = np.array([p.effort for p in trajectory.points])
    exact_p, exact_v, _ = plan.sample(times)
    np.testing.assert_allclose(positions, exact_p, atol=1e-8)
    np.testing.assert_allclose(velocities, exact_v, atol=1e-8)
    np.testing.assert_allclose(velocities[-1], 0.0, atol=0.0)
    np.testing.assert_allclose(positions[-1], target, atol=1e-12)
    accelerations = np.array([p.accelerations for p in trajectory.points])
    # stamps are whole nanoseconds and every switching has a point 1 ns before it:
    # half a nanosecond later is inside the segment that starts at the point
    segment_a = plan.sample(times + 0.5e-9)[2]
    np.testing.assert_allclose(accelerations[:-1], segment_a[:-1], rtol=1e-12)
    # effort: the relay torques of the segment that starts at the point, (2.1)
    np.testing.assert_allclose(accelerations[:-1, 0],
                               (efforts[:-1, 0] - efforts[:-1, 1]) / P.inertia_psi,
                               rtol=1e-12)
    np.testing.assert_allclose(accelerations[:-1, 1], efforts[:-1, 1] / P.inertia2,
                               rtol=1e-12)
    assert set(np.abs(efforts[:-1, 0])) == {P.max_torque1}
    assert set(np.abs(efforts[:-1, 1])) == {P.max_torque2}
    # a cubic spline through the points reproduces the motion exactly
    h = np.diff(times)[:, None]
    mid = times[:-1] + 0.37 * h[:, 0]
    spline = hermite(positions[:-1], velocities[:-1], positions[1:], velocities[1:], h,
                     0.37 * h)
    np.testing.assert_allclose(spline, plan.sample(mid)[0], atol=1e-8)

    # the simulated motion ends at the target at rest
    status = [s for s in system.statuses if s['goal_id'] == goal_id and s['state'] == 'done']
    assert len(status) == 1
    assert max(status[0]['final_position_error']) < 1e-6
    assert max(status[0]['final_velocity_error']) < 1e-6
    # the measured velocities respect the limits
    with system.lock:
        states = list(system.joint_states)
    moving = [s for s in states if s.header.stamp.sec > 0 and max(map(abs, s.velocity)) > 0]
    assert moving
    peak = np.abs(np.array([s.velocity for s in moving])).max(axis=0)
    assert peak[0] <= P.max_velocity1 * (1 + 1e-9) and peak[1] <= P.max_velocity2 * (1 + 1e-9)


def check_trajectory_rules(trajectory, plan):
    """Check the point rules of the issue against the exact state of ``plan``."""
    times = point_times(trajectory)
    assert times[0] == 0.0 and np.all(np.diff(times) > 0)
    assert times[-1] == pytest.approx(plan.T, abs=1e-9)
    switching, _ = plan.switching()
    for s in [*switching['M1'], *switching['M2']]:
        assert np.abs(times - s).min() < 1e-9
    assert np.diff(times).max() <= SAMPLE_PERIOD + 1e-9
    positions = np.array([p.positions for p in trajectory.points])
    velocities = np.array([p.velocities for p in trajectory.points])
    exact_p, exact_v, _ = plan.sample(times)
    np.testing.assert_allclose(positions, exact_p, atol=1e-8)
    np.testing.assert_allclose(velocities, exact_v, atol=1e-8)
    assert list(trajectory.points[-1].velocities) == [0.0, 0.0]


def test_target_outside_the_domain_gets_the_velocity_limited_trajectory(system):
    start = system.rest_position()
    target = (start[0] + 2.0, start[1] - 2.0)
    record = run_goal(system, target, 'outside-vl')
    paper = verdict(P, record['start'], target)
    assert not paper.reachable
    assert record['accepted'] and record['reachable'] is False
    assert record['violated'] == list(paper.violated)
    assert record['plan'] == 'velocity_limited' and record['trajectory'] is True
    assert record['min_time_attainable'] is False
    assert record['time_optimal_T'] > record['T']
    vl = plan_velocity_limited(P, record['start'], target)
    assert record['time_optimal_T'] == pytest.approx(vl.T, rel=1e-12)
    trajectory = trajectory_of(system, 'outside-vl')
    check_trajectory_rules(trajectory, vl.motion)
    efforts = np.array([p.effort for p in trajectory.points])
    assert np.abs(efforts[:, 0]).max() <= P.max_torque1 * (1 + 1e-9)
    assert np.abs(efforts[:, 1]).max() <= P.max_torque2 * (1 + 1e-9)
    status = next(s for s in system.statuses
                  if s['goal_id'] == 'outside-vl' and s['state'] == 'done')
    assert max(status['final_position_error']) < 1e-6
    assert max(status['final_velocity_error']) < 1e-6
    # the simulated joint states of this motion stay within the velocity limits
    with system.lock:
        states = list(system.joint_states)
    peak = np.abs(np.array([s.velocity for s in states])).max(axis=0)
    assert peak[0] <= P.max_velocity1 * (1 + 1e-9) and peak[1] <= P.max_velocity2 * (1 + 1e-9)


def test_outside_domain_reject_gives_a_verdict_only(system):
    assert set_parameter(system, 'reach_server', 'outside_domain', 'reject').successful
    try:
        start = system.rest_position()
        target = (start[0] - 2.0, start[1] + 2.0)
        n_trajectories = len(system.trajectories)
        record = run_goal(system, target, 'outside-reject')
        assert record['accepted'] and record['reachable'] is False
        assert record['plan'] == 'velocity_limited' and record['trajectory'] is False
        time.sleep(0.3)
        assert len(system.trajectories) == n_trajectories
    finally:
        assert set_parameter(system, 'reach_server', 'outside_domain',
                             'velocity_limited').successful


@pytest.mark.parametrize('names, positions, message', [
    (('joint1', 'elbow'), (0.1, 0.1), 'unknown joint'),
    (('joint1',), (0.1,), 'lacks joint'),
    (('joint1', 'joint2'), (math.nan, 0.1), 'not finite'),
    (('joint1', 'joint2'), (0.1,), 'names but 1 positions'),
    (('joint2', 'joint2'), (0.1, 0.2), 'duplicated'),
    ((), (), 'lacks joint'),
])
def test_bad_goals_get_an_error_verdict_and_the_server_keeps_serving(
        system, names, positions, message):
    goal_id = f'bad-{"+".join(names)}-{message}'
    system.send_goal(positions, names=names, goal_id=goal_id)
    record = system.verdict_of(goal_id)
    assert record['accepted'] is False and message in record['error']
    assert record['trajectory'] is False
    # still serving: a good goal right after is answered
    start = system.rest_position()
    good = run_goal(system, (start[0] + 0.05, start[1]), f'after-{goal_id}', done=True)
    assert good['accepted'] and good['error'] is None


def test_goals_in_either_joint_order_and_generated_ids(system):
    start = system.rest_position()
    n_verdicts = len(system.verdicts)
    system.send_goal((start[1] + 0.1, start[0] - 0.1), names=('joint2', 'joint1'))
    system.wait_for(lambda: len(system.verdicts) > n_verdicts)
    record = system.verdicts[n_verdicts]
    assert record['target'] == pytest.approx([start[0] - 0.1, start[1] + 0.1])
    assert record['goal_id'].startswith('goal-')
    system.wait_for(lambda: any(s['goal_id'] == record['goal_id'] and s['state'] == 'done'
                                for s in system.statuses), timeout=30)


def test_goals_while_moving_are_queued_and_executed_in_order(system):
    start = system.rest_position()
    first = (start[0] + 0.4, start[1] + 0.5)
    second = (first[0] - 0.2, first[1] + 1.0)
    n_verdicts = len(system.verdicts)
    system.send_goal(first, goal_id='queue-1')
    system.send_goal(second, goal_id='queue-2')
    v1, v2 = system.verdict_of('queue-1'), system.verdict_of('queue-2')
    assert [v['goal_id'] for v in system.verdicts[n_verdicts:]][:2] == ['queue-1', 'queue-2']
    assert v1['trajectory'] and v2['trajectory']
    # the second is planned from the first's target
    assert v2['start'] == list(first)
    assert v2['T'] == pytest.approx(verdict(P, first, second).plan.T, rel=1e-12)
    system.wait_for(lambda: any(s['goal_id'] == 'queue-2' and s['state'] == 'done'
                                for s in system.statuses), timeout=30)
    order = [s['goal_id'] for s in system.statuses if s['goal_id'].startswith('queue-')]
    assert order == ['queue-1', 'queue-1', 'queue-2', 'queue-2']
    assert system.rest_position() == pytest.approx(second, abs=1e-6)


def test_the_simulator_publishes_the_urdf_on_robot_description(system):
    from rclpy.qos import DurabilityPolicy, QoSProfile, ReliabilityPolicy
    from std_msgs.msg import String
    from twolink_reach_ros.viz.urdf import urdf_text
    received = []
    qos = QoSProfile(depth=1, reliability=ReliabilityPolicy.RELIABLE,
                     durability=DurabilityPolicy.TRANSIENT_LOCAL)
    subscription = system.create_subscription(String, 'robot_description',
                                              lambda m: received.append(m.data), qos)
    try:
        system.wait_for(lambda: received, timeout=10, what='robot_description (latched)')
    finally:
        system.destroy_subscription(subscription)
    assert received[0] == urdf_text(P, joint_names=('joint1', 'joint2'))
    assert '<joint name="joint2" type="revolute">' in received[0]

"""
Plan.joint_trajectory is the message that a running reach_server publishes for the same goal.

A real reach_server and simulator (processes, over DDS) on the arm of the
issue's case, in the relative convention: the server plans each goal from the
simulator's state and publishes the trajectory; the API plans the same goal
from the start that the verdict names and builds its message. The two are
equal field for field, every number bit for bit. The first goal is the case
whose plan switches 7e-12 s after the start (its trajectory once began at
time_from_start -1 ns and the arm refused it): now it succeeds.
"""

import struct

import pytest
from ros_harness import running_system, set_parameter

import twolink_reach_ros as tr

pytestmark = pytest.mark.ros

NAMES = ('joint1', 'joint2')
PARAMETERS = """\
/**:
  ros__parameters:
    link_length: 1.0
    link2_mass: 10.0
    inertia1: 3.3333333333333335
    inertia2: 3.3333333333333335
    max_torque1: 20.0
    max_torque2: 10.0
    max_velocity1: 3.0
    max_velocity2: 5.0
    joint_names: [joint1, joint2]
    joint2_angle: relative
"""
#: The issue's start, phi = (-0.15000006005403693, 0.600000080064661), as joint angles.
START = (-0.15000006005403693, 0.750000140118698)


def bits(msg):
    """Return every field of a JointTrajectory, the numbers as their IEEE 754 bytes."""
    def doubles(values):
        return struct.pack(f'<{len(values)}d', *values)
    return (msg.header.stamp.sec, msg.header.stamp.nanosec, msg.header.frame_id,
            list(msg.joint_names),
            [(p.time_from_start.sec, p.time_from_start.nanosec, doubles(p.positions),
              doubles(p.velocities), doubles(p.accelerations), doubles(p.effort))
             for p in msg.points])


def published(listener, goal_id):
    listener.wait_for(lambda: any(t.header.frame_id == goal_id for t in listener.trajectories),
                      what=f'the trajectory of {goal_id}')
    with listener.lock:
        found = [t for t in listener.trajectories if t.header.frame_id == goal_id]
    assert len(found) == 1
    return found[0]


def test_the_api_s_message_is_the_server_s_bit_for_bit(tmp_path):
    params = tmp_path / 'issue_arm.yaml'
    params.write_text(PARAMETERS)
    arm = tr.Arm.from_file(params)
    initial = f'initial_positions:=[{START[0]!r},{START[1]!r}]'
    with running_system('plan_trajectory_test', params_file=params,
                        simulator_args=('real_time_factor:=0.0', initial)) as listener:
        goals = [('issue', (0.0, 0.4), 0.0, False), ('sampled', (0.5, -0.3), 0.01, True)]
        for goal_id, target, sample_period, effort in goals:
            assert set_parameter(listener, 'reach_server', 'sample_period',
                                 sample_period).successful
            assert set_parameter(listener, 'reach_server', 'trajectory_effort',
                                 effort).successful
            listener.send_goal(target, goal_id=goal_id)
            verdict = listener.verdict_of(goal_id)
            assert verdict['accepted'] and verdict['trajectory'], verdict
            message = published(listener, goal_id)
            result = listener.result_of(goal_id)
            assert result['outcome'] == 'succeeded', result
            plan = tr.plan(arm, target, start=verdict['start'])
            if goal_id == 'issue':      # the case itself: a switching within 1 ns of 0
                assert plan.kind == 'relay' and 0.0 < plan.motion.times[1] < 1e-9
            ours = plan.joint_trajectory(NAMES, sample_period, effort=effort, goal_id=goal_id)
            assert bits(ours) == bits(message)
            assert len(message.points) > 2 and len(message.points[0].effort) == 2 * effort

"""
com_offset, a parameter of the arm: every plan of such an arm is the full model's (no ROS).

The public side (tr.plan, tr.stop, planner.plan_goal, the CLI, the trajectory
message and the simulator's core) against the full-model planner itself
(full_planner.plan_full, in the paper's angles) and the plant's equations.
Full-model plans take tens of milliseconds each: a few of them here.
"""

import json
import math
import subprocess
import sys

import numpy as np
from parameter_sets import CASE_A, HEAVY
import pytest
import twolink_reach_ros as tr
from twolink_reach_ros.control.node_parameters import SERVER, SIMULATOR
from twolink_reach_ros.control.sim_core import quintic_positions, ReceivedTrajectory, SimulatorCore
from twolink_reach_ros.core import tolerances
from twolink_reach_ros.core.conventions import from_paper, to_paper
from twolink_reach_ros.core.dynamics import ArmState
from twolink_reach_ros.core.full_planner import plan_full, stop_full
from twolink_reach_ros.core.params import load_parameters, ParameterError
from twolink_reach_ros.core.planner import plan_goal
from twolink_reach_ros.core.relay import TargetError
from twolink_reach_ros.core.sampling import full_sample_period, trajectory_points
import yaml

#: A fast arm (its motions take under a second), link 2's centre of mass 0.1 m out.
D = 0.1
ARM = HEAVY.replace(com_offset=D)
BOUND = math.sqrt(HEAVY.inertia2 / HEAVY.link2_mass)
NAMES = ('joint1', 'joint2')


def write_params(path, arm, joint2_angle='relative'):
    values = dict(arm.as_dict(), joint2_angle=joint2_angle)
    path.write_text(yaml.safe_dump({'/**': {'ros__parameters': values}}))
    return path


def test_com_offset_is_a_parameter_of_the_arm(tmp_path):
    assert HEAVY.com_offset == 0.0 and ARM.com_offset == D
    assert ARM != HEAVY and ARM.as_dict() == dict(HEAVY.as_dict(), com_offset=D)
    assert load_parameters(write_params(tmp_path / 'p.yaml', ARM)) == ARM.replace(
        joint2_angle='relative')
    assert tr.Arm.from_file(tmp_path / 'p.yaml').com_offset == D
    # every shipped parameter file says it, balanced
    assert load_parameters('config/params.yaml').com_offset == 0.0
    for bad in (BOUND, -1.001 * BOUND, math.nan, math.inf, True, 'x'):
        with pytest.raises(ParameterError, match='com_offset'):
            HEAVY.replace(com_offset=bad)
        with pytest.raises(ParameterError, match='com_offset'):
            SERVER.validate(dict(HEAVY.as_dict(), com_offset=bad))
    assert SERVER.validate(dict(HEAVY.as_dict(), com_offset=D)).arm.com_offset == D
    # the arm's URDF puts link 2's centre of mass there
    from twolink_reach_ros.viz.urdf import urdf_text
    assert f'com_offset d = {D!r} m' in urdf_text(ARM)


def test_a_plan_of_such_an_arm_is_the_full_models_in_the_arms_joint_angles():
    arm = ARM.replace(joint2_angle='relative')
    target_q = (0.6, -0.9)
    plan = tr.plan(arm, target_q)
    phi = to_paper(target_q, 'relative')
    full = plan_full(HEAVY, D, phi)                   # the planner itself, the paper's phi
    assert plan.kind == 'full_model' and plan.T is None and plan.reachable in (True, False)
    assert plan.time_optimal_T == plan.planned_T == full.T
    assert plan.target == target_q and json.loads(plan.to_json())['plan'] == 'full_model'
    for t in np.linspace(-0.1, 1.1 * full.T, 23):
        ours, theirs = plan.state(t), full.state(t)
        for a, b in zip(ours, theirs):
            assert a == from_paper(b, 'relative')
        assert plan.torques(t) == full.torques(t)
    assert plan.switching_times == full.switching_times
    assert plan.record.switching_times == {k: list(v) for k, v in full.switching_times.items()}
    assert max(abs(a - b) for a, b in zip(plan.motion.end, target_q)) <= 1e-9
    # from a moving start, and the stop
    moving = tr.plan(arm, target_q, start=(0.1, 0.2), start_velocity=(1.0, -1.5))
    assert moving.kind == 'full_model' and moving.motion.start_velocity == pytest.approx(
        (1.0, -1.5), abs=1e-12)
    stop = tr.stop(arm, (0.1, 0.2), (1.0, -1.5))
    ref = stop_full(HEAVY, D, to_paper((0.1, 0.2), 'relative'),
                    to_paper((1.0, -1.5), 'relative'))
    assert stop.kind == 'full_stop' and stop.planned_T == ref.T
    assert stop.target == from_paper(ref.target, 'relative') == stop.motion.end
    assert stop.state(stop.planned_T)[1] == (0.0, 0.0)


def test_switching_times_are_the_plans_for_every_kind():
    relay = tr.plan(CASE_A, (0.8, 1.0))
    assert relay.kind == 'relay'
    assert relay.switching_times == {k: tuple(v) for k, v in relay.record.switching_times.items()}
    stop = tr.stop(CASE_A, (0.0, 0.0), (0.2, 0.5))
    assert len(stop.switching_times['M1']) + len(stop.switching_times['M2']) == \
        stop.record.switching_count


def test_the_command_line_refuses_to_draw_a_full_model_plan(tmp_path, capsys):
    from twolink_reach_ros.apps.cli import main
    params = write_params(tmp_path / 'p.yaml', ARM)
    assert main(['plan', '--params', str(params), '0.6', '-0.9', '--plot',
                 str(tmp_path / 'x.png')]) == 2
    assert "--plot draws the paper's model's plans" in capsys.readouterr().err
    assert main(['stop', '--params', str(params), '--start', '0', '0', '--start-velocity',
                 '1', '0']) == 0
    assert json.loads(capsys.readouterr().out)['plan'] == 'full_stop'


def test_a_goal_where_the_arm_rests_and_a_stop_at_rest_need_no_motion():
    for plan in (tr.plan(ARM, (0.2, 0.3), start=(0.2, 0.3)), tr.stop(ARM, (0.2, 0.3), (0, 0))):
        assert plan.kind in ('full_model', 'full_stop') and plan.planned_T == 0.0
        assert plan.target == (0.2, 0.3) and plan.state(0.0) == ((0.2, 0.3), (0, 0), (0, 0))


def test_what_the_full_model_cannot_take_is_refused_with_the_reason():
    with pytest.raises(TargetError, match='gamma must be 0'):
        tr.plan(ARM, (0.5, 0.5), gamma=1)
    with pytest.raises(TargetError, match='beyond the limit'):
        tr.plan(ARM, (0.5, 0.5), start_velocity=(2.0 * ARM.max_velocity1, 0.0))
    with pytest.raises(TargetError, match='finite'):
        tr.stop(ARM, (math.nan, 0.0), (0.1, 0.1))
    # outside_domain reject executes the paper's relay only: nothing of the full model
    assert plan_goal(ARM, (0.0, 0.0), (0.5, 0.5), outside_domain='reject').executed is None


def plans():
    """Plans of both signs of d, from rest and moving, one with a velocity held (code 2)."""
    case = CASE_A.replace(com_offset=0.3 * math.sqrt(CASE_A.inertia2 / CASE_A.link2_mass))
    return [plan_goal(ARM, (0.0, 0.0), (0.6, -0.9)).motion,
            plan_goal(ARM.replace(com_offset=-2 * D), (0.1, 0.2), (-0.7, 1.1),
                      start_velocity=(1.0, -1.5)).motion,
            plan_goal(case, (0.0, 0.0), (-1.2, 1.5)).motion]


def test_jtc_follows_the_trajectory_of_a_full_model_plan_within_the_stated_bound():
    motions = plans()
    assert any(2 in codes or -2 in codes for codes in motions[2].codes)     # a held velocity
    for motion in motions:
        points = trajectory_points(motion, 0.0)
        assert np.max(np.diff(points.times)) <= full_sample_period(motion) + 1e-9  # (ns stamps)
        t = np.linspace(0.0, points.times[-1], 801)
        spline = quintic_positions(points.times, points.positions, points.velocities,
                                   points.accelerations, t)
        exact, _, _ = motion.sample(t)
        assert np.max(np.abs(spline - exact)) <= tolerances.FULL_INTERPOLATION


def jtc_efforts(times, efforts, at):
    """Return JTC's efforts at ``at`` (s): linear between two points (trajectory.cpp)."""
    i = np.clip(np.searchsorted(times, at, side='right') - 1, 0, len(times) - 2)
    fraction = ((at - times[i]) / (times[i + 1] - times[i]))[:, None]
    return efforts[i] + (efforts[i + 1] - efforts[i]) * fraction


def test_jtc_interpolates_the_efforts_of_a_full_model_plan_within_the_stated_bound():
    """
    The points' efforts, linear in time, against the plan's torques away from its switchings.

    On an arc that holds a velocity the torque changes with the state: the
    points every full_sample_period follow it within tolerances.FULL_EFFORT
    of each torque limit; at a switching the torque jumps within the 1 ns
    before the point that starts the next arc. Also an arm with d at 0.6
    sqrt(I2 / m2), where link 1's velocity is held by M2.
    """
    case = CASE_A.replace(com_offset=0.6 * math.sqrt(CASE_A.inertia2 / CASE_A.link2_mass))
    motions = [*plans(), plan_goal(case, (0.0, 0.0), (-1.2, 1.5)).motion]
    assert any(3 in codes or -3 in codes for codes in motions[-1].codes)
    held = 0.0
    for motion, arm in zip(motions, (ARM, ARM, CASE_A, CASE_A)):
        points = trajectory_points(motion, 0.0)
        t = np.linspace(0.0, points.times[-1], 4001)
        bounds = np.asarray(motion.times)
        t = t[np.min(np.abs(t[:, None] - bounds[None, :]), axis=1) > 2e-9]
        limits = np.array([arm.max_torque1, arm.max_torque2])
        exact = motion.efforts(t)
        error = np.abs(jtc_efforts(points.times, points.efforts, t) - exact) / limits
        assert np.max(error) <= tolerances.FULL_EFFORT, np.max(error)
        i = np.clip(np.searchsorted(points.times, t, side='right') - 1, 0, len(points) - 2)
        held = max(held, float(np.max(np.abs(points.efforts[i] - exact) / limits)))
    assert held > 10 * tolerances.FULL_EFFORT      # a hold of each point's effort would not


@pytest.mark.parametrize('effort', [False, True])
def test_the_simulator_with_the_plants_com_offset_ends_a_full_goal_at_its_target(effort):
    """
    Feed-forward, no feedback: within 1e-4 rad.

    The torques are the trajectory's efforts interpolated as JTC does, or
    without efforts the model's inverse dynamics of the points.
    """
    for motion, d in zip(plans()[:2], (D, -2 * D)):
        points = trajectory_points(motion, 0.0)
        rows = [(points.positions[i].tolist(), points.velocities[i].tolist(),
                 points.accelerations[i].tolist(),
                 points.efforts[i].tolist() if effort else [], int(points.time_ns[i]))
                for i in range(len(points))]
        trajectory = ReceivedTrajectory.from_message('g', 0, NAMES, rows, NAMES, 'absolute')
        arm = HEAVY.replace(com_offset=d)
        core = SimulatorCore(SIMULATOR.validate(dict(arm.as_dict(), joint2_angle='absolute',
                                                     plant_com_offset=d)))
        core.state = ArmState(motion.start, motion.start_velocity)
        statuses = core.receive(trajectory)
        while core.moving:
            statuses += core.advance(core.time_ns + 10_000_000)
        assert statuses[-1].state == 'done'
        assert max(abs(a - b) for a, b in zip(core.state.position, motion.end)) <= 1e-4
        assert max(statuses[-1].final_velocity_error) <= 1e-4


def test_plan_batch_plans_each_row_with_the_full_model(tmp_path):
    params = write_params(tmp_path / 'p.yaml', ARM)
    table = tmp_path / 'rows.csv'
    table.write_text('start1,start2,target1,target2\n0,0,0.6,-0.9\n0,0,nan,1\n')
    out = subprocess.run([sys.executable, '-m', 'twolink_reach_ros', 'plan', '--params',
                          str(params), '--batch', str(table)], capture_output=True, text=True,
                         check=True).stdout.splitlines()
    first, bad = (json.loads(line) for line in out)
    assert first['plan'] == 'full_model' and first['target'] == [0.6, -0.9]
    assert first['time_optimal_T'] == tr.plan(ARM.replace(joint2_angle='relative'),
                                              (0.6, -0.9)).time_optimal_T
    assert not bad['accepted'] and 'target1' in bad['error']


def test_the_server_core_plans_a_goal_with_the_arms_com_offset():
    from twolink_reach_ros.control.server_core import ServerCore
    from twolink_reach_ros.control.server_state import PublishResult, PublishTrajectory
    actions = {}
    for mode in ('velocity_limited', 'reject'):
        core = ServerCore(SERVER.validate(dict(ARM.as_dict(), joint2_angle='absolute',
                                               outside_domain=mode)))
        core.on_joint_state(NAMES, [0.0, 0.0], [0.0, 0.0], 1, 100.0)
        actions[mode] = core.on_goal('g', NAMES, [0.6, -0.9], 100.0)
    sent = [a for a in actions['velocity_limited'] if isinstance(a, PublishTrajectory)]
    assert len(sent) == 1 and sent[0].motion.T == plan_full(HEAVY, D, (0.6, -0.9)).T
    refused = [a.record for a in actions['reject'] if isinstance(a, PublishResult)]
    assert refused[0].outcome == 'rejected' and 'full model' in refused[0].reason


def test_the_verdict_from_rest_says_whether_the_target_is_in_r_d():
    from twolink_reach_ros.core.full_domain import relay_full
    arm = CASE_A.replace(com_offset=0.3 * math.sqrt(CASE_A.inertia2 / CASE_A.link2_mass))
    seen = set()
    # targets inside R(M*) and beyond it (case (A)'s link 1 limit binds early)
    for target in ((0.2, 0.3), (0.6, -0.4), (1.5, 2.5)):
        record = tr.plan(arm, target).record
        relay = relay_full(arm.replace(com_offset=0.0), arm.com_offset, target)
        assert relay.exists
        assert record.reachable == relay.in_domain
        assert record.violated == [n for n, v in zip(('max_velocity1', 'max_velocity2'),
                                                     relay.violated) if v]
        # the relay's peaks are its own: within both limits exactly when in R_d(M*)
        within = (record.peak_velocity[0] <= arm.max_velocity1 * (1 + 1e-9)
                  and record.peak_velocity[1] <= arm.max_velocity2 * (1 + 1e-9))
        assert within == record.reachable
        if record.reachable:
            # a relay within the limits is a feasible motion: the minimum is no slower
            assert record.time_optimal_T <= relay.T * (1 + 1e-9)
        seen.add(record.reachable)
    assert seen == {True, False}
    # from a moving start the relay of section 3 does not apply
    moving = tr.plan(arm, (0.2, 0.3), start_velocity=(0.01, 0.0)).record
    assert moving.reachable is None and moving.peak_velocity is None


def test_a_moved_target_continues_the_running_plan():
    """
    A streamed target: the plan from a state on the running plan starts from its arcs.

    Two routes to one answer: the continuation of the running plan's
    sequence and the full search from the balanced plans give the same T;
    the continued plan, integrated by the independent integrator under its
    own torques, ends at the new target at rest within the limits.
    """
    from oracles.full_integration import end_error, integrate
    d = 0.1
    first = plan_full(HEAVY, d, (-0.3, 0.25))
    t = 0.05
    arcs = first.motion.arcs_after(t)
    assert math.isclose(sum(a[2] for a in arcs) * HEAVY.time_scale, first.T - t, rel_tol=1e-12)
    assert sum(a[2] for a in first.motion.arcs_after(0.0)) * HEAVY.time_scale == \
        pytest.approx(first.T, rel=1e-12)
    position, velocity, _ = first.state(t)
    target = (-0.32, 0.22)
    cold = plan_full(HEAVY, d, target, start=position, start_velocity=velocity)
    warm = plan_full(HEAVY, d, target, start=position, start_velocity=velocity, warm=arcs)
    assert [name for name, _, _ in warm.stats['tried']] == ['running plan']
    assert cold.certified and warm.certified
    assert warm.T == pytest.approx(cold.T, rel=1e-9)
    result = integrate(HEAVY, d, position, velocity, warm.motion.torques_at,
                       list(warm.motion.times))
    assert end_error(result, target) <= 1e-6
    assert result.max_velocity[0] <= HEAVY.max_velocity1 * (1.0 + 1e-6)
    assert result.max_velocity[1] <= HEAVY.max_velocity2 * (1.0 + 1e-6)
    # the same through the goal planner the server calls, given the running motion
    arm = HEAVY.replace(com_offset=d)
    answer = plan_goal(arm, position, target, start_velocity=velocity,
                       running=(first.motion, t))
    assert answer.full.stats['tried'][0][0] == 'running plan'
    assert answer.full.T == pytest.approx(cold.T, rel=1e-9)

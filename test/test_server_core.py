"""
The reach_server's decisions without ROS: events in, actions out, in milliseconds.

An ideal arm follows each published trajectory (its Motion, from its start
instant) and reports joint states; the tests check what the server decides
from them: one verdict and one result per goal, success only after the
plan's end within the tolerances, corrections, aborts, queue and reject.
"""

import math

from hypothesis import given, settings, strategies as st
from parameter_sets import CASE_A
import pytest

from twolink_reach_ros.control.node_parameters import SERVER
from twolink_reach_ros.control.server_core import ServerCore
from twolink_reach_ros.control.server_state import (Log, PublishResult, PublishTrajectory,
                                                    PublishVerdict)
from twolink_reach_ros.core.conventions import from_paper
from twolink_reach_ros.core.records import StatusRecord
from twolink_reach_ros.core.units import NS

NAMES = ('joint1', 'joint2')


def make_settings(**overrides):
    values = dict(CASE_A.as_dict(), **overrides)
    return SERVER.validate(values)


class Arm:
    """An ideal arm: follows the last trajectory exactly from its start instant."""

    def __init__(self, core, position=(0.0, 0.0)):
        self.core = core
        self.position = tuple(position)
        self.velocity = (0.0, 0.0)
        self.now_ns = 10 * NS
        self.wall = 100.0
        self.motion = None
        self.start_ns = None
        self.verdicts, self.results, self.trajectories, self.logs = [], [], [], []
        self.offset = (0.0, 0.0)        # where the arm ends off the plan (a model error)

    def take(self, actions):
        for action in actions:
            if isinstance(action, PublishVerdict):
                self.verdicts.append(action.record)
            elif isinstance(action, PublishResult):
                self.results.append(action.record)
            elif isinstance(action, PublishTrajectory):
                self.trajectories.append(action)
                self.motion = action.motion
                self.start_ns = action.stamp_ns or self.now_ns
            elif isinstance(action, Log):
                self.logs.append(action)
        return actions

    def goal(self, target, goal_id='', names=NAMES):
        return self.take(self.core.on_goal(goal_id, list(names), list(target), self.wall))

    def advance(self, seconds, rate=100.0):
        """Let time pass, publishing joint states at ``rate`` Hz of the arm's clock."""
        steps = max(1, int(round(seconds * rate)))
        for _ in range(steps):
            self.now_ns += int(NS / rate)
            self.wall += 1.0 / rate
            if self.motion is not None and self.now_ns >= self.start_ns:
                t = (self.now_ns - self.start_ns) / NS
                position, velocity, _ = self.motion.state(t)
                if t >= self.motion.T:
                    position = (position[0] + self.offset[0], position[1] + self.offset[1])
                self.position, self.velocity = position, velocity
            convention = self.core.convention           # the arm reports joint angles
            self.take(self.core.on_joint_state(
                list(NAMES), list(from_paper(self.position, convention)),
                list(from_paper(self.velocity, convention)), self.now_ns, self.wall))
            self.take(self.core.on_timer(self.wall))

    def result_of(self, goal_id):
        found = [r for r in self.results if r.goal_id == goal_id]
        assert len(found) <= 1, found
        return found[0] if found else None

    def verdict_of(self, goal_id):
        found = [v for v in self.verdicts if v.goal_id == goal_id]
        assert len(found) == 1, found
        return found[0]


@pytest.fixture
def arm():
    arm = Arm(ServerCore(make_settings()))
    arm.advance(0.05)
    return arm


def test_a_goal_before_any_joint_state_is_rejected_with_a_result():
    arm = Arm(ServerCore(make_settings()))
    arm.goal((0.1, 0.1), 'early')
    assert not arm.verdict_of('early').accepted
    assert 'no joint state' in arm.verdict_of('early').error
    assert arm.result_of('early').outcome == 'rejected' and not arm.trajectories


def test_a_goal_succeeds_after_its_end_within_the_tolerances(arm):
    arm.goal((0.5, 0.3), 'g')
    verdict = arm.verdict_of('g')
    assert verdict.accepted and verdict.trajectory and verdict.reachable
    assert arm.trajectories[-1].stamp_ns == 0           # starts on receipt
    T = arm.trajectories[-1].motion.T
    arm.advance(T - 0.05)
    assert arm.result_of('g') is None                   # not before the end
    arm.advance(0.1)
    result = arm.result_of('g')
    assert result.outcome == 'succeeded' and result.corrections == 0
    assert result.duration == pytest.approx(T, abs=0.011)
    assert result.planned_T == pytest.approx(T)
    assert max(result.final_position_error) < 1e-9
    assert result.end_stamp_ns - result.start_stamp_ns == pytest.approx(T * NS, abs=1.1e7)


def test_a_motion_that_ends_off_target_is_corrected_then_succeeds(arm):
    arm.offset = (5e-3, 0.0)            # the arm ends 5 mrad off, once
    arm.goal((0.5, 0.3), 'off')
    arm.advance(arm.trajectories[-1].motion.T + 0.05)
    assert len(arm.trajectories) == 2 and arm.result_of('off') is None
    correction = arm.trajectories[-1]
    assert correction.goal_id == 'off' and correction.stamp_ns == 0
    assert correction.motion.start == pytest.approx((0.505, 0.8))      # measured, phi
    arm.offset = (0.0, 0.0)
    arm.advance(correction.motion.T + 0.05)
    result = arm.result_of('off')
    assert result.outcome == 'succeeded' and result.corrections == 1


def test_corrections_are_bounded_then_the_goal_is_aborted():
    arm = Arm(ServerCore(make_settings(max_corrections=1)))
    arm.advance(0.05)
    arm.offset = (5e-3, 0.0)
    arm.goal((0.5, 0.3), 'stubborn')
    for _ in range(2):
        arm.advance(arm.trajectories[-1].motion.T + 0.05)
    assert arm.result_of('stubborn') is None            # within goal_time_tolerance
    arm.advance(1.0)
    result = arm.result_of('stubborn')
    assert result.outcome == 'aborted' and result.corrections == 1
    assert 'goal_tolerance' in result.reason and len(arm.trajectories) == 2


def test_an_arm_that_never_stops_is_aborted_after_the_goal_time():
    arm = Arm(ServerCore(make_settings(max_corrections=0)))
    arm.advance(0.05)
    arm.goal((0.5, 0.3), 'runaway')
    T = arm.trajectories[-1].motion.T
    arm.motion = None                   # the arm does not follow: it drifts
    arm.velocity = (0.2, 0.0)
    arm.advance(T + 0.9)
    assert arm.result_of('runaway') is None
    arm.advance(0.2)
    assert arm.result_of('runaway').outcome == 'aborted'
    assert 'goal_time_tolerance' in arm.result_of('runaway').reason


def test_queue_mode_executes_in_order_and_reject_mode_refuses():
    arm = Arm(ServerCore(make_settings(on_busy='queue')))
    arm.advance(0.05)
    arm.goal((0.5, 0.3), 'q1')
    arm.goal((0.2, 0.9), 'q2')
    assert arm.verdict_of('q2').accepted and arm.verdict_of('q2').start == [0.5, 0.3]
    assert [t.goal_id for t in arm.trajectories] == ['q1']
    arm.advance(arm.trajectories[-1].motion.T + 0.05)
    assert arm.result_of('q1').outcome == 'succeeded'
    assert [t.goal_id for t in arm.trajectories] == ['q1', 'q2']
    arm.advance(arm.trajectories[-1].motion.T + 0.05)
    assert arm.result_of('q2').outcome == 'succeeded'
    arm.core.configure(make_settings(on_busy='reject'))
    arm.goal((0.0, 0.0), 'r1')
    arm.goal((0.3, 0.3), 'r2')
    assert arm.result_of('r2').outcome == 'rejected' and 'moving' in arm.verdict_of('r2').error


def test_a_queued_goal_that_the_measured_start_puts_outside_the_domain_says_so():
    # From rest at phi = (0.5, 0.3) the domain of this arm ends at 0.5 (1, -1) (found by
    # bisection of plan_goal); q2 is just inside from q1's target, just outside from
    # where the arm ends, within goal_tolerance of it
    arm = Arm(ServerCore(make_settings(on_busy='queue', outside_domain='reject',
                                       joint2_angle='absolute')))
    arm.advance(0.05)
    arm.goal((0.5, 0.3), 'q1')
    arm.goal((0.5 + 0.4995, 0.3 - 0.4995), 'q2')
    assert arm.verdict_of('q2').accepted and arm.verdict_of('q2').trajectory
    arm.offset = (-0.0009, 0.0009)
    arm.advance(arm.trajectories[-1].motion.T + 0.05)
    assert arm.result_of('q1').outcome == 'succeeded'
    result = arm.result_of('q2')
    assert result.outcome == 'aborted' and 'outside R(M*)' in result.reason
    assert any('queued goal q2 cannot be executed: outside R(M*)' in log.text
               for log in arm.logs)


def test_stale_or_restarted_joint_states_abandon_the_motion_and_the_queue():
    arm = Arm(ServerCore(make_settings(on_busy='queue')))
    arm.advance(0.05)
    arm.goal((0.5, 0.3), 'a')
    arm.goal((0.1, 0.1), 'b')
    silence(arm, 1.5)                   # no joint state for 1.5 s
    assert arm.result_of('a').outcome == 'aborted' and 'stale' in arm.result_of('a').reason
    assert arm.result_of('b').outcome == 'aborted'
    arm.motion, arm.velocity = None, (0.0, 0.0)
    arm.advance(0.05)
    arm.goal((0.4, 0.4), 'c')
    arm.now_ns -= 5 * NS                # a restarted simulator
    arm.advance(0.01)
    assert 'restarted' in arm.result_of('c').reason


def silence(arm, seconds):
    """Let ``seconds`` pass without a joint state, the node's timer ticking every 0.1 s."""
    for _ in range(int(round(seconds / 0.1))):
        arm.wall += 0.1
        arm.take(arm.core.on_timer(arm.wall))


def test_our_own_long_plan_is_not_taken_for_a_silent_arm():
    arm = Arm(ServerCore(make_settings()))
    arm.advance(0.05)
    arm.goal((0.5, 0.3), 'a')
    arm.wall += 1.5                     # we planned for 1.5 s; states wait in our queue
    arm.core.busy_until(arm.wall)
    silence(arm, 0.1)
    assert arm.result_of('a') is None
    silence(arm, 1.1)                   # still nothing: now the arm is silent
    assert 'stale' in arm.result_of('a').reason
    # and a goal after our own work is not planned from that stale state
    arm.wall += 1.3
    arm.core.busy_until(arm.wall)
    arm.goal((0.1, 0.1), 'b')
    assert 'stale' in arm.verdict_of('b').error


def test_a_server_held_up_is_not_taken_for_a_silent_arm():
    """
    Stopped for 0.9 s (SIGSTOP, a starved process): its latest state is that old.

    Its timer's next tick comes 0.9 s after the one before; the states the
    arm sent meanwhile wait in the queue, and the motion goes on. An arm
    silent after it is still found stale.
    """
    arm = Arm(ServerCore(make_settings()))
    arm.advance(0.05)
    arm.goal((0.5, 0.3), 'a')
    arm.advance(0.1)
    arm.wall += 0.9
    arm.take(arm.core.on_timer(arm.wall))
    arm.wall += 0.15                    # (the joint state taken 1.05 s after its send)
    arm.take(arm.core.on_timer(arm.wall))
    assert arm.result_of('a') is None
    arm.advance(0.1)                    # the states of the hold-up, taken
    assert arm.result_of('a') is None and not [log for log in arm.logs if 'stale' in log.text]
    silence(arm, 1.2)
    assert 'stale' in arm.result_of('a').reason


def test_a_trajectory_stamped_zero_that_starts_late_is_not_corrected_before_it_ran():
    """
    The arm starts it later than the instant the server counts from, by more than T.

    (A starved simulator that catches up runs its clock ahead of the
    server's by up to a second; no "moving" status here, as from a foreign
    arm.) At rest where the plan starts, the arm has not begun: no
    correction before the deadline (the end plus goal_time_tolerance). A
    trajectory lost on its way is sent again then.
    """
    arm = Arm(ServerCore(make_settings(goal_time_tolerance=2.0)))
    arm.advance(0.05)
    arm.goal((0.02, 0.01), 'late')
    T = arm.trajectories[-1].motion.T
    arm.start_ns += int((T + 0.5) * NS)
    arm.advance(2 * T + 0.6)
    result = arm.result_of('late')
    assert result.outcome == 'succeeded' and result.corrections == 0, (result, arm.logs)
    arm.goal((0.0, 0.0), 'lost')
    T = arm.trajectories[-1].motion.T
    arm.motion = None
    arm.advance(T + 1.9)
    assert len(arm.trajectories) == 2 and arm.result_of('lost') is None
    arm.advance(0.2)
    assert [t.goal_id for t in arm.trajectories] == ['late', 'lost', 'lost']
    arm.advance(arm.trajectories[-1].motion.T + 0.1)
    result = arm.result_of('lost')
    assert result.outcome == 'succeeded' and result.corrections == 1, result


def near_the_end_of_a_stop():
    """Return an arm stopped at 40 % of a motion, 20 ms before the stop's end, and the stop."""
    arm = Arm(ServerCore(make_settings()))
    arm.advance(0.05)
    arm.goal((0.5, 0.3), 'moving')
    arm.advance(0.4 * arm.trajectories[-1].motion.T)
    arm.take(arm.core.on_stop(arm.wall)[2])
    stop = arm.trajectories[-1]
    arm.advance(stop.motion.T - 0.02)
    return arm, stop


def test_a_stop_that_ends_at_rest_elsewhere_succeeded():
    arm, stop = near_the_end_of_a_stop()
    # the arm came to rest 5 mrad beyond the planned stop (it started late, say)
    arm.motion, arm.velocity = None, (0.0, 0.0)
    arm.position = (stop.motion.end[0] + 0.005, stop.motion.end[1])
    arm.advance(0.1)
    result = arm.result_of('stop-1')
    assert result.outcome == 'succeeded'
    assert max(result.final_position_error) == pytest.approx(0.005, abs=1e-6)


def test_a_stop_still_moving_at_its_end_brakes_again():
    arm, stop = near_the_end_of_a_stop()
    # the arm coasts on at 0.05 rad/s (the stop started late, on an arm without feedback)
    arm.motion, arm.velocity = None, (0.05, 0.0)
    arm.advance(0.1)
    again = arm.trajectories[-1]
    assert again.goal_id == 'stop-1' and again is not stop
    assert again.motion.start_velocity == pytest.approx((0.05, 0.0))
    arm.advance(again.motion.T + 0.1)
    result = arm.result_of('stop-1')
    assert result.outcome == 'succeeded' and result.corrections == 1


def test_status_hints_refine_the_start_and_report_refusals(arm):
    arm.goal((0.5, 0.3), 'hinted')
    exact_start = arm.now_ns + 3_000_000
    arm.start_ns = exact_start
    arm.take(arm.core.on_status(StatusRecord(goal_id='hinted', state='moving',
                                             stamp_ns=exact_start), arm.wall))
    assert arm.core.active.start_ns == exact_start
    arm.advance(arm.trajectories[-1].motion.T + 0.05)
    result = arm.result_of('hinted')
    assert result.outcome == 'succeeded' and result.start_stamp_ns == exact_start
    assert result.duration == pytest.approx((result.end_stamp_ns - exact_start) / NS)
    arm.goal((0.0, 0.0), 'refused')
    arm.take(arm.core.on_status(StatusRecord(goal_id='refused', state='aborted',
                                             stamp_ns=arm.now_ns, reason='too far'),
                                arm.wall))
    assert arm.result_of('refused').outcome == 'aborted'
    assert 'too far' in arm.result_of('refused').reason


def test_outside_domain_reject_and_too_long_trajectories_are_rejected():
    arm = Arm(ServerCore(make_settings(outside_domain='reject', max_trajectory_points=50,
                                       sample_period=0.01)))
    arm.advance(0.05)
    arm.goal((2.0, -2.0), 'outside')
    assert arm.verdict_of('outside').accepted and not arm.verdict_of('outside').trajectory
    assert arm.result_of('outside').outcome == 'rejected'
    arm.goal((0.5, 0.3), 'long')        # T = 4.9 s: 490 points at 0.01 s
    assert not arm.verdict_of('long').accepted
    assert 'max_trajectory_points' in arm.verdict_of('long').error
    assert arm.result_of('long').outcome == 'rejected' and not arm.trajectories


def test_joint2_angle_relative_converts_at_the_boundary_only():
    absolute = Arm(ServerCore(make_settings(joint2_angle='absolute')))
    relative = Arm(ServerCore(make_settings(joint2_angle='relative')))
    for arm in (absolute, relative):
        arm.advance(0.05)
    # the same physical target: phi = (0.5, 0.8), q = (0.5, 0.3)
    absolute.goal((0.5, 0.8), 'same')
    relative.goal((0.5, 0.3), 'same')
    a, r = absolute.verdict_of('same'), relative.verdict_of('same')
    assert a.region == r.region and a.T == r.T and a.switching_times == r.switching_times
    assert a.target == [0.5, 0.8] and r.target == [0.5, 0.3]
    assert r.joint2_angle == 'relative'
    assert absolute.trajectories[0].motion == relative.trajectories[0].motion


def test_a_goal_while_moving_preempts_from_the_exact_state_at_the_switch(arm):
    arm.goal((0.5, 0.3), 'A')
    first = arm.trajectories[-1].motion
    arm.advance(0.3 * first.T)
    switch_expected = arm.now_ns + int(0.05 * NS)
    arm.goal((-0.2, 0.4), 'B')
    verdict = arm.verdict_of('B')
    assert verdict.accepted and verdict.preempts == 'A' and verdict.plan == 'moving_start'
    assert verdict.reachable is None and verdict.region is None and any(verdict.start_velocity)
    second = arm.trajectories[-1]
    assert second.goal_id == 'B' and second.stamp_ns == verdict.start_stamp_ns
    assert second.stamp_ns == switch_expected
    # the new plan starts at the running plan's exact state at t_s
    position, velocity, _ = first.state(
        (second.stamp_ns - arm.result_of('A').start_stamp_ns) / NS)
    assert second.motion.start == pytest.approx(position, abs=1e-12)
    assert second.motion.start_velocity == pytest.approx(velocity, abs=1e-12)
    a = arm.result_of('A')
    assert a.outcome == 'preempted' and a.end_stamp_ns == second.stamp_ns
    arm.advance(second.motion.T + 0.2)
    b = arm.result_of('B')
    assert b.outcome == 'succeeded' and max(b.final_position_error) < 1e-9
    assert b.duration == pytest.approx(second.motion.T, abs=0.011)


def test_ten_goals_in_a_row_each_preempt_the_last(arm):
    targets = [(0.1 * k, 0.3 - 0.05 * k) for k in range(1, 11)]
    for k, target in enumerate(targets):
        arm.goal(target, f'row-{k}')
        arm.advance(0.2)
    arm.advance(arm.trajectories[-1].motion.T + 0.1)
    outcomes = [arm.result_of(f'row-{k}').outcome for k in range(10)]
    assert outcomes == ['preempted'] * 9 + ['succeeded']
    assert [arm.verdict_of(f'row-{k}').preempts for k in range(1, 10)] == [
        f'row-{k}' for k in range(9)]


def test_a_stop_brakes_in_minimum_time_and_drops_the_queue():
    arm = Arm(ServerCore(make_settings(on_busy='queue')))
    arm.advance(0.05)
    arm.goal((0.5, 0.3), 'moving')
    arm.goal((0.0, 0.0), 'queued')
    motion = arm.trajectories[-1].motion
    arm.advance(0.4 * motion.T)
    success, message, actions = arm.core.on_stop(arm.wall)
    arm.take(actions)
    assert success and message.startswith('stop-1: stopping at')
    stop = arm.trajectories[-1]
    assert stop.goal_id == 'stop-1' and stop.stamp_ns > arm.now_ns
    # the stop's own verdict: its plan, what it preempts and when it starts (the recorder
    # keeps the stop as a run of its own)
    verdict = arm.verdict_of('stop-1')
    assert verdict.accepted and verdict.plan == 'stop' and verdict.trajectory
    assert verdict.preempts == 'moving' and verdict.start_stamp_ns == stop.stamp_ns
    assert verdict.planned_T == pytest.approx(stop.motion.T, abs=1e-12)
    assert arm.result_of('moving').outcome == 'preempted'
    assert arm.result_of('queued').outcome == 'aborted'
    assert 'stop' in arm.result_of('queued').reason
    assert any('queued goal queued dropped' in log.text for log in arm.logs)
    # the stop starts at the exact state at t_s and ends at rest where it said
    start = arm.result_of('moving').start_stamp_ns
    position, velocity, _ = motion.state((stop.stamp_ns - start) / NS)
    assert stop.motion.start == pytest.approx(position, abs=1e-12)
    assert stop.motion.start_velocity == pytest.approx(velocity, abs=1e-12)
    end = from_paper(stop.motion.end, 'relative')
    assert f'[{end[0]:.6g}, {end[1]:.6g}]' in message
    arm.advance(stop.motion.T + 0.1)
    assert arm.result_of('stop-1').outcome == 'succeeded'
    assert arm.velocity == (0.0, 0.0) and arm.position == pytest.approx(stop.motion.end)
    success, message, _ = arm.core.on_stop(arm.wall)
    assert success and 'at rest' in message


GOAL = st.tuples(st.floats(-1.0, 1.0), st.floats(-1.0, 1.0))
EVENTS = st.lists(st.one_of(
    st.tuples(st.just('goal'), GOAL),
    st.tuples(st.just('bad'), st.just(None)),
    st.tuples(st.just('wait'), st.floats(0.0, 6.0)),
    st.tuples(st.just('stale'), st.just(None))), max_size=12)


@settings(max_examples=30, deadline=None)
@given(events=EVENTS, mode=st.sampled_from(['preempt', 'queue', 'reject']))
def test_every_goal_gets_one_verdict_and_one_result(events, mode):
    arm = Arm(ServerCore(make_settings(on_busy=mode)))
    arm.advance(0.05)
    sent = []
    for number, (kind, value) in enumerate(events):
        goal_id = f'g{number}'
        if kind == 'goal':
            sent.append(goal_id)
            arm.goal(value, goal_id)
        elif kind == 'bad':
            sent.append(goal_id)
            arm.goal((math.nan, 0.0), goal_id)
        elif kind == 'wait':
            arm.advance(value, rate=50.0)
        else:
            arm.wall += 2.0
            arm.take(arm.core.on_timer(arm.wall))
            arm.advance(0.05)
    for _ in range(60):
        if arm.core.active is None and not arm.core.queue:
            break
        arm.advance(1.0, rate=10.0)
    for goal_id in sent:
        verdict = arm.verdict_of(goal_id)
        result = arm.result_of(goal_id)
        assert result is not None, goal_id
        sent_trajectory = any(t.goal_id == goal_id for t in arm.trajectories)
        # rejected exactly when no trajectory was planned; done only if one was sent
        assert (result.outcome == 'rejected') == (not verdict.trajectory)
        if result.outcome in ('succeeded', 'preempted'):
            assert sent_trajectory
        if not verdict.accepted:
            assert result.outcome == 'rejected'
    assert arm.core.active is None and not arm.core.queue


def test_a_torque_margin_plans_with_less_torque_and_the_verdict_says_so():
    plain = Arm(ServerCore(make_settings()))
    margin = Arm(ServerCore(make_settings(torque_margin=0.1)))
    for arm in (plain, margin):
        arm.advance(0.05)
        arm.goal((0.5, 0.3), 'm')
    full, reduced = plain.verdict_of('m'), margin.verdict_of('m')
    # the relay's time scales with 1 / sqrt(torque): T / sqrt(0.9)
    assert reduced.planned_T == pytest.approx(full.planned_T / 0.9 ** 0.5, rel=1e-12)
    assert max(abs(m1) for _, m1, _ in reduced.segments) == pytest.approx(
        0.9 * CASE_A.max_torque1)


def test_every_refused_goal_is_logged_once_with_its_reason():
    # the node logs only the core's Log actions: one warning per refused goal, none else
    arm = Arm(ServerCore(make_settings(max_trajectory_points=2000, sample_period=0.01,
                                       on_busy='reject')))
    refused = {'early': arm.goal((0.1, 0.1), 'early')}          # no joint state yet
    arm.advance(0.05)
    refused['one-joint'] = arm.goal((0.1,), 'one-joint', names=('joint1',))
    refused['too-far'] = arm.goal((40.0, -30.0), 'too-far')      # too many points
    refused['not-finite'] = arm.goal((math.nan, 0.1), 'not-finite')
    accepted = arm.goal((0.5, 0.3), 'fine')
    refused['while-moving'] = arm.goal((0.2, 0.1), 'while-moving')
    for goal_id, actions in refused.items():
        verdict = next(a.record for a in actions if isinstance(a, PublishVerdict))
        assert not verdict.accepted and verdict.error
        logs = [a for a in actions if isinstance(a, Log)]
        assert [(log.level, log.text) for log in logs] == [
            ('warning', f'goal {goal_id}: {verdict.error}')], goal_id
    assert not any(isinstance(a, Log) for a in accepted)


def test_the_core_follows_the_arm_only_while_a_motion_runs_or_waits():
    """follows_the_arm: every joint state counts from a goal's trajectory to its result."""
    arm = Arm(ServerCore(make_settings(on_busy='queue')))
    arm.advance(0.05)
    assert not arm.core.follows_the_arm
    arm.goal((0.5, 0.3), 'q1')
    arm.goal((0.2, 0.9), 'q2')
    assert arm.core.follows_the_arm
    arm.advance(arm.trajectories[-1].motion.T + 0.05)
    assert arm.result_of('q1').outcome == 'succeeded' and arm.core.follows_the_arm   # q2 runs
    arm.advance(arm.trajectories[-1].motion.T + 0.05)
    assert arm.result_of('q2').outcome == 'succeeded' and not arm.core.follows_the_arm
    arm.goal((0.1, 0.1), 'bad', names=('a', 'b'))     # refused: nothing to follow
    assert not arm.verdict_of('bad').accepted and not arm.core.follows_the_arm


def test_at_rest_the_latest_joint_state_alone_gives_the_same_answer_as_all_of_them():
    """What the node relies on when it reads joint states only when a goal comes, at rest."""
    every, latest = Arm(ServerCore(make_settings())), Arm(ServerCore(make_settings()))
    every.advance(1.0)                          # 100 joint states at rest, each taken
    latest.now_ns, latest.wall = every.now_ns, every.wall
    latest.take(latest.core.on_joint_state(list(NAMES), [0.0, 0.0], [0.0, 0.0],
                                           latest.now_ns, latest.wall))     # the last alone
    for arm in (every, latest):
        arm.wall += 0.05
        arm.goal((0.5, 0.3), 'g')
    assert every.verdict_of('g') == latest.verdict_of('g')
    assert every.trajectories[0].stamp_ns == latest.trajectories[0].stamp_ns
    assert every.trajectories[0].motion.T == latest.trajectories[0].motion.T

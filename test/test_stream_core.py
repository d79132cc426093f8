"""
Streamed targets without ROS: the server's core drives the simulator's core, in milliseconds.

A :class:`Loop` joins the two pure cores as the nodes do over DDS: the
server's trajectories reach the simulator ``delay`` later (as messages, its
points sampled), the simulator's joint states reach the server at 100 Hz, its
statuses at once. Time is the simulated clock in steps of 1 ms (the server's
wall clock runs with it, and its plans take none of it unless told:
:class:`TimedPlans`). The checks do not trust the planner: velocities
against the limits (2.5) in every step, each sent plan's torques against
the limits, the end against the target.
"""

import math

import numpy as np
from parameter_sets import CASE_A, HEAVY
import pytest

from twolink_reach_ros.control.node_parameters import SERVER, SIMULATOR
from twolink_reach_ros.control.server_core import ServerCore
from twolink_reach_ros.control.server_state import (PublishResult, PublishTrajectory,
                                                    PublishVerdict)
from twolink_reach_ros.control.sim_core import ReceivedTrajectory, SimulatorCore
from twolink_reach_ros.core.conventions import from_paper, to_paper
from twolink_reach_ros.core.records import StatusRecord
from twolink_reach_ros.core.sampling import trajectory_points
from twolink_reach_ros.core.units import NS

NAMES = ('joint1', 'joint2')
MS = 1_000_000


class TimedPlans(ServerCore):
    """
    A server core whose every plan takes ``seconds`` of the loop's time (0: none).

    Its plans are timed by a clock of their own (ServerCore.clock), which
    only they advance: what a plan costs does not depend on the machine's load.
    """

    def __init__(self, settings, seconds):
        super().__init__(settings)
        self.seconds = seconds
        self.elapsed = 0.0
        self.clock = lambda: self.elapsed

    def plan_answer(self, *args, **kwargs):
        self.elapsed += self.seconds
        return super().plan_answer(*args, **kwargs)


class Loop:
    """The server's core and the simulator's core, joined as the nodes are (see above)."""

    def __init__(self, arm=HEAVY, delay_ms=5, convention='absolute', simulator=(),
                 plan_ms=0, timed_plans=True, **server):
        """
        ``plan_ms``: every plan takes that long (TimedPlans), its trajectory comes later.

        ``timed_plans`` false: the plans take the wall time they take.
        """
        values = dict(arm.as_dict(), joint2_angle=convention)
        settings = SERVER.validate(dict(values, **server))
        self.server = (TimedPlans(settings, plan_ms / 1e3) if timed_plans
                       else ServerCore(settings))
        self.sim = SimulatorCore(SIMULATOR.validate(dict(values, **dict(simulator))))
        self.sim.time_ns = 10 * NS
        self.arm = arm
        self.convention = convention
        # a trajectory reaches the simulator after the plan and the transport
        self.delay_ns = (delay_ms + plan_ms) * MS
        self.in_flight = []         # (arrival ns, ReceivedTrajectory)
        self.verdicts, self.results, self.trajectories, self.statuses = [], [], [], []
        self.peak_velocity_ratio = 0.0
        self.step(20)

    @property
    def now_ns(self):
        return self.sim.time_ns

    @property
    def wall(self):
        return self.now_ns / NS

    def take(self, actions):
        for action in actions:
            if isinstance(action, PublishVerdict):
                self.verdicts.append(action.record)
            elif isinstance(action, PublishResult):
                self.results.append(action.record)
            elif isinstance(action, PublishTrajectory):
                self.trajectories.append(action)
                points = trajectory_points(action.motion, self.server.settings.sample_period,
                                           self.convention)
                rows = [(points.positions[i].tolist(), points.velocities[i].tolist(),
                         points.accelerations[i].tolist(), [], int(points.time_ns[i]))
                        for i in range(len(points))]
                message = ReceivedTrajectory.from_message(action.goal_id, action.stamp_ns,
                                                          NAMES, rows, NAMES, self.convention)
                self.in_flight.append((self.now_ns + self.delay_ns, message))
        return actions

    def _statuses(self, statuses):
        for status in statuses:
            self.statuses.append(status)
            self.take(self.server.on_status(status, self.wall))

    def step(self, milliseconds=1):
        """Let ``milliseconds`` pass: deliveries, 1 ms of simulation, joint states at 100 Hz."""
        for _ in range(milliseconds):
            arrived = [m for at, m in self.in_flight if at <= self.now_ns]
            self.in_flight = [(at, m) for at, m in self.in_flight if at > self.now_ns]
            for message in arrived:
                self._statuses(self.sim.receive(message))
            self._statuses(self.sim.advance(self.now_ns + MS))
            w = self.sim.state.velocity
            self.peak_velocity_ratio = max(self.peak_velocity_ratio,
                                           abs(w[0]) / self.arm.max_velocity1,
                                           abs(w[1]) / self.arm.max_velocity2)
            if self.now_ns % (10 * MS) == 0:
                position = from_paper(self.sim.state.position, self.convention)
                velocity = from_paper(self.sim.state.velocity, self.convention)
                self.take(self.server.on_joint_state(list(NAMES), list(position),
                                                     list(velocity), self.now_ns, self.wall))
                self.take(self.server.on_timer(self.wall))
            # the node's stream timer fires when the next target may be planned
            self.take(self.server.on_stream_timer(self.wall))

    def target(self, position, stream_id='joystick', names=NAMES):
        return self.take(self.server.on_target(stream_id, list(names), list(position),
                                               self.wall))

    def goal(self, position, goal_id):
        return self.take(self.server.on_goal(goal_id, list(NAMES), list(position), self.wall))

    def stop(self):
        return self.take(self.server.on_stop(self.wall)[2])

    def settle(self, seconds=5.0):
        """Step until the server has nothing active (at most ``seconds``)."""
        for _ in range(int(seconds * 1000)):
            if self.server.active is None and not self.in_flight and not self.sim.moving:
                return
            self.step()
        raise AssertionError('the motion did not end')

    def of(self, goal_id):
        """Return the verdicts, results, trajectories and statuses of ``goal_id``."""
        return ([v for v in self.verdicts if v.goal_id == goal_id],
                [r for r in self.results if r.goal_id == goal_id],
                [t for t in self.trajectories if t.goal_id == goal_id],
                [s for s in self.statuses if s.goal_id == goal_id])

    def position(self):
        return from_paper(self.sim.state.position, self.convention)


def circle(t, center, radius=0.3, frequency=0.2):
    angle = 2.0 * math.pi * frequency * t
    return (center[0] + radius * math.cos(angle), center[1] + radius * math.sin(angle))


def torque_ratio(motion, arm):
    """Return the largest |torque| of a plan over its limit."""
    return max((max(abs(m1) / arm.max_torque1, abs(m2) / arm.max_torque2)
                for m1, m2 in motion.torques), default=0.0)


@pytest.mark.parametrize('convention', ['absolute', 'relative'])
def test_a_circle_streamed_at_100_hz_is_followed_within_the_limits_to_its_end(convention):
    loop = Loop(convention=convention)
    start = loop.position()
    center = (start[0] - 0.3, start[1])         # the circle starts where the arm is
    t0 = loop.wall
    sent = []
    while loop.wall - t0 < 4.0:
        sent.append(circle(loop.wall - t0, center))
        loop.target(sent[-1])
        loop.step(10)
    for _ in range(300):                        # then held, still streamed
        loop.target(sent[-1])
        loop.step(10)
    verdicts, results, trajectories, statuses = loop.of('joystick')
    assert len(verdicts) == 1 and verdicts[0].accepted and verdicts[0].stream
    assert verdicts[0].preempts is None and verdicts[0].start_stamp_ns == trajectories[0].stamp_ns
    # one plan per target (each one differs), every one stamped ahead of its arrival
    assert len(trajectories) == len(sent)
    assert all(t.stamp_ns > 0 for t in trajectories)
    assert [s.state for s in statuses] == ['moving', 'done']
    assert loop.sim.late_count == 0
    assert loop.peak_velocity_ratio <= 1.0 + 1e-6
    assert max(torque_ratio(t.motion, HEAVY) for t in trajectories) <= 1.0 + 1e-9
    # each plan starts at the exact state of the one before at its switch
    for before, after in zip(trajectories, trajectories[1:]):
        position, velocity, _ = before.motion.state((after.stamp_ns - before.stamp_ns) / NS)
        assert after.motion.start == pytest.approx(position, abs=1e-12)
        assert after.motion.start_velocity == pytest.approx(velocity, abs=1e-12)
    assert len(results) == 1 and results[0].outcome == 'succeeded'
    # exact up to the whole-ns stamps of the switchings (test_sim_core.stamp_tolerance),
    # over some 700 plans in a row
    assert max(results[0].final_position_error) < 1e-5
    assert loop.position() == pytest.approx(sent[-1], abs=1e-5)
    assert max(map(abs, loop.sim.state.velocity)) < 1e-6
    assert results[0].planned_T == pytest.approx(
        (trajectories[-1].stamp_ns - trajectories[0].stamp_ns) / NS
        + trajectories[-1].motion.T, abs=1e-9)


def test_a_target_right_after_the_server_was_held_up_waits_for_the_queued_joint_states():
    """
    The server stopped 1.05 s (SIGSTOP) while the arm came to rest at its last target.

    When it runs again, a newer target comes before the joint states sent
    meanwhile (and before its timer): the latest state it has taken is older
    than joint_state_timeout, yet the arm is not silent. The target waits for
    them, and the stream goes on: one verdict, one result, at the new target.
    """
    loop = Loop()
    start = loop.position()
    target = (start[0] + 0.2, start[1])
    for _ in range(30):
        loop.target(target)
        loop.step(10)
    queued = []
    for _ in range(1050):                       # the server held up, the arm goes on
        queued += loop.sim.advance(loop.now_ns + MS)
    assert [s.state for s in queued] == ['done']
    moved = (target[0], target[1] + 0.2)
    loop.target(moved)
    loop.take(loop.server.on_stream_timer(loop.wall))
    loop._statuses(queued)
    for _ in range(300):
        loop.target(moved)
        loop.step(10)
    verdicts, results, trajectories, statuses = loop.of('joystick')
    assert len(verdicts) == 1 and [r.outcome for r in results] == ['succeeded'], (
        verdicts, results)
    assert max(abs(a - b) for a, b in zip(loop.position(), moved)) <= 1e-3


def test_targets_faster_than_target_period_wait_and_only_the_latest_is_planned():
    loop = Loop(target_period=0.01)
    start = loop.position()
    sent = []
    for k in range(300):                        # 1 kHz for 0.3 s
        sent.append((start[0] + 0.001 * k, start[1] - 0.0005 * k))
        loop.target(sent[-1])
        loop.step(1)
    loop.settle()
    trajectories = loop.of('joystick')[2]
    stamps = [t.stamp_ns for t in trajectories]
    assert min(b - a for a, b in zip(stamps, stamps[1:])) >= 10 * MS
    assert 25 <= len(trajectories) <= 31
    assert to_paper(sent[-1], 'absolute') == trajectories[-1].motion.end   # the latest wins
    assert loop.of('joystick')[1][0].outcome == 'succeeded'


def test_a_held_target_is_not_planned_again_and_a_moved_one_starts_the_stream_again():
    loop = Loop()
    start = loop.position()
    target = (start[0] + 0.2, start[1] + 0.1)
    for _ in range(100):
        loop.target(target)
        loop.step(10)
    verdicts, results, trajectories, _ = loop.of('joystick')
    assert len(trajectories) == 1 and len(verdicts) == 1
    assert [r.outcome for r in results] == ['succeeded']
    loop.target((target[0] + 1e-4, target[1]))  # within goal_tolerance: held
    loop.step(100)
    assert len(loop.trajectories) == 1
    loop.target((target[0] - 0.1, target[1]))   # moved: the same stream again
    loop.settle()
    verdicts, results, trajectories, _ = loop.of('joystick')
    assert len(verdicts) == 2 and len(trajectories) == 2
    assert [r.outcome for r in results] == ['succeeded', 'succeeded']


def test_a_goal_replaces_the_stream_whose_targets_then_wait_for_a_change():
    loop = Loop()
    start = loop.position()
    for k in range(50):
        loop.target((start[0] + 0.004 * k, start[1]))
        loop.step(10)
    loop.goal((start[0] - 0.3, start[1] + 0.2), 'goal')
    stream_results = loop.of('joystick')[1]
    assert [(r.outcome, r.reason) for r in stream_results] == [('preempted',
                                                                'preempted by goal')]
    assert loop.of('goal')[0][0].preempts == 'joystick'
    # the stream goes on publishing, held: ignored while the goal runs (one verdict says so),
    # and after it (the target has not changed)
    for _ in range(300):
        loop.target((start[0] + 0.196, start[1]))
        loop.step(10)
    verdicts = loop.of('joystick')[0]
    assert len(verdicts) == 2 and not verdicts[1].accepted
    assert 'replaced by goal' in verdicts[1].error
    assert [r.outcome for r in loop.of('goal')[1]] == ['succeeded']
    assert loop.position() == pytest.approx((start[0] - 0.3, start[1] + 0.2), abs=1e-6)
    assert len(loop.of('joystick')[2]) == 50
    # moved: the stream starts again, from where the goal left the arm
    loop.target((start[0] + 0.1, start[1]))
    loop.settle()
    assert [r.outcome for r in loop.of('joystick')[1]] == ['preempted', 'succeeded']
    statuses = [s.state for s in loop.statuses]
    assert 'aborted' not in statuses


def test_a_stop_ends_the_stream_and_another_stream_preempts_the_first():
    loop = Loop()
    start = loop.position()
    for k in range(30):
        loop.target((start[0] + 0.01 * k, start[1]), stream_id='a')
        loop.step(10)
    loop.target((start[0], start[1] + 0.3), stream_id='b')
    assert loop.of('a')[1][0].outcome == 'preempted'
    assert loop.of('b')[0][0].preempts == 'a' and loop.of('b')[0][0].accepted
    for k in range(20):
        loop.target((start[0], start[1] + 0.3 + 0.01 * k), stream_id='b')
        loop.step(10)
    loop.stop()
    assert loop.of('b')[1][0].outcome == 'preempted'
    assert loop.of('b')[1][0].reason == 'preempted by stop-1'
    loop.target((start[0], start[1] + 0.6), stream_id='b')       # ignored while it stops
    assert len(loop.of('b')[2]) == 20          # its first target came twice
    loop.settle()
    assert loop.of('stop-1')[1][0].outcome == 'succeeded'
    assert loop.sim.late_count == 0
    assert [s.state for s in loop.statuses if s.state in ('aborted',)] == []


def test_refused_targets_get_one_verdict_per_reason_and_the_stream_goes_on():
    loop = Loop()
    start = loop.position()
    loop.target((start[0] + 0.2, start[1]))
    loop.step(10)
    for _ in range(5):                          # the same mistake, five times in a row
        loop.target((start[0], start[1]), names=('joint1', 'elbow'))
        loop.step(10)
    loop.target((math.nan, 0.0))
    loop.step(10)
    verdicts = loop.of('joystick')[0]
    assert [v.accepted for v in verdicts] == [True, False, False]
    assert 'unknown joint' in verdicts[1].error and 'not finite' in verdicts[2].error
    assert all(v.stream and v.goal_id == 'joystick' for v in verdicts)
    loop.target((start[0] + 0.1, start[1]))     # accepted again: a verdict says so
    loop.settle()
    verdicts, results, trajectories, _ = loop.of('joystick')
    assert [v.accepted for v in verdicts] == [True, False, False, True]
    assert len(trajectories) == 2 and [r.outcome for r in results] == ['succeeded']


def test_a_first_target_refused_is_a_stream_that_does_not_start_and_says_so_once():
    loop = Loop(on_busy='reject')
    start = loop.position()
    loop.goal((start[0] + 0.5, start[1]), 'goal')
    for _ in range(10):
        loop.target((start[0], start[1] + 0.2))
        loop.step(10)
    verdicts, results, trajectories, _ = loop.of('joystick')
    assert len(verdicts) == 1 and 'on_busy: reject' in verdicts[0].error
    assert [r.outcome for r in results] == ['rejected'] and not trajectories
    loop.settle()
    loop.target((start[0], start[1] + 0.2))     # the arm is idle now: it starts
    loop.settle()
    assert [r.outcome for r in loop.of('joystick')[1]] == ['rejected', 'succeeded']


def test_anonymous_streams_are_numbered():
    loop = Loop()
    start = loop.position()
    loop.target((start[0] + 0.1, start[1]), stream_id='')
    loop.settle()
    loop.target((start[0] + 0.1, start[1]), stream_id='')       # held: nothing
    loop.target((start[0] - 0.1, start[1]), stream_id='')
    loop.settle()
    assert [(r.goal_id, r.outcome) for r in loop.results] == [('target-1', 'succeeded'),
                                                              ('target-2', 'succeeded')]
    assert {t.goal_id for t in loop.trajectories} == {'target-1', 'target-2'}


def test_the_paper_arm_falls_behind_a_fast_target_but_never_breaks_a_limit():
    """The circle is faster than a1 = 0.316 rad/s: the velocity-limited plans lag."""
    loop = Loop(arm=CASE_A)
    start = loop.position()
    center = (start[0] - 0.3, start[1])
    t0 = loop.wall
    while loop.wall - t0 < 2.0:
        loop.target(circle(loop.wall - t0, center))
        loop.step(10)
    assert loop.peak_velocity_ratio <= 1.0 + 1e-6
    assert max(torque_ratio(t.motion, CASE_A) for t in loop.trajectories) <= 1.0 + 1e-9
    assert loop.sim.late_count == 0 and 'aborted' not in [s.state for s in loop.statuses]
    assert np.hypot(*np.subtract(loop.position(), circle(loop.wall - t0, center))) > 0.05


def test_an_aborted_stream_waits_for_the_arm_at_rest_before_it_starts_again():
    loop = Loop()
    start = loop.position()
    for k in range(30):
        loop.target((start[0] + 0.01 * k, start[1]))
        loop.step(10)
    # the arm refused a trajectory (a foreign controller, say)
    loop.take(loop.server.on_status(StatusRecord(goal_id='joystick', state='aborted',
                                                 stamp_ns=loop.now_ns, reason='refused'),
                                    loop.wall))
    assert [r.outcome for r in loop.of('joystick')[1]] == ['aborted']
    for k in range(30, 40):                     # the arm still moves: ignored, said once
        loop.target((start[0] + 0.01 * k, start[1]))
        loop.step(10)
    verdicts = loop.of('joystick')[0]
    assert len(verdicts) == 2 and 'the arm is at rest' in verdicts[1].error
    assert len(loop.of('joystick')[2]) == 30
    loop.settle()
    loop.step(20)                               # the server measures the arm at rest
    loop.target((start[0] + 0.5, start[1]))     # at rest: the stream starts again
    loop.settle()
    assert [r.outcome for r in loop.of('joystick')[1]] == ['aborted', 'succeeded']
    assert loop.position() == pytest.approx((start[0] + 0.5, start[1]), abs=1e-6)


def test_a_plan_done_after_its_switch_instant_is_not_sent_while_the_arm_moves():
    """
    A lead shorter than many a full-model plan: those are done past their switch instant.

    Sent, such a plan would start from a state the arm has already left; so,
    while the running motion goes on, it is dropped and its target planned
    again later. Every plan sent from a moving state took less than the lead;
    the others start where the running motion ends, at rest; and the stream
    still ends at its last target.
    """
    lead = 0.002
    loop = Loop(arm=HEAVY.replace(com_offset=0.1), preempt_lead=lead, delay_ms=0,
                simulator={'plant_com_offset': 0.1}, timed_plans=False)
    start = loop.position()
    target = (start[0] - 0.2, start[1] + 0.3)
    loop.target(target)                         # the first, from rest
    loop.step(50)
    for k in range(1, 30):                      # moved a little every 10 ms, mid-motion
        loop.target((target[0] + 0.002 * k, target[1]))
        loop.step(10)
    live = loop.server.active
    assert live is not None and live.stream is not None and live.stream.late_plans > 0
    seconds = list(live.stream.plan_seconds)
    loop.settle()
    verdicts, results, trajectories, _ = loop.of('joystick')
    assert len(trajectories) >= len(seconds) >= 2
    for trajectory, took in zip(trajectories[1:], seconds[1:]):
        assert trajectory.motion.start_velocity == (0.0, 0.0) or took < lead
    assert len(results) == 1 and results[0].outcome == 'succeeded'
    assert loop.position() == pytest.approx((target[0] + 0.002 * 29, target[1]), abs=1e-4)


def test_a_slow_plan_is_never_sent_too_close_to_its_switch_instant():
    """
    Every plan takes 30 ms (a starved server), the lead is 20 ms.

    Stamped t_s, a plan from rest (the first target, or where the running
    plan ends) would be in the past when done: it would reach the arm late,
    executed from inside (the arm off the plan), or after its short motion's
    end, dropped by the arm (as JTC does) while the server plans on from it,
    and the next one refused. Every trajectory is stamped at least half the
    lead after the instant it is sent, reaches the arm in time, and the
    stream ends at its last target.
    """
    loop = Loop(plan_ms=30, delay_ms=2, preempt_lead=0.02, target_period=0.02)
    start = loop.position()
    for k in range(1, 16):                      # moved a little every 20 ms
        target = (start[0] + 0.0005 * k, start[1] - 0.0003 * k)
        loop.target(target)
        loop.step(20)
    loop.settle()
    verdicts, results, trajectories, statuses = loop.of('joystick')
    assert [s.state for s in statuses if s.state == 'aborted'] == [], statuses
    assert loop.sim.late_count == 0
    assert len(results) == 1 and results[0].outcome == 'succeeded', results
    assert loop.position() == pytest.approx(target, abs=1e-6)
    assert verdicts[0].start_stamp_ns == trajectories[0].stamp_ns


@pytest.mark.parametrize('by', ['goal', 'stream'])
def test_a_slow_preemption_is_planned_again_from_a_later_instant(by):
    """
    A goal moves; a goal or a stream's first target preempts it.

    Every plan takes 30 ms (a long search of the full model, a starved
    server), the lead is 20 ms: stamped t_s, the preempting trajectory would
    reach the arm after it, executed from inside (the arm jumps on a JTC).
    It is planned again from a later instant of the running plan, sent with
    at least half the lead left, starts at that plan's exact state then, and
    its goal is reached.
    """
    loop = Loop(plan_ms=30, delay_ms=2, preempt_lead=0.02)
    start = loop.position()
    loop.goal((start[0] + 0.6, start[1] - 0.4), 'first')
    loop.step(150)                      # on its way
    sent_ns = loop.now_ns + 30 * MS     # when the preempting trajectory is sent (plan_ms)
    target = (start[0] - 0.3, start[1] + 0.2)
    if by == 'goal':
        loop.goal(target, 'second')
    else:
        loop.target(target, 'second')
    loop.settle()
    first, second = loop.of('first')[2][-1], loop.of('second')[2][0]
    assert second.stamp_ns >= sent_ns + 10 * MS       # half the lead (TRANSPORT_SHARE)
    began = loop.of('first')[1][0].start_stamp_ns     # (it started on receipt: stamp 0)
    position, velocity, _ = first.motion.state((second.stamp_ns - began) / NS)
    assert second.motion.start == pytest.approx(position, abs=1e-12)
    assert second.motion.start_velocity == pytest.approx(velocity, abs=1e-12)
    assert loop.sim.late_count == 0
    assert [r.outcome for r in loop.of('first')[1]] == ['preempted']
    assert [r.outcome for r in loop.of('second')[1]] == ['succeeded']
    assert loop.position() == pytest.approx(target, abs=1e-6)

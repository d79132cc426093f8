"""
Every plan gives a JointTrajectory that joint_trajectory_controller takes, from every start.

The rules (docs/real-arm.md, from Jazzy's validate_trajectory_msg and
trajectory.cpp): time_from_start >= 0 and strictly increasing in whole
nanoseconds, every number finite, the first point the plan's start and the
last its end with velocities exactly zero, every link velocity within its
limit. Beyond them, what the docs promise (core/sampling.py): each point is
the motion's exact state at an instant within half a nanosecond of its stamp,
and the simulator (JTC's validation and splines, control/sim_core.py) takes
the trajectory and ends within J * 1 ns * T of the plan's end (J the sum of
the acceleration jumps).

The starts are the degenerate ones (property-based, hypothesis): on the target
and 1e-15 to 1e-6 rad from it, at and within 1e-12 s of a switching instant of
an earlier plan with the velocity there, start velocities at and one rounding
below each limit, targets on R(M*)'s boundary, angles up to 1e3 rad, both
joint2_angle conventions, sample_period 0 and 0.01, on three arms; motions
whose switchings lie 0 to 3 ns apart; and the reach_server's own starts
(preemptions, streamed targets, stops and corrections at and around a
switching instant, on the arm's nanosecond clock). Nothing in them is
refused; what the docs say is refused raises ValueError with the reason.
"""

import functools
import math
from pathlib import Path

from hypothesis import given, settings, strategies as st
import numpy as np
from parameter_sets import WEAK_DRIVE1
import pytest

import twolink_reach_ros as tr
from twolink_reach_ros.control.node_parameters import SERVER, SIMULATOR
from twolink_reach_ros.control.server_core import ServerCore
from twolink_reach_ros.control.server_state import (PublishResult, PublishTrajectory,
                                                    PublishVerdict)
from twolink_reach_ros.control.sim_core import ReceivedTrajectory, SimulatorCore
from twolink_reach_ros.core import tolerances
from twolink_reach_ros.core.conventions import array_to_paper, from_paper, to_paper
from twolink_reach_ros.core.domain import boundary
from twolink_reach_ros.core.dynamics import ArmState
from twolink_reach_ros.core.motion import integrate
from twolink_reach_ros.core.sampling import MAX_TIME_FROM_START_NS, trajectory_points
from twolink_reach_ros.core.units import NS

ROOT = Path(__file__).resolve().parents[1]
NAMES = ('joint1', 'joint2')
EPS = np.finfo(float).eps

#: The paper's arm (relative, as the file says), the arm of the issue's case
#: (where a switching came 7e-12 s after the start), and one with M1^0 < M2^0.
ARMS = {
    'paper': tr.Arm.from_file(ROOT / 'config' / 'params.yaml'),
    'issue': tr.Arm(link_length=1.0, link2_mass=10.0, inertia1=10 / 3, inertia2=10 / 3,
                    max_torque1=20.0, max_torque2=10.0, max_velocity1=3.0, max_velocity2=5.0,
                    joint2_angle='absolute'),
    'weak_drive1': WEAK_DRIVE1,
}
#: The simulator runs trajectories of at most this many points (a Python loop per point).
SIMULATED_POINTS = 3000


def arm_of(name, convention):
    return ARMS[name].replace(joint2_angle=convention)


def jumps(motion):
    """Return J: the sum of the jumps of the acceleration (rad/s^2), from and to rest."""
    accelerations = [(0.0, 0.0), *motion.accelerations, (0.0, 0.0)]
    return sum(max(abs(a[0] - b[0]), abs(a[1] - b[1]))
               for a, b in zip(accelerations, accelerations[1:]))


def scales(motion):
    """Return the largest |position|, |velocity| and |acceleration| of ``motion``."""
    position = max(max(abs(p[0]), abs(p[1])) for p in motion.positions)
    velocity = max(max(abs(v[0]), abs(v[1])) for v in motion.velocities)
    acceleration = max((max(abs(a[0]), abs(a[1])) for a in motion.accelerations), default=0.0)
    return position, velocity, acceleration


def close(values, expected, tolerance):
    return np.all(np.abs(np.asarray(values, float) - np.asarray(expected, float)) <= tolerance)


def rows(points):
    """Return the points as the simulator core takes a message's (per point)."""
    return [(points.positions[i].tolist(), points.velocities[i].tolist(),
             points.accelerations[i].tolist(), points.efforts[i].tolist(),
             int(points.time_ns[i])) for i in range(len(points))]


def check_motion(arm, motion, convention, sample_period, effort=True):
    """
    Check the trajectory of ``motion`` (the paper's phi) by the rules; return its points.

    ``arm`` gives the limits; the points are in ``convention``.
    """
    points = trajectory_points(motion, sample_period, convention)
    ns = points.time_ns
    T = motion.T
    # whole nanoseconds from 0, strictly increasing, within what a Duration holds
    assert ns.dtype == np.int64 and ns[0] == 0 and np.all(np.diff(ns) > 0), ns[:8]
    assert ns[-1] == (max(int(np.rint(T * NS)), 1) if motion.torques else 0) <= \
        MAX_TIME_FROM_START_NS
    for values in (points.positions, points.velocities, points.accelerations, points.efforts):
        assert values.shape == (len(ns), 2) and np.all(np.isfinite(values))
    # the first point is the start, the last the end at rest (exactly, in the convention)
    assert points.positions[0].tolist() == list(from_paper(motion.start, convention))
    assert points.velocities[0].tolist() == list(from_paper(motion.start_velocity, convention))
    assert points.positions[-1].tolist() == list(from_paper(motion.end, convention))
    assert points.velocities[-1].tolist() == [0.0, 0.0]
    assert points.accelerations[-1].tolist() == [0.0, 0.0]
    # each point: the exact state at an instant within half a ns of its stamp (1 ns for
    # a motion shorter than that)
    position_scale, velocity_scale, acceleration_scale = scales(motion)
    window = 0.5e-9 if T >= 0.5e-9 else 1e-9
    positions = array_to_paper(points.positions, convention)
    velocities = array_to_paper(points.velocities, convention)
    exact_p, exact_v, _ = motion.sample(points.times)
    rounding_p = 8 * EPS * (1.0 + position_scale)
    rounding_v = 8 * EPS * (1.0 + velocity_scale)
    assert close(positions, exact_p, velocity_scale * window
                 + acceleration_scale * window ** 2 + rounding_p)
    assert close(velocities, exact_v, acceleration_scale * window + rounding_v)
    # every link velocity (absolute, as the limits bound them) within its limit
    slack = 1.0 + tolerances.VELOCITY
    assert np.all(np.abs(velocities[:, 0]) <= arm.max_velocity1 * slack)
    assert np.all(np.abs(velocities[:, 1]) <= arm.max_velocity2 * slack)
    # and every torque within its limit
    assert np.all(np.abs(points.efforts) <= np.array([arm.max_torque1, arm.max_torque2])
                  * (1.0 + tolerances.SWITCH))
    if len(points) <= SIMULATED_POINTS:
        simulate(arm, motion, points, convention, effort)
    return points


def simulate(arm, motion, points, convention, effort):
    """Check that the simulator takes the trajectory (JTC's rules) and ends as the docs say."""
    data = rows(points)
    if not effort:
        data = [(p, v, a, [], t) for p, v, a, _, t in data]
    trajectory = ReceivedTrajectory.from_message('g', 0, NAMES, data, NAMES, convention)
    core = SimulatorCore(SIMULATOR.validate(dict(arm.as_dict(), joint2_angle=convention)))
    core.time_ns = 10 * NS
    core.state = ArmState(motion.start, motion.start_velocity)
    statuses = core.receive(trajectory)
    begin = core.time_ns
    while core.moving:
        statuses += core.advance(core.time_ns + 13_700_000)
    assert [s.state for s in statuses] == ['moving', 'done'], statuses
    assert statuses[-1].stamp_ns - begin == points.time_ns[-1]
    # every switching instant moved by less than 1 ns: J * 1 ns in velocity, that times
    # T in position (and the rounding of an integration over the whole motion)
    position_scale, velocity_scale, acceleration_scale = scales(motion)
    velocity = jumps(motion) * 1e-9 + 1e-12 * (velocity_scale + acceleration_scale * motion.T)
    position = velocity * (motion.T + 1e-9) + 1e-12 * (
        1.0 + position_scale + velocity_scale * motion.T)
    done = statuses[-1]                         # the state at the end, as simulated
    end_position = to_paper(done.position, convention)
    end_velocity = to_paper(done.velocity, convention)
    assert close(end_velocity, (0.0, 0.0), velocity), (end_velocity, velocity)
    assert close(end_position, motion.end, position), (end_position, motion.end, position)
    # JTC's spline between the points is the motion, within the same bound
    middle = (points.time_ns[:-1] + points.time_ns[1:]) // 2
    for t_ns in middle[:: max(1, len(middle) // 200)]:
        desired = trajectory.desired(int(t_ns))[0]
        exact = motion.state(t_ns / NS)[0]
        assert close(desired, exact, position + velocity_scale * 1e-9), (t_ns, desired, exact)


def check_plan(plan, sample_period, start, start_velocity, target=None, effort=True):
    """Check a Plan's trajectory, and that it starts (and ends) where it was asked to."""
    arm = plan.answer.parameters
    convention = plan.joint2_angle
    points = check_motion(arm, plan.answer.motion, convention, sample_period, effort)
    scale = 1.0 + max(abs(v) for v in (*start, *(target or ())))
    # the given numbers, up to the rounding of q2 = phi2 - phi1 in the relative convention
    assert close(points.positions[0], start, 4 * EPS * scale)
    velocity_scale = 1.0 + max(abs(v) for v in start_velocity)
    assert close(points.velocities[0], start_velocity,
                 velocity_scale * max(4 * EPS, tolerances.START_VELOCITY))
    if target is not None:
        assert close(points.positions[-1], target, 4 * EPS * scale)
    if len(points) <= SIMULATED_POINTS:
        msg = plan.joint_trajectory(NAMES, sample_period, effort=effort)
        assert [p.time_from_start.sec * NS + p.time_from_start.nanosec
                for p in msg.points] == points.time_ns.tolist()
        assert [list(p.positions) for p in msg.points] == points.positions.tolist()
    return points


# -- strategies ------------------------------------------------------------------------

arm_names = st.sampled_from(sorted(ARMS))
conventions = st.sampled_from(('relative', 'absolute'))
periods = st.sampled_from((0.0, 0.01))
signs = st.sampled_from((-1.0, 1.0))
#: Angles of the start: near zero, or anywhere up to 1e3 rad.
angles = st.one_of(st.floats(-3.0, 3.0), st.floats(-1e3, 1e3))
#: 1e-15 to 1e-6, log-uniform, either sign.
hairs = st.builds(lambda sign, exponent: sign * 10.0 ** exponent, signs, st.floats(-15.0, -6.0))
#: 1e-15 to 1e-12 (s), log-uniform, either sign.
instants = st.builds(lambda sign, exponent: sign * 10.0 ** exponent, signs,
                     st.floats(-15.0, -12.0))


@functools.cache
def domain(name, count=256):
    """Return the boundary points of R(M*) around the origin (rad, the paper's phi)."""
    return boundary(ARMS[name], count)[1]


@st.composite
def displacements(draw, name, reach=3.0):
    """Draw a displacement (phi, rad) within ``reach`` times R(M*)'s extent."""
    box = np.abs(domain(name)).max(axis=0) * reach
    return (draw(st.floats(-box[0], box[0])), draw(st.floats(-box[1], box[1])))


# -- the issue's case and the degenerate starts ------------------------------------------

def test_the_issue_s_case_merges_a_switching_7e_12_s_after_the_start():
    arm = ARMS['issue']
    plan = tr.plan(arm, (0.0, 0.4), start=(-0.15000006005403693, 0.600000080064661))
    times = plan.motion.times
    assert plan.kind == 'relay' and 0.0 < times[1] < 1e-11       # the switching at 7e-12 s
    for sample_period in (0.0, 0.01):
        points = check_plan(plan, sample_period, plan.start, (0.0, 0.0), plan.target)
        assert points.time_ns[0] == 0 < points.time_ns[1]
        # the segment of 7e-12 s merged into the next: the start carries its acceleration
        assert points.accelerations[0].tolist() == list(plan.motion.accelerations[1])
    # two more switchings 7e-12 s apart, on one nanosecond: one point, and the point
    # 1 ns before it; T and the point before it
    stamps = [int(np.rint(t * NS)) for t in times]
    assert stamps[0] == stamps[1] == 0 and stamps[2] == stamps[3] < stamps[4]
    points = trajectory_points(plan.answer.motion, 0.0)
    assert points.time_ns.tolist() == [0, stamps[2] - 1, stamps[2], stamps[4] - 1, stamps[4]]


@settings(max_examples=60, deadline=None)
@given(name=arm_names, convention=conventions, sample_period=periods,
       target=st.tuples(angles, angles), joint=st.sampled_from((0, 1)),
       hair=st.one_of(st.just(0.0), hairs))
def test_a_start_on_the_target_or_a_hair_from_it(name, convention, sample_period, target,
                                                 joint, hair):
    arm = arm_of(name, convention)
    start = list(target)
    start[joint] += hair
    plan = tr.plan(arm, target, start=start)
    check_plan(plan, sample_period, start, (0.0, 0.0), target)


@settings(max_examples=60, deadline=None)
@given(data=st.data(), name=arm_names, convention=conventions, sample_period=periods,
       base=st.tuples(angles, angles), which=st.integers(0, 100),
       offset=st.one_of(st.just(0.0), instants),
       same_target=st.booleans())
def test_a_start_at_or_near_a_switching_instant_of_an_earlier_plan(
        data, name, convention, sample_period, base, which, offset, same_target):
    """The state of a running plan at (and 1e-15 to 1e-12 s around) one of its switchings."""
    arm = arm_of(name, convention)
    base_phi = to_paper(base, convention)
    first_target = from_paper(np.add(base_phi, data.draw(displacements(name))), convention)
    first = tr.plan(arm, first_target, start=base)
    inner = first.motion.times[1:-1] or (0.5 * first.planned_T,)
    t = inner[which % len(inner)] + offset
    position, velocity, _ = first.state(t)
    target = first_target if same_target else from_paper(
        np.add(base_phi, data.draw(displacements(name))), convention)
    plan = tr.plan(arm, target, start=position, start_velocity=velocity)
    check_plan(plan, sample_period, position, velocity, target)
    check_plan(tr.stop(arm, position, velocity), sample_period, position, velocity)


@settings(max_examples=50, deadline=None)
@given(data=st.data(), name=arm_names, convention=conventions, sample_period=periods,
       start=st.tuples(angles, angles), link=st.sampled_from((0, 1)), sign=signs,
       below=st.booleans(), other=st.floats(-1.0, 1.0), both=st.booleans())
def test_a_start_velocity_at_or_one_rounding_below_a_limit(
        data, name, convention, sample_period, start, link, sign, below, other, both):
    arm = arm_of(name, convention)
    limits = (arm.max_velocity1, arm.max_velocity2)
    at = [sign * (math.nextafter(limit, 0.0) if below else limit) for limit in limits]
    velocity_phi = [at[i] if (i == link or both) else other * limits[i] for i in (0, 1)]
    velocity = from_paper(velocity_phi, convention)
    target = from_paper(np.add(to_paper(start, convention), data.draw(displacements(name))),
                        convention)
    plan = tr.plan(arm, target, start=start, start_velocity=velocity)
    check_plan(plan, sample_period, start, velocity, target)
    check_plan(tr.stop(arm, start, velocity), sample_period, start, velocity)


@settings(max_examples=50, deadline=None)
@given(name=arm_names, convention=conventions, sample_period=periods,
       start=st.tuples(angles, angles), index=st.integers(0, 10_000),
       ulps=st.integers(-2, 2))
def test_a_target_on_the_boundary_of_the_reachable_domain(name, convention, sample_period,
                                                          start, index, ulps):
    arm = arm_of(name, convention)
    points = domain(name)
    point = points[index % len(points)] * (1.0 + ulps * EPS)
    target = from_paper(np.add(to_paper(start, convention), point), convention)
    plan = tr.plan(arm, target, start=start)
    assert plan.kind in ('relay', 'velocity_limited')
    check_plan(plan, sample_period, start, (0.0, 0.0), target)


@settings(max_examples=12, deadline=None)
@given(name=arm_names, convention=conventions, sample_period=periods,
       start=st.tuples(angles, angles), target=st.tuples(angles, angles))
def test_angles_up_to_1e3_rad_apart(name, convention, sample_period, start, target):
    arm = arm_of(name, convention)
    check_plan(tr.plan(arm, target, start=start), sample_period, start, (0.0, 0.0), target)


# -- switchings 0 to 3 ns apart, placed anywhere on the nanosecond grid --------------------

@settings(max_examples=80, deadline=None)
@given(name=arm_names, convention=conventions, sample_period=periods,
       start=st.tuples(angles, angles), head=st.floats(0.0, 2e-9),
       first=st.floats(1e-3, 0.3), gaps=st.lists(st.floats(0.0, 3e-9), min_size=1, max_size=4),
       controls=st.lists(st.tuples(st.floats(-1.0, 1.0), st.floats(-1.0, 1.0)), min_size=6,
                         max_size=6))
def test_switchings_0_to_3_ns_apart(name, convention, sample_period, start, head, first, gaps,
                                    controls):
    """
    A motion whose switchings cluster within nanoseconds, that returns to rest.

    Segments: ``head`` s (0 to 2 ns), ``first`` s, the ``gaps``, then the same
    backwards with the opposite torques: the velocity ends at zero (up to rounding).
    """
    arm = ARMS[name]
    tau = arm.time_scale
    durations = [head, first, *gaps]
    forward = [(m1 * arm.M, m2) for m1, m2 in controls[:len(durations)]]   # within the box
    steps = durations + durations[::-1]
    torques = forward + [(-m1, -m2) for m1, m2 in forward[::-1]]
    bounds = np.concatenate(([0.0], np.cumsum(steps))) / tau
    motion, _ = integrate(arm, to_paper(start, convention), tuple(bounds), torques)
    # the integrated end holds the rounding of the velocity sum: JTC's end is at rest
    check_motion(arm.replace(max_velocity1=1e300, max_velocity2=1e300), motion, convention,
                 sample_period)


# -- the reach_server's starts: preemptions, streams, stops, corrections -----------------

class IdealArm:
    """An arm that follows each trajectory's Motion exactly, on a nanosecond clock."""

    def __init__(self, core, position):
        self.core = core
        self.position, self.velocity = tuple(position), (0.0, 0.0)
        self.now_ns, self.wall = 10 * NS, 100.0
        self.motion = self.start_ns = None
        self.sent = []

    def take(self, actions):
        for action in actions:
            if isinstance(action, PublishTrajectory):
                self.sent.append(action)
                self.motion, self.start_ns = action.motion, action.stamp_ns or self.now_ns
        return actions

    def report(self, now_ns, offset=(0.0, 0.0)):
        """Report the joint state at ``now_ns`` (the plan's exact state, plus ``offset``)."""
        self.wall += (now_ns - self.now_ns) / NS
        self.now_ns = now_ns
        if self.motion is not None and now_ns >= self.start_ns:
            position, velocity, _ = self.motion.state((now_ns - self.start_ns) / NS)
            self.position = (position[0] + offset[0], position[1] + offset[1])
            self.velocity = velocity
        convention = self.core.convention
        self.take(self.core.on_joint_state(list(NAMES),
                                           list(from_paper(self.position, convention)),
                                           list(from_paper(self.velocity, convention)),
                                           now_ns, self.wall))


@settings(max_examples=40, deadline=None)
@given(data=st.data(), name=arm_names, convention=conventions, sample_period=periods,
       start=st.tuples(angles, angles), which=st.integers(0, 100),
       offset_ns=st.integers(-3, 3), event=st.sampled_from(('goal', 'target', 'stop')),
       hair=hairs)
def test_the_server_s_plans_at_and_around_a_switching_instant(
        data, name, convention, sample_period, start, which, offset_ns, event, hair):
    arm = ARMS[name]
    lead = 0.05
    core = ServerCore(SERVER.validate(dict(arm.as_dict(), joint2_angle=convention,
                                           sample_period=sample_period, preempt_lead=lead)))
    start_phi = to_paper(start, convention)
    ideal = IdealArm(core, start_phi)
    ideal.report(ideal.now_ns)
    first = from_paper(np.add(start_phi, data.draw(displacements(name))), convention)
    ideal.take(core.on_goal('first', list(NAMES), list(first), ideal.wall))
    motion, begin = ideal.motion, ideal.start_ns
    inner = motion.times[1:-1] or (0.5 * motion.T,)
    # the switch instant t_s = now + preempt_lead on a switching of the running plan
    switch = begin + int(round(inner[which % len(inner)] * NS)) + offset_ns
    ideal.report(max(switch - int(round(lead * NS)), ideal.now_ns))
    second = from_paper(np.add(start_phi, data.draw(displacements(name))), convention)
    if event == 'goal':
        ideal.take(core.on_goal('second', list(NAMES), list(second), ideal.wall))
    elif event == 'target':
        ideal.take(core.on_target('stream', list(NAMES), list(second), ideal.wall))
    else:
        ideal.take(core.on_stop(ideal.wall)[2])
    # the arm ends a hair off (a correction from rest, or not: within goal_tolerance)
    end = ideal.start_ns + int(round(ideal.motion.T * NS))
    ideal.report(end, offset=(hair, -hair))
    ideal.report(end + 20_000_000)
    assert ideal.sent
    for action in ideal.sent:
        check_motion(arm, action.motion, convention, sample_period)


@settings(max_examples=20, deadline=None)
@given(name=arm_names, convention=conventions, sample_period=periods,
       start=st.tuples(angles, angles), miss=st.floats(2e-3, 0.1), moving=st.booleans())
def test_the_server_s_corrections(name, convention, sample_period, start, miss, moving):
    """A plan that ends off the target (at rest, or still moving): the correction's trajectory."""
    arm = ARMS[name]
    core = ServerCore(SERVER.validate(dict(arm.as_dict(), joint2_angle=convention,
                                           sample_period=sample_period)))
    start_phi = to_paper(start, convention)
    ideal = IdealArm(core, start_phi)
    ideal.report(ideal.now_ns)
    target = from_paper(np.add(start_phi, (0.1, -0.05)), convention)
    ideal.take(core.on_goal('g', list(NAMES), list(target), ideal.wall))
    end = ideal.start_ns + int(round(ideal.motion.T * NS))
    ideal.motion = None
    ideal.position = tuple(np.add(to_paper(target, convention), (miss, 0.0)))
    ideal.velocity = (0.1 * arm.max_velocity1, 0.0) if moving else (0.0, 0.0)
    ideal.report(end + 1)
    assert len(ideal.sent) == 2
    for action in ideal.sent:
        check_motion(arm, action.motion, convention, sample_period)


# -- what is refused says why ------------------------------------------------------------

def test_what_is_refused_raises_value_error_with_the_reason():
    arm = ARMS['issue']
    with pytest.raises(ValueError, match='beyond the limit'):
        tr.plan(arm, (0.1, 0.1), start_velocity=(3.0 * (1 + 1e-6), 0.0))
    with pytest.raises(ValueError, match='target'):
        tr.plan(arm, (math.nan, 0.1))
    plan = tr.plan(arm, (0.1, 0.1))
    with pytest.raises(ValueError, match='sample_period'):
        plan.joint_trajectory(NAMES, -0.01)
    # a motion longer than time_from_start holds (2^31 s): refused, by the server too
    far = tr.plan(arm, (1e10, 0.0))
    assert far.planned_T > 2 ** 31
    with pytest.raises(ValueError, match='time_from_start'):
        far.joint_trajectory(NAMES)
    core = ServerCore(SERVER.validate(dict(arm.as_dict(), joint2_angle='absolute')))
    ideal = IdealArm(core, (0.0, 0.0))
    ideal.report(ideal.now_ns)
    actions = core.on_goal('far', list(NAMES), [1e10, 0.0], ideal.wall)
    records = [a.record for a in actions if isinstance(a, (PublishVerdict, PublishResult))]
    assert not records[0].accepted and 'time_from_start' in records[0].error
    assert records[1].outcome == 'rejected'
    ideal.take(actions)
    assert not ideal.sent


def _hermite(t0, p0, v0, t1, p1, v1, t):
    """Return JTC's cubic between two points of positions and velocities at t."""
    h = t1 - t0
    s = (t - t0) / h
    return ((2 * s**3 - 3 * s**2 + 1) * p0 + (s**3 - 2 * s**2 + s) * h * v0
            + (-2 * s**3 + 3 * s**2) * p1 + (s**3 - s**2) * h * v1)


def test_jtc_s_blend_to_a_preempting_first_point_stays_on_the_running_plan():
    """
    JTC blends from the arm's state on arrival to a preempting trajectory's first point at t_s.

    docs/real-arm.md: on the paper's arm at the default preempt_lead that
    cubic departs from the running plan by less than 1e-4 rad (the plan's
    state at both ends, its own motion between them, exact).
    """
    arm = tr.Arm.from_file(Path(__file__).resolve().parents[1] / 'config' / 'params.yaml')
    lead = SERVER.defaults()['preempt_lead']
    rng = np.random.default_rng(7)
    worst = 0.0
    for _ in range(100):
        plan = tr.plan(arm, tuple(rng.uniform(-1.5, 1.5, 2)))
        if plan.planned_T <= lead:
            continue
        t_s = rng.uniform(lead, plan.planned_T)
        arrival = t_s - lead
        (q0, dq0, _), (q1, dq1, _) = plan.state(arrival), plan.state(t_s)
        for t in np.linspace(arrival, t_s, 41):
            blend = _hermite(arrival, np.array(q0), np.array(dq0), t_s, np.array(q1),
                             np.array(dq1), t)
            worst = max(worst, float(np.max(np.abs(blend - np.array(plan.state(t)[0])))))
    assert 0.0 < worst < 1e-4

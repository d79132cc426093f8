"""
The simulator's core without ROS: JTC's rules and splines, replacement, exact execution.

The checks do not trust the planner's sampling: the executed state is
compared with the plan's exact Motion, and the splines with JTC's formulas
written out here independently (notes: ros2_controllers jazzy trajectory.cpp).
"""

from exact import close
import numpy as np
from parameter_sets import ALL, random_targets
import pytest

from twolink_reach_ros.control.node_parameters import SIMULATOR
from twolink_reach_ros.control.sim_core import (NS, ReceivedTrajectory, SimulatorCore,
                                                TrajectoryError)
from twolink_reach_ros.core.dynamics import clip_torques
from twolink_reach_ros.core.planner import plan_goal
from twolink_reach_ros.core.sampling import trajectory_points

NAMES = ('joint1', 'joint2')


def settings_of(p, **overrides):
    """Return simulator settings in the paper's angles unless told otherwise."""
    return SIMULATOR.validate(dict(p.as_dict(), **dict({'joint2_angle': 'absolute'},
                                                       **overrides)))


def received(motion, goal_id='g', stamp_ns=0, sample_period=0.01, effort=True,
             accelerations=True, convention='absolute'):
    points = trajectory_points(motion, sample_period, convention)
    rows = []
    for i in range(len(points)):
        rows.append((points.positions[i].tolist(), points.velocities[i].tolist(),
                     points.accelerations[i].tolist() if accelerations else [],
                     points.efforts[i].tolist() if effort else [], int(points.time_ns[i])))
    return ReceivedTrajectory.from_message(goal_id, stamp_ns, NAMES, rows, NAMES, convention)


def run_to_end(core, trajectory, step_ns=13_700_000):
    statuses = core.receive(trajectory)
    while core.moving:
        statuses += core.advance(core.time_ns + step_ns)
    return statuses


#: A rounding-level tolerance (rad, rad/s) where stamps do not enter.
EXACT = 1e-8


def stamp_tolerance(motion):
    """
    How far an exact execution may be from the plan because stamps are whole ns.

    Every switching instant moves by up to 0.5 ns: the velocity is off by
    at most the sum of the acceleration jumps times 0.5 ns, the position by
    that times T. Returns (positions, velocities) with a factor 2 of margin.
    """
    accelerations = [(0.0, 0.0), *motion.accelerations, (0.0, 0.0)]
    jumps = sum(max(abs(a[0] - b[0]), abs(a[1] - b[1]))
                for a, b in zip(accelerations, accelerations[1:]))
    velocity = 2.0 * jumps * 0.5e-9 + 1e-12
    return velocity * (1.0 + motion.T) + 1e-12, velocity


def new_core(p, **overrides):
    """Return a simulator core whose clock is at 10 s (a stamp of 0 would mean 'now')."""
    core = SimulatorCore(settings_of(p, **overrides))
    core.time_ns = 10 * NS
    return core


@pytest.mark.parametrize('name', sorted(ALL))
@pytest.mark.parametrize('effort', [True, False])
def test_the_held_torques_reproduce_the_plan_exactly(name, effort):
    """With efforts, or from the accelerations by inverse dynamics, steps unrelated to points."""
    p = ALL[name]
    x, y = random_targets(p, 8, seed=40)
    core = new_core(p, initial_positions=[0.1, -0.2])
    for target in zip(x, y):
        start = tuple(core.state.position)
        motion = plan_goal(p, start, (start[0] + target[0], start[1] + target[1])).motion
        tol_p, tol_v = stamp_tolerance(motion)
        # the previous motion's velocity error (a few 1e-8) goes on, planned from rest
        inherited = max(abs(v) for v in core.state.velocity)
        tol_v += inherited
        tol_p += inherited * motion.T
        trajectory = received(motion, effort=effort)
        statuses = core.receive(trajectory)
        begin = core.time_ns
        while core.moving:
            statuses += core.advance(core.time_ns + 13_700_000)
            if core.running is not None:
                exact, velocity, _ = motion.state((core.time_ns - begin) / NS)
                assert close(core.state.position, exact, tol_p)
                assert close(core.state.velocity, velocity, tol_v)
        assert [s.state for s in statuses] == ['moving', 'done']
        assert statuses[-1].stamp_ns - begin == pytest.approx(motion.T * NS, abs=2)
        assert np.allclose(core.state.position, motion.end, rtol=0, atol=tol_p)
        assert np.allclose(core.state.velocity, 0.0, rtol=0, atol=tol_v)
        assert max(statuses[-1].final_position_error) <= tol_p


def jtc_quintic(p0, v0, a0, p1, v1, a1, h, t):
    """Return JTC's quintic segment at t (trajectory.cpp, interpolate_between_points)."""
    c = [p0, v0, 0.5 * a0,
         (-20 * p0 + 20 * p1 - 3 * a0 * h ** 2 + a1 * h ** 2 - 12 * v0 * h - 8 * v1 * h)
         / (2 * h ** 3),
         (30 * p0 - 30 * p1 + 3 * a0 * h ** 2 - 2 * a1 * h ** 2 + 16 * v0 * h + 14 * v1 * h)
         / (2 * h ** 4),
         (-12 * p0 + 12 * p1 - a0 * h ** 2 + a1 * h ** 2 - 6 * v0 * h - 6 * v1 * h)
         / (2 * h ** 5)]
    return sum(ck * t ** k for k, ck in enumerate(c))


@pytest.mark.parametrize('name', sorted(ALL))
@pytest.mark.parametrize('sample_period', [0.0, 0.01])
def test_jtc_quintic_through_the_points_is_the_planned_motion(name, sample_period):
    p = ALL[name]
    x, y = random_targets(p, 10, seed=5)
    for target in zip(x, y):
        motion = plan_goal(p, (0.0, 0.0), target).motion
        points = trajectory_points(motion, sample_period)
        t = points.times
        segments = range(len(t) - 1)
        if len(t) > 60:         # every segment near a switching, a sample of the others
            rng = np.random.default_rng(len(t))
            near = {i for i in segments if points.time_ns[i + 1] - points.time_ns[i] <= 2}
            near |= {i - 1 for i in near} | {i + 1 for i in near}
            segments = sorted((near & set(segments)) | set(rng.choice(len(t) - 1, 30)))
        for i in segments:
            h = t[i + 1] - t[i]
            for s in (0.25 * h, 0.5 * h, 0.9 * h):
                value = jtc_quintic(points.positions[i], points.velocities[i],
                                    points.accelerations[i], points.positions[i + 1],
                                    points.velocities[i + 1], points.accelerations[i + 1],
                                    h, s)
                exact = motion.state(t[i] + s)[0]
                assert close(value, exact, EXACT), (i, h, value, exact)
        if sample_period == 0.0:
            # only the switching instants, t = 0, T and the points 1 ns before them
            assert len(points) == 2 * len(motion.times) - 1


def rows_of(motion, **changes):
    points = trajectory_points(motion, 0.01)
    rows = [(points.positions[i].tolist(), points.velocities[i].tolist(),
             points.accelerations[i].tolist(), [], int(points.time_ns[i]))
            for i in range(len(points))]
    for index, row in changes.items():
        rows[int(index[1:])] = row
    return rows


def test_jtc_validation_rules_refuse_with_the_reason():
    p = ALL['case_a']
    motion = plan_goal(p, (0.0, 0.0), (0.5, 0.3)).motion
    rows = rows_of(motion)

    def refused(names, rows, match):
        with pytest.raises(TrajectoryError, match=match):
            ReceivedTrajectory.from_message('g', 0, names, rows, NAMES, 'absolute')
    refused(('joint1', 'other'), rows, 'joint_names')
    refused(('joint1',), rows, 'joint_names')
    refused(NAMES, [], 'no points')
    swapped = list(rows)
    swapped[1], swapped[2] = swapped[2], swapped[1]
    refused(NAMES, swapped, 'strictly increasing')
    last = list(rows[-1])
    last[1] = [0.0, 1e-12]
    refused(NAMES, rows[:-1] + [tuple(last)], 'at rest')
    short = list(rows[3])
    short[0] = [0.1]
    refused(NAMES, rows[:3] + [tuple(short)] + rows[4:], 'positions')
    no_velocity = [(r[0], [], r[2], r[3], r[4]) for r in rows]
    refused(NAMES, no_velocity, 'accelerations without velocities')
    # either joint order is accepted and means the same
    flipped = [([r[0][1], r[0][0]], [r[1][1], r[1][0]], [r[2][1], r[2][0]], [], r[4])
               for r in rows]
    a = ReceivedTrajectory.from_message('g', 0, NAMES, rows, NAMES, 'absolute')
    b = ReceivedTrajectory.from_message('g', 0, NAMES[::-1], flipped, NAMES, 'absolute')
    assert np.array_equal(a.positions, b.positions)


def test_stamped_trajectories_replace_the_running_one_as_jtc_does():
    p = ALL['case_a']
    core = new_core(p)
    first = plan_goal(p, (0.0, 0.0), (0.5, 0.3)).motion
    assert [s.state for s in core.receive(received(first, 'a'))] == ['moving']
    core.advance(core.time_ns + NS)                         # 1 s into a
    switch = core.time_ns + NS // 2
    position, velocity, _ = first.state(1.5)
    second = first.after(1.5)                               # starts at the state at t_s
    assert core.receive(received(second, 'b', stamp_ns=switch)) == []   # waits for t_s
    statuses = core.advance(switch + 1000)
    assert [(s.goal_id, s.state, s.stamp_ns) for s in statuses] == [
        ('a', 'preempted', switch), ('b', 'moving', switch)]
    assert np.allclose(statuses[0].position, position, rtol=0, atol=EXACT)
    statuses = []
    while core.moving:
        statuses += core.advance(core.time_ns + 7_000_000)
    assert [s.state for s in statuses] == ['done']
    assert statuses[-1].stamp_ns == pytest.approx(switch + second.T * NS, abs=2)
    assert np.allclose(core.state.position, first.end, rtol=0, atol=EXACT)


def test_a_trajectory_far_from_the_state_is_refused_and_the_running_one_goes_on():
    p = ALL['case_a']
    core = new_core(p)
    first = plan_goal(p, (0.0, 0.0), (0.5, 0.3)).motion
    core.receive(received(first, 'a'))
    core.advance(core.time_ns + NS)
    elsewhere = plan_goal(p, (1.0, 1.0), (0.5, 0.3)).motion       # a replayed recording
    statuses = core.receive(received(elsewhere, 'replayed'))
    assert [(s.goal_id, s.state) for s in statuses] == [('replayed', 'aborted')]
    assert 'rad from the simulated state' in statuses[0].reason
    assert core.running.trajectory.goal_id == 'a'
    statuses = run_to_end(core, received(first, 'a-again', stamp_ns=core.running.start_ns))
    assert statuses[-1].state == 'done' and max(statuses[-1].final_position_error) < EXACT


def running_and_next(p, goal_id, target, fraction, next_target):
    """
    Start a goal to ``target`` on a new core and plan the next from its state at ``fraction``.

    Returns (core, the running motion, its start, the switch instant (ns), the
    next motion, the state at the switch: position, velocity).
    """
    core = new_core(p)
    first = plan_goal(p, (0.0, 0.0), target).motion
    core.receive(received(first, goal_id))
    start = core.time_ns
    switch = start + int(fraction * first.T * NS)
    position, velocity, _ = first.state((switch - start) / NS)
    following = plan_goal(p, position, next_target, start_velocity=velocity).motion
    return core, first, start, switch, following, (position, velocity)


def test_a_preempting_trajectory_that_arrives_late_is_taken_a_replayed_one_is_not():
    p = ALL['case_a']
    core, first, start, switch, preempting, _ = running_and_next(p, 'a', (0.5, 0.3), 0.4,
                                                                 (-0.2, 0.4))
    core.advance(switch + NS // 10)          # it arrives 0.1 s after its switch instant
    statuses = core.receive(received(preempting, 'b', stamp_ns=switch))
    assert [(s.goal_id, s.state) for s in statuses] == [('a', 'preempted'), ('b', 'moving')]
    # the same trajectory at a switch it was not planned for is refused
    core = new_core(p)
    core.receive(received(first, 'a'))
    core.advance(switch + NS // 10)
    statuses = core.receive(received(preempting, 'b', stamp_ns=switch - NS // 2))
    assert [(s.goal_id, s.state) for s in statuses] == [('b', 'aborted')]


def test_a_late_trajectory_whose_predecessor_has_ended_since_is_taken_as_planned():
    """
    A stream's plan comes after its switch instant and after the plan it replaces has ended.

    It was planned from that plan's state at its stamp, as JTC takes it (a
    trajectory that does not end in the past is sampled at now): taken, not
    compared with where the arm rests now, the end of the plan before.
    One planned from elsewhere is still refused.
    """
    p = ALL['case_a']
    core, first, start, switch, late, (position, velocity) = running_and_next(
        p, 's', (0.05, 0.02), 0.8, (0.3, 0.2))
    statuses = core.advance(start + int(first.T * NS) + NS // 5)   # ended 0.2 s ago
    assert [s.state for s in statuses] == ['done'] and not core.moving
    assert max(abs(a - b) for a, b in zip(position, core.state.position)) > 1e-3
    statuses = core.receive(received(late, 's', stamp_ns=switch))
    assert [s.state for s in statuses] == ['moving'], statuses
    assert core.running is not None and core.running.start_ns == switch
    elsewhere = plan_goal(p, (position[0] + 0.01, position[1]), (0.3, 0.2),
                          start_velocity=velocity).motion
    core = new_core(p)
    core.receive(received(first, 's'))
    core.advance(start + int(first.T * NS) + NS // 5)
    statuses = core.receive(received(elsewhere, 's', stamp_ns=switch))
    assert [s.state for s in statuses] == ['aborted'] and 'its start' in statuses[0].reason


def test_a_trajectory_stamped_in_the_past_starts_at_the_point_matching_now():
    p = ALL['case_a']
    core = new_core(p)
    motion = plan_goal(p, (0.0, 0.0), (0.5, 0.3)).motion
    core.receive(received(motion, 'a'))
    start = core.time_ns
    core.advance(start + 2 * NS)
    # the same trajectory, stamped at its true start (2 s ago): no jump, same end
    statuses = core.receive(received(motion, 'a2', stamp_ns=start))
    assert [s.state for s in statuses] == ['preempted', 'moving']
    statuses = run_to_end(core, received(motion, 'a3', stamp_ns=start))
    assert statuses[-1].state == 'done' and max(statuses[-1].final_position_error) < EXACT
    ended = received(motion, 'late', stamp_ns=start)        # ends in the past now
    core.advance(core.time_ns + 5 * NS)
    statuses = core.receive(ended)
    assert statuses[0].state == 'aborted' and 'past' in statuses[0].reason


def test_pd_tracks_an_imperfect_plant_better_than_feedforward_and_holds_the_end():
    p = ALL['case_a']
    motion = plan_goal(p, (0.0, 0.0), (0.5, 0.3)).motion
    errors = {}
    for controller in ('feedforward', 'pd'):
        core = new_core(p, controller=controller, plant_com_offset=0.05, plant_mass_scale=1.1)
        run_to_end(core, received(motion, controller, effort=False))
        at_end = max(abs(a - b) for a, b in zip(core.state.position, motion.end))
        # holding the end (pd): the default joint 1 settles with kd1 / kp1 = 9 s
        core.advance(core.time_ns + 16 * NS)
        errors[controller] = max(abs(a - b) for a, b in zip(core.state.position, motion.end))
    assert errors['pd'] < 0.05 * errors['feedforward'], errors
    assert errors['pd'] < 2e-3 and errors['pd'] < 0.2 * at_end, (errors, at_end)


def test_torques_are_clipped_to_their_limits():
    p = ALL['case_a']
    assert clip_torques(p, 10.0, -10.0) == (p.max_torque1, -p.max_torque2)
    core = new_core(p)
    # (JTC interpolates the efforts of two points: both above the limits)
    rows = [([0.0, 0.0], [], [], [10.0, 10.0], 0), ([0.0, 0.0], [], [], [10.0, 10.0], NS)]
    core.receive(ReceivedTrajectory.from_message('g', 0, NAMES, rows, NAMES, 'absolute'))
    core.advance(core.time_ns + NS)
    # (2.1) with M1 = M1^0, M2 = M2^0 for 1 s
    assert core.state.velocity[1] == pytest.approx(p.max_torque2 / p.inertia2)
    assert core.state.velocity[0] == pytest.approx((p.max_torque1 - p.max_torque2)
                                                   / p.inertia_psi)


def test_efforts_are_interpolated_linearly_between_points_as_jtc_does():
    """
    Efforts of two points are interpolated linearly in time (JTC's trajectory.cpp).

    Efforts rising from 0 to a over 1 s give the torque a t: (2.1) integrated
    by hand, the velocity a / 2 and the position a / 6 over the inertia (a
    hold of each point's effort to the next would not move the arm at all).
    Before the first point JTC starts from its effort command, after the last
    it keeps commanding the last point's effort.
    """
    p = ALL['case_a']
    core = new_core(p)
    a1, a2 = 0.5 * p.max_torque1, 0.25 * p.max_torque2
    rows = [([0.0, 0.0], [0.0, 0.0], [], [0.0, 0.0], 0),
            ([0.0, 0.0], [0.0, 0.0], [], [a1, a2], NS)]
    trajectory = ReceivedTrajectory.from_message('g', 0, NAMES, rows, NAMES, 'absolute')
    assert trajectory.feedforward(p, NS // 4) == pytest.approx((a1 / 4, a2 / 4), rel=1e-12)
    statuses = core.receive(trajectory)
    statuses += core.advance(core.time_ns + NS)
    assert [s.state for s in statuses] == ['moving', 'done']
    inertia = np.array([p.inertia_psi, p.inertia2])
    impulse = np.array([a1 - a2, a2])                     # (2.1): (M1 - M2, M2) per second
    assert np.allclose(core.state.velocity, impulse / 2 / inertia, rtol=1e-9, atol=0)
    assert np.allclose(core.state.position, impulse / 6 / inertia, rtol=1e-5, atol=0)
    assert core.state.effort == pytest.approx([a1, a2])
    # after the end: the last point's effort, a for another second
    core.advance(core.time_ns + NS)
    assert np.allclose(core.state.velocity, 1.5 * impulse / inertia, rtol=1e-9, atol=0)
    # before a first point at 0.5 s: from the torques at the switch
    late = ReceivedTrajectory.from_message(
        'h', 0, NAMES, [(row[0], row[1], row[2], row[3], row[4] + NS // 2) for row in rows],
        NAMES, 'absolute')
    assert late.feedforward(p, NS // 4, before=(2.0, 1.0)) == pytest.approx((1.0, 0.5))
    assert late.feedforward(p, NS) == pytest.approx((a1 / 2, a2 / 2))


def test_the_relative_convention_is_the_same_motion():
    p = ALL['heavy']
    motion = plan_goal(p, (0.2, 0.5), (0.7, -0.1)).motion
    ends = []
    for convention in ('absolute', 'relative'):
        core = new_core(p, joint2_angle=convention,
                        initial_positions=[0.2, 0.5 - (0.2 if convention == 'relative' else 0)])
        statuses = run_to_end(core, received(motion, convention=convention))
        assert statuses[-1].joint2_angle == convention
        ends.append(tuple(core.state.position))
    assert np.allclose(ends[0], ends[1], atol=1e-12) and np.allclose(ends[0], motion.end)


def test_a_trajectory_after_its_stamp_is_counted_late_one_before_is_not():
    p = ALL['case_a']
    core = new_core(p)
    first = plan_goal(p, (0.0, 0.0), (0.5, 0.3)).motion
    core.receive(received(first, 'a'))
    start = core.time_ns
    core.advance(start + NS)
    switch = core.time_ns + NS // 20                        # 50 ms ahead
    early = received(first.after((switch - start) / NS), 'early', stamp_ns=switch)
    assert core.receive(early, arrival_ns=core.time_ns + 3_000_000) == []
    statuses = core.advance(switch + 1)
    moving = [s for s in statuses if s.state == 'moving'][0]
    assert moving.lateness == pytest.approx(-0.047, abs=1e-9)
    assert moving.late_trajectories == 0 and core.late_count == 0
    # arriving 20 ms after its stamp: still taken (from the point matching now), counted
    switch = core.time_ns + NS // 10
    late = received(first.after((switch - start) / NS), 'late', stamp_ns=switch)
    core.advance(switch + 20_000_000)
    statuses = core.receive(late)
    assert [s.state for s in statuses] == ['preempted', 'moving']
    assert statuses[1].lateness == pytest.approx(0.02, abs=1e-9)
    assert core.late_count == 1 and statuses[0].late_trajectories == 1
    # the integration before the stamp, the arrival after it (the node's clock between
    # steps): late, yet it starts exactly at its stamp
    switch = core.time_ns + NS // 10
    late_again = received(first.after((switch - start) / NS), 'late-again', stamp_ns=switch)
    assert core.receive(late_again, arrival_ns=switch + 1_000_000) == []
    statuses = core.advance(switch + 1)
    assert [(s.state, s.stamp_ns) for s in statuses] == [('preempted', switch),
                                                         ('moving', switch)]
    assert core.late_count == 2 and statuses[1].lateness == pytest.approx(1e-3)
    run_to_end(core, received(first.after(1e9), 'rest', stamp_ns=0))
    assert np.allclose(core.state.position, first.end, rtol=0, atol=EXACT)


def chain(p, start, targets, start_ns, step_ns, lead_ns):
    """
    Return trajectories as the server plans a stream: each from the previous at its switch.

    Target k is planned at start_ns + k step_ns and switches lead_ns later.
    """
    motion = plan_goal(p, start, targets[0]).motion
    switches = [start_ns + lead_ns]
    plans = [motion]
    for k, target in enumerate(targets[1:], start=1):
        switch = start_ns + k * step_ns + lead_ns
        position, velocity, _ = plans[-1].state((switch - switches[-1]) / NS)
        plans.append(plan_goal(p, position, target, start_velocity=velocity).motion)
        switches.append(switch)
    return plans, switches


def test_waiting_trajectories_start_in_turn_and_one_of_the_same_goal_continues_it():
    """A stream: five trajectories in flight, each replacing the one before at its stamp."""
    p = ALL['heavy']
    core = new_core(p)
    targets = [(0.3 * np.cos(k / 10), 0.3 * np.sin(k / 10)) for k in range(12)]
    plans, switches = chain(p, (0.0, 0.0), targets, core.time_ns, 10_000_000, 50_000_000)
    statuses = []
    for k, (plan, switch) in enumerate(zip(plans, switches)):
        # each is received 10 ms after the one before, 50 ms before its stamp
        statuses += core.advance(switch - 50_000_000)
        statuses += core.receive(received(plan, 'stream', stamp_ns=switch, sample_period=0.0))
    # those stamped now or later wait: none is dropped, none came late
    assert len(core.pending) == 6 and core.late_count == 0
    while core.moving:
        statuses += core.advance(core.time_ns + 3_000_000)
        for plan, switch in zip(plans, switches):
            t = (core.time_ns - switch) / NS
            if switch <= core.time_ns and (plan is plans[-1] or t < 0.01):
                # the executed state is the one of the plan that runs now, exactly
                position = plan.state(t)[0]
                assert np.allclose(core.state.position, position, rtol=0, atol=1e-7)
    assert [(s.goal_id, s.state) for s in statuses] == [('stream', 'moving'), ('stream', 'done')]
    assert np.allclose(core.state.position, targets[-1], rtol=0, atol=1e-7)


def test_a_newer_trajectory_drops_the_waiting_ones_that_start_after_it():
    p = ALL['heavy']
    core = new_core(p)
    motion = plan_goal(p, (0.0, 0.0), (0.4, -0.2)).motion
    core.receive(received(motion, 'far', stamp_ns=core.time_ns + 200_000_000))
    core.receive(received(motion, 'near', stamp_ns=core.time_ns + 100_000_000))
    assert [t.goal_id for t, _, _ in core.pending] == ['near']
    statuses = run_to_end(core, received(motion, 'now'))   # stamp zero: starts now
    assert not core.pending and [(s.goal_id, s.state) for s in statuses] == [
        ('now', 'moving'), ('now', 'done')]


def test_a_trajectory_stamped_zero_starts_at_the_first_step_after_its_arrival():
    """
    JTC starts it at the first control update that samples it, never before it came.

    A node that did not step for 0.3 s (a busy machine) published its last
    state before the goal was even sent: a motion started there would begin
    with a state that a recorder had no run for. At the integration's own
    instant (nothing owed) it starts there.
    """
    p = ALL['case_a']
    core = new_core(p, publish_rate=100.0)
    period = 10_000_000
    last_step = core.time_ns
    motion = plan_goal(p, (0.0, 0.0), (0.3, 0.1)).motion
    assert core.receive(received(motion, 'late-node'), arrival_ns=last_step + 303_000_000) == []
    first = last_step + 31 * period
    assert core.advance(first) == []            # the node's step there: the motion's first state
    statuses = core.advance(first + period)
    assert [(s.state, s.stamp_ns) for s in statuses] == [('moving', first)]
    assert np.allclose(core.state.position, motion.state(period / NS)[0], rtol=0, atol=EXACT)
    while core.moving:
        core.advance(core.time_ns + period)
    now = core.time_ns
    statuses = core.receive(received(plan_goal(p, motion.end, (0.0, 0.0)).motion, 'back'),
                            arrival_ns=now)
    assert [(s.state, s.stamp_ns) for s in statuses] == [('moving', now)]


def test_a_node_behind_wall_time_takes_a_trajectory_at_its_next_step():
    """
    A starved node owes 0.6 s of steps: the others know its clock by its latest state.

    Stamped zero, the motion starts at the next step (where the reach_server
    counts its start from), not 0.6 s on; stamped 50 ms after the latest
    state (the server's switch instant), it came in time. Owing less than a
    step, the arrival is the instant between the two steps.
    """
    p = ALL['case_a']
    core = new_core(p, publish_rate=100.0)
    period = 10_000_000
    behind = 600_000_000
    assert core.arrival_ns(3_000_000) == core.time_ns + 3_000_000
    latest = core.time_ns
    motion = plan_goal(p, (0.0, 0.0), (0.3, 0.1)).motion
    assert core.receive(received(motion, 'zero'), arrival_ns=core.arrival_ns(behind)) == []
    assert core.advance(latest + period) == []      # the node's step there: the first state
    statuses = core.advance(latest + 2 * period)
    assert [(s.state, s.stamp_ns) for s in statuses] == [('moving', latest + period)]
    switch = core.time_ns + 50_000_000
    ahead = received(motion.after((switch - latest - period) / NS), 'ahead', stamp_ns=switch)
    assert core.receive(ahead, arrival_ns=core.arrival_ns(behind)) == []
    statuses = core.advance(switch + period)
    assert [(s.state, s.stamp_ns) for s in statuses] == [('preempted', switch), ('moving', switch)]
    assert statuses[1].lateness < 0.0 and core.late_count == 0


def test_two_trajectories_stamped_zero_within_one_step_each_get_their_statuses():
    """
    Both wait for the same first step: the first runs there and the second replaces it.

    A goal at the arm's position (a zero-length motion) and the next goal's
    trajectory, both arriving between two steps: the first is done, not lost
    without a status (a run file with its trajectory and no "moving").
    """
    p = ALL['case_a']
    core = new_core(p, publish_rate=100.0)
    period = 10_000_000
    here = tuple(core.state.position)
    still = plan_goal(p, here, here).motion
    assert still.T == 0.0
    away = plan_goal(p, here, (0.3, 0.1)).motion
    step = core.time_ns
    assert core.receive(received(still, 'still'), arrival_ns=step + 2_000_000) == []
    assert core.receive(received(away, 'away'), arrival_ns=step + 4_000_000) == []
    assert core.advance(step + period) == []       # the first step at or after both
    statuses = core.advance(step + 2 * period)
    assert [(s.goal_id, s.state) for s in statuses] == [
        ('still', 'moving'), ('still', 'done'), ('away', 'moving')]
    assert {s.stamp_ns for s in statuses} == {step + period}
    # two motions within one step: the first is preempted at the instant both start
    core = new_core(p, publish_rate=100.0)
    step = core.time_ns
    core.receive(received(away, 'first'), arrival_ns=step + 2_000_000)
    core.receive(received(away, 'second'), arrival_ns=step + 4_000_000)
    assert core.advance(step + period) == []
    assert [(s.goal_id, s.state) for s in core.advance(step + 2 * period)] == [
        ('first', 'moving'), ('first', 'preempted'), ('second', 'moving')]


def test_a_trajectory_stamped_zero_never_starts_before_one_that_came_earlier():
    """
    The node's "now" can fall back (fast mode resets the time it owes): order holds.

    The first, waiting for the next step, is not replaced unseen by the
    second, whose arrival the node put earlier: both run, in turn.
    """
    p = ALL['case_a']
    core = new_core(p, publish_rate=100.0)
    period = 10_000_000
    here = tuple(core.state.position)
    step = core.time_ns
    assert core.receive(received(plan_goal(p, here, here).motion, 'first'),
                        arrival_ns=step + 7_000_000) == []
    assert core.receive(received(plan_goal(p, here, (0.3, 0.1)).motion, 'second'),
                        arrival_ns=step) == []
    assert core.advance(step + period) == []
    assert [(s.goal_id, s.state) for s in core.advance(step + 2 * period)] == [
        ('first', 'moving'), ('first', 'done'), ('second', 'moving')]


def test_a_zero_length_motion_is_done_when_the_next_trajectory_comes_at_its_instant():
    # the arm at its target already: a goal there is a motion of duration 0; the next
    # goal's trajectory can arrive before the integration steps again
    p = ALL['case_a']
    core = new_core(p)
    here = plan_goal(p, (0.0, 0.0), (0.0, 0.0)).motion
    assert here.T == 0.0
    now = core.time_ns
    assert [s.state for s in core.receive(received(here, 'still'))] == ['moving']
    away = plan_goal(p, (0.0, 0.0), (0.3, 0.1)).motion
    statuses = core.receive(received(away, 'away'))
    assert [(s.goal_id, s.state, s.stamp_ns) for s in statuses] == [
        ('still', 'done', now), ('away', 'moving', now)]
    assert statuses[0].final_position_error == [0.0, 0.0]

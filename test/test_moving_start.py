"""
Tests of planning from a moving start and of the minimum-time stop (no ROS).

Nothing here trusts the planner's own bookkeeping. Every motion is
integrated again, segment by segment in closed form, in the physical
equations (2.1) from the start state, using only its torques
(``Motion.segments()``) and duration; the minimum times are compared with
the linear-program transcription of test/oracles/lp_transcription.py (link
coordinates, torques as unknowns, no psi, no arcs).

How the LP comparison is made affordable. The grid program (n equal
intervals of constant torques) is a restriction of the problem, and its
reach ratio r(T) >= 1 exactly when the target is reachable on the grid in
time T (r(T) is the largest r with p + r (D - p) reachable, p the straight
stop). So instead of bisecting for the grid's minimum time, two solves per
case suffice: r(T (1 - e)) < 1 and r(T (1 + e)) >= 1, T the planner's
time, e = ``LP_MARGIN`` = 8e-5. The first says the grid's minimum time
exceeds T (1 - e); the grid time exceeds the true minimum by the
discretisation error only. Measured by bisection to 1e-10 on 40 random
moving starts (ten per parameter set), T_lp / T - 1 has median 1.7e-5
and largest 4.9e-5 at n = 200, 3.7e-6 and 1.3e-5 at n = 400, 1.1e-6 and
3.2e-6 at n = 800: always positive, falling like 1/n^2. Over the 900 cases
of the slow run (interpolating r between the two solves) it has median
3.5e-6 at n = ``LP_GRID`` = 400 and largest 4.7e-5, for a 39 s move along
the motion whose shortest phases span four grid steps (1.7e-5 at n = 800,
2.6e-6 at n = 1600). So T is within e + 4.7e-5 of the true minimum in the
worst case measured and within e + 2e-5 < 1e-4 but for long moves. The
second says the grid, hence the problem, reaches the target by T (1 + e);
that T itself is reached is shown exactly by the integration. Cases whose
T (1 - e) is shorter than the stopping time are infeasible on every grid
(r = -inf).
"""

import math

from exact import near
import numpy as np
from oracles import halfpath
from oracles.lp_transcription import reach_ratio, stop_feasible, support
from oracles.unconstrained import minimum_time_unconstrained
from parameter_sets import ALL
import pytest
from test_velocity_limited import CASES

from twolink_reach_ros.core import arcs, faces, minimum_time, paths, tolerances
from twolink_reach_ros.core.moving_start import (_dimensionless, check_start_velocity,
                                                 plan_from_state, plan_stop, StartVelocityError)
from twolink_reach_ros.core.params import Arm
from twolink_reach_ros.core.relay import TargetError
from twolink_reach_ros.core.velocity_limited import plan_velocity_limited

#: Exact integration: end state and limits (rad, rad/s, relative).
EXACT = 1e-9
#: The LP brackets T within this (relative) on both sides; with the grid's
#: discretisation error (module docstring) T is within 1e-4 of the true
#: minimum but for long moves (within 1.3e-4 there).
LP_MARGIN = 8e-5
#: Intervals of the LP grid (discretisation error in the module docstring).
LP_GRID = 400
#: Cases per parameter set against the LP: default run, and with -m slow.
LP_CASES, LP_CASES_SLOW = 6, 200
#: Arc cases per parameter set against the LP (they rest on the derived family).
ARC_CASES, ARC_CASES_SLOW = 2, 25


def integrate(p, start, start_velocity, motion):
    """
    Integrate (2.1) exactly from (start, start_velocity) under the motion's torques.

    Returns (position, velocity, peak |phi_i'| / a_i, peak |M_i| / M_i^0).
    Velocities are piecewise linear, so checking every segment boundary
    checks every instant.
    """
    inertia1 = p.inertia1 + p.link2_mass * p.link_length ** 2
    x = [float(start[0]), float(start[1])]
    v = [float(start_velocity[0]), float(start_velocity[1])]
    peak_v = [abs(v[0]) / p.max_velocity1, abs(v[1]) / p.max_velocity2]
    peak_m = [0.0, 0.0]
    segments = motion.segments()
    for i, (t0, m1, m2) in enumerate(segments):
        t1 = segments[i + 1][0] if i + 1 < len(segments) else motion.T
        h = t1 - t0
        assert h > 0.0
        acc = ((m1 - m2) / inertia1, m2 / p.inertia2)              # (2.1)
        for j in range(2):
            x[j] += v[j] * h + 0.5 * acc[j] * h * h
            v[j] += acc[j] * h
        peak_v = [max(peak_v[0], abs(v[0]) / p.max_velocity1),
                  max(peak_v[1], abs(v[1]) / p.max_velocity2)]
        peak_m = [max(peak_m[0], abs(m1) / p.max_torque1),
                  max(peak_m[1], abs(m2) / p.max_torque2)]
    return x, v, max(peak_v), max(peak_m)


def states(p, count, seed):
    """
    Return ``count`` (start, start_velocity, target) cases (rad, rad/s).

    In turn: a velocity at the limit of link 1 (either sign), of link 2,
    at the corner where both are at their limits, a target equal to the
    start (brake and come back), a short hop against the motion, a long
    move along it, and uniform random velocities with targets of random
    size and direction.
    """
    rng = np.random.default_rng(seed)
    limits = np.array([p.max_velocity1, p.max_velocity2])
    cases = []
    for k in range(count):
        kind = k % 9
        start = rng.uniform(-math.pi, math.pi, 2)
        w = rng.uniform(-1.0, 1.0, 2)
        if kind in (0, 1):
            w[0] = 1.0 if kind == 0 else -1.0
        elif kind in (2, 3):
            w[1] = 1.0 if kind == 2 else -1.0
        elif kind == 4:
            w = rng.choice([-1.0, 1.0], 2)
        velocity = w * limits
        direction = velocity / np.hypot(*velocity)
        if kind == 5:
            target = start.copy()
        elif kind == 6:
            target = start - 10.0 ** rng.uniform(-3.0, -1.0) * direction
        elif kind == 7:
            target = start + 10.0 ** rng.uniform(0.3, 1.0) * direction
        else:
            angle = rng.uniform(0.0, 2.0 * math.pi)
            target = start + 10.0 ** rng.uniform(-2.5, 0.8) * np.array(
                [math.cos(angle), math.sin(angle)])
        cases.append((tuple(start), tuple(velocity), tuple(target)))
    return cases


def arc_states(p, count, seed):
    """
    Return cases whose minimum time is on an arc.

    The target is the displacement of the pointwise vertex path of a
    cut-off cone at a random T: it lies in the corner the arc cuts off, so
    its minimum time exceeds that T and is found on the arc (this only picks
    cases; what is checked of them is independent).
    """
    rng = np.random.default_rng(seed)
    b, c, tau = p.I2 * p.a2, p.J * p.a1, p.time_scale
    found = []
    for _ in range(100 * count):
        velocity = tuple(rng.uniform(-1.0, 1.0, 2) * [p.max_velocity1, p.max_velocity2])
        z0 = p.I2 * velocity[1] * tau
        u0 = p.J * velocity[0] * tau + z0
        horizon = max(abs(u0) / p.M, abs(z0)) + rng.uniform(0.05, 4.0)
        cone = ((5, 2) if p.M > 1.0 else (1, 4))[int(rng.integers(2))]
        d_psi, d_z = faces.vertex_displacement(p.M, b, c, u0, z0, cone, horizon)
        target = ((d_psi - d_z) / p.J, d_z / p.I2)
        if plan_from_state(p, (0.0, 0.0), velocity, target).critical == 'arc':
            found.append(((0.0, 0.0), velocity, target))
            if len(found) == count:
                return found
    raise AssertionError(f'only {len(found)} arc cases found')


def lp_ratios(p, case, T, n=LP_GRID, margin=LP_MARGIN):
    """Return the grid reach ratios r(T (1 - margin)), r(T (1 + margin)) (T in s)."""
    start, velocity, target = case
    tau = p.time_scale
    w = (velocity[0] * tau, velocity[1] * tau)                      # (2.6)
    d1, d2 = target[0] - start[0], target[1] - start[1]
    t = T / tau
    return tuple(reach_ratio(p.J, p.I2, p.M, p.a1, p.a2, d1, d2, t * f, n, start_velocity=w)
                 for f in (1.0 - margin, 1.0 + margin))


def check_exact(p, case, plan):
    """Check that the torques take the start state to the target at rest within every limit."""
    start, velocity, target = case
    x, v, peak_v, peak_m = integrate(p, start, velocity, plan.motion)
    assert max(abs(x[0] - target[0]), abs(x[1] - target[1])) <= EXACT, (case, x)
    assert max(abs(v[0]), abs(v[1])) <= EXACT, (case, v)
    assert peak_v <= 1.0 + EXACT, (case, peak_v)
    assert peak_m <= 1.0 + EXACT, (case, peak_m)


@pytest.mark.parametrize('name', sorted(ALL))
def test_exact_integration_reaches_the_target_within_the_limits(name):
    p = ALL[name]
    for case in states(p, 450, seed=sorted(ALL).index(name)):
        plan = plan_from_state(p, *case)
        check_exact(p, case, plan)
        assert plan.T >= plan.T_unconstrained * (1.0 - 1e-12)
        assert plan.switching_count == (len(plan.switching_times['M1'])
                                        + len(plan.switching_times['M2']))
        assert plan.end_error <= EXACT
        # the Motion's own states agree with the independent integration
        assert plan.motion.start == case[0] and plan.motion.end == case[2]
        assert np.allclose(plan.motion.start_velocity, case[1], rtol=0, atol=1e-12)


def _agree_with_lp(name, count, seed):
    p = ALL[name]
    cases = states(p, max(count, 9), seed)
    if count < 9:
        # the default sample: link 1 and link 2 at a limit, the corner, the
        # target at the start, a short hop against the motion, a long move along
        cases = [cases[i] for i in (0, 3, 4, 5, 6, 7)][:count]
    for case in cases:
        plan = plan_from_state(p, *case)
        if plan.T == 0.0:
            continue
        below, above = lp_ratios(p, case, plan.T)
        assert below < 1.0, (name, case, plan.T, plan.critical, below)
        assert above >= 1.0, (name, case, plan.T, plan.critical, above)


@pytest.mark.parametrize('name', sorted(ALL))
def test_agrees_with_linear_program(name):
    _agree_with_lp(name, LP_CASES, seed=100 + sorted(ALL).index(name))


@pytest.mark.slow
@pytest.mark.parametrize('name', sorted(ALL))
def test_agrees_with_linear_program_many(name):
    _agree_with_lp(name, LP_CASES_SLOW, seed=200 + sorted(ALL).index(name))


def _arcs_agree_with_lp(name, count, seed):
    p = ALL[name]
    for case in arc_states(p, count, seed):
        plan = plan_from_state(p, *case)
        check_exact(p, case, plan)
        below, above = lp_ratios(p, case, plan.T)
        assert below < 1.0 <= above, (name, case, plan.T, below, above)


@pytest.mark.parametrize('name', sorted(ALL))
def test_arcs_agree_with_linear_program(name):
    _arcs_agree_with_lp(name, ARC_CASES, seed=300 + sorted(ALL).index(name))


@pytest.mark.slow
@pytest.mark.parametrize('name', sorted(ALL))
def test_arcs_agree_with_linear_program_many(name):
    _arcs_agree_with_lp(name, ARC_CASES_SLOW, seed=400 + sorted(ALL).index(name))


@pytest.mark.parametrize('case', sorted(CASES) + sorted(ALL))
def test_rest_start_agrees_with_the_half_path_oracle(case):
    """
    Check two routes to one answer: from rest the planner and the half-path oracle give one T.

    The oracle (test/oracles/halfpath.py) builds the time from symmetric half
    paths and its own piecewise-linear machinery; the planner from the
    faces and arcs of the reachable set from any state. Both the rest-to-rest
    plan and the plan from a zero start velocity are checked, and the face
    (or the arc) that binds.
    """
    p = CASES.get(case) or ALL[case]
    rng = np.random.default_rng(7)
    size = 10.0 ** rng.uniform(-2.5, 1.0, 150)
    angle = rng.uniform(0.0, 2.0 * math.pi, 150)
    for s, a in zip(size, angle):
        target = (0.3 + s * math.cos(a), -0.2 + s * math.sin(a))
        oracle_T, oracle_critical = halfpath.minimum_time(p, (0.3, -0.2), target)
        rest = plan_velocity_limited(p, (0.3, -0.2), target)
        moving = plan_from_state(p, (0.3, -0.2), (0.0, 0.0), target)
        assert near(rest.T, oracle_T, rel=1e-9, atol=1e-12), (case, target, rest.T, oracle_T)
        assert near(moving.T, oracle_T, rel=1e-9, atol=1e-12), (case, target, moving.T)
        assert rest.critical.split('/')[0] == oracle_critical, (case, target, rest.critical)
        assert near(moving.T_unconstrained, rest.T_star, rel=1e-12), (case, target)


@pytest.mark.parametrize('name', sorted(ALL))
def test_stop_is_the_minimum_time_stop(name):
    """Check the stop against the LP with a free end; it rests where integration ends."""
    p = ALL[name]
    tau = p.time_scale
    for k, (start, velocity, _) in enumerate(states(p, 36, seed=500)):
        stop = plan_stop(p, start, velocity)
        x, v, peak_v, peak_m = integrate(p, start, velocity, stop.motion)
        assert np.allclose(x, stop.final_position, rtol=0, atol=EXACT)
        assert max(abs(v[0]), abs(v[1])) <= EXACT
        assert peak_v <= 1.0 + EXACT and peak_m <= 1.0 + EXACT
        assert stop.motion.end == stop.final_position and stop.T == stop.motion.T
        if k < 6:
            w = (velocity[0] * tau, velocity[1] * tau)
            t = stop.T / tau
            assert not stop_feasible(p.J, p.I2, p.M, p.a1, p.a2, t * (1 - LP_MARGIN), 50, w)
            assert stop_feasible(p.J, p.I2, p.M, p.a1, p.a2, t * (1 + LP_MARGIN), 50, w)
    at_rest = plan_stop(p, (0.1, 0.2), (0.0, 0.0))
    assert at_rest.T == 0.0 and at_rest.final_position == (0.1, 0.2)


def test_start_velocity_beyond_a_limit():
    p = ALL['case_a']
    a1, a2 = p.max_velocity1, p.max_velocity2
    for velocity, joint in (((a1 * 1.01, 0.0), 1), ((0.0, -a2 * 1.5), 2)):
        with pytest.raises(StartVelocityError, match=f"phi{joint}'") as error:
            plan_from_state(p, (0.0, 0.0), velocity, (1.0, 1.0))
        reason = str(error.value)
        assert '\n' not in reason
        limit = (a1, a2)[joint - 1]
        assert f'{velocity[joint - 1]:.9g}' in reason and f'{limit:.9g}' in reason
    # within START_VELOCITY the velocity is clipped to the limit
    slightly = (a1 * (1 + 0.5 * tolerances.START_VELOCITY),
                -a2 * (1 + 0.5 * tolerances.START_VELOCITY))
    assert check_start_velocity(p, slightly) == (a1, -a2)
    plan = plan_from_state(p, (0.0, 0.0), slightly, (1.0, 1.0))
    assert plan.start_velocity == (a1, -a2)
    check_exact(p, ((0.0, 0.0), (a1, -a2), (1.0, 1.0)), plan)
    with pytest.raises(TargetError, match='finite'):
        check_start_velocity(p, (float('nan'), 0.0))
    with pytest.raises(StartVelocityError):
        plan_stop(p, (0.0, 0.0), (0.0, 2.0 * a2))


def test_unconstrained_minimum_time_against_linear_program():
    """Check T under the torque limits alone: the LP without velocity limits brackets it."""
    for name, p in sorted(ALL.items()):
        tau = p.time_scale
        for case in states(p, 9, seed=600)[4:7]:
            start, velocity, target = case
            t = minimum_time_unconstrained(p, *case) / tau
            w = (velocity[0] * tau, velocity[1] * tau)
            d1, d2 = target[0] - start[0], target[1] - start[1]
            below, above = (reach_ratio(p.J, p.I2, p.M, None, None, d1, d2, t * f, LP_GRID,
                                        start_velocity=w)
                            for f in (1.0 - LP_MARGIN, 1.0 + LP_MARGIN))
            assert below < 1.0 <= above, (name, case, below, above)
            assert plan_from_state(p, *case).T_unconstrained == pytest.approx(t * tau)


@pytest.mark.parametrize('name', sorted(ALL))
def test_arc_family_support_against_linear_program(name):
    """
    Check the derived part alone: the support value h_T(lambda) = Y - lambda X.

    It is the maximum of n . int v over admissible motions for the normal n
    of lambda in the cut-off cone; the grid LP's maximum is at most it and
    within its discretisation error of it.
    """
    p = ALL[name]
    b, c = p.I2 * p.a2, p.J * p.a1
    rng = np.random.default_rng(700)
    for _ in range(2):
        u_over_c, z_over_b = rng.uniform(-1.0, 1.0, 2)
        z0 = z_over_b * b
        u0 = z0 + u_over_c * c
        horizon = max(abs(u0) / p.M, abs(z0)) + rng.uniform(0.2, 3.0)
        arc = arcs.Arc(p.M, b, c, u0, z0)
        for lam in (0.0, 0.4, 1.0):
            member = arc.member(lam, horizon)
            # (u, z) normal of lambda: (1, -lambda) for M > 1, (-lambda, 1) for M < 1
            n_uz = (1.0, -lam) if p.M > 1.0 else (-lam, 1.0)
            h = member.Y - lam * member.X
            # in link angles: int u = J d1 + I2 d2, int z = I2 d2
            direction = (n_uz[0] * p.J, (n_uz[0] + n_uz[1]) * p.I2)
            w = ((u0 - z0) / p.J, z0 / p.I2)
            lp = support(p.J, p.I2, p.M, p.a1, p.a2, direction, horizon, 200, w)
            assert lp <= h + 1e-9 * (1.0 + abs(h)), (name, lam, horizon, lp, h)
            assert lp >= h - 2e-4 * (abs(h) + (b + c) * horizon), (name, lam, lp, h)


def test_degenerate_states():
    p = ALL['heavy']
    # at rest at the target: no motion
    plan = plan_from_state(p, (0.4, 0.5), (0.0, 0.0), (0.4, 0.5))
    assert plan.T == 0.0 and plan.critical == 'rest' and plan.switching_count == 0
    # moving, target = start: brake, come back
    case = ((0.4, 0.5), (p.max_velocity1, -p.max_velocity2), (0.4, 0.5))
    plan = plan_from_state(p, *case)
    assert plan.T > plan_stop(p, case[0], case[1]).T
    check_exact(p, case, plan)
    # the target where the straight stop ends is reached in the stop time; a
    # target delta short of a braking distance takes 2 sqrt(delta / a) more,
    # so the rounding of the final position (1e-17) may show as 1e-8 here
    stop = plan_stop(p, case[0], case[1])
    plan = plan_from_state(p, case[0], case[1], stop.final_position)
    assert plan.T == pytest.approx(stop.T, rel=1e-7)
    check_exact(p, (case[0], case[1], stop.final_position), plan)


def test_state_is_continuous():
    p = ALL['case_b']
    case = ((0.3, -0.2), (0.2, -0.1), (1.7, -1.4))
    motion = plan_from_state(p, *case).motion
    assert motion.state(-1.0)[1] == case[1]
    assert motion.state(motion.T + 1.0)[0] == case[2]
    for i in range(1, len(motion.times) - 1):
        t = motion.times[i]
        before, after = motion.state(t - 1e-9), motion.state(t)
        assert np.allclose(before[0], after[0], atol=1e-8)
        assert np.allclose(before[1], after[1], atol=1e-7)


def test_other_parameters():
    """Check M just above and below 1, and extreme ratios: exact, within limits."""
    rng = np.random.default_rng(800)
    for dims in ((1.0, 1.0, 1.0 + 1e-6, 0.5, 0.5), (1.0, 1.0, 1.0 - 1e-6, 0.5, 0.5),
                 (0.05, 5.0, 20.0, 2.0, 0.05), (5.0, 0.05, 0.05, 0.05, 3.0)):
        p = Arm.from_dimensionless(*dims)
        for case in states(p, 60, seed=int(rng.integers(1000))):
            plan = plan_from_state(p, *case)
            check_exact(p, case, plan)
            assert plan.T >= plan.T_unconstrained * (1.0 - 1e-12)


@pytest.mark.parametrize('name', sorted(ALL))
def test_arc_fallbacks_agree(name):
    """The fallbacks of the arc solve (Newton, nested roots) give the same plans."""
    p = ALL[name]
    b, c = p.I2 * p.a2, p.J * p.a1
    for case in arc_states(p, 3, seed=900 + sorted(ALL).index(name)):
        start, velocity, target = case
        state = _dimensionless(p, start, check_start_velocity(p, velocity), target)
        fast = minimum_time.solve(p.M, b, c, *state)
        assert fast[1] == 'arc'
        # Broyden off: Newton from the inner root; both off: nested monotone roots
        for methods in (minimum_time.NEWTON, 0):
            T, critical, path = minimum_time.solve(p.M, b, c, *state, arc_methods=methods)
            assert T == pytest.approx(fast[0], rel=1e-9) and critical == 'arc'
            reach = 1.0 + abs(state[2]) + abs(state[3]) + (b + c) * T
            bounds, rates = paths.controls(path, p.M, reach)
            x, y, u_end, z_end = paths.end_state(state[0], state[1], bounds, rates)
            assert max(abs(x - state[2]), abs(y - state[3]), abs(u_end), abs(z_end)) <= (
                1e-12 * reach)

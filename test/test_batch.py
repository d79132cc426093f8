"""
The batch paths against the single-target ones (two routes, one answer).

domain.batch_verdict runs the relay's own arithmetic row by row
(relay.relay_table), so its numbers must equal the single-target verdict's
exactly; the relay's peaks in closed form (test/oracles/switching_peaks.py)
are a second route. batch.planner_times (the CSV's T_v, and the maps of the
domain pictures) is the planner row by row: it must equal
plan_velocity_limited to the bit, and the half-path construction
(test/oracles/halfpath.py: symmetric half motions, its own piecewise-linear
machinery) within 1e-9.
"""

from exact import near
import numpy as np
from oracles import halfpath
from oracles.switching_peaks import peak_verdict
from parameter_sets import ALL, domain_box
import pytest

from twolink_reach_ros.core import minimum_time
from twolink_reach_ros.core.batch import (ARC, attainable_boundary, CRITICAL_NAMES, PHI1,
                                          planner_times, time_ratio_grid)
from twolink_reach_ros.core.domain import batch_verdict, boundary, verdict
from twolink_reach_ros.core.params import Arm
from twolink_reach_ros.core.relay import REGION_NAMES
from twolink_reach_ros.core.velocity_limited import plan_velocity_limited

#: Beyond test/parameter_sets.py: M < 1 with arcs in the reachable set (between the
#: phi2 and phi1 faces), and M = 1 exactly, where the family switches form.
EXTRA = {'weak_drive1_arcs': Arm.from_dimensionless(I1=1.0, I2=1.0, M=0.4, a1=0.3,
                                                    a2=3.0),
         'equal_drives': Arm.from_dimensionless(I1=0.7, I2=1.3, M=1.0, a1=0.8,
                                                a2=1.1)}
SETS = {**ALL, **EXTRA}


def random_goals(parameters, count, seed, spread=(-3.0, 3.0)):
    """Return random starts and targets (rad), around R(M*) scaled by e^U(spread)."""
    rng = np.random.default_rng(seed)
    box = domain_box(parameters)
    scale = np.exp(rng.uniform(*spread, count))
    start = rng.uniform(-1.0, 1.0, (count, 2))
    target = start + rng.uniform(-box, box, (count, 2)) * scale[:, None]
    return start, target


def phi0_targets(parameters, count, seed):
    """Targets on the half-lines Phi0 (3.8) from the origin, and the origin itself."""
    p = parameters
    rng = np.random.default_rng(seed)
    radius = rng.uniform(0.05, 3.0, count)
    slopes = [-p.J / (p.I2 * (p.M + 1.0))] + ([p.J / (p.I2 * (p.M - 1.0))] if p.M > 1 else [])
    x = np.concatenate([s * radius for s in (1.0, -1.0)] * len(slopes))
    y = np.concatenate([slope * s * radius for slope in slopes for s in (1.0, -1.0)])
    return np.column_stack([np.append(x, 0.0), np.append(y, 0.0)])


@pytest.mark.parametrize('name', sorted(ALL))
@pytest.mark.parametrize('gamma', (0, 1))
def test_batch_verdict_is_the_single_target_verdict_to_the_bit(name, gamma):
    p = ALL[name]
    start, target = random_goals(p, 300, 1, spread=(-2.0, 1.0))
    on_lines = phi0_targets(p, 10, 2)
    start = np.vstack([start, np.zeros_like(on_lines)])
    target = np.vstack([target, on_lines])
    batch = batch_verdict(p, target[:, 0], target[:, 1], start[:, 0], start[:, 1], gamma)
    assert batch.reachable.any() and not batch.reachable.all()
    assert (batch.region == 0).sum() >= len(on_lines)
    for i in range(len(target)):
        single = verdict(p, start[i], target[i], gamma)
        plan = single.plan
        assert batch.reachable[i] == single.reachable
        assert REGION_NAMES[batch.region[i]] == plan.region
        assert batch.alpha[i] == plan.alpha
        assert (None if batch.k[i] < 0 else batch.k[i]) == plan.k
        assert batch.T[i] == plan.T
        assert (batch.peak_velocity1[i], batch.peak_velocity2[i]) == single.peak_velocity
        assert (batch.violated1[i], batch.violated2[i]) == (
            'max_velocity1' in single.violated, 'max_velocity2' in single.violated)


@pytest.mark.parametrize('name', sorted(ALL))
def test_batch_verdict_agrees_with_the_closed_form_peaks(name):
    p = ALL[name]
    start, target = random_goals(p, 20000, 3, spread=(-2.0, 1.0))
    on_lines = phi0_targets(p, 10, 2)               # k on Phi0, and the origin
    start = np.vstack([start, np.zeros_like(on_lines)])
    target = np.vstack([target, on_lines])
    ours = batch_verdict(p, target[:, 0], target[:, 1], start[:, 0], start[:, 1])
    assert (ours.k >= 0).sum() >= len(on_lines)
    theirs = peak_verdict(p, target[:, 0], target[:, 1], start[:, 0], start[:, 1])
    np.testing.assert_array_equal(ours.region, theirs.region)
    np.testing.assert_array_equal(ours.alpha, theirs.alpha)
    np.testing.assert_array_equal(ours.k, theirs.k)
    np.testing.assert_allclose(ours.T, theirs.T, rtol=1e-14)
    np.testing.assert_allclose(ours.peak_velocity1, theirs.peak_velocity1, rtol=1e-12,
                               atol=1e-15 * p.max_velocity1)
    np.testing.assert_allclose(ours.peak_velocity2, theirs.peak_velocity2, rtol=1e-12,
                               atol=1e-15 * p.max_velocity2)
    # the verdicts may differ only within rounding of the boundary of R(M*)
    differ = ours.reachable != theirs.reachable
    near = np.minimum(np.abs(theirs.peak_velocity1 / p.max_velocity1 - 1.0),
                      np.abs(theirs.peak_velocity2 / p.max_velocity2 - 1.0)) < 1e-12
    assert not (differ & ~near).any()


@pytest.mark.parametrize('name', sorted(SETS))
def test_planner_times_agree_with_the_half_path_oracle(name):
    p = SETS[name]
    start, target = random_goals(p, 400, 4)
    times = planner_times(p, start[:, 0], start[:, 1], target[:, 0], target[:, 1])
    critical = set()
    for i in range(len(target)):
        oracle_T, oracle_critical = halfpath.minimum_time(p, tuple(start[i]), tuple(target[i]))
        assert near(times.T[i], oracle_T, rel=1e-9, atol=1e-300), (start[i], target[i], oracle_T)
        # the same face (or the arc) limits the time in both constructions
        name_here = CRITICAL_NAMES[times.critical[i]]
        assert name_here == oracle_critical, (start[i], target[i])
        critical.add(name_here)
    # the cross-check reaches every kind of target
    assert {'psi', 'phi2'} <= critical
    if name in ('case_a', 'heavy', 'weak_drive1_arcs'):
        assert ARC in times.critical and PHI1 in times.critical
    assert times.min_time_attainable.any() and not times.min_time_attainable.all()


@pytest.mark.parametrize('name', sorted(SETS))
def test_planner_times_are_the_planners_to_the_bit(name):
    p = SETS[name]
    start, target = random_goals(p, 300, 7, spread=(-2.0, 1.0))
    far = np.array([[1e6, 1e6], [-3e5, 1e6], [2e4, -7e4], [1e-9, 3e-10]])
    start = np.vstack([start, np.zeros_like(far), [[0.4, -0.2]]])
    target = np.vstack([target, far, [[0.4, -0.2]]])         # the last: no motion
    times = planner_times(p, start[:, 0], start[:, 1], target[:, 0], target[:, 1])
    b, c = p.I2 * p.a2, p.J * p.a1
    kinds = set()
    relay_taken = 0
    for i in range(len(target)):
        plan = plan_velocity_limited(p, start[i], target[i])
        assert times.T[i] == plan.T, (start[i], target[i])
        assert times.T_star[i] == plan.T_star, (start[i], target[i])
        assert times.min_time_attainable[i] == plan.min_time_attainable, (start[i], target[i])
        if plan.T > 0.0:
            assert CRITICAL_NAMES[times.critical[i]] == plan.critical.split('/')[0]
        kinds.add(plan.critical)
        if plan.critical.endswith('/relay'):
            d1, d2 = target[i] - start[i]
            T, _ = minimum_time.minimum_time(p.M, b, c, 0.0, 0.0, p.J * d1 + p.I2 * d2,
                                             p.I2 * d2)
            relay_taken += T * p.time_scale != plan.T
    assert {'psi', 'phi2', 'rest'} <= kinds and times.min_time_attainable.any()
    assert not times.min_time_attainable.all()
    if name in ('heavy', 'weak_drive1_arcs'):
        # the planner's T is T* to rounding, not T*: the plan took the relay (T*)
        assert relay_taken > 0
    if name in ('case_a', 'heavy', 'weak_drive1_arcs'):
        assert 'arc' in kinds


@pytest.mark.parametrize('name', sorted(SETS))
def test_the_minimum_time_is_the_plans_duration(name):
    # minimum_time.minimum_time is solve without its path: the same T, from any start in P
    p = SETS[name]
    b, c = p.I2 * p.a2, p.J * p.a1
    rng = np.random.default_rng(8)
    kinds = set()
    rest = []
    for k in range(200):
        z0 = 0.0 if k % 2 else b * rng.uniform(-0.95, 0.95)
        u0 = 0.0 if k % 2 else z0 + c * rng.uniform(-0.95, 0.95)
        du, dz = rng.uniform(-1.0, 1.0, 2) * 10.0 ** rng.uniform(-3.0, 3.0)
        T, critical = minimum_time.minimum_time(p.M, b, c, u0, z0, du, dz)
        planned, named, bounds, _ = minimum_time.plan(p.M, b, c, u0, z0, du, dz)
        assert (T, critical) == (planned, named) and bounds[-1] == T, (u0, z0, du, dz)
        kinds.add(critical)
        if k % 2:
            rest.append((du, dz, T, critical))
    assert {'psi', 'phi2', 'phi1'} <= kinds
    # the batch's loop over rows from rest (in the kernel) gives the same
    du, dz, times, names = (list(column) for column in zip(*rest))
    assert minimum_time.rest_minimum_times(p.M, b, c, du, dz) == (times, names)


def test_planner_times_at_rest_far_and_tiny():
    p = ALL['case_a']
    target = np.array([[0.0, 0.0], [1e9, -3e8], [-2e12, 7e11], [1e-12, 3e-13],
                       [3.0, 3.0], [1e15, 1e15]])
    times = planner_times(p, np.zeros(len(target)), np.zeros(len(target)),
                          target[:, 0], target[:, 1])
    assert times.T[0] == 0.0 and times.min_time_attainable[0]
    for i in range(1, len(target)):
        plan = plan_velocity_limited(p, (0.0, 0.0), target[i])
        assert times.T[i] == plan.T
        assert times.min_time_attainable[i] == plan.min_time_attainable
        oracle_T, _ = halfpath.minimum_time(p, (0.0, 0.0), tuple(target[i]))
        assert times.T[i] == pytest.approx(oracle_T, rel=1e-9)


@pytest.mark.parametrize('name', sorted(SETS))
def test_inside_the_domain_the_minimum_time_is_the_relays(name):
    # R(M*) lies inside the set where T* is attainable: there T_v = T
    p = SETS[name]
    start, target = random_goals(p, 20000, 5, spread=(-2.0, 0.5))
    relay = batch_verdict(p, target[:, 0], target[:, 1], start[:, 0], start[:, 1])
    inside = np.flatnonzero(relay.reachable)
    assert inside.size > 100
    times = planner_times(p, start[inside, 0], start[inside, 1], target[inside, 0],
                          target[inside, 1])
    assert times.min_time_attainable.all()
    np.testing.assert_allclose(times.T, relay.T[inside], rtol=1e-12)


@pytest.mark.parametrize('name', ['case_a', 'weak_drive1_arcs'])
def test_the_maps_of_the_pictures_are_the_planners(name):
    p = SETS[name]
    angles, points = attainable_boundary(p, count=8)
    np.testing.assert_array_equal(angles, boundary(p, 8)[0])
    for point in points:
        # the edge of the set where T* is attainable, to the bisection's 2^-40
        assert plan_velocity_limited(p, (0.0, 0.0), point).min_time_attainable
        assert not plan_velocity_limited(p, (0.0, 0.0), point * (1 + 1e-9)).min_time_attainable
    xs, ys = np.linspace(-3.0, 3.0, 9), np.linspace(-8.0, 8.0, 7)
    ratio = time_ratio_grid(p, xs, ys)
    for row, y in enumerate(ys):
        for column, x in enumerate(xs):
            if x or y:
                plan = plan_velocity_limited(p, (0.0, 0.0), (x, y))
                assert ratio[row, column] == plan.T / plan.T_star
    assert ratio[3, 4] == 1.0 and ratio.max() > 1.01

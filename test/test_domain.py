"""
Section 4: the reachable domain R(M*), by two independent routes and integration.

The package's verdict (domain.verdict, domain.batch_verdict: the relay's
exact velocities) against the paper's closed forms
(test/oracles/closed_forms.py) and an independent integrator (exact.py).
"""

import math

from exact import integrate, near, peak_velocities
import numpy as np
from oracles.closed_forms import closed_form_verdict
from parameter_sets import ALL, CASE_A, CASE_B, CLOSED_FORM, random_targets, WEAK_DRIVE1
import pytest

from twolink_reach_ros.core.domain import (batch_verdict, boundary, paper_points, phi0_endpoints,
                                           REGION_NAMES, verdict)
from twolink_reach_ros.core.params import Arm


@pytest.mark.parametrize('name', sorted(CLOSED_FORM))
def test_the_two_routes_agree_on_many_targets(name):
    p = CLOSED_FORM[name]
    x, y = random_targets(p, 150_000, seed=3)
    exact = batch_verdict(p, x, y)
    reachable, region, w1, w2 = closed_form_verdict(p, x, y)
    assert 0.02 < reachable.mean() < 0.98          # both answers occur
    np.testing.assert_array_equal(exact.reachable, reachable)
    np.testing.assert_array_equal(exact.region, region)
    np.testing.assert_allclose(exact.peak_velocity1, w1, rtol=1e-9, atol=1e-12)
    np.testing.assert_allclose(exact.peak_velocity2, w2, rtol=1e-9, atol=1e-12)


@pytest.mark.parametrize('name', sorted(ALL))
def test_batch_verdict_equals_single_verdict_and_integration(name):
    p = ALL[name]
    x, y = random_targets(p, 1500, seed=8)
    start = (0.7, -1.3)
    batch = batch_verdict(p, x + start[0], y + start[1], *start)
    for i in range(x.size):
        target = (x[i] + start[0], y[i] + start[1])
        single = verdict(p, start, target)
        assert single.reachable == batch.reachable[i]
        assert REGION_NAMES[batch.region[i]] == single.plan.region
        assert near(single.plan.T, batch.T[i], rel=1e-12), (target, single.plan.T, batch.T[i])
        batch_peaks = (batch.peak_velocity1[i], batch.peak_velocity2[i])
        assert near(single.peak_velocity, batch_peaks, rel=1e-9, atol=1e-12), (
            target, single.peak_velocity, batch_peaks)
        if i < 300:
            # the independent integrator sees the same peaks
            w = peak_velocities(p, start, single.plan)
            assert near(single.peak_velocity, w, rel=1e-9, atol=1e-12), (target, w)
            assert list(single.violated) == [name for name, peak, limit in (
                ('max_velocity1', w[0], p.max_velocity1),
                ('max_velocity2', w[1], p.max_velocity2)) if peak > limit * (1 + 1e-9)]


@pytest.mark.parametrize('name', sorted(ALL))
def test_velocity_maxima_are_at_switching_instants(name):
    # paper-notes N5: a dense sampling never exceeds the switching-instant peaks
    p = ALL[name]
    x, y = random_targets(p, 40, seed=21)
    for target in zip(x, y):
        result = verdict(p, (0.0, 0.0), target)
        t = np.linspace(0.0, result.plan.T, 4001)
        dense = result.plan.motion.sample(t)[1]
        assert (np.abs(dense).max(axis=0) <= np.array(result.peak_velocity) * (1 + 1e-12)).all()


def test_paper_points_of_4_32_and_4_33():
    # docs/paper-notes.md: A = (4/3, 16/3), B = (4/9, -16/27); case (B): C, D
    a = paper_points(CASE_A)
    assert a['A'] == pytest.approx((4 / 3, 16 / 3)) and a['B'] == pytest.approx((4 / 9, -16 / 27))
    b = paper_points(CASE_B)
    assert b['C'] == pytest.approx((0.046875, 0.1875))
    assert b['D'] == pytest.approx((0.140625, -0.1875))
    assert [name for name, _ in phi0_endpoints(CASE_A).values()] == ['A', 'B']
    assert [name for name, _ in phi0_endpoints(CASE_B).values()] == ['C', 'D']


@pytest.mark.parametrize('p, names', [(CASE_A, 'AB'), (CASE_B, 'CD')])
def test_segment_endpoints_are_where_a_limit_is_first_reached_at_t0(p, names):
    points = paper_points(p)
    for name in names:
        target = points[name]
        plan = verdict(p, (0.0, 0.0), target).plan
        assert plan.region == 'Phi0'
        _, _, log = integrate(p, (0, 0), plan.switching_times, plan.torque_values, plan.T,
                              record=True)
        t0, _, v = log[1]
        assert t0 == pytest.approx(plan.T / 2)
        if name in 'AB':   # link 1 reaches a1 exactly at t0, link 2 stays below a2
            assert abs(v[0]) == pytest.approx(p.max_velocity1, rel=1e-12)
            assert abs(v[1]) < p.max_velocity2
        else:
            assert abs(v[1]) == pytest.approx(p.max_velocity2, rel=1e-12)
            assert abs(v[0]) < p.max_velocity1
        # the segment [0, endpoint] is in R, the half-line beyond is not
        assert verdict(p, (0, 0), target).reachable
        assert verdict(p, (0, 0), np.multiply(target, 0.5)).reachable
        assert not verdict(p, (0, 0), np.multiply(target, 1.001)).reachable


@pytest.mark.parametrize('name', sorted(ALL))
def test_domain_is_centrally_symmetric(name):
    p = ALL[name]
    x, y = random_targets(p, 100_000, seed=4)
    plus = batch_verdict(p, x, y)
    minus = batch_verdict(p, -x, -y)
    np.testing.assert_array_equal(plus.reachable, minus.reachable)
    np.testing.assert_allclose(plus.peak_velocity1, minus.peak_velocity1, rtol=1e-12)


def _in_region_zero(p, x, y, region):
    exact = batch_verdict(p, x, y)
    if region == 1:
        mask = (exact.region == 1) & (p.J * x + p.I2 * y > 0)
    else:
        mask = (exact.region == 2) & (y > 0)
    return exact, mask


@pytest.mark.parametrize('region', [1, 2])
def test_inclusions_4_34(region):
    # (A): D(a1) within D(a2), so R = D(a1); (B): the reverse, R = D(a2)
    for p, inner, outer in ((CASE_A, 'violated1', 'violated2'),
                            (CASE_B, 'violated2', 'violated1')):
        x, y = random_targets(p, 200_000, seed=6)
        exact, mask = _in_region_zero(p, x, y, region)
        inside_inner = mask & ~getattr(exact, inner)
        assert inside_inner.sum() > 1000
        assert not (getattr(exact, outer) & inside_inner).any()
        np.testing.assert_array_equal(exact.reachable[mask], inside_inner[mask])


def test_domain_narrows_near_the_origin_in_case_a():
    # B, where link 1 is pushed by M1^0 + M2^0, is much closer to the origin than A
    points = paper_points(CASE_A)
    assert math.hypot(*points['B']) < 0.2 * math.hypot(*points['A'])
    # the boundary, star-shaped around 0, passes through B on its half-line, and
    # the waist of R (its smallest radius) lies between (1) near B and (3)'
    angles, edge, _, region = boundary(CASE_A, 4096)
    radius = np.hypot(edge[:, 0], edge[:, 1])
    b_angle = math.atan2(points['B'][1], points['B'][0])
    at_b = np.argmin(np.abs(angles - b_angle))
    assert radius[at_b] == pytest.approx(math.hypot(*points['B']), rel=1e-9)
    waist = np.argmin(radius)
    assert radius[waist] < math.hypot(*points['B']) < 0.2 * radius.max()
    assert region[waist] == 1 and 0 > edge[waist, 1] > points['B'][1]


@pytest.mark.parametrize('name', sorted(ALL))
def test_boundary_points_are_on_the_edge_of_the_domain(name):
    p = ALL[name]
    _, edge, active, _ = boundary(p, 1000)
    inside = batch_verdict(p, edge[:, 0] * (1 - 1e-6), edge[:, 1] * (1 - 1e-6))
    outside = batch_verdict(p, edge[:, 0] * (1 + 1e-6), edge[:, 1] * (1 + 1e-6))
    assert inside.reachable.all() and not outside.reachable.any()
    limits = np.where(active == 0, p.max_velocity1, p.max_velocity2)
    on = batch_verdict(p, edge[:, 0], edge[:, 1])
    peaks = np.where(active == 0, on.peak_velocity1, on.peak_velocity2)
    np.testing.assert_allclose(peaks, limits, rtol=1e-9)


def test_gamma_does_not_change_the_verdict():
    # paper-notes N4, also for M1^0 <= M2^0
    for p in ALL.values():
        x, y = random_targets(p, 500, seed=9)
        for target in zip(x, y):
            v0 = verdict(p, (0, 0), target, gamma=0)
            v1 = verdict(p, (0, 0), target, gamma=1)
            assert v0.reachable == v1.reachable
            assert near(v0.peak_velocity, v1.peak_velocity, rel=1e-9, atol=1e-12), (
                target, v0.peak_velocity, v1.peak_velocity)


def test_non_finite_batch_targets_are_not_reachable():
    exact = batch_verdict(CASE_A, [math.nan, 0.1, math.inf], [0.0, 0.1, 0.0])
    assert exact.reachable.tolist() == [False, True, False]


def test_closed_forms_refuse_weak_drive1():
    with pytest.raises(ValueError, match='max_torque1 > max_torque2'):
        closed_form_verdict(WEAK_DRIVE1, [0.1], [0.1])


def test_velocity_scaling_is_consistent():
    # same dimensionless arm, different physical units: the same verdicts
    other = Arm.from_dimensionless(CASE_B.I1, CASE_B.I2, CASE_B.M, CASE_B.a1,
                                   CASE_B.a2, link_length=2.0, link2_mass=0.3,
                                   max_torque2=40.0)
    x, y = random_targets(CASE_B, 10_000, seed=2)
    np.testing.assert_array_equal(batch_verdict(CASE_B, x, y).reachable,
                                  batch_verdict(other, x, y).reachable)

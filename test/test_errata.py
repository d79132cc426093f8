"""
One test per correction and note of docs/paper-notes.md (C1-C7, N1-N5).

Each test integrates the motion exactly and shows that the corrected formula
holds and the printed one does not.
"""

import math

from exact import integrate
import numpy as np
from parameter_sets import CASE_A, CASE_B, random_targets, WEAK_DRIVE1
import pytest

from twolink_reach_ros.core.domain import batch_verdict, paper_points, phi0_endpoints, verdict
from twolink_reach_ros.core.params import Arm
from twolink_reach_ros.core.relay import plan_relay


def velocities_at_switches(p, target, gamma=0):
    """{instant (dimensionless): (w1, w2) dimensionless} by independent integration."""
    plan = plan_relay(p, (0.0, 0.0), target, gamma)
    _, _, log = integrate(p, (0, 0), plan.switching_times, plan.torque_values, plan.T,
                          record=True)
    tau = p.time_scale
    return plan, [(t / tau, (v[0] * tau, v[1] * tau)) for t, _, v in log]


def test_c1_sign_of_4_13():
    p = CASE_A
    target = (1.0, -0.3)                               # Phi1^(0) with phi2^T < 0
    plan, log = velocities_at_switches(p, target)
    assert plan.region == 'Phi1'
    t0 = plan.T / 2 / p.time_scale
    t2 = plan.switching_times['M2'][1] / p.time_scale
    w2_t2 = {round(t, 12): w[1] for t, w in log}[round(t2, 12)]
    corrected = (target[1] / t0 - t0 / p.I2) / 2
    printed = (target[1] / t0 + t0 / p.I2) / 2
    assert w2_t2 == pytest.approx(corrected, rel=1e-12)
    assert w2_t2 != pytest.approx(printed, rel=1e-3)
    # the peak for either sign, as (4.16) uses it
    peak = max(abs(w[1]) for _, w in log)
    assert peak == pytest.approx((abs(target[1]) / t0 + t0 / p.I2) / 2, rel=1e-12)


def test_c2_bound_of_4_29():
    p = CASE_B                                         # I2 = 1/3: I2 a2^2 != a2^2 / I2
    corrected = p.I2 * p.a2 ** 2
    printed = p.a2 ** 2 / p.I2
    assert corrected < printed
    # on the phi2 axis (Phi2^(0)), peak |phi2'| = t0 / I2 = a2 exactly at the corrected bound
    for factor, reachable in ((0.999, True), (1.001, False)):
        result = verdict(p, (0, 0), (0.0, factor * corrected))
        assert result.plan.region == 'Phi2'
        assert (p.max_velocity2 * 1.0000001 >= result.peak_velocity[1]) == reachable
    between = verdict(p, (0, 0), (0.0, 0.5 * (corrected + printed)))
    assert 'max_velocity2' in between.violated       # the printed bound would admit it


def test_c3_point_d_of_4_8():
    p = CASE_B
    a2, I2, M, J = p.a2, p.I2, p.M, p.J
    corrected = paper_points(p)['D']
    printed = (a2 ** 2 * I2 ** 2 * (M + 1) / J, -a2 ** 2 * I2 ** 2)
    slope = -J / (I2 * (M + 1))                        # Phi0^(0,1), (3.8)
    assert corrected[1] == pytest.approx(slope * corrected[0], rel=1e-12)
    assert printed[1] != pytest.approx(slope * printed[0], rel=1e-3)
    _, log = velocities_at_switches(p, corrected)
    assert max(abs(w[1]) for _, w in log) == pytest.approx(a2, rel=1e-12)


def test_c4_case_b_satisfies_4_7():
    for p, first_link_first in ((CASE_A, True), (CASE_B, False)):
        condition_4_5 = p.a1 * p.J / (p.M - 1) < p.a2 * p.I2
        assert condition_4_5 == first_link_first
    # (4.17) is the formula for phi1^(+-), not a condition on the parameters:
    # case (B) is the reverse inequality (4.7), under which C and D are the endpoints
    assert [name for name, _ in phi0_endpoints(CASE_B).values()] == ['C', 'D']


def test_n1_each_half_line_has_its_own_first_limit():
    # a1 J / (M + 1) < a2 I2 < a1 J / (M - 1): (4.7) holds, yet on Phi0^(0,1)
    # link 1 reaches a1 first, so the segments end at C and B.
    p = Arm.from_dimensionless(1 / 3, 1 / 3, 2.0, 1.0, 2.0)
    assert p.a1 * p.J / (p.M + 1) < p.a2 * p.I2 < p.a1 * p.J / (p.M - 1)
    ends = phi0_endpoints(p)
    assert ends[(0, 0)][0] == 'C' and ends[(0, 1)][0] == 'B'
    points = paper_points(p)
    # B is where link 1 hits a1 on Phi0^(0,1): in R, and just beyond is not
    at_b = verdict(p, (0, 0), points['B'])
    assert at_b.reachable and at_b.peak_velocity[0] == pytest.approx(p.max_velocity1)
    assert verdict(p, (0, 0), np.multiply(points['B'], 1.001)).violated == ('max_velocity1',)
    # the rule (4.5)/(4.7) of Phi0^(0,0) applied here would give D, beyond B
    assert abs(points['D'][0]) > abs(points['B'][0])
    assert not verdict(p, (0, 0), points['D']).reachable


def test_n2_weak_drive1_peaks_are_not_at_t0():
    # For M <= 1 the peak of |phi1'| in Phi1 need not be at t0 (4.9 fails);
    # regions still follow from comparing the two minimum times.
    p = WEAK_DRIVE1
    x, y = random_targets(p, 3000, seed=1)
    found = 0
    for target in zip(x, y):
        plan, log = velocities_at_switches(p, target)
        if plan.region != 'Phi1':
            continue
        t0 = plan.T / 2 / p.time_scale
        at_t0 = abs({round(t, 12): w[0] for t, w in log}[round(t0, 12)])
        peak = max(abs(w[0]) for _, w in log)
        if peak > at_t0 * (1 + 1e-6):
            found += 1
    assert found > 10


def test_n3_identity_in_phi1():
    p = CASE_A
    x, y = random_targets(p, 2000, seed=12)
    checked = 0
    for target in zip(x, y):
        plan, log = velocities_at_switches(p, target)
        if plan.region != 'Phi1' or plan.alpha != 0:
            continue
        t0 = plan.T / 2 / p.time_scale
        w1_t0 = {round(t, 12): w[0] for t, w in log}[round(t0, 12)]
        assert w1_t0 == pytest.approx(target[0] / t0, rel=1e-10)
        formula_4_11 = -p.I2 / p.J * target[1] / t0 + p.M / p.J * t0
        assert w1_t0 == pytest.approx(formula_4_11, rel=1e-10)
        checked += 1
    assert checked > 100


def test_n4_gamma_gives_the_same_peaks():
    for p in (CASE_A, CASE_B, WEAK_DRIVE1):
        x, y = random_targets(p, 300, seed=13)
        for target in zip(x, y):
            a = verdict(p, (0, 0), target, 0)
            b = verdict(p, (0, 0), target, 1)
            assert a.plan.switching_times != b.plan.switching_times or a.region == 'Phi0'
            assert a.peak_velocity == pytest.approx(b.peak_velocity, rel=1e-9, abs=1e-12)


def test_n5_exact_verdict_by_integration():
    # the verdict is "integrate exactly to each switching instant and compare"
    p = CASE_A
    x, y = random_targets(p, 500, seed=14)
    exact = batch_verdict(p, x, y)
    for i, target in enumerate(zip(x, y)):
        _, log = velocities_at_switches(p, target)
        w1 = max(abs(w[0]) for _, w in log) / p.time_scale
        w2 = max(abs(w[1]) for _, w in log) / p.time_scale
        assert exact.reachable[i] == (w1 <= p.max_velocity1 * (1 + 1e-12)
                                      and w2 <= p.max_velocity2 * (1 + 1e-12))


def test_c5_c6_region_bounds_3_2_and_3_5():
    # (3.2) prints the lower bound of Phi1^(0) without its minus sign and (3.5)
    # the upper bound of Phi2^(0) with the slope inverted; (4.15) and the
    # comparison of the two minimum times give the corrected bounds.
    p = CASE_A
    J, I2, M = p.J, p.I2, p.M
    x = 1.0
    corrected_lower = -J / (I2 * (M + 1)) * x
    printed_lower = J / (I2 * (M + 1)) * x
    probe = 0.5 * (corrected_lower + 0.0)              # between the two lower bounds
    assert corrected_lower < probe < printed_lower
    assert plan_relay(p, (0, 0), (x, probe)).region == 'Phi1'
    y = 1.0
    corrected_upper = I2 * (M - 1) / J * y
    printed_upper = J / (I2 * (M - 1)) * y
    probe = 0.5 * (corrected_upper + printed_upper)
    assert plan_relay(p, (0, 0), (probe, y)).region == 'Phi1'   # beyond Phi2^(0)
    assert plan_relay(p, (0, 0), (0.9 * corrected_upper, y)).region == 'Phi2'


def test_c7_sign_of_m2_in_3_9():
    # (3.9) prints M2* = (-1)^k sign(t0 - t); on Phi0^(1,0) (phi1, phi2 < 0) the
    # second drive must push negative first: M2* = (-1)^(alpha + k) sign(t0 - t).
    p = CASE_A
    slope = p.J / (p.I2 * (p.M - 1))
    target = (-0.5, -0.5 * slope)
    plan = plan_relay(p, (0, 0), target)
    assert (plan.region, plan.alpha, plan.k) == ('Phi0', 1, 0)
    assert plan.torque_values['M2'][0] == -p.max_torque2
    printed = {'M1': plan.torque_values['M1'], 'M2': (p.max_torque2, -p.max_torque2)}
    x, _ = integrate(p, (0, 0), plan.switching_times, printed, plan.T)
    assert not math.isclose(x[1], target[1], abs_tol=1e-3)
    x, _ = integrate(p, (0, 0), plan.switching_times, plan.torque_values, plan.T)
    assert math.isclose(x[1], target[1], abs_tol=1e-12)

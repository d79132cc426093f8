"""
Tests of the velocity-limited minimum-time planner (issue 4, core).

The checks do not trust the planner's own bookkeeping: every plan is
integrated again here, segment by segment in closed form, in the physical
equations (2.1), and compared with the limits (2.4), (2.5) and the target.
The minimum time is compared with lower bounds derived independently and
with a linear-program transcription of the same problem (oracles/lp_transcription.py).
"""

import math

import numpy as np
from oracles.lp_transcription import reach_ratio
from parameter_sets import CASE_A, CASE_B
import pytest
from scipy.optimize import brentq

from twolink_reach_ros.core.domain import batch_verdict
from twolink_reach_ros.core.params import Arm
from twolink_reach_ros.core.velocity_limited import plan_velocity_limited

CASES = {
    'A': CASE_A,
    'B': CASE_B,
    'M<1': CASE_A.replace(max_torque1=0.8),
    'M<1,B': CASE_B.replace(max_torque1=0.5),
    'M=1': CASE_B.replace(max_torque1=1.0),
    'odd': Arm.from_dimensionless(0.1, 2.0, 5.0, 0.3, 0.2),
}
REL = 1e-9


def random_targets(seed, count, low=-2.5, high=1.0):
    """Targets with log-uniform size 10^low .. 10^high (rad) and random direction."""
    rng = np.random.default_rng(seed)
    size = 10.0 ** rng.uniform(low, high, count)
    angle = rng.uniform(0.0, 2.0 * math.pi, count)
    return np.column_stack((size * np.cos(angle), size * np.sin(angle)))


def integrate(p, plan):
    """
    Exact piecewise integration of (2.1); return end state and the limit ratios.

    Velocities are piecewise linear, so their extrema over a segment are at
    its ends: checking every boundary checks every instant.
    """
    assert plan.motion.times[0] == 0.0
    assert abs(plan.motion.times[-1] - plan.T) <= 1e-12 * max(plan.T, 1.0)
    x = np.array(plan.start, dtype=float)
    v = np.zeros(2)
    peak_v = np.zeros(2)
    peak_m = np.zeros(2)
    for i, (m1, m2) in enumerate(plan.motion.torques):
        h = plan.motion.times[i + 1] - plan.motion.times[i]
        assert h > 0.0
        acc = np.array([(m1 - m2) / (p.inertia1 + p.link2_mass * p.link_length ** 2),
                        m2 / p.inertia2])
        x = x + v * h + 0.5 * acc * h * h
        v = v + acc * h
        peak_v = np.maximum(peak_v, np.abs(v))
        peak_m = np.maximum(peak_m, np.abs([m1, m2]))
    limits_v = np.array([p.max_velocity1, p.max_velocity2])
    limits_m = np.array([p.max_torque1, p.max_torque2])
    return x, v, peak_v / limits_v, peak_m / limits_m


def bang_coast_time(distance, acceleration, velocity):
    """Minimum time of a double integrator moving ``distance`` from rest to rest."""
    distance = abs(distance)
    if distance * acceleration <= velocity * velocity:
        return 2.0 * math.sqrt(distance / acceleration)
    return distance / velocity + velocity / acceleration


def lower_bounds(p, d1, d2):
    """Dimensionless lower bounds: phi1, phi2, psi alone, and a sharper psi bound."""
    j1, i2, m = p.J, p.I2, p.M
    psi = j1 * d1 + i2 * d2
    bounds = {
        'phi1': bang_coast_time(d1, (m + 1.0) / j1, p.a1),
        'phi2': bang_coast_time(d2, 1.0 / i2, p.a2),
        'psi': bang_coast_time(psi, m, j1 * p.a1 + i2 * p.a2),
    }
    # Sharper: phi2' starts and ends at rest with |phi2''| <= 1/I2, so at time t
    # |I2 phi2'| <= min(t, T - t, I2 a2) and psi' <= J a1 + that, besides
    # psi' <= M min(t, T - t). The best psi travel in time T is the integral
    # of this envelope, 2 int_0^(T/2) f(e) de with f(e) = min(M e, J a1 +
    # min(e, I2 a2)): exact by trapezoids between f's kinks. The least T that
    # covers |psi| is its root.
    c, d = j1 * p.a1, i2 * p.a2
    kinks = [d, (c + d) / m] + ([c / (m - 1.0)] if m > 1.0 else [])

    def envelope(e):
        return min(m * e, c + min(e, d))

    def travel(t_v):
        half = 0.5 * t_v
        xs = sorted({0.0, half, *(k for k in kinks if 0.0 < k < half)})
        return sum((envelope(a) + envelope(b)) * (b - a) for a, b in zip(xs, xs[1:]))
    hi = 1.0
    while travel(hi) < abs(psi):
        hi *= 2.0
    root = brentq(lambda t_v: travel(t_v) - abs(psi), 0.0, hi, xtol=1e-300, rtol=1e-15)
    bounds['psi_sharp'] = root * (1.0 - 1e-13)         # brentq's rtol
    return bounds


@pytest.mark.parametrize('case', sorted(CASES))
def test_feasible_and_exact(case):
    p = CASES[case]
    starts = random_targets(100, 400, -1.0, 0.5)
    for k, target in enumerate(random_targets(sorted(CASES).index(case), 400)):
        start = tuple(starts[k]) if k % 4 == 0 else (0.0, 0.0)
        goal = (start[0] + target[0], start[1] + target[1])
        plan = plan_velocity_limited(p, start, goal)
        x, v, ratio_v, ratio_m = integrate(p, plan)
        assert np.all(ratio_m <= 1.0 + REL), (case, goal, ratio_m)
        assert np.all(ratio_v <= 1.0 + REL), (case, goal, ratio_v)
        assert np.max(np.abs(x - goal)) <= 1e-9, (case, goal, x)
        assert np.max(np.abs(v)) <= 1e-9, (case, goal, v)
        assert plan.T >= plan.T_star * (1.0 - REL)
        assert plan.min_time_attainable == (plan.T <= plan.T_star * (1.0 + REL))
        # bookkeeping agrees with the segments
        assert plan.switching_count == (len(plan.switching_times['M1'])
                                        + len(plan.switching_times['M2']))
        for j, key in enumerate(('M1', 'M2')):
            values = [m[j] for m in plan.motion.torques]
            changes = [plan.motion.times[i] for i in range(1, len(values))
                       if abs(values[i] - values[i - 1]) > 1e-9]
            assert np.allclose(changes, plan.switching_times[key], rtol=0, atol=1e-9)
            assert len(plan.torque_values[key]) == len(changes) + 1
        w1, w2 = plan.motion.peak_velocity()
        assert w1 <= p.max_velocity1 * (1 + REL) and w2 <= p.max_velocity2 * (1 + REL)


@pytest.mark.parametrize('case', sorted(CASES))
def test_lower_bounds(case):
    p = CASES[case]
    tau = p.time_scale
    for d1, d2 in random_targets(7, 150, -2.0, 1.0):
        t_v = plan_velocity_limited(p, (0.0, 0.0), (d1, d2)).T / tau
        for name, bound in lower_bounds(p, d1, d2).items():
            assert t_v >= bound * (1.0 - REL), (case, d1, d2, name, t_v, bound)


def test_state_continuous_and_clamped():
    p = CASES['B']
    plan = plan_velocity_limited(p, (0.3, -0.2), (1.7, -1.4))
    assert plan.motion.state(-1.0)[0] == plan.start
    assert plan.motion.state(plan.T + 1.0)[0] == plan.target
    for i in range(1, len(plan.motion.times) - 1):
        t = plan.motion.times[i]
        before = plan.motion.state(t - 1e-9)
        after = plan.motion.state(t)
        assert np.allclose(before[0], after[0], atol=1e-8)
        assert np.allclose(before[1], after[1], atol=1e-7)
        assert plan.motion.segment_indices([t])[0] == i
    assert np.allclose(plan.motion.state(plan.T - 1e-12)[0], plan.target, atol=1e-9)


@pytest.mark.parametrize('case', sorted(CASES))
def test_translation_and_symmetry(case):
    p = CASES[case]
    for d1, d2 in random_targets(11, 40):
        t_v = plan_velocity_limited(p, (0.0, 0.0), (d1, d2)).T
        assert plan_velocity_limited(p, (0.0, 0.0), (-d1, -d2)).T == pytest.approx(t_v, rel=1e-12)
        shifted = plan_velocity_limited(p, (1.5, -4.0), (1.5 + d1, -4.0 + d2)).T
        assert shifted == pytest.approx(t_v, rel=1e-9)


@pytest.mark.parametrize('case', sorted(CASES))
def test_minimum_time_inside_reachable_domain(case):
    p = CASES[case]
    targets = random_targets(3, 3000, -2.0, 1.0)
    verdict = batch_verdict(p, targets[:, 0], targets[:, 1])
    inside = targets[verdict.reachable][:100]
    assert len(inside) >= 10
    for (d1, d2), t_relay in zip(inside, verdict.T[verdict.reachable][:100]):
        plan = plan_velocity_limited(p, (0.0, 0.0), (d1, d2))
        assert plan.min_time_attainable
        assert plan.T == pytest.approx(t_relay, rel=1e-9)
        # the relay of section 3 has at most three switchings
        assert plan.switching_count <= 3


def test_zero_motion():
    plan = plan_velocity_limited(CASES['A'], (0.5, 0.5), (0.5, 0.5))
    assert plan.T == 0.0 and plan.switching_count == 0 and plan.min_time_attainable


def test_velocity_limits_bind_outside():
    # far targets must coast at a velocity limit: the time exceeds T*
    p = CASES['A']
    plan = plan_velocity_limited(p, (0.0, 0.0), (20.0, 0.0))
    assert plan.T > plan.T_star * 1.01 and not plan.min_time_attainable
    w1, _ = plan.motion.peak_velocity()
    assert w1 == pytest.approx(p.max_velocity1, rel=1e-9)


LP_TARGETS = {'A': 24, 'B': 24, 'M<1': 10, 'M<1,B': 10}


@pytest.mark.parametrize('case', sorted(LP_TARGETS))
def test_agrees_with_linear_program(case):
    """
    T_v is optimal against an independent direct transcription.

    The grid program optimises over torques constant on n equal intervals,
    all admissible, so its least time T_lp is an upper bound of the true
    minimum: T_v must not exceed it, and must be close to it (the grid error
    is O(1/n), about 1e-4 at n = 200 for these targets). The reach ratio r(T)
    of the program grows with T and T_lp is where it reaches 1, so both hold
    exactly when r < 1 just below T_v and r >= 1 at T_v (1 + 2.5e-4): two
    programs per target instead of a bisection for T_lp.
    """
    p = CASES[case]
    tau = p.time_scale
    rng = np.random.default_rng(42)
    for d1, d2 in rng.uniform(-3.0, 3.0, (LP_TARGETS[case], 2)):
        t_v = plan_velocity_limited(p, (0.0, 0.0), (d1, d2)).T / tau
        below, above = (reach_ratio(p.J, p.I2, p.M, p.a1, p.a2, d1, d2, t, 200)
                        for t in (t_v / (1.0 + 1e-8), t_v * (1.0 + 2.5e-4)))
        assert below < 1.0, (case, d1, d2, t_v, below)          # T_v <= T_lp (1 + 1e-8)
        assert above >= 1.0, (case, d1, d2, t_v, above)         # T_lp <= T_v (1 + 2.5e-4)

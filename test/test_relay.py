"""Section 3: the relay controls, checked against the paper and exact integration."""

import math

from exact import close, integrate
import numpy as np
from parameter_sets import ALL, CASE_A, random_targets
import pytest

from twolink_reach_ros.core.relay import plan_relay, TargetError


def paper_dimensionless(p, d1, d2, gamma=0):
    """T, t0 and the switching instants straight from (3.3)-(3.9), dimensionless."""
    J, I2, M = p.I1 + 1.0, p.I2, p.M
    psi = J * d1 + I2 * d2
    T_psi = 2.0 * math.sqrt(abs(psi) / M)                       # (3.3)
    T_2 = 2.0 * math.sqrt(abs(I2 * d2))                          # (3.6)
    if T_psi > T_2:
        T = T_psi
        t1 = (-1) ** gamma * I2 * d2 / T + T / 4                 # (3.4)
        t2 = (-1) ** gamma * I2 * d2 / T + 3 * T / 4
        return 'Phi1', T, {'M1': [T / 2], 'M2': [t1, t2]}
    T = T_2
    t1 = (-1) ** gamma * psi / (M * T) + T / 4                   # (3.7)
    t2 = (-1) ** gamma * psi / (M * T) + 3 * T / 4
    return 'Phi2', T, {'M1': [t1, t2], 'M2': [T / 2]}


@pytest.mark.parametrize('gamma', [0, 1])
@pytest.mark.parametrize('target', [(1.0, 1.0), (0.3, -0.2), (-0.4, 2.5), (0.02, -3.0),
                                    (-1.5, 0.0), (0.0, 0.7)])
def test_minimum_time_and_switching_instants_follow_the_paper(target, gamma):
    p = CASE_A
    region, T, switches = paper_dimensionless(p, *target, gamma=gamma)
    plan = plan_relay(p, (0.0, 0.0), target, gamma)
    tau = p.time_scale
    assert plan.region == region
    assert plan.T == pytest.approx(T * tau, rel=1e-13)
    for drive in ('M1', 'M2'):
        assert plan.switching_times[drive] == pytest.approx(
            [t * tau for t in switches[drive]], rel=1e-12, abs=1e-12)
        assert all(0.0 <= t <= plan.T for t in plan.switching_times[drive])   # (3.4)


def test_phi0_controls_switch_once_each_at_t0():
    # Phi0^(0,0): phi2 = J phi1 / (I2 (M - 1)), both relays switch at t0 (3.9)
    p = CASE_A
    for k, slope in ((0, p.J / (p.I2 * (p.M - 1))), (1, -p.J / (p.I2 * (p.M + 1)))):
        for alpha, sign in ((0, 1.0), (1, -1.0)):
            target = (sign * 0.8, sign * 0.8 * slope)
            plan = plan_relay(p, (0.0, 0.0), target)
            assert (plan.region, plan.alpha, plan.k) == ('Phi0', alpha, k)
            t0 = plan.T / 2
            assert plan.switching_times == {'M1': (pytest.approx(t0),),
                                            'M2': (pytest.approx(t0),)}
            assert plan.torque_values['M1'][0] == (-1) ** alpha * p.max_torque1
            x, v = integrate(p, (0, 0), plan.switching_times, plan.torque_values, plan.T)
            assert close(x, target, 1e-12) and close(v, (0, 0), 1e-12)


@pytest.mark.parametrize('name', sorted(ALL))
@pytest.mark.parametrize('gamma', [0, 1])
def test_exact_integration_ends_at_the_target_at_rest(name, gamma):
    p = ALL[name]
    x1, x2 = random_targets(p, 400, seed=11)
    rng = np.random.default_rng(5)
    starts = rng.uniform(-3.0, 3.0, size=(400, 2))
    worst = 0.0
    for start, target in zip(starts, zip(x1 + starts[:, 0], x2 + starts[:, 1])):
        plan = plan_relay(p, start, target, gamma)
        x, v = integrate(p, start, plan.switching_times, plan.torque_values, plan.T)
        worst = max(worst, abs(x[0] - target[0]), abs(x[1] - target[1]),
                    abs(v[0]) * plan.T, abs(v[1]) * plan.T)
        # torques within their limits (2.4)
        assert max(map(abs, plan.torque_values['M1'])) <= p.max_torque1
        assert max(map(abs, plan.torque_values['M2'])) <= p.max_torque2
    assert worst < 1e-9


@pytest.mark.parametrize('name', sorted(ALL))
def test_minimum_time_equals_the_larger_double_integrator_time(name):
    # psi = (I1 + m2 L^2) phi1 + I2 phi2 and phi2 are decoupled double integrators
    p = ALL[name]
    for target in [(0.3, 0.1), (-0.2, 0.6), (1.0, -1.0)]:
        plan = plan_relay(p, (0.0, 0.0), target)
        psi = p.inertia_psi * target[0] + p.inertia2 * target[1]
        expected = max(2 * math.sqrt(abs(psi) / p.max_torque1),
                       2 * math.sqrt(p.inertia2 * abs(target[1]) / p.max_torque2))
        assert plan.T == pytest.approx(expected, rel=1e-13)


def test_state_is_exact_and_continuous():
    p = CASE_A
    plan = plan_relay(p, (0.2, -0.1), (0.9, 0.5))
    _, _, log = integrate(p, plan.start, plan.switching_times, plan.torque_values, plan.T,
                          record=True)
    for t, x, v in log:
        position, velocity, _ = plan.motion.state(t)
        assert close(position, x, 1e-12) and close(velocity, v, 1e-12)
    # the vectorised route gives the same states, before, during and after the motion
    times = np.array([-1.0] + [t for t, _, _ in log] + [plan.T + 1.0])
    positions, velocities, accelerations = plan.motion.sample(times)
    for t, x, v, a in zip(times, positions, velocities, accelerations):
        position, velocity, acceleration = plan.motion.state(t)
        assert close(position, x, 1e-15) and close(velocity, v, 1e-15)
        assert close(acceleration, a, 0.0)
    # continuity across every segment boundary
    for t in plan.motion.times[1:-1]:
        before = plan.motion.state(t - 1e-9)
        after = plan.motion.state(t)
        assert close(before[0], after[0], 1e-8) and close(before[1], after[1], 1e-8)
    assert plan.motion.state(-1.0)[0] == plan.start
    assert plan.motion.state(plan.T + 1.0) == (plan.target, (0.0, 0.0), (0.0, 0.0))


def test_no_motion_for_the_start_itself():
    plan = plan_relay(CASE_A, (0.4, 0.4), (0.4, 0.4))
    assert plan.T == 0.0 and plan.switching_times == {'M1': (), 'M2': ()}
    assert plan.motion.state(0.0)[0] == (0.4, 0.4)


@pytest.mark.parametrize('bad', [(math.nan, 0.0), (0.0, math.inf), (1.0,), (1, 2, 3),
                                 ('x', 1.0), None])
def test_invalid_targets_are_refused_clearly(bad):
    with pytest.raises(TargetError, match='target'):
        plan_relay(CASE_A, (0.0, 0.0), bad)


def test_invalid_start_and_gamma_are_refused():
    with pytest.raises(TargetError, match='start'):
        plan_relay(CASE_A, (-math.inf, 0.0), (0.0, 0.0))
    with pytest.raises(TargetError, match='gamma'):
        plan_relay(CASE_A, (0.0, 0.0), (1.0, 0.0), gamma=2)

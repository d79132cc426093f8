"""
``Plan.torques(t)``: the joint torques a plan applies, checked by integrating the arm under them.

The torques drive an integrator that knows nothing of the planner
(scipy's DOP853 with tight tolerances) on the equations of motion written
here from the paper's model (2.1), in either joint2_angle: with the paper's
absolute angles phi the generalized forces of the drives' torques are
(M1 - M2, M2); with the joint angles q = (phi1, phi2 - phi1) the kinetic
energy 1/2 J phi1'^2 + 1/2 I2 phi2'^2 gives the mass matrix
[[J + I2, I2], [I2, I2]] and the generalized forces are (M1, M2) themselves.
So the same motor torques must move both descriptions of the arm. The
relay's switching instants come from the paper's closed forms (3.3), (3.4),
(3.6), (3.7), not from the planner.
"""

import math
from pathlib import Path

import numpy as np
from parameter_sets import ALL, CASE_A
import pytest
from scipy.integrate import solve_ivp

import twolink_reach_ros as tr

ROOT = Path(__file__).resolve().parents[1]
RELATIVE = ROOT / 'config' / 'params.yaml'          # the paper's arm, joint2_angle relative
ABSOLUTE = ROOT / 'config' / 'paper_case_a.yaml'    # the same arm in the paper's angles

#: How far the integrated motion may be from the plan's exact state (rad, rad/s).
FOLLOW = 1e-9
#: How far it may end from the target at rest (rad, rad/s).
END = 1e-6


def _mass_matrix(arm):
    """Return the mass matrix of (2.1) in the arm's joint2_angle (the module's docstring)."""
    J = arm.inertia1 + arm.link2_mass * arm.link_length ** 2
    if arm.joint2_angle == 'absolute':
        return np.array([[J, 0.0], [0.0, arm.inertia2]])
    return np.array([[J + arm.inertia2, arm.inertia2], [arm.inertia2, arm.inertia2]])


def _generalized_forces(arm, m1, m2):
    """Return the generalized forces of the drives' torques (virtual work, docstring)."""
    if arm.joint2_angle == 'absolute':
        return np.array([m1 - m2, m2])
    return np.array([m1, m2])


def _link_velocities(arm, velocities):
    """Return the links' absolute velocities (phi1', phi2') of velocities in joint2_angle."""
    v = np.asarray(velocities, dtype=float)
    if arm.joint2_angle == 'absolute':
        return v
    return np.stack([v[..., 0], v[..., 0] + v[..., 1]], axis=-1)


def _integrate_under_torques(plan, arm):
    """
    Integrate the arm from the plan's start under ``plan.torques(t)``.

    Returns the end state (positions, velocities) and how many pieces held a
    link at its velocity limit.

    Piecewise between the plan's segment boundaries (the torques are constant in
    between, which is asserted), each piece from where the previous one ended.
    Checks on the way that the motion follows ``plan.state``, that the torques
    and the link velocities keep their limits, and that a link at its
    velocity limit over a whole piece is held there (its acceleration zero).
    """
    inverse = np.linalg.inv(_mass_matrix(arm))
    limits = np.array([arm.max_velocity1, arm.max_velocity2])
    y = np.array([*plan.start, *plan.record.start_velocity], dtype=float)
    times = plan.motion.times
    arcs = 0
    for a, b in zip(times, times[1:]):
        m1, m2 = plan.torques(0.5 * (a + b))
        inside = np.linspace(a, b, 9)[:-1]            # the left end too: right-continuous
        assert all(plan.torques(float(t)) == (m1, m2) for t in inside)
        assert abs(m1) <= arm.max_torque1 * (1 + 1e-12)
        assert abs(m2) <= arm.max_torque2 * (1 + 1e-12)
        acceleration = inverse @ _generalized_forces(arm, m1, m2)

        def rhs(_t, state, acceleration=acceleration):
            return np.concatenate([state[2:], acceleration])
        piece = solve_ivp(rhs, (a, b), y, method='DOP853', rtol=1e-13, atol=1e-13,
                          dense_output=True)
        assert piece.success
        for t in np.linspace(a, b, 7)[1:-1]:
            (q, dq, _) = plan.state(float(t))
            assert piece.sol(t) == pytest.approx([*q, *dq], abs=FOLLOW)
        y = piece.y[:, -1]
        links = _link_velocities(arm, piece.y[2:].T)
        assert np.all(np.abs(links) <= limits * (1 + 1e-9))
        # on an arc along a velocity limit the torques hold that link's velocity
        held = np.all(np.abs(np.abs(links) - limits) <= 1e-9 * limits, axis=0)
        link_accelerations = _link_velocities(arm, acceleration)
        for i in np.flatnonzero(held):
            assert abs(link_accelerations[i]) <= 1e-9 * (arm.max_torque1 / arm.inertia2), i
            arcs += 1
    return y, arcs


def _plans(arm, seed, count=3):
    """Return plans of every kind for ``arm``: relay, velocity_limited, moving_start, stop."""
    rng = np.random.default_rng(seed)
    limits = np.array([arm.max_velocity1, arm.max_velocity2])
    plans = []
    while len({p.kind for p in plans}) < 2 or len(plans) < 2 * count:   # inside and outside
        plans.append(tr.plan(arm, tuple(rng.uniform(-1.5, 1.5, 2)),
                             start=tuple(rng.uniform(-0.5, 0.5, 2))))
    for _ in range(count):
        links = rng.uniform(-0.9, 0.9, 2) * limits        # absolute link velocities
        velocity = (links[0], links[1] - links[0]) if arm.joint2_angle == 'relative' else links
        start = tuple(rng.uniform(-0.5, 0.5, 2))
        plans.append(tr.plan(arm, tuple(rng.uniform(-1.5, 1.5, 2)), start=start,
                             start_velocity=tuple(velocity)))
        plans.append(tr.stop(arm, start, tuple(velocity)))
    return plans


@pytest.mark.parametrize('convention', ['absolute', 'relative'])
@pytest.mark.parametrize('name', sorted(ALL))
def test_the_arm_driven_by_the_torques_follows_the_plan_to_the_target_at_rest(name, convention):
    arm = ALL[name].replace(joint2_angle=convention)
    plans = _plans(arm, seed=len(name)) + [tr.plan(arm, (3.0, -3.0))]
    assert {p.kind for p in plans} == {'relay', 'velocity_limited', 'moving_start', 'stop'}
    arcs = 0
    for plan in plans:
        end, held = _integrate_under_torques(plan, arm)
        arcs += held
        assert end[:2] == pytest.approx(plan.target, abs=END), plan.kind
        assert end[2:] == pytest.approx((0.0, 0.0), abs=END), plan.kind
        # before the start and from the end on the plan applies no torque
        for t in (-math.inf, -1.0, -1e-12, plan.planned_T, plan.planned_T + 1.0, math.inf):
            assert plan.torques(t) == (0.0, 0.0), (plan.kind, t)
    assert arcs > 0                 # the torques held a link on its velocity limit


def _relay_instants(arm, phi, gamma):
    """
    Return (T, M1 values, M1 instants, M2 values, M2 instants) of the paper's relay, in SI.

    From rest at (0, 0) to ``phi`` (the paper's angles): the critical coordinate
    switches once at T/2 (3.3), (3.6), the other twice at t1, t2 (3.4), (3.7);
    in the dimensionless variables (2.6), converted back.
    """
    m2l2 = arm.link2_mass * arm.link_length ** 2
    tau = math.sqrt(m2l2 / arm.max_torque2)             # (2.6): t = tau t'
    J, I2, M = (arm.inertia1 + m2l2) / m2l2, arm.inertia2 / m2l2, arm.max_torque1 / arm.max_torque2
    psi = J * phi[0] + I2 * phi[1]
    T_psi, T_2 = 2 * math.sqrt(abs(psi) / M), 2 * math.sqrt(abs(I2 * phi[1]))
    g = (-1) ** gamma
    top1, top2 = arm.max_torque1, arm.max_torque2         # M1^0, M2^0 (2.4)
    if T_psi > T_2:                                     # Phi1: psi critical, (3.3), (3.4)
        T = T_psi
        t1 = g * I2 * phi[1] / T + T / 4
        m1 = ((math.copysign(top1, psi), -math.copysign(top1, psi)), (T / 2,))
        m2 = ((g * top2, -g * top2, g * top2), (t1, t1 + T / 2))
    else:                                               # Phi2: phi2 critical, (3.6), (3.7)
        T = T_2
        t1 = g * psi / (M * T) + T / 4
        m1 = ((g * top1, -g * top1, g * top1), (t1, t1 + T / 2))
        m2 = ((math.copysign(top2, phi[1]), -math.copysign(top2, phi[1])), (T / 2,))
    scaled = tuple(tuple(tau * t for t in instants) for _, instants in (m1, m2))
    return tau * T, m1[0], scaled[0], m2[0], scaled[1]


@pytest.mark.parametrize('gamma', [0, 1])
@pytest.mark.parametrize('phi', [(0.8, 1.0), (0.05, 0.6), (-0.3, 0.1)])    # Phi1, Phi2, Phi2
def test_the_relay_applies_the_paper_s_torques_at_its_switching_instants(phi, gamma):
    arm = tr.Arm.from_file(ABSOLUTE)
    plan = tr.plan(arm, phi, gamma=gamma)
    assert plan.kind == 'relay'
    T, m1_values, m1_instants, m2_values, m2_instants = _relay_instants(arm, phi, gamma)
    assert plan.planned_T == pytest.approx(T, rel=1e-12)
    for j, values, instants in ((0, m1_values, m1_instants), (1, m2_values, m2_instants)):
        bounds = (0.0, *instants, T)
        for value, a, b in zip(values, bounds, bounds[1:]):
            for t in np.linspace(a, b, 11)[1:-1]:
                assert plan.torques(float(t))[j] == value
            # right-continuous: at an instant the value that starts there
            assert plan.torques(a)[j] == value
            assert plan.torques(b - 1e-9 * plan.planned_T)[j] == value
        assert plan.record.switching_times[('M1', 'M2')[j]] == pytest.approx(instants,
                                                                             abs=1e-12)
    # every torque is at a limit: the relay (3.1)
    for t in np.linspace(0.0, plan.planned_T, 200, endpoint=False):
        m1, m2 = plan.torques(float(t))
        assert abs(m1) == arm.max_torque1 and abs(m2) == arm.max_torque2


def test_both_conventions_apply_the_same_motor_torques():
    relative, absolute = tr.Arm.from_file(RELATIVE), tr.Arm.from_file(ABSOLUTE)
    assert relative.replace(joint2_angle='absolute') == absolute
    # the same physical problems, numbers in each convention (q2 = phi2 - phi1)
    pairs = [(tr.plan(relative, (0.8, 0.2)), tr.plan(absolute, (0.8, 1.0))),
             (tr.plan(relative, (2.0, -4.0)), tr.plan(absolute, (2.0, -2.0))),
             (tr.plan(relative, (0.5, 0.3), start=(0.1, -0.1), start_velocity=(0.1, -0.3)),
              tr.plan(absolute, (0.5, 0.8), start=(0.1, 0.0), start_velocity=(0.1, -0.2))),
             (tr.stop(relative, (0.2, -0.1), (0.1, -0.3)),
              tr.stop(absolute, (0.2, 0.1), (0.1, -0.2)))]
    for joint, paper in pairs:
        assert joint.kind == paper.kind
        assert joint.planned_T == pytest.approx(paper.planned_T, rel=1e-12)
        for t in np.linspace(-0.5, paper.planned_T + 0.5, 301):
            t = float(t)
            if min(abs(t - s) for s in paper.motion.times) > 1e-9:   # not at a switching
                assert joint.torques(t) == pytest.approx(paper.torques(t), abs=1e-12), t
        # and each moves its own description of the arm to its own target at rest
        for plan, arm in ((joint, relative), (paper, absolute)):
            end, _ = _integrate_under_torques(plan, arm)
            assert end == pytest.approx([*plan.target, 0.0, 0.0], abs=END)


def test_the_stop_brakes_with_the_torques_to_rest():
    arm = CASE_A
    stop = tr.stop(arm, (0.2, 0.1), (0.25, -0.4))
    assert stop.kind == 'stop' and stop.planned_T > 0.0
    # the minimum time of psi = J phi1 + I2 phi2 (psi'' = M1) and of phi2 (I2 phi2'' = M2) to rest
    J = arm.inertia1 + arm.link2_mass * arm.link_length ** 2
    assert stop.planned_T == pytest.approx(max(abs(J * 0.25 + arm.inertia2 * -0.4)
                                               / arm.max_torque1,
                                               arm.inertia2 * 0.4 / arm.max_torque2), rel=1e-12)
    end, _ = _integrate_under_torques(stop, arm)
    assert end == pytest.approx([*stop.target, 0.0, 0.0], abs=END)
    assert stop.torques(stop.planned_T) == (0.0, 0.0)


def test_a_plan_that_does_not_move_applies_no_torque():
    arm = tr.Arm.from_file(RELATIVE)
    still = (tr.plan(arm, (0.3, -0.2), start=(0.3, -0.2)), tr.stop(arm, (0.1, 0.2), (0.0, 0.0)))
    for plan in still:
        assert plan.planned_T == 0.0
        for t in (-1.0, 0.0, 1e-9, 1.0, math.inf):
            assert plan.torques(t) == (0.0, 0.0)


def test_efforts_is_the_vectorised_torques():
    arm = tr.Arm.from_file(ABSOLUTE)
    for plan in (tr.plan(arm, (0.8, 1.0)), tr.plan(arm, (2.0, -2.0)), tr.plan(arm, (0.0, 0.0))):
        times = np.concatenate([np.linspace(-1.0, plan.planned_T + 1.0, 101),
                                plan.motion.times, [-0.0, -1e-300]])
        assert np.array_equal(plan.motion.efforts(times),
                              np.array([plan.torques(float(t)) for t in times]).reshape(-1, 2))


def test_torques_checks_t_as_state_does():
    arm = tr.Arm.from_file(ABSOLUTE)
    for plan in (tr.plan(arm, (0.8, 1.0)), tr.plan(arm, (0.0, 0.0))):     # and T = 0
        for bad, error in ((math.nan, ValueError), ('1.0', TypeError), (None, TypeError),
                           (1j, TypeError), (np.array([0.5, 1.0]), TypeError),
                           (np.zeros((2, 2)), TypeError)):
            messages = set()
            for method in (plan.torques, plan.state, plan.motion.torques_at):
                with pytest.raises(error, match=r'^t must be [^\n]*$') as raised:
                    method(bad)
                messages.add(str(raised.value))
            assert len(messages) == 1, messages           # one check, one message
            assert ' '.join(repr(bad).split())[:6] in messages.pop()
        assert plan.torques(np.float64(0.0)) == plan.torques(0) == plan.torques(0.0)

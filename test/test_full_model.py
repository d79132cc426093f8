"""
The full model's flow and planner (full_model.py, full_planner.py, full_domain.py), no ROS.

Checked against references that share nothing with the kernel: the arcs'
laws against Pinocchio (mass matrix and nonlinear effects from the URDF,
the holding torques solved from them), the integration against SciPy's
DOP853, the sensitivities against finite differences, and, with the centre
of mass on joint 2 (com_offset 0), the planner and the relay against the
exact balanced planner and the paper's relay: two routes to one answer.
"""

import math

import numpy as np
from parameter_sets import ALL, CASE_A, HEAVY, WEAK_DRIVE1
import pinocchio
import pytest
from scipy.integrate import solve_ivp

from twolink_reach_ros.core import full_planner, tolerances
from twolink_reach_ros.core.domain import verdict
from twolink_reach_ros.core.full_domain import relay_full
from twolink_reach_ros.core.full_model import accelerations, Flow
from twolink_reach_ros.core.full_planner import (check_com_offset, FullModelError, plan_full,
                                                 stop_full)
from twolink_reach_ros.core.moving_start import StartVelocityError
from twolink_reach_ros.core.planner import plan_goal
from twolink_reach_ros.core.plant import PlantModel
from twolink_reach_ros.core.relay import TargetError
from twolink_reach_ros.viz.urdf import urdf_text

#: phi = A q: absolute angles from the URDF's joint angles.
A = np.array([[1.0, 0.0], [1.0, 1.0]])


def offset(p, fraction):
    """com_offset [m] as a fraction of its bound sqrt(I2 / m2)."""
    return fraction * math.sqrt(p.inertia2 / p.link2_mass)


class Reference:
    """The arm's dynamics by Pinocchio, in the paper's absolute angles and SI units."""

    def __init__(self, p, d):
        model = pinocchio.buildModelFromXML(urdf_text(p, plant=PlantModel(p, com_offset=d)))
        self.model, self.data = model, model.createData()

    def matrices(self, phi, w):
        """Return (H, h): the mass matrix and the velocity products, in absolute angles."""
        q = np.array([phi[0], phi[1] - phi[0]])
        qd = np.array([w[0], w[1] - w[0]])
        mass_q = pinocchio.crba(self.model, self.data, q)
        mass_q = np.triu(mass_q) + np.triu(mass_q, 1).T
        effects_q = pinocchio.nonLinearEffects(self.model, self.data, q, qd)
        a_inv = np.linalg.inv(A)
        # joint torques tau = Hq qdd + hq, qdd = A^-1 phi''; in phi: A^-T tau = H phi'' + h
        return a_inv.T @ mass_q @ a_inv, a_inv.T @ effects_q

    def law(self, codes, torques, limits, phi, w):
        """Return phi'' and the torques (M1, M2) of an arc's law at (phi, w), SI."""
        mass, effects = self.matrices(phi, w)
        drive = np.array([[1.0, -1.0], [0.0, 1.0]])     # Q = B M
        held = [c in (2, -2) for c in codes]
        # unknowns: for each joint either its acceleration (torque given) or its torque
        # (acceleration 0): H a + h = B M, linear in the unknowns
        system = np.zeros((2, 2))
        rhs = -effects.copy()
        for j in range(2):
            if held[j]:
                system[:, j] = -drive[:, j]            # M_j unknown, a_j = 0
            else:
                system[:, j] = mass[:, j]              # a_j unknown
                rhs += drive[:, j] * torques[j]
        x = np.linalg.solve(system, rhs)
        acc = np.array([0.0 if held[j] else x[j] for j in range(2)])
        torque = np.array([x[j] if held[j] else torques[j] for j in range(2)])
        return acc, torque


def _random_arcs(p, rng, count):
    """Random arcs: bangs, free torques, holds (each joint), dimensionless codes and torques."""
    codes1, codes2, values = [], [], []
    for _ in range(count):
        kind = rng.integers(0, 5)
        if kind == 0:
            c1, c2 = rng.choice([-1, 1]), rng.choice([-1, 1])
        elif kind == 1:
            c1, c2 = 0, 0
        elif kind == 2:
            c1, c2 = rng.choice([-2, 2]), rng.choice([-1, 0, 1])
        elif kind == 3:
            c1, c2 = rng.choice([-1, 0, 1]), rng.choice([-2, 2])
        else:
            c1, c2 = rng.choice([-2, 2]), rng.choice([-2, 2])
        codes1.append(int(c1))
        codes2.append(int(c2))
        values.append((rng.uniform(-p.M, p.M), rng.uniform(-1.0, 1.0)))
    return codes1, codes2, values


@pytest.mark.parametrize('name', sorted(ALL))
@pytest.mark.parametrize('fraction', [0.6, -0.4])
def test_the_flow_is_the_model_integrated(name, fraction):
    """Each arc's law is Pinocchio's dynamics, and the flow is DOP853's integration of it."""
    p = ALL[name]
    d = offset(p, fraction)
    k = d / p.link_length
    reference = Reference(p, d)
    tau, unit = p.time_scale, p.max_torque2
    rng = np.random.default_rng(11)
    flow = Flow(p.J, p.I2, p.M, p.a1, p.a2, k)
    for trial in range(3):
        codes1, codes2, values = _random_arcs(p, rng, 4)
        n = len(codes1)
        free1, free2, theta = [], [], list(rng.uniform(0.05, 0.4, n))
        for i in range(n):
            free1.append(len(theta) if codes1[i] == 0 else -1)
            if codes1[i] == 0:
                theta.append(values[i][0])
            free2.append(len(theta) if codes2[i] == 0 else -1)
            if codes2[i] == 0:
                theta.append(values[i][1])
        flow.set_arcs(n, codes1, codes2, free1, free2, len(theta))
        x0 = [*rng.uniform(-3, 3, 2), *(rng.uniform(-0.5, 0.5, 2) * [p.a1, p.a2])]
        assert flow.run(x0, theta, 1e-12, False, False)
        # the reference: SI, Pinocchio's dynamics, the holds solved for their torques
        y = np.array([x0[0], x0[1], x0[2] / tau, x0[3] / tau])
        for i in range(n):
            given = [(codes1[i] * p.M if codes1[i] else theta[free1[i]]) * unit,
                     (float(codes2[i]) if codes2[i] else theta[free2[i]]) * unit]

            def rhs(t, s, i=i, given=given):
                acc, _ = reference.law((codes1[i], codes2[i]), given, None, s[:2], s[2:])
                return [s[2], s[3], acc[0], acc[1]]
            y = solve_ivp(rhs, (0.0, theta[i] * tau), y, method='DOP853', rtol=1e-13,
                          atol=1e-13).y[:, -1]
            ours = np.array(flow.xs[4 * (i + 1):4 * (i + 2)])
            ours[2:] /= tau
            assert np.allclose(ours, y, rtol=0, atol=1e-9), (trial, i)
            # the law's torques and accelerations at that state
            flow.evaluate(i, ours[0], ours[1], ours[2] * tau, ours[3] * tau, False)
            acc, torque = reference.law((codes1[i], codes2[i]), given, None, ours[:2],
                                        ours[2:])
            assert np.allclose([flow.law[2], flow.law[3]], acc * tau * tau, atol=1e-10)
            assert np.allclose([flow.law[0], flow.law[1]], torque / unit, atol=1e-10)


def test_the_sensitivities_are_the_flow_differentiated():
    """The Jacobians of the boundary states (variational equations) against differences."""
    p = HEAVY
    k = offset(p, 0.6) / p.link_length
    rng = np.random.default_rng(5)
    flow = Flow(p.J, p.I2, p.M, p.a1, p.a2, k)
    codes1, codes2 = [1, 0, 2, -1, 2, -2], [1, -1, 1, 0, 2, 0]
    n = len(codes1)
    theta = list(rng.uniform(0.05, 0.3, n)) + [0.7, -0.3, 0.2]
    free1 = [-1, n, -1, -1, -1, -1]
    free2 = [-1, -1, -1, n + 1, -1, n + 2]
    flow.set_arcs(n, codes1, codes2, free1, free2, len(theta))
    x0 = [0.3, -0.2, 0.4 * p.a1, -0.1 * p.a2]
    assert flow.run(x0, theta, 1e-12, True, False)
    jac = np.array(flow.jac[4 * len(theta) * n:4 * len(theta) * (n + 1)]).reshape(-1, 4).T
    for col in range(len(theta)):
        h = 1e-6
        up, down = list(theta), list(theta)
        up[col] += h
        down[col] -= h
        flow.run(x0, up, 1e-13, False, False)
        high = np.array(flow.xs[4 * n:4 * n + 4])
        flow.run(x0, down, 1e-13, False, False)
        low = np.array(flow.xs[4 * n:4 * n + 4])
        assert np.allclose(jac[:, col], (high - low) / (2 * h), atol=1e-7), col


def test_accelerations_are_pinocchios():
    """The equations' one home against Pinocchio, at random states and torques."""
    rng = np.random.default_rng(2)
    for p in (CASE_A, HEAVY, WEAK_DRIVE1):
        for fraction in (0.5, -0.7):
            d = offset(p, fraction)
            reference = Reference(p, d)
            for _ in range(20):
                phi, w, M = rng.uniform(-3, 3, 2), rng.uniform(-4, 4, 2), rng.uniform(-5, 5, 2)
                mass, effects = reference.matrices(phi, w)
                expected = np.linalg.solve(mass, np.array([M[0] - M[1], M[1]]) - effects)
                ours = accelerations(p.inertia_psi, p.inertia2, p.link2_mass * d * p.link_length,
                                     phi[0], phi[1], w[0], w[1], M[0] - M[1], M[1])
                assert np.allclose(ours, expected, rtol=1e-12, atol=1e-12)


def _balanced_T(p, start, velocity, target):
    return plan_goal(p, start, target, 0, start_velocity=velocity).motion.T


@pytest.mark.parametrize('name', ['case_a', 'heavy', 'weak_drive1'])
def test_without_an_offset_the_balanced_minimum_time(name):
    """com_offset 0: the full model is (2.1), and its plan takes the exact planner's time."""
    p = ALL[name]
    rng = np.random.default_rng(21)
    for j in range(4):
        start = tuple(rng.uniform(-1, 1, 2))
        target = tuple(np.array(start) + rng.uniform(-0.8, 0.8, 2))
        velocity = (0.0, 0.0) if j % 2 == 0 else tuple(
            rng.uniform(-0.5, 0.5, 2) * [p.max_velocity1, p.max_velocity2])
        plan = plan_full(p, 0.0, target, start=start, start_velocity=velocity)
        expected = _balanced_T(p, start, velocity, target)
        assert abs(plan.T - expected) <= 1e-8 * expected, (start, velocity, target)
        assert plan.certified


@pytest.mark.parametrize('name', ['case_a', 'case_b', 'heavy', 'weak_drive1'])
def test_without_an_offset_the_relay_is_the_papers(name):
    """com_offset 0: the full model's minimum-switching relay is the paper's, and its verdict."""
    p = ALL[name]
    rng = np.random.default_rng(8)
    for _ in range(4):
        target = tuple(rng.uniform(-1.5, 1.5, 2))
        ours = relay_full(p, 0.0, target)
        paper = verdict(p, (0.0, 0.0), target)
        assert ours.exists
        assert abs(ours.T - paper.plan.T) <= 1e-9 * paper.plan.T
        for key in ('M1', 'M2'):
            assert np.allclose(ours.switching_times[key], paper.plan.switching_times[key],
                               rtol=1e-9, atol=1e-12)
        assert np.allclose(ours.peak_velocity, paper.peak_velocity, rtol=1e-9)
        assert ours.in_domain == paper.reachable


def test_bad_input_is_refused_with_the_reason():
    p = CASE_A
    bound = math.sqrt(p.inertia2 / p.link2_mass)
    for bad in (bound, -1.01 * bound, math.nan, math.inf, True, 'x'):
        with pytest.raises(FullModelError, match='com_offset'):
            check_com_offset(p, bad)
        with pytest.raises(FullModelError, match='com_offset'):
            plan_full(p, bad, (0.1, 0.1))
    with pytest.raises(StartVelocityError, match='beyond the limit'):
        plan_full(p, 0.1, (0.2, 0.3), start_velocity=(2.0 * p.max_velocity1, 0.0))
    with pytest.raises(TargetError, match='finite'):
        plan_full(p, 0.1, (math.nan, 0.3))
    with pytest.raises(StartVelocityError):
        stop_full(p, 0.1, (0.0, 0.0), (0.0, 3.0 * p.max_velocity2))


def test_the_motion_answers_as_a_motion():
    """A plan's motion: its state, samples, torques, rest after T, its remainder."""
    p = HEAVY
    plan = plan_full(p, offset(p, 0.4), (0.6, -0.4), start=(0.1, 0.2))
    motion = plan.motion
    T = motion.T
    assert motion.times[0] == 0.0 and motion.times[-1] == T
    assert len(motion.torques) == len(motion.times) - 1 == len(motion.codes)
    assert motion.start == (0.1, 0.2)
    assert np.allclose(motion.end, (0.6, -0.4), atol=1e-9)
    assert motion.state(-1.0) == (motion.start, (0.0, 0.0), (0.0, 0.0))
    assert motion.state(T + 1.0)[1] == (0.0, 0.0)
    times = np.linspace(-0.1, T + 0.1, 57)
    positions, velocities, accelerations_ = motion.sample(times)
    for t, pos, vel, acc in zip(times, positions, velocities, accelerations_):
        state = motion.state(t)
        assert np.allclose(pos, state[0], atol=1e-14)
        assert np.allclose(vel, state[1], atol=1e-14)
        assert np.allclose(acc, state[2], atol=1e-12)
    efforts = motion.efforts(times)
    for t, effort in zip(times, efforts):
        assert np.allclose(effort, motion.torques_at(t), atol=1e-12)
        assert abs(effort[0]) <= p.max_torque1 * (1 + 1e-9)
        assert abs(effort[1]) <= p.max_torque2 * (1 + 1e-9)
    rest = motion.after(0.3 * T)
    assert abs(rest.T - 0.7 * T) <= 1e-12 * T
    assert np.allclose(rest.state(0.1 * T)[0], motion.state(0.4 * T)[0], atol=1e-12)
    times_, values = motion.switching()
    assert plan.switching_times == times_
    assert len(values['M1']) == len(times_['M1']) + 1
    peak = motion.peak_velocity()
    assert peak[0] <= p.max_velocity1 * (1 + 1e-9) and peak[1] <= p.max_velocity2 * (1 + 1e-9)


def test_the_stop_comes_to_rest():
    p = WEAK_DRIVE1
    velocity = (0.7 * p.max_velocity1, -0.5 * p.max_velocity2)
    plan = stop_full(p, offset(p, -0.5), (0.3, 1.0), velocity)
    assert plan.kind == 'full_stop'
    assert plan.motion.start_velocity == pytest.approx(velocity, abs=1e-12)
    _, end_velocity, _ = plan.motion.state(plan.T * (1 - 1e-12))
    assert np.allclose(end_velocity, (0.0, 0.0), atol=1e-8)
    assert plan.target == plan.motion.end


def test_the_domain_grid_is_each_targets_relay():
    """R_d(M*) on a grid, warm-started from neighbours, is the verdict of each target alone."""
    from twolink_reach_ros.core.full_domain import domain_grid
    p = CASE_A
    d = offset(p, 0.3)
    xs = np.linspace(-1.2, 1.2, 7)
    ys = np.linspace(-2.0, 2.0, 5)
    grid = domain_grid(p, d, xs, ys)
    for row, y in enumerate(ys):
        for column, x in enumerate(xs):
            alone = relay_full(p, d, (float(x), float(y)))
            assert grid['exists'][row, column] == alone.exists, (x, y)
            assert grid['in_domain'][row, column] == alone.in_domain, (x, y)
            if alone.exists:
                assert abs(grid['T'][row, column] - alone.T) <= 1e-9 * alone.T
    # without the offset: the paper's R(M*)
    zero = domain_grid(p, 0.0, xs, ys)
    for row, y in enumerate(ys):
        for column, x in enumerate(xs):
            assert zero['in_domain'][row, column] == verdict(p, (0.0, 0.0),
                                                             (float(x), float(y))).reachable


def test_near_phi0_the_other_coordinate_may_be_critical():
    """Where the balanced switchings give no relay, the other torque switching once does."""
    p = CASE_A
    d = 0.3
    reference = Reference(p, d)
    for target in ((0.25, 1.778), (-0.5, -2.37), (0.875, -1.185)):
        relay = relay_full(p, d, target)
        paper = verdict(p, (0.0, 0.0), target).plan
        assert relay.exists, (target, relay.reason)
        # the balanced relay switches M2 once (Phi2); this one M1 once, M2 twice
        assert paper.region == 'Phi2' and len(paper.switching_times['M2']) == 1
        assert len(relay.switching_times['M1']) == 1 and len(relay.switching_times['M2']) == 2
        # its bang-bang torques, integrated by SciPy with Pinocchio's dynamics, end at the
        # target at rest
        bounds = sorted({0.0, relay.T, *relay.switching_times['M1'],
                         *relay.switching_times['M2']})
        state = np.zeros(4)
        for a, b in zip(bounds, bounds[1:]):
            torques = [relay.torque_values[key][sum(t <= a for t in relay.switching_times[key])]
                       for key in ('M1', 'M2')]

            def rhs(t, s, torques=torques):
                mass, effects = reference.matrices(s[:2], s[2:])
                q = np.array([torques[0] - torques[1], torques[1]])
                return np.concatenate([s[2:], np.linalg.solve(mass, q - effects)])
            state = solve_ivp(rhs, (a, b), state, method='DOP853', rtol=1e-12,
                              atol=1e-13).y[:, -1]
        assert np.abs(state - [*target, 0.0, 0.0]).max() < 1e-8, (target, state)


#: Problems from rest where the balanced plan's bang-bang candidates meet: (arm,
#: com_offset / sqrt(I2 / m2), start [rad], target [rad]).
MEETING = [
    ('case_b', 0.3, (2.1503925732960694, -0.6309543756832658),
     (2.520853271932275, -0.6430827587237414)),
    ('weak_drive1', 0.3, (2.5005779098977605, 0.5935391590343131),
     (2.7359820600384794, -0.5396468491527682)),
    ('heavy', -0.3, (-1.5145813415954255, -2.6961393463979593),
     (-0.7921232807237257, -3.044548167371928)),
]


@pytest.mark.parametrize('name, fraction, start, target', MEETING, ids=[m[0] for m in MEETING])
def test_a_search_that_meets_an_earlier_ones_way_ends_where_it_did(
        name, fraction, start, target):
    """
    A candidate's search that reaches a solution an earlier certified search passed stops (5).

    Its premise, checked: the same candidate searched without that knowledge
    ends certified at the earlier search's T.
    """
    p = ALL[name]
    d = fraction * math.sqrt(p.inertia2 / p.link2_mass)
    k = d / p.link_length
    _, bangs, _ = full_planner._candidates(p, start, (0.0, 0.0), target, False)
    x0 = [start[0], start[1], 0.0, 0.0]
    planner = full_planner._planner(p, k)
    first = full_planner._Search(planner, x0, target, False)
    assert first.attempt('first', bangs[0], tolerances.FULL_ROUNDS, False) == 0
    assert first.best is not None
    known = list(planner.visited)
    met = 0
    for arcs in bangs[1:]:
        alone = full_planner._Search(planner, x0, target, False)
        status = alone.attempt('alone', arcs, tolerances.FULL_ROUNDS, False)
        T_alone = planner.T
        again = full_planner._Search(planner, x0, target, False)
        planner.visited = list(known)
        if again.attempt('again', arcs, tolerances.FULL_ROUNDS, False) == 5:
            met += 1
            assert status == 0
            assert abs(T_alone - first.best[1]) <= 1e-9 * first.best[1], (T_alone, first.best)
    assert met >= 1


@pytest.mark.parametrize('fraction', [0.6, -0.6])
def test_the_torque_that_holds_link_1_holds_it(fraction):
    """_holding_m2 against the model: with M1 at its bound it makes phi1'' zero (2.6)."""
    p = CASE_A
    k = fraction * math.sqrt(p.inertia2 / p.link2_mass) / p.link_length
    rng = np.random.default_rng(5)
    for _ in range(20):
        node = np.concatenate((rng.uniform(-math.pi, math.pi, 2), rng.uniform(-0.3, 0.3, 2)))
        m1 = p.M * rng.choice([-1.0, 1.0])
        m2 = full_planner._holding_m2(p, k, node, m1)
        acc1, acc2 = accelerations(p.J, p.I2, k, *node, m1 - m2, m2)
        assert abs(acc1) <= 1e-12 * (1.0 + abs(acc2))
        # the closed form of the sum of both equations (docs/theory.md)
        s, c = math.sin(node[1] - node[0]), math.cos(node[1] - node[0])
        closed = p.I2 * (m1 + k * s * (node[3] ** 2 - node[2] ** 2)) / (p.I2 + k * c) \
            + k * s * node[2] ** 2
        assert abs(m2 - closed) <= 1e-9 * (1.0 + abs(closed))


class RidingTrajectory:
    """A stand-in for full_trajectory.Trajectory: arcs, and link velocities as functions of t."""

    def __init__(self, arcs, speeds, relative=math.pi):
        self.codes1 = [a[0] for a in arcs]
        self.codes2 = [a[1] for a in arcs]
        self.m1 = [a[3] for a in arcs]
        self.m2 = [a[4] for a in arcs]
        self.starts = list(np.cumsum([0.0] + [a[2] for a in arcs[:-1]]))
        self.T = float(sum(a[2] for a in arcs))
        self.n = len(arcs)
        self.speeds = speeds
        self.relative = relative            # phi2 - phi1 (link 2 folded back: M2 holds link 1)

    def at(self, t):
        w1, w2 = self.speeds(t)
        return (0.0, self.relative, w1, w2, 0.0, 0.0, 0.0, 0.0)


def test_a_chain_of_free_torques_along_a_velocity_limit_is_read_as_its_hold():
    """
    _held_chains: free-torque arcs whose link velocity stays near its limit hold it.

    Link 1 rides -a1 on three free-M1 arcs (touching the limit inside each,
    8e-3 below it at their ends): one arc holding it (-2); later link 1
    rides +a1 with M1 at its bound and M2 free: M2 holds it (+3). An arc
    that leaves the limit by more than the band (FULL_CHAIN_BANDS[0]) stays as it is. One
    sequence per chain, then both.
    """
    p = CASE_A
    k = -0.6 * math.sqrt(p.inertia2 / p.link2_mass) / p.link_length
    a1, a2 = p.a1, p.a2
    arcs = [(-1, 1, 0.5, 0.0, 0.0), (0, -1, 0.1, 0.3, 0.0), (0, -1, 0.1, -0.2, 0.0),
            (0, -1, 0.1, 0.1, 0.0), (1, -1, 0.2, 0.0, 0.0), (1, 1, 0.3, 0.0, 0.0),
            (1, 0, 0.1, 0.0, 0.4), (0, 0, 0.1, 0.1, 0.2), (-1, -1, 0.2, 0.0, 0.0)]

    def speeds(t):
        if t < 0.5:
            return -a1 * t / 0.5, 0.5 * a2
        if t <= 0.8:                        # touching -a1 at each arc's middle
            return -a1 * (1.0 - 8e-3 * math.cos(math.pi * (t - 0.5) / 0.1) ** 2), 0.4 * a2
        if t < 1.3:
            return -a1 + 2.0 * a1 * (t - 0.8) / 0.5, 0.3 * a2
        if t <= 1.45:                       # (beyond the arc's end: its neighbour not all on)
            return a1 * (1.0 - 1e-3), 0.3 * a2
        if t <= 1.5:
            return 0.97 * a1, 0.3 * a2      # (3 % below: not on the limit)
        return a1 * (1.0 - (t - 1.5) / 0.2), 0.3 * a2
    for tau in np.linspace(0.0, 1.7, 35):   # (the stand-in is within the limits)
        assert abs(speeds(tau)[0]) <= a1 and abs(speeds(tau)[1]) <= a2
    first, second, both = full_planner._held_chains(p, k, RidingTrajectory(arcs, speeds))
    codes = [tuple(a[:2]) for a in both]
    assert codes == [(-1, 1), (-2, -1), (1, -1), (1, 1), (1, 3), (0, 0), (-1, -1)], codes
    assert [tuple(a[:2]) for a in first] == [
        (-1, 1), (-2, -1), (1, -1), (1, 1), (1, 0), (0, 0), (-1, -1)]
    assert [tuple(a[:2]) for a in second] == [
        (-1, 1), (0, -1), (0, -1), (0, -1), (1, -1), (1, 1), (1, 3), (0, 0), (-1, -1)]
    for sequence in (first, second, both):
        assert abs(sum(a[2] for a in sequence) - 1.7) <= 1e-12
    assert both[1][2] == pytest.approx(0.3, abs=1e-12)
    assert both[5][3:] == [0.1, 0.2]        # (the free torques of an arc left free)
    # link 2 almost aligned with link 1 (I2 + k c near 0): M2 cannot hold link 1
    aligned = RidingTrajectory(arcs, speeds, relative=math.acos(-p.I2 / k) + 0.01)
    codes = [tuple(a[:2]) for a in full_planner._held_chains(p, k, aligned)[-1]]
    assert (1, 3) not in codes and (1, 0) in codes, codes
    # a wider band reads the arc 3 % off the limit as a hold too
    codes = [tuple(a[:2]) for a in full_planner._held_chains(
        p, k, RidingTrajectory(arcs, speeds), 0.031)[-1]]
    assert (2, 0) in codes and (0, 0) not in codes, codes
    # nothing on a limit: nothing to read
    assert full_planner._held_chains(p, k, RidingTrajectory(
        arcs, lambda t: (0.5 * a1, 0.5 * a2))) == []


def test_a_hold_of_link_1_by_m2_is_read_only_where_m2_can_hold_it():
    """
    The transcription's reading (_read_holds): link 1 on its limit with M1 at its bound.

    Three intervals so, M2 inside its bounds: where the torque that holds
    link 1 is within M2's bound (link 2 folded back, I2 + k c large), M2
    holds it (+3); where I2 + k c nears 0 (link 2 almost aligned with link
    1, k < 0), no torque within M2's bound holds it, and M2 is read as a
    free torque.
    """
    p = CASE_A
    k = -0.6 * math.sqrt(p.inertia2 / p.link2_mass) / p.link_length
    controls = np.array([[p.M, 0.3]] * 3)
    h = 0.05
    for relative, hold in ((math.pi, True), (math.acos(-p.I2 / k) + 0.01, False)):
        nodes = np.array([[0.0, relative, p.a1, 0.0]] * 4)
        needed = [abs(full_planner._holding_m2(p, k, node, p.M)) for node in nodes]
        assert (max(needed) <= 1.0) == hold and (min(needed) > 1.0) == (not hold), needed
        arcs = full_planner._read_holds(p, k, h, nodes, controls)
        assert [a[:2] for a in arcs] == ([[1, 3]] if hold else [[1, 0]]), arcs
        assert abs(sum(a[2] for a in arcs) - 3 * h) <= 1e-15

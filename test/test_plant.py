"""
The simulated arm (plant.py) and its URDF (urdf.py), no ROS.

The full model is checked against Pinocchio built from the generated URDF
(an independent implementation of rigid-body dynamics, in joint coordinates),
its reduction to (2.1) bit for bit, its RK4 integration error against exact
solutions and finer steps, friction, noise and validation.
"""

import dataclasses
import math
from pathlib import Path
import zlib

import numpy as np
from parameter_sets import ALL, CASE_A, HEAVY
import pinocchio
import pytest
from scipy.linalg import expm

from twolink_reach_ros.core import dynamics, plant as plant_module
from twolink_reach_ros.core.dynamics import ArmState
from twolink_reach_ros.core.params import load_parameters
from twolink_reach_ros.core.planner import plan_goal
from twolink_reach_ros.core.plant import (integrate, nominal_inverse_dynamics, Plant, PlantModel,
                                          step_lengths)
from twolink_reach_ros.viz.urdf import urdf_text

ROOT = Path(__file__).resolve().parents[1]

#: phi = A q (absolute from joint angles); generalized forces Q = A^-T tau.
A = np.array([[1.0, 0.0], [1.0, 1.0]])
A_INV = np.linalg.inv(A)


def model_errors(p):
    """Plant errors to test: exact, COM offsets of both signs, mass/inertia errors, friction."""
    d = 0.3 * math.sqrt(p.inertia2 / p.link2_mass)       # well inside I2 - m2 d^2 > 0
    b1 = 0.2 * p.max_torque1 / p.max_velocity1
    b2 = 0.2 * p.max_torque2 / p.max_velocity2
    return {
        'exact': {},
        'com': {'com_offset': d},
        'com_behind': {'com_offset': -1.5 * d},
        'scales': {'mass_scale': 1.3, 'inertia_scale': 0.8},
        'all': {'com_offset': d, 'mass_scale': 0.7, 'inertia_scale': 1.25,
                'viscous_friction': (b1, b2)},
    }


CASES = [(name, error) for name in sorted(ALL) for error in model_errors(ALL[name])]


def plant_of(name, error):
    p = ALL[name]
    return PlantModel(p, **model_errors(p)[error])


def close(ours, reference, tolerance=1e-9):
    """Largest difference relative to max(1, |reference|); assert it is below tolerance."""
    ours, reference = np.asarray(ours), np.asarray(reference)
    error = np.abs(ours - reference).max() / max(1.0, np.abs(reference).max())
    assert error <= tolerance, (ours, reference, error)
    return error


def random_states(p, rng, count):
    """Angles over several turns, velocities and torques a few times their limits."""
    a = np.array([p.max_velocity1, p.max_velocity2])
    m = np.array([p.max_torque1, p.max_torque2])
    for _ in range(count):
        yield (rng.uniform(-7.0, 7.0, 2), rng.uniform(-3.0, 3.0, 2) * a,
               rng.uniform(-3.0, 3.0, 2) * a / 0.2, rng.uniform(-2.0, 2.0, 2) * m)


# --- the full model against Pinocchio ---------------------------------------------------------


@pytest.mark.parametrize('name,error', CASES)
def test_full_model_agrees_with_pinocchio_from_the_urdf(name, error):
    model = plant_of(name, error)
    pin_model = pinocchio.buildModelFromXML(urdf_text(model.parameters, model))
    # gravity stays along -z (Pinocchio's default): along the joint axes it does no work
    assert np.allclose(pin_model.gravity.linear, [0.0, 0.0, -9.81])
    data = pin_model.createData()
    b = np.array(model.viscous_friction)
    assert np.array_equal(pin_model.damping, b)
    rng = np.random.default_rng(zlib.crc32(f'{name}/{error}'.encode()))
    worst = 0.0
    for q, qd, qdd, tau in random_states(model.parameters, rng, 40):
        phi, phid, phidd = A @ q, A @ qd, A @ qdd
        pin_mass = pinocchio.crba(pin_model, data, q)
        pin_mass = np.triu(pin_mass) + np.triu(pin_mass, 1).T
        pin_h = pinocchio.rnea(pin_model, data, q, qd, np.zeros(2))
        assert np.allclose(pinocchio.nle(pin_model, data, q, qd), pin_h, atol=1e-12)
        coriolis_matrix = pinocchio.computeCoriolisMatrix(pin_model, data, q, qd)
        assert np.allclose(coriolis_matrix @ qd, pin_h, atol=1e-9)
        # Pinocchio's aba ignores the URDF damping: the friction torque is passed as a torque
        pin_qdd = pinocchio.aba(pin_model, data, q, qd, tau - b * qd)
        pin_tau = pinocchio.rnea(pin_model, data, q, qd, qdd) + b * qd
        errors = [
            close(model.mass_matrix(q, 'relative'), pin_mass),
            close(model.mass_matrix(phi), A_INV.T @ pin_mass @ A_INV),       # A^-T M_q A^-1
            close(model.coriolis(q, qd, 'relative'), pin_h),
            close(model.coriolis(phi, phid), A_INV.T @ pin_h),                # Q = A^-T tau
            close(model.forward_dynamics(q, qd, tau, 'relative'), pin_qdd),
            close(model.forward_dynamics(phi, phid, tau), A @ pin_qdd),
            close(model.inverse_dynamics(q, qd, qdd, 'relative'), pin_tau),
            close(model.inverse_dynamics(phi, phid, phidd), pin_tau),
        ]
        worst = max(worst, *errors)
    print(f'Pinocchio agreement {name}/{error}: {worst:.1e} (relative to max(1, |value|))')


def test_the_tool_frame_is_the_tip_and_joint2_is_relative():
    p = HEAVY
    pin_model = pinocchio.buildModelFromXML(urdf_text(p))
    data = pin_model.createData()
    tool = pin_model.getFrameId('tool')
    rng = np.random.default_rng(5)
    for phi in rng.uniform(-7.0, 7.0, (50, 2)):
        q = np.array([phi[0], phi[1] - phi[0]])                # q2 = phi2 - phi1
        pinocchio.framesForwardKinematics(pin_model, data, q)
        tip = data.oMf[tool].translation
        expected = p.link_length * np.array([math.cos(phi[0]) + math.cos(phi[1]),
                                             math.sin(phi[0]) + math.sin(phi[1]), 0.0])
        assert np.allclose(tip, expected, atol=1e-12)
    assert list(pin_model.names) == ['universe', 'joint1', 'joint2']
    assert np.array_equal(pin_model.effortLimit, [p.max_torque1, p.max_torque2])
    assert np.array_equal(pin_model.velocityLimit, [p.max_velocity1, p.max_velocity2])
    assert pin_model.nq == 2                                   # revolute, not (cos, sin)


def test_the_mass_matrix_about_the_joints_has_the_papers_entries():
    model = PlantModel(CASE_A, com_offset=0.2, mass_scale=1.1, inertia_scale=0.9)
    p = CASE_A
    rel = 0.7
    h = model.mass_matrix((0.3, 0.3 + rel))
    k = 1.1 * p.link2_mass * 0.2 * p.link_length
    assert h[0, 0] == pytest.approx(0.9 * p.inertia1 + 1.1 * p.link2_mass * p.link_length ** 2)
    assert h[1, 1] == pytest.approx(0.9 * p.inertia2)
    assert h[0, 1] == h[1, 0] == pytest.approx(k * math.cos(rel))
    assert model.inertia2_com == pytest.approx(0.9 * p.inertia2 - 1.1 * p.link2_mass * 0.04)


# --- the exact model is (2.1) ------------------------------------------------------------------

@pytest.mark.parametrize('name', sorted(ALL))
def test_exact_plant_is_the_planners_model_bit_for_bit(name):
    p = ALL[name]
    model = PlantModel(p)
    assert model.is_exact
    rng = np.random.default_rng(11)
    for q, qd, _, tau in random_states(p, rng, 200):
        expected = dynamics.accelerations(p, tau[0], tau[1])
        assert tuple(model.forward_dynamics(q, qd, tau)) == expected
        rel = model.forward_dynamics(q, qd, tau, 'relative')
        assert tuple(rel) == (expected[0], expected[1] - expected[0])
        assert np.array_equal(model.coriolis(q, qd), [0.0, 0.0])
    for error in ('com', 'scales', 'all'):
        assert not PlantModel(p, **model_errors(p)[error]).is_exact
    assert not PlantModel(p, viscous_friction=(0.0, 1e-9)).is_exact


def test_exact_plant_advances_by_the_exact_piecewise_quadratic_path(monkeypatch):
    p = CASE_A
    plan = plan_goal(p, (0.1, -0.2), (0.9, 1.0)).executed
    plant = Plant(PlantModel(p), position_noise=0.01)    # sensor noise does not change the motion
    assert plant.exact
    calls = []
    original = dynamics.advance

    def spy(*args):
        calls.append(args[-1])
        original(*args)

    monkeypatch.setattr(dynamics, 'advance', spy)
    state, reference = ArmState(plan.start), ArmState(plan.start)
    for i, (m1, m2) in enumerate(plan.torques):
        h = plan.times[i + 1] - plan.times[i]
        plant.advance(state, m1, m2, h)
        original(p, reference, m1, m2, h)
    assert len(calls) == len(plan.torques)                 # one exact call per hold interval
    assert state.position == reference.position and state.velocity == reference.velocity
    assert np.allclose(state.position, plan.end, atol=1e-9)
    assert np.allclose(state.velocity, 0.0, atol=1e-9)
    assert not Plant(PlantModel(p), torque_noise=1e-3).exact
    assert not Plant(PlantModel(p, com_offset=1e-3)).exact


def test_torques_are_clipped_where_the_plant_applies_them():
    p = CASE_A
    for model in (PlantModel(p), PlantModel(p, com_offset=0.1)):
        plant = Plant(model)
        state = ArmState()
        plant.advance(state, 10.0, -10.0, 0.5)
        assert state.effort == [p.max_torque1, -p.max_torque2]
        # the same as the limits themselves applied
        reference = ArmState()
        plant.advance(reference, p.max_torque1, -p.max_torque2, 0.5)
        assert state.position == reference.position and state.velocity == reference.velocity
        x = integrate(model, (0.0, 0.0, 0.0, 0.0), (p.max_torque1, -p.max_torque2), 0.5)
        assert np.allclose(state.position + state.velocity, x, rtol=1e-12, atol=1e-15)


@pytest.mark.parametrize('name', sorted(ALL))
def test_nominal_inverse_dynamics_gives_the_relay_torques(name):
    p = ALL[name]
    plan = plan_goal(p, (0.0, 0.0), (0.5, -0.7)).executed
    for torques, accelerations in zip(plan.torques, plan.accelerations):
        m1, m2 = nominal_inverse_dynamics(p, accelerations)
        assert (m1, m2) == pytest.approx(tuple(torques), rel=1e-12, abs=1e-12 * p.max_torque1)
        assert dynamics.accelerations(p, m1, m2) == pytest.approx(tuple(accelerations), rel=1e-12)
    batch = nominal_inverse_dynamics(p, np.asarray(plan.accelerations))
    assert batch.shape == (len(plan.torques), 2)
    assert np.allclose(batch, plan.torques, rtol=1e-12, atol=1e-12 * p.max_torque1)
    with pytest.raises(ValueError, match='pairs'):
        nominal_inverse_dynamics(p, [1.0, 2.0, 3.0])


# --- the RK4 integration error --------------------------------------------------------------

def run(model, plan, step):
    """Return the final state under ``plan``'s torques held on its segments, RK4 at ``step``."""
    plant = Plant(model, step=step)
    state = ArmState(plan.start)
    for i, (m1, m2) in enumerate(plan.torques):
        plant.advance(state, m1, m2, plan.times[i + 1] - plan.times[i])
    return np.array(state.position + state.velocity)


def typical_plan(p):
    return plan_goal(p, (0.1, -0.2), (0.9, 1.0)).executed


@pytest.mark.parametrize('name', sorted(ALL))
def test_rk4_on_the_exact_model_matches_the_piecewise_quadratic_solution(name):
    # Constant accelerations: RK4 is exact on polynomials of degree <= 4, so only rounding remains.
    p = ALL[name]
    model = PlantModel(p)
    plan = typical_plan(p)
    x = (*plan.start, 0.0, 0.0)
    exact = ArmState(plan.start)
    worst = 0.0
    for i, (m1, m2) in enumerate(plan.torques):
        h = plan.times[i + 1] - plan.times[i]
        x = integrate(model, x, (m1, m2), h, step=1e-3)
        dynamics.advance(p, exact, m1, m2, h)
        worst = max(worst, np.abs(np.array(x) - (*exact.position, *exact.velocity)).max())
    print(f'RK4 1 kHz vs exact piecewise quadratic, {name} (T = {plan.T:.2f} s): {worst:.1e}')
    assert worst < 1e-12


def linear_zoh_solution(model, x, torques, h):
    """Exact solution with d = 0 and friction: x' = F x + g is linear (matrix exponential)."""
    b1, b2 = model.viscous_friction
    inv = np.diag([1.0 / model.inertia_psi, 1.0 / model.inertia2])
    damping = A_INV.T @ np.diag([b1, b2]) @ A_INV          # Q_f = -A^-T B A^-1 phi'
    m1, m2 = torques
    f = np.zeros((5, 5))
    f[0:2, 2:4] = np.eye(2)
    f[2:4, 2:4] = -inv @ damping
    f[2:4, 4] = inv @ [m1 - m2, m2]
    return (expm(f * h) @ np.append(x, 1.0))[:4]


def test_rk4_with_friction_converges_to_the_exact_linear_solution_at_fourth_order():
    p = HEAVY
    # time constants of a few tenths of the motion: friction changes it visibly
    model = PlantModel(p, viscous_friction=(0.5 * p.max_torque1 / p.max_velocity1,
                                            0.5 * p.max_torque2 / p.max_velocity2))
    plan = typical_plan(p)
    exact = np.array([*plan.start, 0.0, 0.0])
    for i, torques in enumerate(plan.torques):
        exact = linear_zoh_solution(model, exact, torques, plan.times[i + 1] - plan.times[i])
    errors = {h: np.abs(run(model, plan, h) - exact).max() for h in (1e-3, 0.02, 0.01, 0.005)}
    print('RK4 with friction vs matrix exponential, heavy:',
          {h: f'{e:.1e}' for h, e in errors.items()})
    assert errors[1e-3] < 1e-9
    for h in (0.02, 0.01):
        assert 12.0 < errors[h] / errors[h / 2] < 20.0        # fourth order: about 16


@pytest.mark.parametrize('name', sorted(ALL))
def test_rk4_error_of_the_full_model_over_a_typical_motion(name):
    p = ALL[name]
    model = PlantModel(p, com_offset=0.1 * p.link_length)
    plan = typical_plan(p)
    error_1khz = np.abs(run(model, plan, 1e-3) - run(model, plan, 1e-4)).max()
    errors = [np.abs(run(model, plan, h) - run(model, plan, h / 10)).max()
              for h in (0.04, 0.02, 0.01)]
    ratios = [errors[0] / errors[1], errors[1] / errors[2]]
    print(f'RK4 full model d = 0.1 L, {name} (T = {plan.T:.2f} s): 1 kHz vs 10 kHz '
          f'{error_1khz:.1e}; 40/20/10 ms vs a tenth {[f"{e:.1e}" for e in errors]}, '
          f'ratios {[f"{r:.1f}" for r in ratios]}')
    # 1 kHz: truncation C h^4 is below 1e-12 here (the ratios extrapolate it), far under the
    # 1e-9 rad to which the simulator reproduces the plan today
    assert error_1khz < 1e-9
    assert all(12.0 < r < 20.0 for r in ratios)


def test_step_lengths_split_the_last_step():
    assert step_lengths(0.0, 1e-3) == (0, 0.0)
    n, last = step_lengths(0.01, 1e-3)
    assert n == 10 and last == pytest.approx(1e-3)
    n, last = step_lengths(0.0105, 1e-3)
    assert n == 11 and last == pytest.approx(0.5e-3)
    n, last = step_lengths(2e-4, 1e-3)
    assert n == 1 and last == 2e-4
    with pytest.raises(ValueError, match='duration'):
        step_lengths(-1.0, 1e-3)
    model = PlantModel(HEAVY, com_offset=0.05)
    # one call of 0.0105 s = the same steps taken one by one
    x = integrate(model, (0.1, 0.2, 1.0, -2.0), (5.0, 1.0), 0.0105)
    y = (0.1, 0.2, 1.0, -2.0)
    for _ in range(10):
        y = plant_module.rk4_step(model, y, (5.0, 1.0), 1e-3)
    y = plant_module.rk4_step(model, y, (5.0, 1.0), 0.0105 - 10 * 1e-3)
    assert x == y


# --- friction and energy ----------------------------------------------------------------------

def test_friction_dissipates_energy_at_the_rate_of_the_joint_velocities():
    p = HEAVY
    b = (0.3, 0.1)
    model = PlantModel(p, com_offset=0.1, viscous_friction=b)
    x = (0.2, 1.5, 3.0, -4.0)
    h = 1e-3
    energy = [model.kinetic_energy(x[:2], x[2:])]
    power = []
    for _ in range(2000):
        q1d, q2d = x[2], x[3] - x[2]
        power.append(b[0] * q1d ** 2 + b[1] * q2d ** 2)
        x = plant_module.rk4_step(model, x, (0.0, 0.0), h)
        energy.append(model.kinetic_energy(x[:2], x[2:]))
    q1d, q2d = x[2], x[3] - x[2]
    power.append(b[0] * q1d ** 2 + b[1] * q2d ** 2)
    assert np.all(np.diff(energy) < 0.0)
    dissipated = np.trapezoid(power, dx=h)
    assert energy[0] - energy[-1] == pytest.approx(dissipated, rel=1e-6)
    assert energy[-1] < 0.6 * energy[0]


def test_without_friction_the_coupled_arm_keeps_its_energy():
    model = PlantModel(HEAVY, com_offset=0.15, mass_scale=1.2)
    x = (0.2, 1.5, 3.0, -4.0)
    e0 = model.kinetic_energy(x[:2], x[2:])
    x = integrate(model, x, (0.0, 0.0), 5.0)
    assert model.kinetic_energy(x[:2], x[2:]) == pytest.approx(e0, rel=1e-10)


# --- noise --------------------------------------------------------------------------------

def test_the_same_seed_gives_the_same_noisy_motion():
    model = PlantModel(CASE_A, com_offset=0.05)

    def motion(seed, read_sensor):
        plant = Plant(model, torque_noise=0.05, position_noise=1e-3, noise_seed=seed)
        state, states, readings = ArmState(), [], []
        for _ in range(30):
            plant.advance(state, 1.0, 0.5, 0.0137)
            states.append(state.position + state.velocity)
            if read_sensor:
                readings.append(plant.measure(state))
        return np.array(states), np.array(readings)

    a, readings_a = motion(7, True)
    b, readings_b = motion(7, True)
    assert np.array_equal(a, b) and np.array_equal(readings_a, readings_b)
    # the torque noise is its own stream: reading the sensor does not change the motion
    assert np.array_equal(motion(7, False)[0], a)
    assert not np.array_equal(motion(8, True)[0], a)


def test_torque_noise_has_the_asked_standard_deviation():
    p = CASE_A
    sigma = 0.2
    plant = Plant(PlantModel(p), torque_noise=sigma, noise_seed=3)
    assert not plant.exact
    h = plant.step
    n = 4000
    samples = np.empty((n, 2))
    for i in range(n):
        state = ArmState()
        plant.advance(state, 0.0, 0.0, h)          # one step: dw = Hinv Q(noise) h, exactly
        n2 = state.velocity[1] * p.inertia2 / h
        n1 = state.velocity[0] * p.inertia_psi / h + n2
        samples[i] = n1, n2
    # the sample std has a relative spread 1 / sqrt(2 n) = 1.1 %; 5 % is 4.5 of them
    assert np.std(samples, axis=0) == pytest.approx([sigma, sigma], rel=0.05)
    assert np.all(np.abs(samples.mean(axis=0)) < 5 * sigma / math.sqrt(n))
    assert abs(np.corrcoef(samples.T)[0, 1]) < 5 / math.sqrt(n)


def test_position_noise_has_the_asked_standard_deviation():
    sigma = 1e-3
    plant = Plant(PlantModel(CASE_A), position_noise=sigma, noise_seed=4)
    state = ArmState((0.3, -0.4))
    readings = np.array([plant.measure(state) for _ in range(4000)])
    assert np.std(readings, axis=0) == pytest.approx([sigma, sigma], rel=0.05)
    assert np.allclose(readings.mean(axis=0), state.position, atol=5 * sigma / math.sqrt(4000))
    assert state.position == [0.3, -0.4]
    assert np.array_equal(Plant(PlantModel(CASE_A)).measure(state), state.position)


# --- the URDF ----------------------------------------------------------------------------------

def test_the_shipped_urdf_is_the_generators_output():
    shipped = (ROOT / 'urdf' / 'twolink.urdf').read_text(encoding='utf-8')
    assert shipped == urdf_text(load_parameters(ROOT / 'config' / 'params.yaml')), (
        'regenerate: python -m twolink_reach_ros.viz.urdf config/params.yaml -o urdf/twolink.urdf')
    assert "glob('urdf/*.urdf')" in (ROOT / 'setup.py').read_text(encoding='utf-8')


def test_urdf_generator_cli_writes_the_file(tmp_path, capsys):
    from twolink_reach_ros.viz.urdf import main
    out = tmp_path / 'arm.urdf'
    assert main([str(ROOT / 'config' / 'params.yaml'), '-o', str(out)]) == 0
    assert out.read_text(encoding='utf-8') == (ROOT / 'urdf' / 'twolink.urdf').read_text(
        encoding='utf-8')


def test_urdf_joint_names_and_plant_parameters():
    model = PlantModel(HEAVY, com_offset=0.1, viscous_friction=(0.2, 0.3))
    text = urdf_text(HEAVY, model, joint_names=('shoulder', 'elbow'))
    pin_model = pinocchio.buildModelFromXML(text)
    assert list(pin_model.names) == ['universe', 'shoulder', 'elbow']
    inertia2 = pin_model.inertias[2]
    assert inertia2.mass == model.link2_mass
    assert np.allclose(inertia2.lever, [0.1, 0.0, 0.0])
    assert inertia2.inertia[2, 2] == pytest.approx(model.inertia2_com, rel=1e-15)
    with pytest.raises(ValueError, match='joint_names'):
        urdf_text(HEAVY, joint_names=('a', 'a'))
    with pytest.raises(ValueError, match='joint_names'):
        urdf_text(HEAVY, joint_names='ab')
    with pytest.raises(ValueError, match='cannot be used'):
        urdf_text(HEAVY, joint_names=('a', 'b"c'))
    with pytest.raises(ValueError, match='plant.parameters'):
        urdf_text(CASE_A, model)
    with pytest.raises(TypeError, match='Arm'):
        urdf_text(model)


# --- validation -----------------------------------------------------------------------------

@pytest.mark.parametrize('changes,name', [
    ({'com_offset': math.nan}, 'com_offset'),
    ({'com_offset': math.inf}, 'com_offset'),
    ({'com_offset': 'x'}, 'com_offset'),
    ({'com_offset': True}, 'com_offset'),
    ({'mass_scale': 0.0}, 'mass_scale'),
    ({'mass_scale': -1.0}, 'mass_scale'),
    ({'mass_scale': math.nan}, 'mass_scale'),
    ({'inertia_scale': 0.0}, 'inertia_scale'),
    ({'inertia_scale': math.inf}, 'inertia_scale'),
    ({'viscous_friction': (-0.1, 0.0)}, 'viscous_friction'),
    ({'viscous_friction': (0.0, math.nan)}, 'viscous_friction'),
    ({'viscous_friction': (0.0, math.inf)}, 'viscous_friction'),
    ({'viscous_friction': (1.0,)}, 'viscous_friction'),
    ({'viscous_friction': 'ab'}, 'viscous_friction'),
    ({'mass_scale': 1e308}, 'overflow'),
])
def test_invalid_model_errors_are_named(changes, name):
    with pytest.raises(ValueError, match=name):
        PlantModel(CASE_A, **changes)


def test_a_centre_of_mass_too_far_from_joint2_is_refused():
    limit = math.sqrt(CASE_A.inertia2 / CASE_A.link2_mass)
    PlantModel(CASE_A, com_offset=0.999 * limit)
    for d in (limit * 1.0001, -limit * 1.0001):
        with pytest.raises(ValueError, match=r'com_offset.*I2 - m2 d\^2'):
            PlantModel(CASE_A, com_offset=d)
    # a larger mass or a smaller inertia moves the limit
    with pytest.raises(ValueError, match='com_offset'):
        PlantModel(CASE_A, com_offset=0.9 * limit, mass_scale=1.5)
    with pytest.raises(ValueError, match='com_offset'):
        PlantModel(CASE_A, com_offset=0.9 * limit, inertia_scale=0.5)


def test_other_invalid_arguments_are_refused_clearly():
    model = PlantModel(CASE_A)
    with pytest.raises(TypeError, match='Arm'):
        PlantModel(CASE_A.as_dict())
    with pytest.raises(dataclasses.FrozenInstanceError):
        model.com_offset = 0.1
    with pytest.raises(ValueError, match='convention'):
        model.mass_matrix((0.0, 0.0), 'joint')
    with pytest.raises(ValueError, match='q must be two numbers'):
        model.forward_dynamics((0.0,), (0.0, 0.0), (0.0, 0.0))
    with pytest.raises(TypeError, match='PlantModel'):
        Plant(CASE_A)
    for kwargs, name in [({'step': 0.0}, 'step'), ({'step': math.nan}, 'step'),
                         ({'torque_noise': -1.0}, 'torque_noise'),
                         ({'position_noise': math.inf}, 'position_noise'),
                         ({'noise_seed': -1}, 'noise_seed'), ({'noise_seed': 1.5}, 'noise_seed')]:
        with pytest.raises(ValueError, match=name):
            Plant(model, **kwargs)
    with pytest.raises(ValueError, match='duration'):
        Plant(model).advance(ArmState(), 0.0, 0.0, -1.0)
    assert PlantModel(CASE_A, viscous_friction=[0, 1]).viscous_friction == (0.0, 1.0)
    assert PlantModel(CASE_A) == model and hash(PlantModel(CASE_A)) == hash(model)

# mypy: allow-untyped-calls
# (the package's own functions are not annotated yet)
"""
The references of the full model (test/oracles/) checked against the package's exact routes.

- The transcription's dynamics, derived from the Lagrangian by CasADi,
  against Pinocchio's (built from the URDF) and plant.py's equations.
- The integrator (Pinocchio + DOP853) against the exact piecewise-quadratic
  integration of the balanced arm (core/dynamics.py), and with com_offset
  != 0 against plant.py's equations integrated by RK4: two independent
  routes to one motion.
- The transcription at com_offset 0 against the package's exact planner
  (relay, velocity-limited, moving start, stop, no velocity limits): T
  within TRANSCRIPTION_ACCURACY, and never below the exact minimum.
- The transcription with com_offset != 0: its own piecewise-constant
  torques, integrated by the independent integrator, take the arm to the
  target at rest within the discretisation error.

Measured (the slow tests print their tables): at com_offset 0, over 18
cases on three arms (rest and moving starts), the relative T error of the
uniform grid is at most 9.2e-6 at N = 400 and 2.1e-6 at N = 800; with the
nodes moved onto the switchings and junctions twice (the default) at most
3.5e-8 at N = 400, most cases 1e-10. Off balance (com_offset = +-0.6
sqrt(I2 / m2), 24 cases on four arms) the crude guess and the balanced plan
as guess give one T (to 1e-11), N = 800 differs from N = 400 by up to 1.1e-5, and
the grid's torques integrated end within 5e-9 of the target at rest.
"""

import math
from pathlib import Path
from typing import Callable, Sequence

import numpy as np
from numpy.typing import NDArray
from oracles.full_integration import end_error, integrate, piecewise_constant, PinocchioArm
from oracles.full_transcription import (Guess, lagrangian_dynamics, transcribe,
                                        TranscriptionError)
from oracles.unconstrained import minimum_time_unconstrained
from parameter_sets import HEAVY, WEAK_DRIVE1
import pytest

import twolink_reach_ros as tr
from twolink_reach_ros.core import dynamics
from twolink_reach_ros.core.dynamics import ArmState
from twolink_reach_ros.core.motion import Motion
from twolink_reach_ros.core.params import Arm, load_parameters
from twolink_reach_ros.core.plant import integrate as rk4_integrate, PlantModel

ROOT = Path(__file__).resolve().parents[1]

#: The arms of the comparisons: the paper's (the nodes' default file), its
#: case (B) and one with M1^0 < M2^0; the paper's angles (absolute).
PAPER = load_parameters(ROOT / 'config' / 'params.yaml').replace(joint2_angle='absolute')
PAPER_B = load_parameters(ROOT / 'config' / 'paper_case_b.yaml')
ARMS = {'paper': PAPER, 'paper_b': PAPER_B, 'weak_drive1': WEAK_DRIVE1}

#: The transcription's T at com_offset 0 (N = 400, refined twice) is within
#: this of the exact minimum, relative (measured: 3.5e-8 at most).
TRANSCRIPTION_ACCURACY = 1e-6
#: ... and the uniform grid's (no refinement) within this (measured 9.2e-6 at N = 400).
UNIFORM_ACCURACY = 2e-5
#: IPOPT's own slack: the grid optimum may undercut the exact one by this, relative.
IPOPT_SLACK = 1e-9
#: The integrator against exact integrations: end states (rad, rad/s).
INTEGRATION = 1e-10
#: The transcription's motion under its own torques ends this near the
#: target at rest (rad, rad/s): Hermite-Simpson's error (measured ~1e-9).
SELF_CONSISTENCY = 1e-7
#: How far the velocity may bulge beyond a limit between the grid's nodes
#: and middles, relative (a constant torque holding a limit; measured 3e-6).
VELOCITY_BULGE = 1e-4


def scaled(arm: Arm, fractions: Sequence[float]) -> tuple[float, float]:
    """Return the velocities (rad/s) that are ``fractions`` of the limits."""
    return (fractions[0] * arm.max_velocity1, fractions[1] * arm.max_velocity2)


def max_offset(arm: Arm) -> float:
    """Return the largest com_offset of the issue's checks: 0.6 sqrt(I2 / m2)."""
    return 0.6 * math.sqrt(arm.inertia2 / arm.link2_mass)


TorquesOfTime = Callable[[float], tuple[float, float]]


def motion_torques(motion: Motion) -> tuple[TorquesOfTime, Sequence[float]]:
    """Return the torques(t) of the package's Motion and its breakpoints."""
    return piecewise_constant(motion.times, motion.torques), motion.times


# --- the dynamics: three derivations ----------------------------------------------------------

@pytest.mark.parametrize('name', sorted(ARMS) + ['heavy'])
def test_lagrangian_dynamics_agree_with_pinocchio_and_plant(name: str) -> None:
    arm = HEAVY if name == 'heavy' else ARMS[name]
    rng = np.random.default_rng(7)
    for d in (0.0, max_offset(arm), -max_offset(arm), 0.3 * arm.link_length):
        if arm.inertia2 - arm.link2_mass * d * d <= 0.0:
            continue
        friction = (0.1, 0.05)
        casadi_rate = lagrangian_dynamics(arm, d, friction)
        pinocchio_arm = PinocchioArm(arm, d, friction)
        plant = PlantModel(arm, com_offset=d, viscous_friction=friction)
        for _ in range(20):
            x = np.concatenate((rng.uniform(-7.0, 7.0, 2),
                                rng.uniform(-3.0, 3.0, 2) * [arm.max_velocity1,
                                                             arm.max_velocity2]))
            torques = rng.uniform(-2.0, 2.0, 2) * [arm.max_torque1, arm.max_torque2]
            ours = np.asarray(casadi_rate(x, torques), dtype=float).ravel()[2:]
            scale = max(1.0, np.abs(ours).max())
            assert np.abs(ours - pinocchio_arm.accelerations(x, torques)).max() < 1e-12 * scale
            assert np.abs(ours - plant.forward_dynamics(x[:2], x[2:], torques)).max() \
                < 1e-12 * scale


# --- the integrator -----------------------------------------------------------------------------

@pytest.mark.parametrize('name', sorted(ARMS))
def test_integrator_reproduces_the_exact_balanced_motion(name: str) -> None:
    arm = ARMS[name]
    plan = tr.plan(arm, (1.5, -1.0), start=(0.2, 0.1), start_velocity=scaled(arm, (0.4, -0.6)))
    motion = plan.motion
    torques, breakpoints = motion_torques(motion)
    result = integrate(arm, 0.0, motion.start, motion.start_velocity, torques, breakpoints)
    exact = ArmState(motion.start, motion.start_velocity)
    for i, (m1, m2) in enumerate(motion.torques):
        dynamics.advance(arm, exact, m1, m2, motion.times[i + 1] - motion.times[i])
    assert np.abs(result.end - [*exact.position, *exact.velocity]).max() < INTEGRATION
    assert end_error(result, plan.target) < INTEGRATION
    # the largest velocities are at the breakpoints (piecewise linear), the torques the plan's
    peak = np.abs(np.array(motion.velocities)).max(axis=0)
    assert np.allclose(result.max_velocity, peak, rtol=1e-10, atol=1e-12)
    assert np.allclose(result.max_torque, np.abs(np.array(motion.torques)).max(axis=0),
                       rtol=0.0, atol=0.0)


def test_integrator_reads_each_pieces_own_torques_at_its_ends() -> None:
    # a torques(t) that jumps exactly at each breakpoint, whichever side it gives there
    arm = HEAVY
    breakpoints = [0.0, 0.13, 0.31, 0.5]
    values = [(30.0, -9.0), (-35.0, 4.0), (10.0, 9.0)]

    def right_continuous(t: float) -> tuple[float, float]:
        return values[min(int(np.searchsorted(breakpoints, t, side='right')) - 1, 2)]

    def left_continuous(t: float) -> tuple[float, float]:
        return values[min(max(int(np.searchsorted(breakpoints, t, side='left')) - 1, 0), 2)]
    ends = [integrate(arm, 0.1, (0.0, 0.0), (0.5, -1.0), f, breakpoints).end
            for f in (right_continuous, left_continuous)]
    assert np.abs(ends[0] - ends[1]).max() < 1e-12
    result = integrate(arm, 0.1, (0.0, 0.0), (0.5, -1.0), right_continuous, breakpoints)
    assert list(result.max_torque) == [35.0, 9.0]


@pytest.mark.parametrize('d_fraction', [0.6, -0.6, 0.25])
def test_integrator_agrees_with_the_plants_equations_off_balance(d_fraction: float) -> None:
    # two routes: Pinocchio's aba + DOP853, and plant.py's equations + RK4 (1e-4 s steps)
    arm = HEAVY
    d = d_fraction * math.sqrt(arm.inertia2 / arm.link2_mass)
    model = PlantModel(arm, com_offset=d)
    breakpoints = [0.0, 0.2, 0.45, 0.6]
    values = [(35.0, -9.0), (-20.0, 9.0), (5.0, -3.0)]
    state = (0.3, -0.4, 1.0, -2.0)
    result = integrate(arm, d, state[:2], state[2:], piecewise_constant(breakpoints, values),
                       breakpoints)
    x = state
    for i, torques in enumerate(values):
        x = rk4_integrate(model, x, torques, breakpoints[i + 1] - breakpoints[i], step=1e-4)
    assert np.abs(result.end - x).max() < 1e-10


def test_integrator_takes_torques_of_the_state() -> None:
    # the torque that holds phi1' constant while phi2 accelerates (inverse dynamics of plant.py)
    arm = WEAK_DRIVE1
    d = max_offset(arm)
    model = PlantModel(arm, com_offset=d)

    def holding(t: float, state: NDArray[np.float64]) -> NDArray[np.float64]:
        return np.asarray(model.inverse_dynamics(state[:2], state[2:], (0.0, 3.0)), dtype=float)
    result = integrate(arm, d, (0.0, 0.5), (1.2, -0.7), holding, [0.0, 0.4])
    assert result.end[2] == pytest.approx(1.2, abs=1e-10)
    assert result.end[3] == pytest.approx(-0.7 + 3.0 * 0.4, abs=1e-10)
    assert result.end[0] == pytest.approx(1.2 * 0.4, abs=1e-10)
    assert np.abs(result.states[:, 2] - 1.2).max() < 1e-10


def test_integrator_refuses_bad_breakpoints() -> None:
    with pytest.raises(ValueError, match='breakpoints'):
        integrate(HEAVY, 0.0, (0.0, 0.0), (0.0, 0.0), lambda t: (0.0, 0.0), [0.0])
    with pytest.raises(ValueError, match='breakpoints'):
        integrate(HEAVY, 0.0, (0.0, 0.0), (0.0, 0.0), lambda t: (0.0, 0.0), [0.0, 1.0, 1.0])


# --- the transcription against the exact balanced planner ----------------------------------

#: (arm, target, start velocity as fractions of the limits): a velocity-limited
#: rest start, two moving starts; each one solve of about a second.
QUICK = [('paper', (2.0, -1.5), (0.0, 0.0)), ('paper_b', (-0.3, 1.0), (0.5, -0.5)),
         ('weak_drive1', (1.5, -1.0), (-0.9, 0.3))]


def relative_error(oracle_T: float, exact_T: float) -> float:
    error = (oracle_T - exact_T) / exact_T
    assert error >= -IPOPT_SLACK, (oracle_T, exact_T)    # the grid optimum is an upper bound
    return error


@pytest.mark.parametrize('name,target,velocity', QUICK)
def test_transcription_finds_the_exact_minimum_time_of_the_balanced_arm(
        name: str, target: tuple[float, float], velocity: tuple[float, float]) -> None:
    arm = ARMS[name]
    w = scaled(arm, velocity)
    exact = tr.plan(arm, target, start_velocity=w).time_optimal_T
    result = transcribe(arm, 0.0, (0.0, 0.0), w, target)
    assert result.success and result.intervals >= 400
    assert relative_error(result.T, exact) < TRANSCRIPTION_ACCURACY
    assert result.times[0] == 0.0 and result.times[-1] == result.T
    assert np.allclose(result.states[-1], [*target, 0.0, 0.0], rtol=0.0, atol=1e-12)
    assert np.all(np.abs(result.controls) <= [arm.max_torque1, arm.max_torque2])


def test_transcription_finds_the_minimum_time_stop() -> None:
    arm = HEAVY
    w = scaled(arm, (0.7, -0.5))
    exact = tr.stop(arm, (0.1, 0.2), w).time_optimal_T
    result = transcribe(arm, 0.0, (0.1, 0.2), w, None)
    assert relative_error(result.T, exact) < TRANSCRIPTION_ACCURACY
    assert np.abs(result.states[-1, 2:]).max() == 0.0


def test_transcription_without_velocity_limits_finds_the_unconstrained_minimum() -> None:
    arm = HEAVY
    w = scaled(arm, (0.7, -0.5))
    exact = minimum_time_unconstrained(arm, (0.1, 0.2), w, (1.0, -2.0))
    result = transcribe(arm, 0.0, (0.1, 0.2), w, (1.0, -2.0), velocity_limits=False)
    assert relative_error(result.T, exact) < TRANSCRIPTION_ACCURACY
    limited = tr.plan(arm, (1.0, -2.0), start=(0.1, 0.2), start_velocity=w).time_optimal_T
    assert result.T < limited                    # the limits bind on this motion


def test_transcription_refuses_what_it_cannot_solve() -> None:
    arm = WEAK_DRIVE1
    with pytest.raises(ValueError, match='com_offset'):
        transcribe(arm, math.sqrt(arm.inertia2 / arm.link2_mass), (0.0, 0.0), (0.0, 0.0),
                   (1.0, 0.0))
    with pytest.raises(ValueError, match='beyond the velocity limits'):
        transcribe(arm, 0.0, (0.0, 0.0), scaled(arm, (1.5, 0.0)), (1.0, 0.0))
    with pytest.raises(TranscriptionError, match='Maximum_Iterations') as failure:
        transcribe(arm, 0.0, (0.0, 0.0), (0.0, 0.0), (1.0, -1.0), intervals=60,
                   max_iterations=2)
    assert not failure.value.result.success
    result = transcribe(arm, 0.0, (0.0, 0.0), (0.0, 0.0), (1.0, -1.0), intervals=60,
                        max_iterations=2, check=False)
    assert result.status == 'Maximum_Iterations_Exceeded' and not result.success


# --- the transcription off balance, checked by the integrator --------------------------------

@pytest.mark.parametrize('sign', [1.0, -1.0])
def test_transcription_off_balance_reaches_the_target_under_its_own_torques(
        sign: float) -> None:
    arm = PAPER
    d = sign * max_offset(arm)
    w = scaled(arm, (0.5, -0.5))
    target = (-0.3, 1.0)
    result = transcribe(arm, d, (0.0, 0.0), w, target, refine=0)
    motion = integrate(arm, d, (0.0, 0.0), w, result.torques, result.times)
    assert end_error(motion, target) < SELF_CONSISTENCY
    assert np.all(motion.max_torque <= [arm.max_torque1, arm.max_torque2])
    limits = np.array([arm.max_velocity1, arm.max_velocity2])
    assert np.all(motion.max_velocity <= limits * (1.0 + VELOCITY_BULGE))
    # the balanced plan's time is not the full model's (the point)
    balanced = tr.plan(arm, target, start_velocity=w).time_optimal_T
    assert abs(result.T - balanced) > 1e-3 * balanced


# --- the long tables (pytest -m slow) -----------------------------------------------------------

SLOW_TARGETS = [((0.8, 0.2), (0.0, 0.0)), ((-0.3, 1.0), (0.0, 0.0)), ((2.0, -1.5), (0.0, 0.0)),
                ((-0.3, 1.0), (0.5, -0.5)), ((1.5, -1.0), (-0.9, 0.3)),
                ((0.1, 0.1), (0.8, 0.9))]


@pytest.mark.slow
def test_transcription_accuracy_table_of_the_balanced_arm() -> None:
    worst = {'N=400': 0.0, 'N=800': 0.0, 'N=400 refined': 0.0}
    for name in sorted(ARMS):
        arm = ARMS[name]
        for target, velocity in SLOW_TARGETS:
            w = scaled(arm, velocity)
            exact = tr.plan(arm, target, start_velocity=w).time_optimal_T
            errors = {
                'N=400': transcribe(arm, 0.0, (0.0, 0.0), w, target, refine=0).T,
                'N=800': transcribe(arm, 0.0, (0.0, 0.0), w, target, 800, refine=0).T,
                'N=400 refined': transcribe(arm, 0.0, (0.0, 0.0), w, target).T,
            }
            for key, T in errors.items():
                errors[key] = relative_error(T, exact)
                worst[key] = max(worst[key], errors[key])
            print(name, target, velocity, {k: f'{e:.1e}' for k, e in errors.items()})
    print('largest relative T error:', {k: f'{e:.1e}' for k, e in worst.items()})
    assert worst['N=400'] < UNIFORM_ACCURACY and worst['N=800'] < UNIFORM_ACCURACY / 4
    assert worst['N=400 refined'] < TRANSCRIPTION_ACCURACY


def plan_guess(arm: Arm, w: tuple[float, float],
               target: tuple[float, float]) -> Guess:
    """Return the exact balanced plan as an initial guess (states and torques)."""
    motion = tr.plan(arm, target, start_velocity=w).motion

    def state(t: float) -> tuple[float, float, float, float]:
        position, velocity, _ = motion.state(t)
        return (*position, *velocity)
    return Guess(motion.T, state, piecewise_constant(motion.times, motion.torques))


@pytest.mark.slow
@pytest.mark.parametrize('name', sorted(ARMS) + ['heavy'])
def test_transcription_off_balance_from_any_guess_and_on_finer_grids(name: str) -> None:
    # crude guess and the balanced plan as guess find one optimum; N = 800 differs from N = 400
    # by the grid's error (measured 1.1e-5, mostly lower; above where N = 400 was refined)
    arm = HEAVY if name == 'heavy' else ARMS[name]
    for target, velocity in SLOW_TARGETS[::2] + SLOW_TARGETS[3:4]:
        w = scaled(arm, velocity)
        for d in (max_offset(arm), -max_offset(arm)):
            crude = transcribe(arm, d, (0.0, 0.0), w, target)
            warm = transcribe(arm, d, (0.0, 0.0), w, target, guess=plan_guess(arm, w, target))
            fine = transcribe(arm, d, (0.0, 0.0), w, target, 800)
            motion = integrate(arm, d, (0.0, 0.0), w, crude.torques, crude.times)
            print(name, target, velocity, f'd={d:+.3f} T={crude.T:.9f}',
                  f'plan guess {warm.T / crude.T - 1:+.1e}, N=800 {fine.T / crude.T - 1:+.1e},',
                  f'end {end_error(motion, target):.1e}, solve {crude.cpu_time:.2f} s CPU')
            assert abs(warm.T / crude.T - 1.0) < 1e-7
            assert abs(fine.T / crude.T - 1.0) < UNIFORM_ACCURACY
            assert end_error(motion, target) < SELF_CONSISTENCY

"""
The full-model planner against the independent oracles (test/oracles/): issue 27's bars.

The minimum time T of a plan against a direct transcription (CasADi and
IPOPT, N = 400, the dynamics from the Lagrangian by CasADi's own
differentiation): within 1e-4 relative. Every plan integrated forward
under its own torques(t) by Pinocchio's articulated-body algorithm and
SciPy's DOP853: at the target at rest within 1e-6, the torques and
velocities within their limits.

make test runs a few fixed problems (four arms, the offset of both signs up
to 0.6 sqrt(I2 / m2), from rest and moving; each transcription takes a few
seconds); the slow suite (pytest -m slow) draws the random problems of the
bar, on four arms, and also holds the rate of problems planned (every plan
found, or refused with its reason in at most 0.1 % of them).
"""

import math

import numpy as np
from oracles.full_integration import end_error, integrate
from oracles.full_transcription import transcribe
from parameter_sets import ALL, domain_box
import pytest

from twolink_reach_ros.core import tolerances
from twolink_reach_ros.core.full_planner import FullModelError, FullMotion, plan_full, stop_full
from twolink_reach_ros.core.full_structure import Planner

#: (arm, com_offset / sqrt(I2 / m2), start [rad], start velocity [rad/s], target [rad]).
FIXED = [
    ('heavy', 0.3, (-0.34299485997811274, 1.8632400853264333),
     (0.25220679099639154, -2.3330122947738374), (-0.2964979006639905, 1.9520889858100765)),
    ('heavy', -0.6, (-1.2768454418418462, -2.875282200900007), (0.0, 0.0),
     (-1.685619429431806, -3.0560000072912614)),
    ('case_b', 0.6, (-2.9627820071529753, 0.9111446053262764), (0.0, 0.0),
     (-3.1272607562866517, 0.8206073318168472)),
    ('case_b', -0.6, (-0.8745142371671948, -0.4972160134015553),
     (-0.06472461622283185, -0.21901778368538363), (-1.2135460461159444, -0.7427900634034983)),
    ('weak_drive1', 0.6, (-1.3455273341394969, 1.8810002329031494),
     (-1.3538798542258372, -2.608415802106492), (-1.6902129130543668, 1.0143278702890275)),
    ('weak_drive1', -0.6, (1.693060782109888, 2.1784477905539816), (0.0, 0.0),
     (1.6328181925198924, 2.8753495361494443)),
    # the paper's arm, link 2 riding its velocity limit: the coarse transcription's
    # sequence with its holds read (the first), its finer grid's (the second)
    ('case_a', -0.3, (-2.344116976705524, 3.005760814260113), (0.0, 0.0),
     (-1.4978418285399333, -10.306876789758437)),
    ('case_a', 0.3, (0.8653379075031324, -2.3233990765224832), (0.0, 0.0),
     (-0.19027170230467028, 3.22846241649554)),
]


def com_offset(p, fraction):
    return fraction * math.sqrt(p.inertia2 / p.link2_mass)


def check_by_integration(p, d, plan, start, velocity, target):
    """Integrate the plan's torques(t) independently; return the end error."""
    return check_motion(p, d, plan.motion, start, velocity, target)


def check_motion(p, d, motion, start, velocity, target):
    """Integrate a motion's torques(t) independently; return the end error."""
    result = integrate(p, d, start, velocity, motion.torques_at, list(motion.times))
    error = end_error(result, target)
    assert error <= 1e-6, error
    assert result.max_velocity[0] <= p.max_velocity1 * (1.0 + 1e-6)
    assert result.max_velocity[1] <= p.max_velocity2 * (1.0 + 1e-6)
    assert result.max_torque[0] <= p.max_torque1 * (1.0 + 1e-9)
    assert result.max_torque[1] <= p.max_torque2 * (1.0 + 1e-9)
    return error


@pytest.mark.parametrize('case', FIXED, ids=[
    f'{c[0]}-{c[1]}-{"rest" if c[3] == (0.0, 0.0) else "moving"}' for c in FIXED])
def test_minimum_time_is_the_transcriptions(case):
    name, fraction, start, velocity, target = case
    p = ALL[name]
    d = com_offset(p, fraction)
    plan = plan_full(p, d, target, start=start, start_velocity=velocity)
    oracle = transcribe(p, d, start, velocity, target)
    assert oracle.success, oracle.status
    assert abs(plan.T - oracle.T) <= 1e-4 * oracle.T, (plan.T, oracle.T)
    check_by_integration(p, d, plan, start, velocity, target)


#: The paper's arm at com_offset 0.6 sqrt(I2 / m2) from rest: the transcription's optimum
#: holds link 1 on its limit with M1 at its bound and M2 inside its bounds (code +-3).
#: (start [rad], target [rad], the sequence read off the transcription: codes and
#: rough durations [s], a start for the planner's solve).
CROSS_HOLD = ((-1.3350939464801723, 2.9965699846390814),
              (-3.267313790767977, -3.1648937627421683),
              ((-1, -1, 2.0), (-2, -1, 1.63), (-2, 1, 0.54), (-1, 1, 0.53), (-1, -3, 0.56),
               (-2, 1, 0.97), (1, 1, 1.07), (1, -1, 0.3), (1, 1, 2.28)))


def solve_sequence(p, d, start, target, sequence, m1=0.0):
    """
    Return the planner after its search from ``sequence`` (codes, durations [s]), and its status.

    From rest; a free M1 starts at ``m1`` (N m).
    """
    tau = p.time_scale
    planner = Planner(p.J, p.I2, p.M, p.a1, p.a2, d / p.link_length)
    planner.final_tol = tolerances.FULL_SEARCH_INTEGRATION
    planner.set_problem([start[0], start[1], 0.0, 0.0], target, False)
    planner.set_arcs([c1 for c1, _, _ in sequence], [c2 for _, c2, _ in sequence],
                     [h / tau for _, _, h in sequence],
                     [m1 / p.max_torque2 if c1 == 0 else 0.0 for c1, _, _ in sequence],
                     [0.0] * len(sequence))
    return planner, planner.solve(tolerances.FULL_ROUNDS, tolerances.FULL_END,
                                  tolerances.FULL_NEEDLE)


def motion_of(p, planner):
    """Return the planner's solution as a FullMotion, integrated with error control."""
    trajectory = planner.trajectory(tolerances.FULL_INTEGRATION)
    assert trajectory is not None and planner.end_error <= tolerances.FULL_END_ACCEPT
    return FullMotion(p, trajectory)


def test_link_1_held_by_m2_is_the_transcriptions():
    """
    The arc where M2 holds link 1 on its limit (M1 at its bound) reaches the optimum.

    From the transcription's sequence the planner's solve meets the
    transcription's T within 1e-4, keeps that arc, and its torques, integrated
    independently, bring the arm to the target at rest within the limits.
    """
    p = ALL['case_a']
    d = com_offset(p, 0.6)
    start, target, sequence = CROSS_HOLD
    planner, status = solve_sequence(p, d, start, target, sequence)
    assert status <= 1
    motion = motion_of(p, planner)
    held = [h * p.time_scale for c1, c2, h, _, _ in planner.arcs() if abs(c2) == 3]
    assert held and max(held) > 0.1, planner.arcs()
    oracle = transcribe(p, d, start, (0.0, 0.0), target)
    assert abs(motion.T - oracle.T) <= 1e-4 * oracle.T, (motion.T, oracle.T)
    check_motion(p, d, motion, start, (0.0, 0.0), target)


#: The paper's arm at com_offset 0.3 sqrt(I2 / m2) from rest: link 2 rides its limit for a
#: third of the motion and link 1 touches its own inside a long bang. (start [rad], target
#: [rad], a sequence with link 2's hold (codes and rough durations [s]) where the search
#: must hold link 1 too, and let that hold go again.)
TOUCH = ((-0.7115561890185531, 0.5815510479547386), (0.23776490330660227, 14.37500820725616),
         ((-1, 1, 0.32), (0, 1, 0.22), (1, 1, 4.68), (1, 2, 0.62), (-1, 2, 2.47),
          (-1, -1, 1.42), (1, -1, 1.19), (0, -1, 0.17), (-1, -1, 2.25)))


def test_a_change_the_search_undoes_is_not_tried_again():
    """
    A hold that the sequence's clean-up merges away is banned there, and the search goes on.

    From TOUCH's sequence the search once inserted a hold of link 2 next to
    the arc that already held it, the clean-up merged the two, and the
    search did the same again until its rounds ran out (no motion). Now it
    holds link 1 where it touches its limit, is certified by the maximum
    principle, and meets the transcription's T within 1e-4.
    """
    p = ALL['case_a']
    d = com_offset(p, 0.3)
    start, target, sequence = TOUCH
    planner, status = solve_sequence(p, d, start, target, sequence, m1=-0.93)
    assert status == 0
    motion = motion_of(p, planner)
    oracle = transcribe(p, d, start, (0.0, 0.0), target)
    assert abs(motion.T - oracle.T) <= 1e-4 * oracle.T, (motion.T, oracle.T)
    check_motion(p, d, motion, start, (0.0, 0.0), target)


#: Stops: (arm, com_offset / sqrt(I2 / m2), start [rad], start velocity [rad/s]).
STOPS = [
    ('heavy', 0.6, (2.658336633434206, 0.0679653168861698),
     (2.3812185285385206, -3.3533118088351825)),
    ('weak_drive1', -0.6, (1.2291884733884553, 2.656822074775003),
     (0.9939445017945205, -3.6660424454830687)),
]


@pytest.mark.parametrize('case', STOPS, ids=[f'{c[0]}-{c[1]}' for c in STOPS])
def test_the_stop_is_the_transcriptions(case):
    """The minimum-time stop (rest anywhere) against the transcription of the stop."""
    name, fraction, start, velocity = case
    p = ALL[name]
    d = com_offset(p, fraction)
    plan = stop_full(p, d, start, velocity)
    oracle = transcribe(p, d, start, velocity, None)
    assert oracle.success, oracle.status
    assert abs(plan.T - oracle.T) <= 1e-4 * oracle.T, (plan.T, oracle.T)
    motion = plan.motion
    result = integrate(p, d, start, velocity, motion.torques_at, list(motion.times))
    assert np.allclose(result.end[2:], 0.0, atol=1e-6)
    assert np.allclose(result.end[:2], plan.target, atol=1e-6)


def random_problems(count, seed):
    """Yield the bar's random problems: four arms, offsets of both signs, rest and moving."""
    rng = np.random.default_rng(seed)
    names = ('case_a', 'case_b', 'heavy', 'weak_drive1')
    fractions = (0.3, -0.3, 0.6, -0.6)
    for j in range(count):
        p = ALL[names[j % len(names)]]
        fraction = fractions[(j // len(names)) % len(fractions)]
        box = domain_box(p)
        start = tuple(rng.uniform(-math.pi, math.pi, 2))
        target = tuple(np.array(start) + rng.uniform(-box, box))
        moving = (j // 16) % 2 == 1
        velocity = tuple(rng.uniform(-1.0, 1.0, 2) * [p.max_velocity1, p.max_velocity2]) \
            if moving else (0.0, 0.0)
        yield names[j % len(names)], fraction, start, velocity, target


@pytest.mark.slow
def test_random_problems_against_the_transcription():
    """T within 1e-4 of the transcription on random problems, and each plan integrates."""
    worse = []
    for index, case in enumerate(random_problems(64, 2027)):
        name, fraction, start, velocity, target = case
        p = ALL[name]
        d = com_offset(p, fraction)
        oracle = transcribe(p, d, start, velocity, target, check=False)
        moving = 'moving' if velocity != (0.0, 0.0) else 'rest'
        try:
            plan = plan_full(p, d, target, start=start, start_velocity=velocity)
        except FullModelError as error:
            worse.append(f'{index} ({name} {fraction:+} {moving}): refused: {error}')
            continue
        check_by_integration(p, d, plan, start, velocity, target)
        if oracle.success and plan.T > oracle.T * (1.0 + 1e-4):
            worse.append(f'{index} ({name} {fraction:+} {moving}): T {plan.T!r} s, '
                         f'{plan.T / oracle.T - 1.0:.2e} above the transcription')
    assert not worse, f'{len(worse)} of 64: ' + '; '.join(worse)

"""
The full-model planner on random problems: every answer is a plan that works, or a refusal.

Each plan is integrated forward under its own torques(t) by the
independent integrator (Pinocchio and DOP853, test/oracles): it ends at the
target at rest within 1e-6 with the torques and the velocities within
their limits. A refusal is a FullModelError with its reason, and never a
motion. make test draws a few dozen problems; the slow suite the thousand
of issue 27's bar, and holds the share of refusals to at most 0.1 % (those
where the independent transcription finds no feasible point either apart).
"""

from oracles.full_integration import end_error, integrate
from oracles.full_transcription import transcribe
from parameter_sets import ALL
import pytest
from test_full_oracles import com_offset, random_problems

from twolink_reach_ros.core.full_planner import FullModelError, plan_full


def outcome(case):
    """Plan one problem: ('plan', end error) after the independent check, or ('refused', why)."""
    name, fraction, start, velocity, target = case
    p = ALL[name]
    d = com_offset(p, fraction)
    try:
        plan = plan_full(p, d, target, start=start, start_velocity=velocity)
    except FullModelError as error:
        assert str(error), case
        return 'refused', str(error)
    motion = plan.motion
    assert motion.T > 0.0 or start == target
    result = integrate(p, d, start, velocity, motion.torques_at, list(motion.times))
    error = end_error(result, target)
    assert error <= 1e-6, (case, error)
    assert result.max_velocity[0] <= p.max_velocity1 * (1.0 + 1e-6), case
    assert result.max_velocity[1] <= p.max_velocity2 * (1.0 + 1e-6), case
    assert result.max_torque[0] <= p.max_torque1 * (1.0 + 1e-9), case
    assert result.max_torque[1] <= p.max_torque2 * (1.0 + 1e-9), case
    return 'plan', error


def test_every_answer_is_a_working_plan_or_a_refusal():
    outcomes = [outcome(case) for case in random_problems(8, 31)]
    assert all(kind in ('plan', 'refused') for kind, _ in outcomes)
    assert any(kind == 'plan' for kind, _ in outcomes)


@pytest.mark.slow
def test_a_thousand_problems_are_planned():
    """
    The bar: every problem planned, or refused with its reason in at most 0.1 % of them.

    From some moving starts no motion stays within the velocity limits (the
    coupling drives a link onto its limit faster than any torque can hold
    it): a refusal there is the answer. Those are the refusals where the
    independent transcription finds no feasible point either (IPOPT's local
    infeasibility: evidence, not a proof); the others count against the bar.
    """
    cases = list(random_problems(1000, 1027))
    outcomes = [outcome(case) for case in cases]
    refused = [(case, why) for case, (kind, why) in zip(cases, outcomes) if kind == 'refused']
    missed = []
    for case, why in refused:
        name, fraction, start, velocity, target = case
        p = ALL[name]
        oracle = transcribe(p, com_offset(p, fraction), start, velocity, target, check=False)
        if oracle.success or 'Infeasible' not in oracle.status:
            missed.append((case, why, oracle.status))
    assert len(missed) <= 0.001 * len(outcomes), (len(refused), len(missed), missed[:3])

"""The whole answer for a goal: the paper's verdict and the velocity-limited plan."""

from exact import integrate
import numpy as np
from oracles.unconstrained import minimum_time_unconstrained
from parameter_sets import ALL, CASE_A, CASE_B, random_targets
import pytest

from twolink_reach_ros.core.batch import attainable_boundary, time_ratio_grid
from twolink_reach_ros.core.domain import batch_verdict
from twolink_reach_ros.core.moving_start import StartVelocityError
from twolink_reach_ros.core.planner import plan_goal, plan_stop_answer
from twolink_reach_ros.core.records import VerdictRecord
from twolink_reach_ros.core.relay import TargetError
from twolink_reach_ros.viz.pictures import draw_motion


@pytest.mark.parametrize('name', sorted(ALL))
def test_verdict_fields_are_consistent(name):
    p = ALL[name]
    x, y = random_targets(p, 150, seed=30)
    for target in zip(x, y):
        answer = plan_goal(p, (0.0, 0.0), target)
        record = answer.record().to_dict()
        assert record['time_optimal_T'] >= record['T'] * (1 - 1e-12)
        if record['reachable']:
            # inside R(M*) the paper's relay is time-optimal within the limits
            assert record['plan'] == 'relay' and record['min_time_attainable']
            assert record['time_optimal_T'] == pytest.approx(record['T'], rel=1e-9)
            assert answer.chosen is answer.verdict.plan
            assert answer.executed is answer.verdict.plan.motion
            # the velocity-limited planner, asked independently, agrees
            assert answer.velocity_limited.T == pytest.approx(record['T'], rel=1e-9)
            assert answer.velocity_limited.min_time_attainable
        else:
            assert record['plan'] == 'velocity_limited'
            assert answer.chosen is answer.velocity_limited
        if not record['min_time_attainable']:
            assert record['time_optimal_T'] > record['T'] * (1 + 1e-9)
        executed = answer.chosen
        assert record['switching_count'] == len(executed.switching_times['M1']) + \
            len(executed.switching_times['M2'])
        # the executed plan ends at the target at rest, independently integrated
        x_end, v_end = integrate(p, (0, 0), executed.switching_times,
                                 executed.torque_values, executed.T)
        assert np.allclose(x_end, target, atol=1e-9) and np.allclose(v_end, 0, atol=1e-9)


def test_reject_mode_executes_nothing_outside():
    answer = plan_goal(CASE_A, (0, 0), (2.0, -2.0), outside_domain='reject')
    assert answer.executed is None and answer.plan == 'velocity_limited'
    with pytest.raises(ValueError, match='outside_domain'):
        plan_goal(CASE_A, (0, 0), (1.0, 1.0), outside_domain='sometimes')


@pytest.mark.parametrize('p', [CASE_A, CASE_B])
def test_attainable_set_contains_the_domain_and_is_exact_at_its_edge(p):
    # the pictures' boundary (test_batch: bisected on the planner's own answers),
    # against the whole answer for one goal on both sides of it
    _, points = attainable_boundary(p, count=24)
    inside = points * (1 - 1e-6)
    outside = points * (1 + 1e-4)
    for a, b in zip(inside, outside):
        assert plan_goal(p, (0, 0), a).record().min_time_attainable
        assert not plan_goal(p, (0, 0), b).record().min_time_attainable
    # R(M*) lies inside: every target of R is attainable
    x, y = random_targets(p, 300, seed=31)
    reachable = batch_verdict(p, x, y).reachable
    for target in np.column_stack([x, y])[reachable]:
        assert plan_goal(p, (0, 0), target).record().min_time_attainable


def test_time_ratio_grid():
    xs = np.linspace(-2, 2, 5)
    ys = np.linspace(-6, 6, 5)
    ratio = time_ratio_grid(CASE_A, xs, ys)
    assert ratio.shape == (5, 5) and (ratio >= 1.0 - 1e-12).all() and ratio.max() > 1.01
    assert ratio[2, 2] == 1.0


def test_motion_picture(tmp_path):
    answer = plan_goal(CASE_A, (0, 0), (2.0, -2.0))
    out = draw_motion(answer.verdict.plan, answer.velocity_limited, tmp_path / 'm.png')
    assert out.read_bytes()[:4] == b'\x89PNG'


REST_ONLY = ('reachable', 'region', 'alpha', 'k', 'switching_times', 'torques',
             'peak_velocity', 'violated')


@pytest.mark.parametrize('name', sorted(ALL))
def test_moving_start_record(name):
    p = ALL[name]
    velocity = (0.6 * p.max_velocity1, -0.9 * p.max_velocity2)
    x, y = random_targets(p, 20, seed=32)
    for target in zip(x, y):
        answer = plan_goal(p, (0.1, -0.3), target, start_velocity=velocity)
        assert answer.plan == 'moving_start' and answer.verdict is None
        assert answer.velocity_limited is None
        assert answer.chosen is answer.moving_start
        assert answer.executed is answer.moving_start.motion
        plan = answer.moving_start
        record = answer.record('relative', goal_id='g').to_dict()
        for field in REST_ONLY:
            assert record[field] is None, field
        t_unc = minimum_time_unconstrained(p, (0.1, -0.3), velocity, target)
        assert record['T'] == record['T_unconstrained'] == pytest.approx(t_unc, rel=1e-12)
        assert record['time_optimal_T'] == record['planned_T'] == plan.T
        assert record['min_time_attainable'] == (plan.T <= t_unc * (1 + 1e-9))
        assert record['switching_count'] == plan.switching_count
        assert record['segments'] == [list(s) for s in plan.motion.segments()]
        # the relative convention: q2 = phi2 - phi1, velocities alike
        assert record['start_velocity'] == pytest.approx(
            [velocity[0], velocity[1] - velocity[0]], abs=1e-15)
        assert record['target'] == pytest.approx([target[0], target[1] - target[0]])
        assert record['plan'] == 'moving_start' and record['goal_id'] == 'g'
        assert VerdictRecord.from_json(answer.record().to_json()) == answer.record()
        # the executed torques take the moving start to the target at rest
        x_end, v_end = integrate_from(p, (0.1, -0.3), velocity, plan.motion)
        assert np.allclose(x_end, target, atol=1e-9) and np.allclose(v_end, 0, atol=1e-9)


def test_rest_start_keeps_its_answer():
    """A zero start velocity is today's answer, with start_velocity [0, 0] and segments."""
    for target in ((0.3, -0.2), (2.0, -2.0), (-1.0, 4.0)):
        before = plan_goal(CASE_A, (0.0, 0.0), target).record()
        after = plan_goal(CASE_A, (0.0, 0.0), target, start_velocity=(0.0, 0.0)).record()
        assert before == after
        assert after.start_velocity == [0.0, 0.0] and after.segments
        assert after.plan in ('relay', 'velocity_limited')


def test_moving_start_in_reject_mode_and_bad_velocities():
    answer = plan_goal(CASE_A, (0, 0), (0.2, 0.1), outside_domain='reject',
                       start_velocity=(0.1, 0.0))
    assert answer.plan == 'moving_start' and answer.executed is None
    with pytest.raises(StartVelocityError, match="phi2'"):
        plan_goal(CASE_A, (0, 0), (0.2, 0.1), start_velocity=(0.0, 10.0))
    with pytest.raises(TargetError):
        plan_goal(CASE_A, (0, 0), (0.2, 0.1), start_velocity=(0.1,))


def test_stop_record():
    velocity = (0.5 * CASE_B.max_velocity1, CASE_B.max_velocity2)
    answer = plan_stop_answer(CASE_B, (0.4, 0.2), velocity)
    record = answer.record('relative', goal_id='stop-1').to_dict()
    stop = answer.stop
    assert record['plan'] == 'stop' and record['goal_id'] == 'stop-1'
    assert record['time_optimal_T'] == record['planned_T'] == stop.T == answer.motion.T
    assert record['target'] == pytest.approx(
        [stop.final_position[0], stop.final_position[1] - stop.final_position[0]])
    assert record['segments'] == [list(s) for s in answer.motion.segments()]
    assert record['switching_count'] == 0 and record['min_time_attainable']
    for field in REST_ONLY:
        assert record[field] is None, field
    x_end, v_end = integrate_from(CASE_B, (0.4, 0.2), velocity, answer.motion)
    assert np.allclose(x_end, stop.final_position, atol=1e-12)
    assert np.allclose(v_end, 0.0, atol=1e-12)


def integrate_from(p, start, velocity, motion):
    """Integrate (2.1) exactly from a moving start under the motion's segments."""
    inertia1 = p.inertia1 + p.link2_mass * p.link_length ** 2
    x, v = list(start), list(velocity)
    segments = motion.segments()
    for i, (t0, m1, m2) in enumerate(segments):
        h = (segments[i + 1][0] if i + 1 < len(segments) else motion.T) - t0
        acc = ((m1 - m2) / inertia1, m2 / p.inertia2)
        for j in range(2):
            x[j] += v[j] * h + 0.5 * acc[j] * h * h
            v[j] += acc[j] * h
    return x, v

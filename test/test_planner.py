"""The whole answer for a goal: the paper's verdict and the velocity-limited plan."""

from exact import integrate
import numpy as np
from parameter_sets import ALL, CASE_A, CASE_B, random_targets
import pytest

from twolink_reach_ros.domain import batch_verdict
from twolink_reach_ros.pictures import draw_motion
from twolink_reach_ros.planner import attainable_boundary, plan_goal, time_ratio_grid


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

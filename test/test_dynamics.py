"""The simulator's own integrator (pure), against the planner's exact state."""

import numpy as np
from parameter_sets import ALL, random_targets
import pytest

from twolink_reach_ros.dynamics import ArmState, clip_torques, Motion
from twolink_reach_ros.planner import plan_goal
from twolink_reach_ros.sampling import trajectory_points


@pytest.mark.parametrize('name', sorted(ALL))
def test_zero_order_hold_of_the_trajectory_efforts_reproduces_the_plan(name):
    p = ALL[name]
    x, y = random_targets(p, 20, seed=40)
    for target in zip(x, y):
        plan = plan_goal(p, (0.1, -0.2), (target[0] + 0.1, target[1] - 0.2)).executed
        points = trajectory_points(plan, 0.01)
        motion = Motion('g', points.times, points.efforts, plan.end)
        state = ArmState(plan.start)
        steps = 0
        while not motion.done:
            motion.step(p, state, 0.0137)            # steps unrelated to the points
            steps += 1
            if steps % 50 == 0:
                exact, velocity, _ = plan.sample([motion.elapsed])
                assert np.allclose(state.position, exact[0], atol=1e-9)
                assert np.allclose(state.velocity, velocity[0], atol=1e-9)
        assert np.allclose(state.position, plan.end, atol=1e-9)
        assert np.allclose(state.velocity, 0.0, atol=1e-9)
        assert state.effort == [0.0, 0.0]


def test_torques_are_clipped_to_their_limits():
    p = ALL['case_a']
    assert clip_torques(p, 10.0, -10.0) == (p.max_torque1, -p.max_torque2)
    motion = Motion('g', [0.0, 1.0], [[10.0, 10.0], [0.0, 0.0]], (0.0, 0.0))
    state = ArmState()
    motion.step(p, state, 1.0)
    # (2.1) with M1 = M1^0, M2 = M2^0 for 1 s
    assert state.velocity[1] == pytest.approx(p.max_torque2 / p.inertia2)
    assert state.velocity[0] == pytest.approx((p.max_torque1 - p.max_torque2) / p.inertia_psi)

"""Faults and bad input against the running server and simulator (real processes)."""

import math
import time

from hypothesis import given, HealthCheck, settings, strategies as st
import pytest
from ros_harness import running_system

pytestmark = pytest.mark.ros


@pytest.fixture(scope='module')
def system():
    # samples every 0.01 s: max_trajectory_points then bounds a motion's duration
    with running_system('hardening_test', 'sample_period:=0.01') as listener:
        yield listener


NAMES = st.sampled_from(['joint1', 'joint2', 'joint3', '', 'JOINT1'])
POSITIONS = st.one_of(
    st.floats(min_value=-8.0, max_value=8.0),
    st.sampled_from([math.nan, math.inf, -math.inf, 1e12, -1e12, 1e300, 0.0]))


@settings(max_examples=60, deadline=None,
          suppress_health_check=[HealthCheck.function_scoped_fixture])
@given(names=st.lists(NAMES, max_size=4), positions=st.lists(POSITIONS, max_size=4))
def test_every_goal_gets_exactly_one_verdict(system, names, positions):
    goal_id = f'fuzz-{time.monotonic_ns()}'
    system.send_goal(positions, names=names, goal_id=goal_id)
    system.verdict_of(goal_id)
    time.sleep(0.02)
    mine = [v for v in system.verdicts if v['goal_id'] == goal_id]
    assert len(mine) == 1
    record = mine[0]
    well_formed = (sorted(names) == ['joint1', 'joint2'] and len(positions) == 2
                   and all(math.isfinite(p) and abs(p) <= 1e15 for p in positions))
    if not well_formed:
        assert record['accepted'] is False and record['error']
    if record['trajectory']:
        # its result, whatever it is: on a busy machine the server can plan from a
        # joint state that the simulator's "done" overtook, and the simulator then
        # refuses the trajectory (aborted, far from its state) instead of moving
        assert system.result_of(goal_id, timeout=60)['outcome'] in (
            'succeeded', 'aborted', 'preempted')


def test_goal_at_the_current_configuration_is_a_zero_length_plan(system):
    # (the simulated arm may still creep below the server's rest_velocity after the last
    # test's motions: the server plans from where it is when the goal comes, which its
    # verdict's start says; a goal that met the arm elsewhere is sent again from there)
    for attempt in range(5):
        goal_id = f'stay-{attempt}'
        here = list(system.rest_position())
        system.send_goal(here, goal_id=goal_id)
        system.wait_for(lambda: any(s['goal_id'] == goal_id and s['state'] == 'done'
                                    for s in system.statuses))
        record = system.verdict_of(goal_id)
        assert record['accepted'] and record['reachable']
        if list(record['start']) == here:
            break
    else:
        pytest.fail('each goal met the arm elsewhere than where it was read at rest')
    assert record['T'] == 0.0
    trajectory = next(t for t in system.trajectories if t.header.frame_id == goal_id)
    assert len(trajectory.points) == 1 and list(trajectory.points[0].velocities) == [0, 0]


def test_huge_targets_are_refused_clearly(system):
    here = list(system.rest_position())
    system.send_goal([here[0] + 1e12, here[1]], goal_id='huge')
    record = system.verdict_of('huge')
    assert record['accepted'] is False and 'max_trajectory_points' in record['error']
    assert record['reachable'] is False and record['time_optimal_T'] > 1e6

"""
From any state over DDS: preemption, a row of preempting goals, the stop service.

The server and the simulator run as processes in real time (the preemption
switch instant is in the arm's clock, which the server extrapolates from the
joint states at wall-clock rate). A fast arm (test/parameter_sets.HEAVY:
motions of about half a second) keeps the tests short.
"""

import time

import numpy as np
from parameter_sets import HEAVY
import pytest
from ros_harness import running_system
from std_srvs.srv import Trigger
from twolink_reach_ros.core.moving_start import plan_from_state
from twolink_reach_ros.core.units import NS
from twolink_reach_ros.ros.client import call_service
import yaml

pytestmark = pytest.mark.ros


@pytest.fixture(scope='module')
def system(tmp_path_factory):
    params = tmp_path_factory.mktemp('preemption') / 'heavy.yaml'
    values = dict(HEAVY.as_dict(), joint2_angle='absolute')
    params.write_text(yaml.safe_dump({'/**': {'ros__parameters': values}}))
    with running_system('preemption_test', simulator_args=('real_time_factor:=1.0',),
                        params_file=params) as listener:
        yield listener


def statuses_of(listener, goal_id):
    """Return the statuses of ``goal_id`` (inside wait_for predicates: the lock is held)."""
    return [s for s in list(listener.statuses) if s['goal_id'] == goal_id]


def test_a_goal_at_30_percent_preempts_from_the_exact_state(system):
    start = system.rest_position()
    system.send_goal((start[0] + 1.2, start[1] - 0.8), goal_id='A')
    a = system.verdict_of('A')
    system.wait_for(lambda: statuses_of(system, 'A'), what='A moving')
    time.sleep(0.3 * a['planned_T'])
    target = (start[0] + 0.2, start[1] + 0.5)
    system.send_goal(target, goal_id='B')
    b = system.verdict_of('B')
    assert b['accepted'] and b['preempts'] == 'A' and b['plan'] == 'moving_start', b
    assert b['reachable'] is None and any(b['start_velocity'])
    result_a, result_b = system.result_of('A'), system.result_of('B', timeout=30)
    assert result_a['outcome'] == 'preempted' and result_b['outcome'] == 'succeeded'
    # the results come from the server, the statuses from the simulator: either may be first
    for goal_id, state in (('A', 'preempted'), ('B', 'done')):
        system.wait_for(lambda: any(s['state'] == state for s in statuses_of(system, goal_id)),
                        what=f'the {state} status of {goal_id}')
    moving_a = statuses_of(system, 'A')[0]
    preempted = [s for s in statuses_of(system, 'A') if s['state'] == 'preempted']
    assert len(preempted) == 1 and preempted[0]['stamp_ns'] == b['start_stamp_ns']
    # B starts at t_s with the exact state of A's plan there, and takes its planned time
    moving_b, done_b = [s for s in statuses_of(system, 'B') if s['state'] in ('moving',
                                                                              'done')]
    assert moving_b['stamp_ns'] == b['start_stamp_ns']
    assert (done_b['stamp_ns'] - moving_b['stamp_ns']) / NS == pytest.approx(
        b['planned_T'], abs=2e-9)
    assert np.allclose(preempted[0]['position'], b['start'], atol=1e-9)
    again = plan_from_state(HEAVY, b['start'], b['start_velocity'], target)
    assert again.T == pytest.approx(b['planned_T'], rel=1e-12)
    assert system.rest_position() == pytest.approx(target, abs=1e-6)
    assert moving_a['state'] == 'moving'


def test_ten_goals_in_a_row_0_2_s_apart_each_preempt_the_last(system):
    start = system.rest_position()
    targets = [(start[0] + 0.15 * k, start[1] - 0.1 * k) for k in range(1, 11)]
    for k, target in enumerate(targets):
        system.send_goal(target, goal_id=f'row-{k}')
        time.sleep(0.2)
    outcomes = [system.result_of(f'row-{k}', timeout=30)['outcome'] for k in range(10)]
    verdicts = [system.verdict_of(f'row-{k}') for k in range(10)]
    # a goal whose motion ended before the next one came succeeded instead
    assert outcomes[-1] == 'succeeded'
    for k in range(1, 10):
        if verdicts[k]['preempts'] is not None:
            assert verdicts[k]['preempts'] == f'row-{k - 1}'
            assert outcomes[k - 1] == 'preempted'
    assert sum(o == 'preempted' for o in outcomes) >= 7
    assert system.rest_position() == pytest.approx(targets[-1], abs=1e-6)


def test_a_stop_ends_at_rest_where_the_response_said(system):
    start = system.rest_position()
    system.send_goal((start[0] - 1.5, start[1] + 1.0), goal_id='to-stop')
    record = system.verdict_of('to-stop')
    system.wait_for(lambda: statuses_of(system, 'to-stop'), what='moving')
    time.sleep(0.4 * record['planned_T'])
    response = call_service(system, Trigger, 'twolink/stop', Trigger.Request())
    assert response.success, response.message
    said = [float(x) for x in response.message.split('[')[1].split(']')[0].split(',')]
    assert system.result_of('to-stop')['outcome'] == 'preempted'
    stop = system.result_of('stop-1', timeout=20)
    assert stop['outcome'] == 'succeeded'
    assert system.rest_position() == pytest.approx(said, abs=1e-5)

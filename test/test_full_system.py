"""
The nodes with a com_offset, over DDS: goals, a stop and a stream planned with the full model.

The server plans with the arm's com_offset (0.1 m on a fast arm), the
simulator's plant has the same (plant_com_offset) and follows the
trajectories open loop (feed-forward: the model's inverse dynamics of
their points, no feedback), in real time. Every goal must end within 1e-4
rad of its target without a correction; the stop is the full model's; a
streamed target is reached and held.
"""

import time

from parameter_sets import HEAVY
import pytest
from ros_harness import running_system, set_parameter
from stream_harness import stream_circle, TargetListener
import yaml

pytestmark = pytest.mark.ros

D = 0.1
#: A planned goal or stop switches this long after now: a full-model plan may take
#: tens of milliseconds, more on a busy machine, and its trajectory must arrive in time.
LEAD = 0.3
#: The stream's: at the defaults (0.05 s, 0.01 s) it passes on an idle machine, but a machine
#: loaded beyond its cores starves the nodes until trajectories arrive late.
STREAM_LEAD = LEAD
STREAM_PERIOD = 0.05


@pytest.fixture(scope='module')
def system(tmp_path_factory):
    params = tmp_path_factory.mktemp('full') / 'heavy.yaml'
    values = dict(HEAVY.as_dict(), com_offset=D, joint2_angle='absolute', preempt_lead=LEAD,
                  plant_com_offset=D)
    params.write_text(yaml.safe_dump({'/**': {'ros__parameters': values}}))
    with running_system('full_system_test', simulator_args=('real_time_factor:=1.0',),
                        params_file=params, listener_class=TargetListener) as listener:
        yield listener


def test_a_streamed_target_with_the_full_model(system):
    """
    First: the circle starts where the arm rests (open loop, a goal leaves it drifting).

    Each target's plan starts from the running plan's arcs (a few ms; the full
    search, tens of ms, where they no longer reach it), and a plan done after
    its switch instant is not sent while the arm moves: its target is planned
    again later.
    """
    stream = 'full-stream'
    for name, value in (('preempt_lead', STREAM_LEAD), ('target_period', STREAM_PERIOD)):
        assert set_parameter(system, 'reach_server', name, value).successful
    try:
        sent, _, _, _ = stream_circle(system, stream, seconds=1.5, rate=100.0,
                                      hold=lambda: any(r['goal_id'] == stream
                                                       for r in list(system.results)))
    finally:
        for name, value in (('preempt_lead', LEAD), ('target_period', 0.01)):
            assert set_parameter(system, 'reach_server', name, value).successful
    result = system.result_of(stream, timeout=10.0)
    verdicts = [v for v in list(system.verdicts) if v['goal_id'] == stream]
    assert verdicts[0]['accepted'] and verdicts[0]['plan'] == 'full_model', verdicts
    assert result['outcome'] == 'succeeded', result
    assert max(abs(a - b) for a, b in zip(result['position'], sent[-1])) <= 1e-3


def test_goals_of_the_full_model_end_within_1e_4_rad_open_loop(system):
    """
    The last goal holds a velocity at its limit, with trajectory_effort.

    There the torques change with the state: the simulator's feed-forward is
    the points' efforts interpolated linearly as JTC does (the model's inverse
    dynamics of the points for the others). The balanced plans' efforts:
    test_system.py.
    """
    for i, target in enumerate([(0.6, -0.3), (-0.4, 0.5), (0.6, -0.9)]):
        goal_id = f'full-{i}'
        effort = i == 2
        if effort:
            assert set_parameter(system, 'reach_server', 'trajectory_effort', True).successful
        try:
            system.send_goal(target, goal_id=goal_id)
            verdict = system.verdict_of(goal_id)
            assert verdict['accepted'] and verdict['plan'] == 'full_model', verdict
            result = system.result_of(goal_id)
        finally:
            if effort:
                assert set_parameter(system, 'reach_server', 'trajectory_effort',
                                     False).successful
        assert result['outcome'] == 'succeeded' and result['corrections'] == 0, result
        assert max(result['final_position_error']) <= 1e-4, result
        with system.lock:
            points = [t.points for t in system.trajectories if t.header.frame_id == goal_id]
        assert len(points) == 1 and all(len(p.effort) == 2 * effort for p in points[0])
        if effort:      # a torque that holds a velocity changes from point to point
            assert len({tuple(p.effort) for p in points[0]}) > 20


def test_a_stop_of_the_full_model(system):
    system.send_goal((1.5, -1.0), goal_id='full-long')
    system.verdict_of('full-long')
    system.wait_for(lambda: any(s['goal_id'] == 'full-long' and s['state'] == 'moving'
                                for s in system.statuses), what='the long goal moving')
    time.sleep(0.2)
    ok, message = system.client.stop()
    assert ok, message
    stop_id = message.split(':')[0]
    verdict = system.verdict_of(stop_id)
    assert verdict['plan'] == 'full_stop' and verdict['preempts'] == 'full-long', verdict
    assert system.result_of('full-long')['outcome'] == 'preempted'
    result = system.result_of(stop_id)
    assert result['outcome'] == 'succeeded', result
    assert max(result['final_velocity_error']) <= 1e-4

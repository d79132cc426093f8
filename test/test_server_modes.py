"""The reach_server alone, in reject mode, and its parameters at run time."""

import time

import pytest
from rcl_interfaces.msg import Parameter, ParameterType, ParameterValue
from rcl_interfaces.srv import SetParameters
import rclpy
from ros_harness import ensure_rclpy, Listener, node_command, NodeProcess

pytestmark = pytest.mark.ros


def set_parameter(node, target_node, name, value):
    """Call ``/<target_node>/set_parameters`` like ``ros2 param set``; return the result."""
    client = node.create_client(SetParameters, f'/{target_node}/set_parameters')
    assert client.wait_for_service(timeout_sec=10.0)
    request = SetParameters.Request()
    if isinstance(value, str):
        parameter_value = ParameterValue(type=ParameterType.PARAMETER_STRING, string_value=value)
    else:
        parameter_value = ParameterValue(type=ParameterType.PARAMETER_DOUBLE,
                                         double_value=float(value))
    request.parameters = [Parameter(name=name, value=parameter_value)]
    future = client.call_async(request)
    deadline = time.monotonic() + 10.0
    while not future.done() and time.monotonic() < deadline:
        time.sleep(0.01)
    node.destroy_client(client)
    return future.result().results[0]


def get_parameter(node, target_node, name):
    from rcl_interfaces.srv import GetParameters
    client = node.create_client(GetParameters, f'/{target_node}/get_parameters')
    assert client.wait_for_service(timeout_sec=10.0)
    future = client.call_async(GetParameters.Request(names=[name]))
    deadline = time.monotonic() + 10.0
    while not future.done() and time.monotonic() < deadline:
        time.sleep(0.01)
    node.destroy_client(client)
    return rclpy.parameter.parameter_value_to_python(future.result().values[0])


def test_goal_before_any_joint_state_gets_an_error_verdict():
    ensure_rclpy()
    server = NodeProcess(node_command('reach_server'))
    listener = Listener('lonely_test')
    try:
        listener.wait_for_graph('/twolink/goal', subscribers=1)
        listener.wait_for_graph('/twolink/verdict', publishers=1)
        time.sleep(0.5)
        listener.send_goal((0.1, 0.1), goal_id='early')
        listener.wait_for(lambda: listener.verdicts, what='verdict')
        record = listener.verdicts[0]
        assert record['accepted'] is False and 'no joint state' in record['error']
        assert record['goal_id'] == 'early' and record['trajectory'] is False
        # invalid changes at run time are refused with a reason, the old value kept
        result = set_parameter(listener, 'reach_server', 'max_velocity1', -2.0)
        assert not result.successful and 'max_velocity1' in result.reason
        assert get_parameter(listener, 'reach_server', 'max_velocity1') == \
            pytest.approx(0.31622776601683794)
        result = set_parameter(listener, 'reach_server', 'on_busy', 'sometimes')
        assert not result.successful and 'on_busy' in result.reason
        assert get_parameter(listener, 'reach_server', 'on_busy') == 'queue'
        assert set_parameter(listener, 'reach_server', 'max_velocity1', 0.5).successful
        assert get_parameter(listener, 'reach_server', 'max_velocity1') == 0.5
    finally:
        listener.close()
        assert server.stop() == 0


def test_reject_mode_refuses_goals_while_moving():
    ensure_rclpy()
    server = NodeProcess(node_command('reach_server', 'on_busy:=reject'))
    simulator = NodeProcess(node_command('simulator', 'real_time_factor:=1.0'))
    listener = Listener('reject_test')
    try:
        listener.wait_for_system()
        n = len(listener.verdicts)
        listener.send_goal((0.5, 0.3), goal_id='slow')       # T = 3.9 s in real time
        listener.wait_for(lambda: any(s['goal_id'] == 'slow' for s in listener.statuses))
        listener.send_goal((0.0, 0.0), goal_id='meanwhile')
        listener.wait_for(lambda: len(listener.verdicts) >= n + 2)
        first, second = listener.verdicts[n:n + 2]
        assert first['accepted'] and first['trajectory']
        assert second['goal_id'] == 'meanwhile' and second['accepted'] is False
        assert 'moving' in second['error']
        assert not [t for t in listener.trajectories if t.header.frame_id == 'meanwhile']
    finally:
        listener.close()
        assert (server.stop(), simulator.stop()) == (0, 0)

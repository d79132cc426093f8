"""
The bridge as a process, seen by a real Foxglove WebSocket client (Python ``websockets``).

The test process publishes on DDS like the system would and talks the
Foxglove WebSocket protocol (foxglove/ws-protocol docs/spec.md) itself:
handshake with both subprotocol names, serverInfo, advertise, subscribe,
binary messageData. A received payload is decoded with rclpy and compared
field by field with the message the test published; the advertised
schemas are parsed by the independent rosbags and hashed against the
installed type hashes.
"""

import asyncio
import json
import os
import socket
import struct
import time

import pytest
import rclpy
from rclpy.serialization import deserialize_message, serialize_message
from ros_harness import ensure_rclpy, node_command, NodeProcess
from rosbags.typesys import get_types_from_msg, get_typestore, Stores
from sensor_msgs.msg import JointState
from std_msgs.msg import String
from twolink_reach_ros.control.topics import TOPIC_TYPES
from twolink_reach_ros.recording import rosbag2_format
from twolink_reach_ros.ros import ros_common
from websockets.asyncio.client import connect
from websockets.exceptions import InvalidStatus

pytestmark = pytest.mark.ros

NAMESPACE = '/bridge_test'
SUBPROTOCOLS = ['foxglove.websocket.v1', 'foxglove.sdk.v1']
SERVED = ['joint_states', 'twolink/markers', 'twolink/verdict', 'twolink/status',
          'twolink/result', 'twolink/trajectory']


def free_port():
    with socket.socket() as probe:
        probe.bind(('127.0.0.1', 0))
        return probe.getsockname()[1]


def wait_for_port(port, process, timeout=20.0):
    deadline = time.monotonic() + timeout
    while time.monotonic() < deadline:
        assert process.process.poll() is None, process.output()
        try:
            socket.create_connection(('127.0.0.1', port), timeout=0.2).close()
            return
        except OSError:
            time.sleep(0.05)
    raise AssertionError(f'the bridge does not listen on {port}: {process.output()}')


@pytest.fixture(scope='module')
def bridge():
    ensure_rclpy()
    port = free_port()
    process = NodeProcess(node_command('bridge', f'port:={port}') + ['-r', f'__ns:={NAMESPACE}'])
    try:
        wait_for_port(port, process)
        yield {'port': port, 'process': process}
    finally:
        started = time.monotonic()
        code = process.stop()
        print(f'bridge stopped in {time.monotonic() - started:.2f} s')
        assert code == 0, process.output()
    with pytest.raises(OSError):                    # the server went with the node
        socket.create_connection(('127.0.0.1', port), timeout=0.5).close()


@pytest.fixture(scope='module')
def publisher_node():
    ensure_rclpy()
    node = rclpy.create_node('bridge_test_publisher', namespace=NAMESPACE)
    yield node
    node.destroy_node()


async def handshake(ws, count=len(SERVED), timeout=10.0):
    """Read serverInfo and the advertisements of ``count`` channels; return both."""
    info = json.loads(await asyncio.wait_for(ws.recv(), timeout))
    channels = {}
    deadline = time.monotonic() + timeout
    while len(channels) < count:
        frame = await asyncio.wait_for(ws.recv(), max(deadline - time.monotonic(), 0.01))
        message = json.loads(frame)
        if message['op'] == 'advertise':
            channels.update({c['topic']: c for c in message['channels']})
    return info, channels


async def first_message(ws, subscription, predicate, timeout=10.0):
    """Return (log time, payload) of the first messageData of ``subscription`` that fits."""
    deadline = time.monotonic() + timeout
    while True:
        frame = await asyncio.wait_for(ws.recv(), max(deadline - time.monotonic(), 0.01))
        if isinstance(frame, bytes) and frame[0] == 0x01:
            sid, log_time = struct.unpack_from('<IQ', frame, 1)
            payload = frame[13:]
            if sid == subscription and predicate(payload):
                return log_time, payload


def joint_state(tag):
    msg = JointState()
    msg.header.stamp.sec, msg.header.stamp.nanosec = 12, 345_678_901
    msg.header.frame_id = tag
    msg.name = ['joint1', 'joint2']
    msg.position = [0.125, -2.5e-3]
    msg.velocity = [1.5, -0.25]
    msg.effort = [2.0, -1.0]
    return msg


def publish_until(publisher, message, done, timeout=10.0):
    """Publish ``message`` every 50 ms (discovery may drop the first) until ``done()``."""
    deadline = time.monotonic() + timeout
    while not done() and time.monotonic() < deadline:
        publisher.publish(message)
        time.sleep(0.05)


def test_a_client_gets_the_channels_and_a_message_equal_to_the_published_one(
        bridge, publisher_node):
    publisher = publisher_node.create_publisher(JointState, 'joint_states',
                                                ros_common.STREAM_QOS)
    deadline = time.monotonic() + 20
    while publisher.get_subscription_count() < 1:
        assert time.monotonic() < deadline, 'the bridge does not subscribe joint_states'
        time.sleep(0.02)
    sent = joint_state(f'tag-{os.getpid()}')
    received = {}

    async def client():
        async with connect(f'ws://127.0.0.1:{bridge["port"]}', subprotocols=SUBPROTOCOLS,
                           proxy=None, max_size=None) as ws:
            assert ws.subprotocol == 'foxglove.sdk.v1'
            info, channels = await handshake(ws)
            received['info'], received['channels'] = info, channels
            topic = f'{NAMESPACE}/joint_states'
            await ws.send(json.dumps({'op': 'subscribe', 'subscriptions': [
                {'id': 7, 'channelId': channels[topic]['id']}]}))
            loop = asyncio.get_running_loop()
            started = time.time_ns()
            pump = loop.run_in_executor(None, publish_until, publisher, sent,
                                        lambda: 'payload' in received)
            try:
                log_time, payload = await first_message(
                    ws, 7, lambda p: deserialize_message(p, JointState).header.frame_id ==
                    sent.header.frame_id)
            finally:
                received['payload'] = None
                await pump
            received.update(payload=payload, log_time=log_time, window=(started,
                                                                        time.time_ns()))
    asyncio.run(client())
    info, channels = received['info'], received['channels']
    assert info['op'] == 'serverInfo' and 'bridge' in info['name']
    assert set(channels) == {f'{NAMESPACE}/{topic}' for topic in SERVED}
    for topic, channel in channels.items():
        type_name = TOPIC_TYPES[topic[len(NAMESPACE) + 1:]]
        assert channel['encoding'] == 'cdr' and channel['schemaEncoding'] == 'ros2msg'
        assert channel['schemaName'] == type_name
        # the schema is a complete definition: rosbags parses it on its own, and
        # the hash of what it parsed equals the installed type's
        store = get_typestore(Stores.EMPTY)
        store.register(get_types_from_msg(channel['schema'], type_name))
        assert store.hash_rihs01(type_name) == rosbag2_format.type_hash(type_name)
    # the payload is the published message, field by field (CDR's padding bytes
    # are unspecified, so the bytes may differ there, but not in length)
    payload = received['payload']
    assert len(payload) == len(serialize_message(sent))
    decoded = deserialize_message(payload, JointState)
    assert decoded.header.stamp.sec == 12 and decoded.header.stamp.nanosec == 345_678_901
    assert decoded.header.frame_id == sent.header.frame_id
    assert list(decoded.name) == list(sent.name)
    for name in ('position', 'velocity', 'effort'):
        assert list(getattr(decoded, name)) == list(getattr(sent, name)), name
    # the log time is the receive time (system clock), not the header stamp
    low, high = received['window']
    assert low <= received['log_time'] <= high


def test_garbage_from_a_client_is_refused_and_the_bridge_keeps_serving(
        bridge, publisher_node):
    port = bridge['port']
    # a client without the SDK's subprotocol is refused at the handshake
    with pytest.raises(InvalidStatus) as refused:
        asyncio.run(_connect_only(port, ['foxglove.websocket.v1']))
    assert refused.value.response.status_code == 400
    # not WebSocket at all
    with socket.create_connection(('127.0.0.1', port), timeout=2.0) as raw:
        raw.sendall(b'\x00\xffGARBAGE\r\n\r\n' + os.urandom(512))
        raw.settimeout(2.0)
        try:
            raw.recv(4096)
        except (socket.timeout, ConnectionResetError):
            pass

    async def garbage():
        async with connect(f'ws://127.0.0.1:{port}', subprotocols=SUBPROTOCOLS,
                           proxy=None) as ws:
            await handshake(ws)
            for frame in ('{{{ not json', json.dumps({'op': 'no-such-op'}),
                          json.dumps({'op': 'subscribe', 'subscriptions': [
                              {'id': 1, 'channelId': 99999}]}),
                          json.dumps({'op': 'subscribe', 'subscriptions': 'x'}),
                          b'\xea' + os.urandom(300), json.dumps([1, 2, 3])):
                await ws.send(frame)
                # refused: an error status for each, the connection stays open
                while True:
                    reply = json.loads(await asyncio.wait_for(ws.recv(), 5.0))
                    if reply['op'] == 'status':
                        break
                assert reply['level'] == 2 and reply['message'], reply
    asyncio.run(garbage())
    assert bridge['process'].process.poll() is None
    # a new client is served as before: channels and data
    publisher = publisher_node.create_publisher(String, 'twolink/verdict',
                                                ros_common.EVENT_QOS)
    sent = String(data=json.dumps({'goal_id': 'after-garbage', 'accepted': True}))
    result = {}

    async def client():
        async with connect(f'ws://127.0.0.1:{port}', subprotocols=SUBPROTOCOLS,
                           proxy=None) as ws:
            _, channels = await handshake(ws)
            await ws.send(json.dumps({'op': 'subscribe', 'subscriptions': [
                {'id': 3, 'channelId': channels[f'{NAMESPACE}/twolink/verdict']['id']}]}))
            pump = asyncio.get_running_loop().run_in_executor(
                None, publish_until, publisher, sent, lambda: 'payload' in result)
            try:
                _, payload = await first_message(ws, 3, lambda p: True)
            finally:
                result['payload'] = None
                await pump
            result['payload'] = payload
    asyncio.run(client())
    assert deserialize_message(result['payload'], String).data == sent.data


async def _connect_only(port, subprotocols):
    async with connect(f'ws://127.0.0.1:{port}', subprotocols=subprotocols, proxy=None):
        pass


def test_a_second_bridge_on_a_taken_port_is_one_line_and_exits(bridge):
    process = NodeProcess(node_command('bridge', f'port:={bridge["port"]}'))
    code = process.process.wait(30)
    output = process.output()
    lines = [line for line in output.splitlines() if line.strip()]
    assert code != 0 and 'Traceback' not in output, output
    assert len(lines) == 1 and f'cannot serve on 127.0.0.1:{bridge["port"]}' in lines[0]

"""
The visualizer over DDS with the real system, and what the layout and run plots make of it.

One running system per joint2_angle convention (module-scoped), each
reach_server, simulator (real_time_factor 0) and visualizer as processes.
In relative (the URDF's convention) the recorder runs too and three goals
are sent: in R(M*), outside it (velocity-limited) and refused; in absolute
the goal in R(M*). The test process listens to joint states, markers,
verdicts and results and checks every marker array against the joint state
of its stamp with its own kinematics. The recorder's files then feed the
layout's topic check and the run plot.
"""

import json
from pathlib import Path
import time

import numpy as np
import pytest
from rclpy.serialization import serialize_message
from ros_harness import ensure_rclpy, Listener, node_command, NodeProcess, PARAMS
from rosbags.highlevel import AnyReader
from twolink_reach_ros.control.topics import MARKERS_TOPIC, role_of, TOPIC_TYPES
from twolink_reach_ros.core.conventions import CONVENTIONS
from twolink_reach_ros.core.params import load_parameters
from twolink_reach_ros.recording import mcap_io
from twolink_reach_ros.ros import ros_common
from twolink_reach_ros.viz import foxglove_layout
from twolink_reach_ros.viz.markers import GHOST_IDS, GHOST_NS, TEXT_NS, VERDICT_COLOURS
from twolink_reach_ros.viz.run_plot import plot_run
from visual_checks import check_links, ends_error, link_points, stamp_ns
from visualization_msgs.msg import MarkerArray

pytestmark = pytest.mark.ros

ARM = load_parameters(PARAMS)
L = ARM.link_length
MAX_RATE = 30.0
REFUSED_HOLD = 0.3
#: Displacements in the paper's angles: in R(M*), outside it (velocity-limited),
#: and so far that the trajectory would exceed max_trajectory_points (refused:
#: more than 16 s at a1 = 0.316 rad/s, over MAX_POINTS samples of 0.01 s).
GOALS = (('reach', (0.3, 0.3), 'reachable'), ('outside', (1.3, 0.0), 'velocity_limited'),
         ('far', (5.0, 0.0), 'refused'))
MAX_POINTS = 1000


class MarkerListener(Listener):
    """The harness listener plus the marker arrays."""

    def __init__(self, name):
        super().__init__(name)
        self.markers = []
        self.create_subscription(MarkerArray, MARKERS_TOPIC, self._on(self.markers),
                                 ros_common.STREAM_QOS)


def wait_for_runs(directory, goal_ids, timeout=10.0):
    """Wait until the recorder has closed the file of every goal; return them."""
    deadline = time.monotonic() + timeout
    while True:
        found = []
        for path in sorted(Path(directory).glob('*.mcap')):
            try:
                mcap_io.check_file(path)
            except mcap_io.McapFileError:
                continue
            if any(path.name.endswith(f'_goal-{g}.mcap') for g in goal_ids):
                found.append(path)
        if len(found) >= len(goal_ids) or time.monotonic() > deadline:
            return found
        time.sleep(0.05)


def to_joints(phi, convention):
    """Return joint values of the paper's phi (the test's own conversion)."""
    return (phi[0], phi[1]) if convention == 'absolute' else (phi[0], phi[1] - phi[0])


def to_phi(q, convention):
    return (q[0], q[1]) if convention == 'absolute' else (q[0], q[0] + q[1])


def wait_for_visualizer(listener, convention, attempts=10):
    """
    Probe until the visualizer shows a small goal and then deletes it.

    Its subscriptions can know the server's publishers later than the
    server knows them (discovery is not symmetric): a probe whose verdict or
    result the visualizer missed is retried, and a later result clears it.
    """
    for attempt in range(attempts):
        start = to_phi(listener.rest_position(), convention)
        goal_id = f'visualizer-probe-{attempt}'
        listener.send_goal(to_joints((start[0] + 0.01, start[1] + 0.01), convention),
                           goal_id=goal_id)
        try:
            listener.wait_for(lambda: any(text_of(a).startswith(f'goal {goal_id}')
                                          for a in listener.markers)
                              and text_of(listener.markers[-1]) == 'no goal',
                              timeout=3.0, what='the visualizer')
            return attempt
        except AssertionError:
            continue
    raise AssertionError('the visualizer never showed a probe goal')


# The system of each convention (core.conventions.CONVENTIONS): in relative (the
# URDF's, a parameter file's default) the whole system with the recorder and every
# goal; in absolute the same nodes less the recorder, and the goal in R(M*) only.


@pytest.fixture(scope='module', params=CONVENTIONS)
def system(request, tmp_path_factory):
    convention = request.param
    full = convention == 'relative'
    ensure_rclpy()
    runs = tmp_path_factory.mktemp(f'runs-{convention}')
    angle = f'joint2_angle:={convention}'
    started = time.monotonic()
    processes = [
        NodeProcess(node_command('reach_server', angle, f'max_trajectory_points:={MAX_POINTS}',
                                 'sample_period:=0.01')),
        NodeProcess(node_command('simulator', angle, 'real_time_factor:=0.0')),
        NodeProcess(node_command('visualizer', angle, f'max_rate:={MAX_RATE}',
                                 f'refused_ghost_time:={REFUSED_HOLD}')),
    ]
    if full:
        processes.append(NodeProcess(node_command(
            'recorder', angle, f'output_dir:={runs}', 'verdict_timeout:=1.0')))
    listener = MarkerListener(f'visual_test_{convention}')
    try:
        listener.wait_for_graph(ros_common.VERDICT_TOPIC, subscribers=2 + full, publishers=1)
        listener.wait_for_graph(MARKERS_TOPIC, subscribers=1, publishers=1)
        graph = time.monotonic()
        listener.wait_for_system(recorder_dir=runs if full else None)
        probed = time.monotonic()
        attempts = wait_for_visualizer(listener, convention)
        ready = time.monotonic()
        goals = {}
        for name, displacement, kind in GOALS if full else GOALS[:1]:
            start = to_phi(listener.rest_position(), convention)
            target = to_joints((start[0] + displacement[0], start[1] + displacement[1]),
                               convention)
            goal_id = f'{name}-{convention}'
            listener.send_goal(target, goal_id=goal_id)
            verdict = listener.verdict_of(goal_id)
            listener.result_of(goal_id, timeout=30)
            goals[name] = {'id': goal_id, 'kind': kind, 'target': target,
                           'verdict': verdict, 'wall': time.monotonic() - ready}
            # the visualizer shows the goal, then (its result in, the drawn arm
            # at its end; a refused one held a while) nothing
            listener.wait_for(lambda: any(text_of(a).startswith(f'goal {goal_id}')
                                          for a in listener.markers)
                              and text_of(listener.markers[-1]) == 'no goal',
                              what=f'the ghost of {goal_id} and its deletion')
        # the listener takes one message per topic in turn: the joint states of a
        # fast motion are still queued when the last array has come
        listener.wait_for(lambda: stamp_ns(listener.joint_states[-1].header.stamp) >=
                          stamp_ns(listener.markers[-1].markers[0].header.stamp),
                          what='the joint states of the last array')
        files = wait_for_runs(runs, [g['id'] for g in goals.values()]) if full else None
        with listener.lock:
            data = {'convention': convention, 'goals': goals,
                    'markers': list(listener.markers),
                    'joint_states': list(listener.joint_states),
                    'results': list(listener.results), 'files': files,
                    'timing': (ready - started, time.monotonic() - ready),
                    'stages': (graph - started, probed - graph, ready - probed, attempts)}
        yield data
    finally:
        listener.close()
        codes = NodeProcess.stop_all(processes)
        assert codes == [0] * len(processes), ''.join(p.output() for p in processes)


#: Tests of the recordings run on the relative system (the one with the recorder).
recorded = pytest.mark.parametrize('system', ['relative'], indirect=True)


def text_of(array):
    return next(m.text for m in array.markers if m.ns == TEXT_NS)


def ghost_of(array):
    return {m.id: m for m in array.markers if m.ns == GHOST_NS and m.action == 0}


def deletes_of(array):
    return sorted(m.id for m in array.markers if m.ns == GHOST_NS and m.action == 2)


def test_every_array_draws_the_joint_state_of_its_stamp(system):
    # the arrays of joint states sent before the listener's subscription was
    # matched, or after the lists were copied, have no partner
    states = [stamp_ns(s.header.stamp) for s in system['joint_states']]
    arrays = [a for a in system['markers']
              if min(states) <= stamp_ns(a.markers[0].header.stamp) <= max(states)]
    count, worst = check_links(system['joint_states'], arrays, L, system['convention'])
    assert count > (150 if system['files'] else 50), count
    assert worst <= 1e-9
    print(f'{system["convention"]}: {count} arrays, links within {worst:.1e} m; set-up '
          f'{system["timing"][0]:.1f} s, goals {system["timing"][1]:.1f} s; graph, system, '
          'visualizer %.1f, %.1f, %.1f s, visualizer probes %d' % system['stages']
          + ''.join(f'; {n} result after {g["wall"]:.1f} s' for n, g in system['goals'].items()))


def test_arrays_come_at_most_at_max_rate_and_skip_only_closer_states(system):
    drawn = [stamp_ns(a.markers[0].header.stamp) for a in system['markers']]
    period = 1e9 / MAX_RATE
    assert drawn == sorted(drawn)
    assert min(np.diff(drawn)) >= period - 1
    # every joint state received between two drawn ones is closer than the period
    # to the earlier: the next one drawn is the first at least a period later
    states = sorted(stamp_ns(s.header.stamp) for s in system['joint_states'])
    for a, b in zip(drawn, drawn[1:]):
        between = [s for s in states if a < s < b]
        assert all(s - a < period for s in between), (a, b, between)


def test_the_ghost_has_the_verdicts_colour_and_goes_with_the_result(system):
    arrays = sorted(system['markers'], key=lambda a: stamp_ns(a.markers[0].header.stamp))
    convention = system['convention']
    for name, goal in system['goals'].items():
        index = [i for i, a in enumerate(arrays) if text_of(a).startswith(f'goal {goal["id"]}')]
        assert index, f'no array shows {goal["id"]}'
        assert index == list(range(index[0], index[-1] + 1))     # one run of arrays
        verdict = goal['verdict']
        o1, o2, o3 = link_points(goal['target'], L, convention)
        for i in index:
            ghost = ghost_of(arrays[i])
            assert sorted(ghost) == sorted(GHOST_IDS.values())
            colours = {tuple(round(c, 6) for c in (m.color.r, m.color.g, m.color.b, m.color.a))
                       for m in ghost.values()}
            assert colours == {tuple(round(c, 6) for c in VERDICT_COLOURS[goal['kind']])}
            assert ends_error(ghost[GHOST_IDS['link1']], o1, o2) < 1e-9
            assert ends_error(ghost[GHOST_IDS['link2']], o2, o3) < 1e-9
        after = arrays[index[-1] + 1]
        assert deletes_of(after) == sorted(GHOST_IDS.values()) and not ghost_of(after)
        assert text_of(after) == 'no goal'
        texts = [text_of(arrays[i]) for i in index]
        if goal['kind'] == 'refused':
            assert verdict['accepted'] is False and 'refused' in texts[0]
            held = [stamp_ns(arrays[i].markers[0].header.stamp) for i in index]
            assert REFUSED_HOLD - 0.1 <= (held[-1] - held[0]) * 1e-9 <= REFUSED_HOLD
            continue
        assert verdict['reachable'] is (goal['kind'] == 'reachable')
        assert f'planned_T {verdict["planned_T"]:.3f} s' in texts[0]
        remaining = np.array([float(t.split('remaining ')[1].split(' s')[0]) for t in texts])
        # it counts down from the planned T to zero; the exact start (the
        # simulator's 'moving' status, a hint) can come after the first arrays,
        # which count from the verdict's arrival: then it moves up once
        steps = np.diff(remaining)
        assert np.sum(steps > 0.0) <= 1
        assert remaining[0] >= verdict['planned_T'] - 0.5 and remaining[-1] <= 0.05
        assert steps[np.argmax(steps > 0.0) + 1:].max() <= 0.0


def file_of(system, name):
    goal_id = system['goals'][name]['id']
    return next(f for f in system['files'] if f.name.endswith(f'_goal-{goal_id}.mcap'))


def layout_topics(layout):
    topics = set()
    for panel_id, config in layout['configById'].items():
        kind = panel_id.split('!')[0]
        if kind == '3D':
            topics |= set(config['topics'])
        elif kind == 'Plot':
            for series in config['paths']:
                try:
                    float(series['value'])
                except ValueError:
                    topics.add(series['value'].split('.')[0])
        elif kind == 'RawMessages':
            topics.add(config['topicPath'].split('.')[0])
    return topics


def resolve(message, path):
    """Return the value of a message path's fields (``a.b[0].c``) in a message."""
    value = message
    for part in path.split('.'):
        name, _, index = part.partition('[')
        value = getattr(value, name)
        if index:
            value = value[int(index.rstrip(']'))]
    return value


@recorded
def test_every_topic_of_the_layout_is_in_a_recording_of_the_system(system):
    layout = json.loads((PARAMS.parent / 'foxglove_layout.json').read_text())
    assert {key.split('!')[0] for key in layout['configById']} == set(
        foxglove_layout.PANEL_TYPES)
    recording = {}
    for path in system['files']:
        with AnyReader([Path(path)]) as reader:
            for connection, _, raw in reader.messages():
                recording.setdefault(connection.topic, reader.deserialize(
                    raw, connection.msgtype))
    live = {'/' + MARKERS_TOPIC: system['markers'][-1]}
    named = layout_topics(layout)
    assert {'/twolink/markers', '/joint_states', '/twolink/verdict', '/twolink/status',
            '/twolink/result'} <= named
    for topic in named:
        assert topic in recording, topic
    # every message path of the layout names fields that the messages have
    for panel_id, config in layout['configById'].items():
        paths = [s['value'] for s in config.get('paths', [])] + (
            [config['topicPath']] if 'topicPath' in config else [])
        for path in paths:
            topic, _, fields = path.partition('.')
            message = recording.get(topic, live.get(topic))
            if fields and message is not None:
                assert resolve(message, fields) is not None, path
    assert resolve(live['/twolink/markers'], 'markers[0].text') == 'no goal'
    assert len(resolve(recording['/joint_states'], 'velocity')) == 2


def read_recording(path):
    by_role = {}
    with AnyReader([Path(path)]) as reader:
        for connection, _, raw in reader.messages():
            by_role.setdefault(role_of(connection.topic), []).append(
                reader.deserialize(raw, connection.msgtype))
    return by_role


def test_the_link_check_runs_on_a_run_read_back_with_rosbags(system, tmp_path):
    """The live messages written to a run file and read back: rosbags' objects pass too."""
    path = tmp_path / 'live.mcap'
    with mcap_io.BagWriter(path) as writer:
        for topic, messages in (('/joint_states', system['joint_states']),
                                ('/twolink/markers', system['markers'])):
            for message in messages:
                stamp = stamp_ns(message.markers[0].header.stamp if topic.endswith('markers')
                                 else message.header.stamp)
                writer.write(topic, TOPIC_TYPES[role_of(topic)], stamp,
                             serialize_message(message))
    read = mcap_io.read_messages(path)
    states = [m.message for m in read if m.topic == '/joint_states']
    arrays = [m.message for m in read if m.topic == '/twolink/markers']
    assert type(arrays[0]).__module__.startswith('rosbags')
    first, last = stamp_ns(states[0].header.stamp), stamp_ns(states[-1].header.stamp)
    arrays = [a for a in arrays if first <= stamp_ns(a.markers[0].header.stamp) <= last]
    count, worst = check_links(states, arrays, L, system['convention'])
    assert count > 50 and worst <= 1e-9


@recorded
def test_the_recorded_markers_draw_the_recorded_joint_states(system):
    """The same check on a recorded run: the recorder records the markers."""
    recording = read_recording(file_of(system, 'outside'))
    count, worst = check_links(recording[ros_common.JOINT_STATES_TOPIC],
                               recording[MARKERS_TOPIC], L, system['convention'])
    assert count > 50 and worst <= 1e-9


@recorded
def test_the_run_plot_shows_the_recorded_run(system, tmp_path):
    name = 'outside'                  # the velocity-limited plan: both limits matter
    path = file_of(system, name)
    data = plot_run(path, tmp_path / 'run.png')
    assert (tmp_path / 'run.png').read_bytes()[:8] == b'\x89PNG\r\n\x1a\n'
    recording = read_recording(path)
    convention = system['convention']
    states = recording[ros_common.JOINT_STATES_TOPIC]
    phi = np.array([to_phi(s.position, convention) for s in states])
    rate = np.array([to_phi(s.velocity, convention) for s in states])
    assert np.array_equal(data.measured_position, phi)
    assert np.array_equal(data.measured_velocity, rate)
    assert np.array_equal(data.measured_effort, np.array([s.effort for s in states]))
    stamps = np.array([stamp_ns(s.header.stamp) for s in states])
    assert np.allclose(data.measured_t, (stamps - data.t0_ns) * 1e-9, atol=1e-12)
    (trajectory,) = recording[ros_common.TRAJECTORY_TOPIC]
    points = trajectory.points
    assert data.point_t.size == len(points)
    assert np.array_equal(data.point_position,
                          np.array([to_phi(p.positions, convention) for p in points]))
    assert np.array_equal(data.point_velocity,
                          np.array([to_phi(p.velocities, convention) for p in points]))
    # the motion starts at the simulator's 'moving' status: the first point is
    # the first joint state's position, the plot's time 0
    assert data.trajectory_starts.tolist() == [0.0] and data.segment_lines.size == 0
    # efforts (none recorded in the points) by inverse dynamics equal the plan's torques
    verdict = system['goals'][name]['verdict']
    assert data.effort_source == 'inverse_dynamics'
    segments = np.array(verdict['segments'])
    index = np.searchsorted(segments[:, 0], data.planned_t, side='right') - 1
    # away from the switching instants (the points' times are whole nanoseconds)
    near = np.min(np.abs(data.planned_t[:, None] - segments[None, :, 0]), axis=1) < 1e-6
    inside = (data.planned_t < verdict['planned_T'] - 1e-6) & ~near
    assert inside.sum() > 100
    assert np.allclose(data.planned_effort[inside], segments[index[inside], 1:],
                       atol=1e-9)
    # the measured motion follows the plan (the simulator integrates it exactly)
    planned = np.array([np.interp(data.measured_t, data.planned_t,
                                  data.planned_position[:, j]) for j in (0, 1)]).T
    assert np.max(np.abs(planned - phi)) < 1e-4
    assert data.velocity_limits.tolist() == [ARM.max_velocity1, ARM.max_velocity2]
    displacement = {g[0]: g[1] for g in GOALS}[name]
    assert np.allclose(data.displacement, displacement, atol=1e-6)
    assert data.summary.reachable is (name == 'reach')

"""
The arm as shapes, pure: forward kinematics, poses, lengths, colours, the goal's ghost.

No ROS: milliseconds. The expected values come from the test's own
kinematics (visual_checks, complex numbers), never from markers.py.
"""

import cmath
import math
from types import SimpleNamespace

import numpy as np
import pytest
from twolink_reach_ros.control.topics import MARKERS_TOPIC, TOPIC_TYPES
from twolink_reach_ros.core.records import ResultRecord, StatusRecord, VerdictRecord
from twolink_reach_ros.viz import markers
from visual_checks import cylinder_ends, distance, link_points, rotate_z_axis

RNG = np.random.default_rng(20261213)
ANGLES = RNG.uniform(-7.0, 7.0, size=(200, 2))


def as_marker(shape):
    """Return a Marker-like object of a Shape, for visual_checks."""
    x, y, z, w = shape.orientation
    return SimpleNamespace(
        pose=SimpleNamespace(position=SimpleNamespace(x=shape.position[0], y=shape.position[1],
                                                      z=shape.position[2]),
                             orientation=SimpleNamespace(x=x, y=y, z=z, w=w)),
        scale=SimpleNamespace(x=shape.scale[0], y=shape.scale[1], z=shape.scale[2]))


def ends(shape):
    return cylinder_ends(as_marker(shape))


def test_forward_kinematics_is_the_sum_of_the_two_link_vectors():
    for phi1, phi2 in ANGLES:
        for length, length2 in ((1.0, None), (0.7, 1.3)):
            o1, o2, o3 = markers.forward_kinematics((phi1, phi2), length, length2)
            tip = length * cmath.exp(1j * phi1) + (length2 or length) * cmath.exp(1j * phi2)
            assert o1 == (0.0, 0.0, 0.0)
            assert distance(o2, (length * math.cos(phi1), length * math.sin(phi1), 0)) < 1e-15
            assert abs(complex(o3[0], o3[1]) - tip) < 1e-14 and o3[2] == 0.0


def test_the_axis_quaternion_turns_z_onto_the_link_direction():
    for angle in np.linspace(-7.0, 7.0, 57):
        q = markers.axis_quaternion(angle)
        assert math.isclose(sum(c * c for c in q), 1.0, rel_tol=1e-15)
        axis = rotate_z_axis(q)
        assert distance(axis, (math.cos(angle), math.sin(angle), 0.0)) < 1e-15


@pytest.mark.parametrize('link2_length', [0.0, 0.6])
def test_links_run_joint_to_joint_with_their_real_lengths(link2_length):
    length = 1.3
    drawn2 = link2_length or length
    for phi in ANGLES:
        shapes = {s.id: s for s in markers.arm_shapes(phi, length, link2_length)}
        o1, o2, o3 = link_points(phi, length, 'absolute', drawn2)
        link1, link2 = shapes[markers.ARM_IDS['link1']], shapes[markers.ARM_IDS['link2']]
        assert link1.kind == link2.kind == 'cylinder'
        for shape, (a, b), size in ((link1, (o1, o2), length), (link2, (o2, o3), drawn2)):
            start, end = ends(shape)
            assert distance(start, a) < 1e-12 and distance(end, b) < 1e-12
            assert math.isclose(shape.scale[2], size, rel_tol=1e-12)
        for name, point in (('joint1', o1), ('joint2', o2), ('tip', o3)):
            sphere = shapes[markers.ARM_IDS[name]]
            assert sphere.kind == 'sphere' and distance(sphere.position, point) < 1e-12


def test_the_counterweight_is_behind_joint_2_on_the_line_of_link_2():
    length = 1.0
    for phi in ANGLES:
        shapes = {s.id: s for s in markers.arm_shapes(phi, length)}
        _, o2, o3 = link_points(phi, length, 'absolute')
        weight = shapes[markers.ARM_IDS['counterweight']].position
        link = np.subtract(o3, o2)
        back = np.subtract(weight, o2)
        assert np.dot(back, link) < 0.0                        # the far side of link 2
        assert abs(back[0] * link[1] - back[1] * link[0]) < 1e-12  # on its line
        rod = shapes[markers.ARM_IDS['counterweight_rod']]
        start, end = ends(rod)
        assert distance(start, o2) < 1e-12 and distance(end, weight) < 1e-12


def verdict(**fields):
    values = {'goal_id': 'g', 'accepted': True, 'trajectory': True, 'reachable': True,
              'plan': 'relay', 'target': [0.3, 0.2], 'start': [0.0, 0.0], 'planned_T': 2.0,
              'T': 2.0}
    values.update(fields)
    return VerdictRecord(**values)


@pytest.mark.parametrize('fields, kind', [
    ({}, 'reachable'),
    ({'reachable': False, 'plan': 'velocity_limited'}, 'velocity_limited'),
    ({'reachable': None, 'plan': 'moving_start'}, 'velocity_limited'),
    ({'accepted': False, 'trajectory': False, 'error': 'too far'}, 'refused'),
    ({'reachable': False, 'plan': 'velocity_limited', 'trajectory': False}, 'refused'),
    ({'accepted': False, 'reachable': True}, 'refused'),
])
def test_verdict_classes_and_their_colours(fields, kind):
    record = verdict(**fields)
    assert markers.verdict_class(record) == kind
    assert markers.verdict_class(record.to_dict()) == kind
    r, g, b, a = markers.ghost_shapes((0.1, 0.2), 1.0, 0.0, kind)[0].colour
    assert 0.0 < a < 1.0                                         # translucent
    if kind == 'reachable':
        assert g > 0.6 and r < 0.3 and b < 0.3                   # green
    elif kind == 'velocity_limited':
        assert r > 0.9 and 0.5 < g < 0.9 and b < 0.2             # amber
    else:
        assert r > 0.8 and g < 0.2 and b < 0.2                   # red


def test_the_ghost_is_the_arm_at_the_target_in_the_verdicts_convention():
    scene = markers.Scene(1.0)
    scene.on_verdict(verdict(target=[0.4, 0.5], joint2_angle='relative'), 0)
    shapes, deletes = scene.draw((0.0, 0.0), 10)
    ghost = {s.id: s for s in shapes if s.ns == markers.GHOST_NS}
    o1, o2, o3 = link_points((0.4, 0.5), 1.0, 'relative')
    start, end = ends(ghost[markers.GHOST_IDS['link2']])
    assert distance(start, o2) < 1e-12 and distance(end, o3) < 1e-12
    assert not deletes


def test_the_text_comes_first_and_ids_are_unique_per_namespace():
    scene = markers.Scene(1.0)
    scene.on_verdict(verdict(), 0)
    shapes, _ = scene.draw((0.1, 0.2), 0)
    assert shapes[0].ns == markers.TEXT_NS and shapes[0].kind == 'text'
    keys = [(s.ns, s.id) for s in shapes]
    assert len(keys) == len(set(keys))
    assert {s.ns for s in shapes} == {markers.TEXT_NS, markers.ARM_NS, markers.GHOST_NS}


def test_ghost_life_cycle_queue_result_and_remaining_time():
    scene = markers.Scene(1.0, refused_hold=0.5)
    ms = 1_000_000
    scene.on_verdict(verdict(goal_id='first', planned_T=2.0), 100 * ms)
    scene.on_verdict(verdict(goal_id='second', planned_T=3.0, reachable=False,
                             plan='velocity_limited'), 120 * ms)
    scene.on_status(StatusRecord(goal_id='first', state='moving', stamp_ns=150 * ms))
    shapes, _ = scene.draw((0, 0), 650 * ms)
    assert shapes[0].text.startswith('goal first') and 'planned_T 2.000 s' in shapes[0].text
    assert 'remaining 1.50 s' in shapes[0].text             # 2 - (0.65 - 0.15)
    # the first ends at 2.2 s: its result can be taken while joint states
    # stamped before that are still to be drawn; the ghost stays until then
    scene.on_result(ResultRecord(goal_id='first', outcome='succeeded',
                                 end_stamp_ns=2200 * ms), 1000 * ms)
    shapes, deletes = scene.draw((0, 0), 2190 * ms)
    assert 'goal first' in shapes[0].text and not deletes
    # then the queued one starts there and is drawn amber
    shapes, deletes = scene.draw((0, 0), 2700 * ms)
    assert not deletes
    ghost = [s for s in shapes if s.ns == markers.GHOST_NS]
    assert ghost and ghost[0].colour == markers.VERDICT_COLOURS['velocity_limited']
    assert 'goal second' in shapes[0].text and 'remaining 2.50 s' in shapes[0].text
    scene.on_result(ResultRecord(goal_id='second', outcome='succeeded'), 5300 * ms)
    shapes, deletes = scene.draw((0, 0), 5310 * ms)
    assert sorted(deletes) == markers.ghost_ids()
    assert not [s for s in shapes if s.ns == markers.GHOST_NS]
    assert shapes[0].text == markers.IDLE_TEXT
    assert scene.draw((0, 0), 5320 * ms)[1] == []            # deleted once
    # a refused goal: its result comes at once, its red ghost stays refused_hold
    scene.on_verdict(verdict(goal_id='far', accepted=False, trajectory=False,
                             error='too many points'), 6000 * ms)
    scene.on_result(ResultRecord(goal_id='far', outcome='rejected'), 6000 * ms)
    shapes, _ = scene.draw((0, 0), 6400 * ms)
    ghost = [s for s in shapes if s.ns == markers.GHOST_NS]
    assert ghost and ghost[0].colour == markers.VERDICT_COLOURS['refused']
    assert 'refused: too many points' in shapes[0].text
    shapes, deletes = scene.draw((0, 0), 6500 * ms)
    assert deletes and not [s for s in shapes if s.ns == markers.GHOST_NS]


def test_a_verdict_after_its_result_draws_no_ghost_and_bad_targets_none():
    scene = markers.Scene(1.0)
    scene.on_result(ResultRecord(goal_id='late', outcome='succeeded'), 0)
    scene.on_verdict(verdict(goal_id='late'), 0)
    assert scene.current(0) is None
    scene.on_verdict(verdict(goal_id='odd', target=['x', 1.0]), 0)
    shapes, _ = scene.draw((0, 0), 0)
    assert 'goal odd' in shapes[0].text
    assert not [s for s in shapes if s.ns == markers.GHOST_NS]


def test_long_goal_ids_are_shortened_in_the_text():
    text = markers.goal_text('x' * 300, 1.25, 0.5, 'reachable')
    assert len(text.splitlines()[0]) < 60 and 'planned_T 1.250 s' in text


def test_a_lost_result_is_ended_by_a_later_one_or_by_the_timeout():
    ms = 1_000_000
    scene = markers.Scene(1.0, stale_after=1.0)
    scene.on_verdict(verdict(goal_id='lost', planned_T=0.5), 0)
    scene.on_verdict(verdict(goal_id='next', planned_T=0.5), 10 * ms)
    assert scene.current(100 * ms).goal_id == 'lost'
    scene.on_result(ResultRecord(goal_id='next', outcome='succeeded',
                                 end_stamp_ns=900 * ms), 200 * ms)
    assert scene.current(300 * ms).goal_id == 'next'      # results come in order
    assert scene.current(900 * ms) is None
    scene.on_verdict(verdict(goal_id='silent', planned_T=0.5), 1000 * ms)
    assert scene.current(2400 * ms).goal_id == 'silent'
    assert scene.current(2600 * ms) is None               # 0.5 s + 1 s after it began


def test_markers_are_a_topic_of_the_system():
    assert TOPIC_TYPES[MARKERS_TOPIC] == 'visualization_msgs/msg/MarkerArray'

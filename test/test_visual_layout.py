"""
The shipped Foxglove layout: what the generator makes of config/params.yaml (pure).

The limits are read from the parameter file here with PyYAML, not through
the package; the topics of the layout are checked against a recording of
the running system in test_visual_system.py.
"""

import json
from pathlib import Path

from twolink_reach_ros.control.topics import role_of, TOPIC_TYPES
from twolink_reach_ros.core.params import load_parameters
from twolink_reach_ros.viz import foxglove_layout
import yaml

ROOT = Path(__file__).resolve().parents[1]
PARAMS = ROOT / 'config' / 'params.yaml'
SHIPPED = ROOT / 'config' / 'foxglove_layout.json'
ARM = yaml.safe_load(PARAMS.read_text())['/**']['ros__parameters']


def leaves(node):
    if isinstance(node, str):
        return [node]
    assert set(node) >= {'first', 'second', 'direction'}
    assert node['direction'] in ('row', 'column') and 0 < node['splitPercentage'] < 100
    return leaves(node['first']) + leaves(node['second'])


def test_the_shipped_layout_is_the_generators_output_for_params_yaml():
    text = SHIPPED.read_text()
    assert text == foxglove_layout.layout_of_file(PARAMS), \
        'regenerate: python -m twolink_reach_ros.viz.foxglove_layout config/params.yaml ' \
        '-o config/foxglove_layout.json'
    layout = json.loads(text)
    assert set(layout) == {'configById', 'layout', 'globalVariables', 'userNodes',
                           'playbackConfig'}
    # every panel of the tree is configured, and every configured panel is shown
    assert sorted(leaves(layout['layout'])) == sorted(layout['configById'])
    kinds = [key.split('!')[0] for key in layout['configById']]
    assert set(kinds) == {'3D', 'Plot', 'RawMessages'}
    assert kinds.count('Plot') == 2 and kinds.count('RawMessages') == 4


def series(panel):
    lines, paths = [], []
    for item in panel['paths']:
        assert item['enabled'] is True and item['timestampMethod'] == 'receiveTime'
        try:
            lines.append(float(item['value']))
        except ValueError:
            paths.append(item['value'])
    return lines, paths


def test_the_plots_show_both_joints_with_the_limits_of_params_yaml():
    panels = json.loads(SHIPPED.read_text())['configById']
    lines, paths = series(panels['Plot!velocities'])
    assert paths == ['/joint_states.velocity[0]', '/joint_states.velocity[1]']
    a1, a2 = ARM['max_velocity1'], ARM['max_velocity2']
    assert sorted(lines) == sorted([a1, -a1, a2, -a2])
    lines, paths = series(panels['Plot!efforts'])
    assert paths == ['/joint_states.effort[0]', '/joint_states.effort[1]']
    m1, m2 = ARM['max_torque1'], ARM['max_torque2']
    assert sorted(lines) == sorted([m1, -m1, m2, -m2])
    for key in ('Plot!velocities', 'Plot!efforts'):
        panel = panels[key]
        assert panel['maxYValue'] > max(abs(v) for v in series(panel)[0])


def test_the_3d_panel_and_the_raw_messages():
    panels = json.loads(SHIPPED.read_text())['configById']
    three_d = panels['3D!arm']
    assert three_d['followTf'] == 'base' and three_d['cameraState']['perspective'] is False
    assert three_d['topics'] == {'/twolink/markers': {'visible': True}}
    raw = {key: panel['topicPath'] for key, panel in panels.items()
           if key.startswith('RawMessages')}
    assert sorted(raw.values()) == ['/twolink/markers.markers[0].text', '/twolink/result',
                                    '/twolink/status', '/twolink/verdict']
    for topic in raw.values():
        assert role_of(topic.split('.')[0]) in TOPIC_TYPES
    assert all(panel['foxglovePanelTitle'] for panel in panels.values())


def test_a_namespace_and_the_relative_convention():
    layout = foxglove_layout.layout(load_parameters(PARAMS), 'relative', namespace='left/')
    text = json.dumps(layout)
    topics = [p['value'] for p in layout['configById']['Plot!velocities']['paths']]
    assert topics[:2] == ['/left/joint_states.velocity[0]', '/left/joint_states.velocity[1]']
    assert '/left/twolink/markers' in layout['configById']['3D!arm']['topics']
    assert '"/twolink/' not in text and '"/joint_states' not in text
    labels = [p['label'] for p in layout['configById']['Plot!velocities']['paths']]
    assert any("phi2' = q1' + q2'" in label for label in labels)
    assert foxglove_layout.topic_name('joint_states', '/') == '/joint_states'


def test_the_command_line_writes_the_file(tmp_path):
    out = tmp_path / 'layout.json'
    assert foxglove_layout.main([str(PARAMS), '-o', str(out)]) == 0
    assert out.read_text() == SHIPPED.read_text()

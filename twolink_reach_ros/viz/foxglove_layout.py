"""
The Foxglove layout of the system, generated from the arm's parameters (pure: no ROS).

``python -m twolink_reach_ros.viz.foxglove_layout config/params.yaml -o
config/foxglove_layout.json`` writes the shipped layout (a test checks that
the file equals this output). The layout is the classic ``configById`` +
``layout`` document that Foxglove's *Import layout* reads as it is:

- a 3D panel on ``/twolink/markers`` with display frame ``base``, seen from
  above (2D), with a grid;
- a Plot of ``/joint_states.velocity[0]`` and ``[1]`` with the velocity
  limits +-a1, +-a2 as constant lines (a numeric series is a reference
  line), and one of the efforts with +-M1^0, +-M2^0;
- RawMessages panels of the verdict, the status and the result, and one of
  the goal text: ``/twolink/markers.markers[0].text`` (the visualizer
  always puts the text marker first: goal id, planned T, time left).

Topics are resolved names: ``namespace`` (default ``/``) is prefixed to the
relative names of :mod:`topics`. With ``joint2_angle: relative`` the second
velocity is q2' = phi2' - phi1' while a2 bounds phi2': the line is drawn and
labelled so.
"""

import argparse
import json
import os
import sys
from typing import Any, Mapping, Sequence

from twolink_reach_ros.control.topics import (JOINT_STATES_TOPIC, MARKERS_TOPIC, RESULT_TOPIC,
                                              STATUS_TOPIC, VERDICT_TOPIC)
from twolink_reach_ros.core.params import Arm, load_parameters, write_output

#: Series colours of joint 1 and joint 2 (matplotlib's tab10, as the run plots).
JOINT_COLOURS = ('#1f77b4', '#d62728')
#: Panel types this layout uses (Foxglove's panel type names).
PANEL_TYPES = ('3D', 'Plot', 'RawMessages')
#: A JSON object of the layout (a panel's configuration, a plot's series, ...).
Json = dict[str, Any]


def topic_name(relative: str, namespace: str = '/') -> str:
    """Return the resolved name of a relative topic in ``namespace``."""
    namespace = '/' + namespace.strip('/') if namespace.strip('/') else ''
    return f'{namespace}/{relative}'


def _series(value: str, label: str, colour: str | None = None) -> Json:
    series: Json = {'value': value, 'enabled': True, 'timestampMethod': 'receiveTime',
                    'label': label}
    if colour is not None:
        series['color'] = colour
    return series


def _limit_lines(limits: Sequence[float], symbol: str, notes: tuple[str, str] = ('', '')
                 ) -> list[Json]:
    lines = []
    for joint, (limit, colour) in enumerate(zip(limits, JOINT_COLOURS)):
        for sign in (1, -1):
            lines.append(_series(repr(sign * float(limit)),
                                 f'{"+" if sign > 0 else "-"}{symbol}{joint + 1}{notes[joint]}',
                                 colour))
    return lines


def _plot(title: str, field: str, names: Mapping[str, str], limits: Sequence[float],
          symbol: str, unit: str, notes: tuple[str, str] = ('', '')) -> Json:
    topic = names[JOINT_STATES_TOPIC]
    bound = 1.15 * max(limits)
    return {
        'foxglovePanelTitle': title,
        'paths': [_series(f'{topic}.{field}[{i}]', label, JOINT_COLOURS[i])
                  for i, label in enumerate(_joint_labels(field, notes))]
        + _limit_lines(limits, symbol, notes),
        'minYValue': -bound, 'maxYValue': bound,
        'showLegend': True, 'legendDisplay': 'floating', 'showPlotValuesInLegend': True,
        'showXAxisLabels': True, 'showYAxisLabels': True, 'isSynced': True,
        'xAxisVal': 'timestamp', 'sidebarDimension': 240, 'followingViewWidth': 15,
        'yAxisLabel': unit,
    }


def _joint_labels(field: str, notes: tuple[str, str]) -> list[str]:
    if field == 'velocity':
        return ['joint 1 velocity', 'joint 2 velocity' + (' (relative)' if notes[1] else '')]
    return ['joint 1 effort M1', 'joint 2 effort M2']


def _raw(title: str, topic_path: str) -> Json:
    return {'foxglovePanelTitle': title, 'topicPath': topic_path, 'diffEnabled': False,
            'diffMethod': 'custom', 'diffTopicPath': '', 'showFullMessageForDiff': False,
            'expansion': 'all'}


def layout(parameters: Arm, convention: str = 'absolute', namespace: str = '/') -> Json:
    """
    Return the Foxglove layout of an arm, as a JSON-ready dict.

    ``parameters`` is a params.Arm (the limits of the plots,
    the scale of the 3D view); ``convention`` the joint2_angle of the joint
    states; ``namespace`` the namespace the nodes run in.
    """
    names = {role: topic_name(role, namespace) for role in (
        JOINT_STATES_TOPIC, MARKERS_TOPIC, VERDICT_TOPIC, STATUS_TOPIC, RESULT_TOPIC)}
    p = parameters
    reach = 2.0 * p.link_length
    notes = ('', " (bounds phi2' = q1' + q2')") if convention == 'relative' else ('', '')
    panels = {
        '3D!arm': {
            'foxglovePanelTitle': 'Arm and goal (twolink/markers; goal id on the text)',
            'followTf': 'base',
            'followMode': 'follow-pose',
            'scene': {'transforms': {'visible': False, 'showLabel': False},
                      'enableStats': False},
            'topics': {names[MARKERS_TOPIC]: {'visible': True}},
            'transforms': {'frame:base': {'visible': False}},
            'layers': {'grid': {
                'visible': True, 'frameLocked': True, 'label': 'Grid', 'instanceId': 'grid',
                'layerId': 'foxglove.Grid', 'size': 2.0 * reach, 'divisions': 20,
                'lineWidth': 1, 'color': '#248eff', 'position': [0, 0, 0],
                'rotation': [0, 0, 0], 'order': 1}},
            'cameraState': {'perspective': False, 'distance': 3.0 * reach, 'phi': 0,
                            'thetaOffset': 0, 'target': [0, 0, 0],
                            'targetOffset': [0, 0, 0], 'targetOrientation': [0, 0, 0, 1],
                            'fovy': 45, 'near': 0.01, 'far': 1000},
        },
        'Plot!velocities': _plot(
            'Joint velocities and the limits a1, a2 [rad/s]', 'velocity', names,
            (p.max_velocity1, p.max_velocity2), 'a', 'rad/s', notes),
        'Plot!efforts': _plot(
            'Joint efforts and the torque limits M1^0, M2^0 [N m]', 'effort', names,
            (p.max_torque1, p.max_torque2), 'M0_', 'N m'),
        'RawMessages!goal': _raw('Goal: id, planned T, time left',
                                 f'{names[MARKERS_TOPIC]}.markers[0].text'),
        'RawMessages!verdict': _raw('Verdict (twolink/verdict)', names[VERDICT_TOPIC]),
        'RawMessages!status': _raw('Status (twolink/status)', names[STATUS_TOPIC]),
        'RawMessages!result': _raw('Result (twolink/result)', names[RESULT_TOPIC]),
    }
    tree = {
        'direction': 'column', 'splitPercentage': 62,
        'first': {'direction': 'row', 'splitPercentage': 50, 'first': '3D!arm',
                  'second': {'direction': 'column', 'splitPercentage': 50,
                             'first': 'Plot!velocities', 'second': 'Plot!efforts'}},
        'second': {'direction': 'row', 'splitPercentage': 25, 'first': 'RawMessages!goal',
                   'second': {'direction': 'row', 'splitPercentage': 34,
                              'first': 'RawMessages!verdict',
                              'second': {'direction': 'row', 'splitPercentage': 50,
                                         'first': 'RawMessages!status',
                                         'second': 'RawMessages!result'}}},
    }
    return {'configById': panels, 'globalVariables': {}, 'userNodes': {},
            'playbackConfig': {'speed': 1}, 'layout': tree}


def layout_json(parameters: Arm, convention: str = 'absolute', namespace: str = '/') -> str:
    """Return the layout as the text of the shipped file (sorted keys, indented)."""
    return json.dumps(layout(parameters, convention, namespace), indent=2,
                      sort_keys=True) + '\n'


def layout_of_file(path: 'str | os.PathLike[str]', namespace: str = '/') -> str:
    """Return the layout text for a ROS 2 parameter file (its arm and joint2_angle)."""
    parameters = load_parameters(path)          # joint2_angle: the file's, else relative
    return layout_json(parameters, parameters.joint2_angle, namespace)


def main(argv: Sequence[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.split('\n\n')[0])
    parser.add_argument('params', help='ROS 2 parameter file of the arm')
    parser.add_argument('-o', '--out', help='output file (default: standard output)')
    parser.add_argument('--namespace', default='/', help='namespace of the nodes')
    args = parser.parse_args(argv)
    text = layout_of_file(args.params, args.namespace)
    write_output(text, args.out)
    return 0


if __name__ == '__main__':
    sys.exit(main())

"""
The parameter tables: pure validation, docs/parameters.md, and every node's start-up and changes.

The pure part runs in milliseconds; the process part starts real nodes and
talks to their parameter services over DDS, as ``ros2 param set`` does.
"""

from importlib.machinery import SourceFileLoader
import os
import re
import time
import types

import pytest
from ros_harness import (BIN, ensure_rclpy, get_parameter, Listener, node_command, NodeProcess,
                         PARAMS, ROOT, set_parameter, set_parameters_atomically)

from twolink_reach_ros.control import node_parameters
from twolink_reach_ros.control.parameter_table import (ARM_ENTRIES, coerce, Entry, positive,
                                                       REQUIRED, Table)
from twolink_reach_ros.core.params import ParameterError

TABLES = node_parameters.TABLES


# -- pure ---------------------------------------------------------------------

@pytest.mark.parametrize('kind, value, expected', [
    ('double', 1, 1.0), ('double', 2.5, 2.5), ('integer', 3, 3), ('integer', 4.0, 4),
    ('bool', True, True), ('string', 'x', 'x'), ('double_array', [1, 2.5], [1.0, 2.5]),
    ('string_array', ['a', 'b'], ['a', 'b'])])
def test_values_of_the_right_type_are_coerced(kind, value, expected):
    result = coerce(kind, 'p', value)
    assert result == expected and type(result) is type(expected)


@pytest.mark.parametrize('kind, value', [
    ('double', 'abc'), ('double', True), ('double', None), ('integer', 1.5),
    ('integer', 'x'), ('bool', 1), ('string', 3), ('double_array', 'ab'),
    ('double_array', [1, 'x']), ('string_array', [1])])
def test_values_of_the_wrong_type_are_refused_naming_the_parameter(kind, value):
    with pytest.raises(ParameterError, match=r'^p\b'):
        coerce(kind, 'p', value)


def arm_values():
    return {'link_length': 1.0, 'link2_mass': 10.0, 'inertia1': 10 / 3, 'inertia2': 10 / 3,
            'max_torque1': 2.0, 'max_torque2': 1.0, 'max_velocity1': 0.3,
            'max_velocity2': 1.7}


@pytest.mark.parametrize('name', sorted(TABLES))
def test_every_table_validates_its_defaults_with_an_arm(name):
    table = TABLES[name]
    settings = table.validate(arm_values())
    assert settings.arm.max_torque1 == 2.0
    for entry in table.entries:
        if entry.default is not REQUIRED:
            assert getattr(settings, entry.name) == entry.default
        # every entry documents itself; numbers carry a unit or are counts
        assert entry.description and entry.description[-1] in '.)'
    with pytest.raises(ParameterError, match='missing parameter'):
        table.validate({})


def test_invalid_values_and_relations_are_named():
    with pytest.raises(ParameterError, match='inertia1 must be a double'):
        node_parameters.SERVER.validate(dict(arm_values(), inertia1='abc'))
    with pytest.raises(ParameterError, match='on_busy must be one of'):
        node_parameters.SERVER.validate(dict(arm_values(), on_busy='later'))
    with pytest.raises(ParameterError, match='close_delay must be finite and >= 0'):
        node_parameters.RECORDER.validate(dict(arm_values(), close_delay=-3.0))

    def ordered(settings):
        if settings.low > settings.high:
            raise ParameterError('low must not exceed high')
    table = Table('t', (Entry('low', 'double', 1.0, 'Low.', '', positive),
                        Entry('high', 'double', 2.0, 'High.', '', positive)), ordered)
    assert table.validate({}).high == 2.0
    with pytest.raises(ParameterError, match='low must not exceed high'):
        table.validate({'low': 3.0})


def test_command_line_values_are_checked_before_rcl_merges_them(tmp_path):
    table = node_parameters.SERVER
    args = ['reach_server', '--ros-args', '--params-file', str(PARAMS)]
    table.check_arguments(args)
    with pytest.raises(ParameterError, match=r'inertia1 must be a double.*-p inertia1:=abc'):
        table.check_arguments(args + ['-p', 'inertia1:=abc'])
    # a -p for another node, or outside --ros-args, is not ours
    table.check_arguments(args + ['-p', 'simulator:inertia1:=abc'])
    table.check_arguments(['reach_server', '-p', 'inertia1:=abc'])
    garbage = tmp_path / 'garbage.yaml'
    garbage.write_bytes(os.urandom(300))
    for path, message in ((tmp_path / 'nope.yaml', 'cannot read parameter file'),
                          (garbage, 'parameter file .* is not')):
        with pytest.raises(ParameterError, match=message):
            table.check_arguments(['reach_server', '--ros-args', '--params-file', str(path)])
    wrong = tmp_path / 'wrong.yaml'
    wrong.write_text('reach_server:\n  ros__parameters:\n    sample_period: fast\n')
    with pytest.raises(ParameterError, match='sample_period must be a double'):
        table.check_arguments(['x', '--ros-args', '--params-file', str(wrong)])


def test_the_docs_show_the_tables_and_schemas_of_the_code():
    loader = SourceFileLoader('update_readme', str(ROOT / 'tools' / 'update-readme'))
    tool = types.ModuleType(loader.name)
    tool.__file__ = loader.path
    loader.exec_module(tool)
    for page in tool.sections():
        text = (ROOT / page).read_text()
        assert tool.render(page, text) == text, f'regenerate {page}: tools/update-readme'
    assert node_parameters.readme_tables() in (ROOT / 'docs' / 'parameters.md').read_text()


def test_arm_entries_are_in_every_table_and_read_only_ones_are_marked():
    for table in TABLES.values():
        assert [e.name for e in table.entries[:len(ARM_ENTRIES)]] == [
            e.name for e in ARM_ENTRIES]
    assert node_parameters.SIMULATOR.entry('initial_positions').read_only
    assert node_parameters.SERVER.entry('joint_names').read_only


# -- processes ----------------------------------------------------------------

def start_and_wait(command, timeout=30):
    node = NodeProcess(command)
    code = node.process.wait(timeout)
    return code, node.output()


@pytest.mark.ros
@pytest.mark.parametrize('executable', sorted(TABLES))
def test_bad_start_up_is_one_line_and_exit_code_2(executable, tmp_path):
    garbage = tmp_path / 'garbage.yaml'
    garbage.write_bytes(os.urandom(300))
    cases = [
        (node_command(executable, 'inertia1:=abc'), 'inertia1 must be a double'),
        (node_command(executable, params_file=tmp_path / 'nope.yaml'),
         'cannot read parameter file'),
        (node_command(executable, params_file=garbage), 'parameter file'),
        (node_command(executable, 'inertia2:=0.0'), 'inertia2 must be finite and positive'),
    ]
    for command, message in cases:
        code, output = start_and_wait(command)
        lines = [line for line in output.splitlines() if line.strip()]
        assert code == 2, output
        assert len(lines) == 1 and message in lines[0], output
        assert 'Traceback' not in output


@pytest.mark.ros
@pytest.mark.parametrize('executable, override, message', [
    ('reach_server', 'max_velocity1:=-1.0', 'max_velocity1 must be finite and positive'),
    ('reach_server', 'on_busy:=later', 'on_busy must be'),
    ('reach_server', "joint_names:=['a']", 'joint_names must list 2 names'),
    ('reach_server', 'outside_domain:=maybe', 'outside_domain must be one of'),
    ('simulator', 'real_time_factor:=-1.0', 'real_time_factor must be finite and >= 0'),
    ('simulator', 'initial_positions:=[0.0]', 'initial_positions'),
    ('recorder', 'close_delay:=abc', 'close_delay must be a double'),
])
def test_invalid_values_stop_the_node_at_start_up(executable, override, message):
    code, output = start_and_wait(node_command(executable, override))
    assert code == 2 and message in output, output


@pytest.mark.ros
def test_changes_are_validated_whole_and_applied_only_when_accepted():
    """The simulator runs at the old speed after a refused atomic set, and logs why."""
    ensure_rclpy()
    server = NodeProcess(node_command('reach_server'))
    simulator = NodeProcess(node_command('simulator', 'real_time_factor:=1.0'))
    listener = Listener('parameters_test')
    try:
        listener.wait_for_system()
        refused = set_parameters_atomically(listener, 'simulator',
                                            {'real_time_factor': 5.0, 'max_torque1': -1.0})
        assert not refused.successful and 'max_torque1' in refused.reason
        assert get_parameter(listener, 'simulator', 'real_time_factor') == 1.0
        for name, value in (('on_busy', 'sometimes'), ('sample_period', -1.0)):
            assert not set_parameter(listener, 'reach_server', name, value).successful
        assert not set_parameter(listener, 'simulator', 'initial_positions',
                                 [1.0, 1.0]).successful
        # a motion of T = 1.2 s takes about that long in wall time (5x would be 0.24 s)
        start = listener.rest_position()
        target = (start[0] + 0.03, start[1] + 0.05)
        listener.send_goal(target, goal_id='after-refused-set')
        assert listener.verdict_of('after-refused-set')['accepted']
        listener.wait_for(lambda: any(s['goal_id'] == 'after-refused-set' and
                                      s['state'] == 'done' for s in listener.statuses),
                          timeout=20, what='done')
        done = next(s for s in listener.statuses
                    if s['goal_id'] == 'after-refused-set' and s['state'] == 'done')
        planned = listener.verdict_of('after-refused-set')['planned_T']
        assert done['wall_duration'] == pytest.approx(planned, rel=0.3)
        # an accepted change is used: integer given for a double
        assert set_parameter(listener, 'simulator', 'real_time_factor', 2).successful
        assert get_parameter(listener, 'simulator', 'real_time_factor') == 2.0
    finally:
        listener.close()
        codes = (server.stop(), simulator.stop())
    logs = server.output() + simulator.output()
    assert codes == (0, 0), logs
    assert re.search(r'parameter change refused .*max_torque1 must be finite', logs)
    assert re.search(r'parameter change refused \(on_busy\): on_busy must be one of', logs)
    assert re.search(r'parameter change refused \(sample_period\)', logs)
    assert 'initial_positions is read-only' in logs


@pytest.mark.ros
def test_resolved_names_are_logged():
    command = [str(BIN / 'reach_server'), '--ros-args', '--params-file', str(PARAMS),
               '-r', 'twolink/goal:=/elsewhere/goals', '-r', '__ns:=/left']
    node = NodeProcess(command)
    try:
        deadline = time.monotonic() + 20
        while 'serving goals' not in node.output() and time.monotonic() < deadline:
            time.sleep(0.1)
    finally:
        node.stop()
    output = node.output()
    assert 'serving goals on /elsewhere/goals' in output, output
    assert '/left/twolink/verdict' in output and '/left/joint_states' in output

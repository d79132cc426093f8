"""
The parameter tables: pure validation, docs/parameters.md, and every node's start-up and changes.

The pure part runs in milliseconds; the process part starts real nodes and
talks to their parameter services over DDS, as ``ros2 param set`` does.
"""

from importlib.machinery import SourceFileLoader
import os
import re
import subprocess
import sys
import time
import types

import pytest
from ros_harness import (BIN, ensure_rclpy, get_parameter, list_parameters, Listener,
                         node_command, NodeProcess, PARAMS, ROOT, set_parameter,
                         set_parameters_atomically)

from twolink_reach_ros.control import node_parameters
from twolink_reach_ros.control.parameter_table import (ARM_ENTRIES, coerce, Entry, positive,
                                                       REQUIRED, Table)
from twolink_reach_ros.core.params import ParameterError, RCL_PARAMETERS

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


@pytest.mark.parametrize('executable', sorted(TABLES))
def test_the_console_scripts_refuse_a_bad_command_line_before_loading_rclpy(executable):
    """The check runs on the tables alone: neither rclpy nor numpy is imported to refuse."""
    code = ('import sys\n'
            'from twolink_reach_ros.ros import start\n'
            'try:\n'
            f'    start.{executable}([{executable!r}, "--ros-args", "-p", "max_torque1:=-1"])\n'
            'except SystemExit as stop:\n'
            '    print(stop.code, sorted({"rclpy", "numpy"} & set(sys.modules)))\n')
    found = subprocess.run([sys.executable, '-c', code], capture_output=True, text=True,
                           timeout=60)
    assert found.stdout.split('\n')[0] == '2 []', found.stdout + found.stderr
    assert found.stderr.strip() == (f'[FATAL] [{executable}]: invalid parameters: max_torque1 '
                                    'must be finite and positive, got -1.0 (from -p '
                                    'max_torque1:=-1)'), found.stderr
    # the same entry points are the installed console scripts
    script = (BIN / executable).read_text()
    assert f'from twolink_reach_ros.ros.start import {executable}' in script


def test_unknown_names_on_the_command_line_are_named_before_rcl_ignores_them(tmp_path):
    table = node_parameters.RECORDER
    args = ['recorder', '--ros-args', '--params-file', str(PARAMS)]
    with pytest.raises(ParameterError, match=r'^unknown parameter joint2_angel \(did you mean '
                                             r'joint2_angle\?\) \(from -p joint2_angel:=x\)$'):
        table.check_arguments(args + ['-p', 'joint2_angel:=x'])
    with pytest.raises(ParameterError, match=r'sample_period \(a parameter of reach_server, '
                                             r'not of recorder\)'):
        table.check_arguments(args + ['-p', 'sample_period:=0.1'])
    # the same name for another node, or rcl's own, is not this node's mistake
    table.check_arguments(args + ['-p', 'reach_server:joint2_angel:=x',
                                  '-p', 'use_sim_time:=true'])
    shared = tmp_path / 'shared.yaml'
    shared.write_text(PARAMS.read_text() + '    sample_period: 0.1\n'
                      'recorder:\n  ros__parameters:\n    output_dir: runs/\n'
                      'simulator:\n  ros__parameters:\n    publish_rat: 10.0\n')
    table.check_arguments(['recorder', '--ros-args', '--params-file', str(shared)])
    # a renamed node reads the sections of its new name, under its own table's names
    renamed = ['recorder', '--ros-args', '--params-file', str(shared), '-r', '__node:=left']
    shared.write_text(shared.read_text() + 'left:\n  ros__parameters:\n    out_dir: runs/\n')
    with pytest.raises(ParameterError, match=r'out_dir \(did you mean output_dir\?\) in '
                                             r'section left of .*shared.yaml'):
        table.check_arguments(renamed, 'left')
    table.check_arguments(renamed)          # as recorder, section left is another node's


def test_missing_parameters_are_asked_for_where_they_were_not_given(tmp_path):
    from twolink_reach_ros.control.parameter_table import missing_advice
    assert '--params-file' in missing_advice(['reach_server', '--ros-args', '-p', 'a:=1'])
    partial = tmp_path / 'partial.yaml'
    advice = missing_advice(['reach_server', '--ros-args', '--params-file', str(partial)])
    assert advice == f'not in {partial} (nor given with -p)'


def test_the_docs_show_the_tables_and_schemas_of_the_code():
    loader = SourceFileLoader('update_readme', str(ROOT / 'tools' / 'update-readme'))
    tool = types.ModuleType(loader.name)
    tool.__file__ = loader.path
    loader.exec_module(tool)
    for page in tool.sections():
        text = (ROOT / page).read_text()
        assert tool.render(page, text) == text, f'regenerate {page}: tools/update-readme'
    assert node_parameters.readme_tables() in (ROOT / 'docs' / 'parameters.md').read_text()
    for name, text in tool.files().items():
        assert (ROOT / name).read_text() == text, f'regenerate {name}: tools/update-readme'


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


#: The kinds of bad start-up every node refuses: (name, the node's arguments, the message).
BAD_START_UPS = ('-p of the wrong type', 'no parameter file', 'garbage file',
                 '-p out of range')
#: make test: each node with one kind, every kind on at least one node (every node runs
#: the same check, ros_common.run before rcl); make test-load: every node with every kind.
BAD_START_UP_CASES = [
    *[pytest.param(name, (kind,), id=f'{name}-{kind}') for name, kind in zip(
        sorted(TABLES), BAD_START_UPS * len(TABLES))],
    *[pytest.param(name, BAD_START_UPS, id=f'{name}-all', marks=pytest.mark.load)
      for name in sorted(TABLES)]]


@pytest.mark.ros
@pytest.mark.parametrize('executable, kinds', BAD_START_UP_CASES)
def test_bad_start_up_is_one_line_and_exit_code_2(executable, kinds, tmp_path):
    garbage = tmp_path / 'garbage.yaml'
    garbage.write_bytes(os.urandom(300))
    cases = {
        '-p of the wrong type': (node_command(executable, 'inertia1:=abc'),
                                 'inertia1 must be a double'),
        'no parameter file': (node_command(executable, params_file=tmp_path / 'nope.yaml'),
                              'cannot read parameter file'),
        'garbage file': (node_command(executable, params_file=garbage), 'parameter file'),
        '-p out of range': (node_command(executable, 'inertia2:=0.0'),
                            'inertia2 must be finite and positive'),
    }
    assert set(cases) == set(BAD_START_UPS)
    assert_refused([cases[kind] for kind in kinds], absent='Traceback')


def assert_refused(cases, absent):
    """Start each (command, message): exit code 2, one line holding the message, no ``absent``."""
    for command, message in cases:
        code, output = start_and_wait(command)
        lines = [line for line in output.splitlines() if line.strip()]
        assert code == 2, output
        assert len(lines) == 1 and message in lines[0], output
        assert absent not in output


@pytest.mark.ros
@pytest.mark.parametrize('executable', sorted(TABLES))
def test_a_misspelt_name_stops_every_node_naming_the_nearest(executable, tmp_path):
    """
    A misspelt key, in a file or a -p, is one line and exit code 2, not a default.

    Every node runs the same check (ros_common.run, before rcl); the file's
    typo is tried on each, the -p and the file without the arm on the server.
    """
    typo = tmp_path / 'typo.yaml'
    typo.write_text(PARAMS.read_text().replace('joint2_angle:', 'joint2_angel:'))
    near = '(did you mean joint2_angle?)'
    cases = [(node_command(executable, params_file=typo), f'joint2_angel {near} in section /**')]
    if executable == 'reach_server':
        partial = tmp_path / 'partial.yaml'
        partial.write_text('/**:\n  ros__parameters:\n    link_length: 1.0\n')
        cases += [
            (node_command(executable, 'joint2_angel:=relative'), f'joint2_angel {near} (from -p'),
            # a file was passed: the line says what it lacks, and does not ask for one
            (node_command(executable, params_file=partial), 'link2_mass, inertia1, inertia2, '
             f'max_torque1, max_torque2, max_velocity1, max_velocity2: not in {partial}'),
        ]
    assert_refused(cases, absent='--params-file')


@pytest.mark.ros
def test_every_node_starts_from_one_file_with_every_node_s_parameters(tmp_path):
    """A key of another node of the package, or rcl's use_sim_time, is no misspelling."""
    import yaml
    values = yaml.safe_load(PARAMS.read_text())['/**']['ros__parameters']
    for table in TABLES.values():
        values.update({e.name: e.default for e in table.entries
                       if e.name not in values and e.default is not REQUIRED})
    values.update(use_sim_time=False, port=0, output_dir=str(tmp_path / 'runs'))
    shared = tmp_path / 'shared.yaml'
    shared.write_text(yaml.safe_dump({'/**': {'ros__parameters': values},
                                      'robot_state_publisher': {'ros__parameters': {
                                          'robot_description': '<robot/>'}}}))
    ensure_rclpy()
    nodes = [NodeProcess(node_command(name, params_file=shared)) for name in sorted(TABLES)]
    listener = Listener('parameter_names_test', joint_states=False)
    try:
        deadline = time.monotonic() + 30
        for node in nodes:      # each logs an INFO line once its parameters are taken
            while ('[INFO]' not in node.output() and node.process.poll() is None
                   and time.monotonic() < deadline):
                time.sleep(0.1)
            assert node.process.poll() is None and '[INFO]' in node.output(), node.output()
        # what the check knows of a node is what it declares, its table's and rcl's
        for name, table in sorted(TABLES.items()):
            assert list_parameters(listener, name) == sorted(
                set(table.names) | set(RCL_PARAMETERS))
    finally:
        listener.close()
        codes = NodeProcess.stop_all(nodes)
    assert codes == [0] * len(nodes), [node.output() for node in nodes]
    assert not any('unknown' in node.output() for node in nodes)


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

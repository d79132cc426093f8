"""Parameters, the scaling (2.6) and ROS 2 parameter files."""

import json
import math

from parameter_sets import CASE_A, CASE_B, SQRT_01
import pytest

from twolink_reach_ros.core.conventions import from_paper
from twolink_reach_ros.core.params import (Arm, load_parameters, ParameterError,
                                           PARAMETERS, read_parameter_file)

GOOD = CASE_A.as_dict()


def test_paper_parameters_give_the_dimensionless_values_4_32():
    # (4.31) -> (4.32): I1 = I2 = 1/3, M1^0 = 2; (4.33) (A): a1 = 1, a2 = 5.4
    assert CASE_A.I1 == pytest.approx(1 / 3) and CASE_A.I2 == pytest.approx(1 / 3)
    assert CASE_A.M == 2.0 and CASE_A.J == pytest.approx(4 / 3)
    assert CASE_A.a1 == pytest.approx(1.0) and CASE_A.a2 == pytest.approx(5.4)
    assert CASE_B.a2 == pytest.approx(0.75)
    assert CASE_A.time_scale == pytest.approx(1 / SQRT_01)


def test_scaling_round_trip():
    p = Arm.from_dimensionless(0.25, 0.6, 1.7, 2.0, 3.0, link_length=0.8,
                               link2_mass=4.0, max_torque2=7.0)
    assert (p.I1, p.I2, p.M, p.a1, p.a2) == pytest.approx((0.25, 0.6, 1.7, 2.0, 3.0))
    for value in (0.0, 1.5, -2.0):
        assert p.time_to_seconds(p.time_to_dimensionless(value)) == pytest.approx(value)
        assert p.velocity_to_physical(p.velocity_to_dimensionless(value)) == \
            pytest.approx(value)
    # (2.6): t' = sqrt(M2^0 / (m2 L^2)) t
    assert p.time_to_dimensionless(1.0) == pytest.approx(math.sqrt(7.0 / (4.0 * 0.64)))
    assert p.torque1_to_physical(p.M) == pytest.approx(p.max_torque1)


@pytest.mark.parametrize('name', sorted(PARAMETERS))
@pytest.mark.parametrize('value', [0.0, -1.0, math.nan, math.inf, 'abc', None, True])
def test_every_parameter_must_be_finite_and_positive(name, value):
    values = dict(GOOD, **{name: value})
    with pytest.raises(ParameterError, match=name):
        Arm(**values)


def test_missing_and_unknown_parameters_are_named():
    values = dict(GOOD)
    del values['inertia2']
    with pytest.raises(ParameterError, match='inertia2'):
        Arm.from_mapping(values)
    with pytest.raises(ParameterError, match='colour'):
        CASE_A.replace(colour=1.0)


def test_parameters_are_immutable_values():
    with pytest.raises(AttributeError):
        CASE_A.link_length = 2.0
    assert CASE_A == Arm(**GOOD) and hash(CASE_A) == hash(Arm(**GOOD))


def test_arms_that_measure_joint_2_differently_are_not_equal(tmp_path):
    """The keywords' default and a file's differ: equality sees it, so no mix-up passes."""
    relative = Arm(**GOOD, joint2_angle='relative')
    assert Arm(**GOOD) != relative and hash(Arm(**GOOD)) != hash(relative)
    assert relative.as_dict() == Arm(**GOOD).as_dict()             # the same physical arm
    path = tmp_path / 'p.yaml'
    lines = ''.join(f'    {k}: {v!r}\n' for k, v in GOOD.items())
    path.write_text('/**:\n  ros__parameters:\n' + lines)
    assert Arm.from_file(path) == relative and Arm.from_file(path) != Arm(**GOOD)
    path.write_text('/**:\n  ros__parameters:\n' + lines + '    joint2_angle: absolute\n')
    assert Arm.from_file(path) == Arm(**GOOD)


def test_ros_parameter_files(tmp_path):
    path = tmp_path / 'p.yaml'
    path.write_text('/**:\n  ros__parameters:\n' +
                    ''.join(f'    {k}: {v!r}\n' for k, v in GOOD.items()) +
                    'reach_server:\n  ros__parameters:\n    max_velocity1: 0.5\n')
    assert load_parameters(path).as_dict() == CASE_A.as_dict()
    assert load_parameters(path) == CASE_A.replace(joint2_angle='relative')  # a file's default
    assert load_parameters(path, 'reach_server').max_velocity1 == 0.5
    assert read_parameter_file(path)['link_length'] == 1.0


@pytest.mark.parametrize('text, message', [
    ('', 'must map'),
    ('a: [1, 2', 'not valid YAML'),
    ('/**:\n  params: {}\n', 'no ros__parameters'),
    ('/**:\n  ros__parameters:\n    link_length: 1.0\n', 'missing parameter'),
])
def test_bad_parameter_files_give_clear_errors(tmp_path, text, message):
    path = tmp_path / 'bad.yaml'
    path.write_text(text)
    with pytest.raises(ParameterError, match=message):
        load_parameters(path)


def test_invalid_value_in_a_parameter_file_is_named(tmp_path):
    path = tmp_path / 'p.yaml'
    values = dict(GOOD, max_torque2=-1.0)
    path.write_text('/**:\n  ros__parameters:\n' +
                    ''.join(f'    {k}: {v!r}\n' for k, v in values.items()))
    with pytest.raises(ParameterError, match='max_torque2 must be finite and positive'):
        load_parameters(path)


def test_unreadable_parameter_file(tmp_path):
    with pytest.raises(ParameterError, match='cannot read'):
        load_parameters(tmp_path / 'missing.yaml')


def test_shipped_presets_are_the_paper_cases():
    from pathlib import Path
    config = Path(__file__).resolve().parents[1] / 'config'
    a = load_parameters(config / 'paper_case_a.yaml')
    b = load_parameters(config / 'paper_case_b.yaml')
    assert (a.I1, a.I2, a.M, a.a1, a.a2) == pytest.approx((1 / 3, 1 / 3, 2.0, 1.0, 5.4))
    assert (b.I1, b.I2, b.M, b.a1, b.a2) == pytest.approx((1 / 3, 1 / 3, 2.0, 1.0, 0.75))
    assert load_parameters(config / 'params.yaml').as_dict() == a.as_dict()


def test_a_parameter_file_s_joint_convention_is_honoured(tmp_path, capsys):
    """The same file and the same numbers are the same target in Python and on the CLI."""
    from pathlib import Path
    from twolink_reach_ros.apps.cli import main
    from twolink_reach_ros.core.planner import plan_goal, plan_stop_answer
    config = Path(__file__).resolve().parents[1] / 'config'
    relative = load_parameters(config / 'params.yaml')           # joint2_angle: relative
    absolute = load_parameters(config / 'paper_case_a.yaml')      # the paper's phi2
    assert (relative.joint2_angle, absolute.joint2_angle) == ('relative', 'absolute')
    # q = (0.8, 0.2) relative is phi = (0.8, 1.0): in R(M*), the relay (not the absolute
    # (0.8, 0.2) outside it, velocity-limited, as load_parameters once made it)
    joint = plan_goal(relative, (0.0, 0.0), (0.8, 0.2)).record()
    paper = plan_goal(absolute, (0.0, 0.0), (0.8, 1.0)).record()
    assert joint.plan == paper.plan == 'relay' and joint.T == paper.T
    assert joint.segments == paper.segments and joint.region == paper.region
    assert (joint.joint2_angle, joint.target) == ('relative', [0.8, 0.2])
    assert main(['plan', '--params', str(config / 'params.yaml'), '0.8', '0.2']) == 0
    assert json.loads(capsys.readouterr().out) == joint.to_dict()
    # from a moving start and the stop: velocities convert too
    moving = plan_goal(relative, (0.1, 0.2), (0.8, 0.2), start_velocity=(0.1, -0.05))
    same = plan_goal(absolute, (0.1, 0.3), (0.8, 1.0), start_velocity=(0.1, 0.05))
    assert moving.record().time_optimal_T == same.record().time_optimal_T
    stop = plan_stop_answer(relative, (0.1, 0.2), (0.1, -0.05)).record()
    assert stop.target == pytest.approx(list(from_paper(
        plan_stop_answer(absolute, (0.1, 0.3), (0.1, 0.05)).record().target, 'relative')))
    # a file without joint2_angle is relative, as the nodes read it; a bad one is named
    path = tmp_path / 'p.yaml'
    path.write_text('/**:\n  ros__parameters:\n' +
                    ''.join(f'    {k}: {v!r}\n' for k, v in GOOD.items()))
    assert load_parameters(path).joint2_angle == 'relative'
    path.write_text(path.read_text() + '    joint2_angle: sideways\n')
    with pytest.raises(ParameterError, match='joint2_angle must be one of'):
        load_parameters(path)
    # the keyword form is the paper's; equality sees how joint 2 is measured
    assert Arm(**GOOD).joint2_angle == 'absolute' and relative != absolute
    assert relative.as_dict() == absolute.as_dict()


# -- keys that no node reads --------------------------------------------------

def parameter_file(tmp_path, sections):
    """Write {section: {name: value}} as a ROS 2 parameter file; return its path."""
    import yaml
    path = tmp_path / 'arm.yaml'
    path.write_text(yaml.safe_dump({key: {'ros__parameters': values}
                                    for key, values in sections.items()}, sort_keys=False))
    return path


@pytest.mark.parametrize('typo, meant', [
    ('joint2_angel', 'joint2_angle'), ('max_velocity_1', 'max_velocity1'),
    ('Inertia2', 'inertia2'), ('sample_perod', 'sample_period'),
    ('use_sim_tme', 'use_sim_time')])
def test_a_misspelt_key_is_an_error_naming_the_nearest_known_one(tmp_path, typo, meant):
    """The API refuses the file (ValueError) instead of planning in the other convention."""
    import twolink_reach_ros as tr
    values = dict(GOOD, joint2_angle='absolute')
    values[typo] = values.pop(meant, 1.0)
    path = parameter_file(tmp_path, {'/**': values})
    for read in (tr.Arm.from_file, load_parameters, read_parameter_file):
        with pytest.raises(ValueError, match=rf'unknown parameter {typo} \(did you mean '
                                             rf'{meant}\?\) in section /\*\* of '):
            read(path)


def test_every_node_s_parameters_and_rcl_s_are_known_in_a_shared_section(tmp_path):
    """One file serves every node: a key another node of the package declares is no typo."""
    from twolink_reach_ros.control.node_parameters import TABLES
    shared = dict(GOOD)
    for table in TABLES.values():
        shared.update({e.name: e.default for e in table.entries if e.name not in GOOD})
    shared.update(use_sim_time=False, start_type_description_service=True)
    path = parameter_file(tmp_path, {'/**': shared})
    assert tr_arm(path) == CASE_A.replace(joint2_angle=shared['joint2_angle'])
    assert read_parameter_file(path)['publish_rate'] == shared['publish_rate']


def tr_arm(path, node_name=None):
    import twolink_reach_ros as tr
    return tr.Arm.from_file(path, node_name)


def test_a_node_s_own_section_holds_only_its_own_parameters(tmp_path):
    good = {'/**': GOOD, 'simulator': {'publish_rate': 50.0},
            '/left/reach_server': {'sample_period': 0.01},
            'robot_state_publisher': {'robot_description': '<robot/>'}}   # not ours: its own
    as_in_a_file = CASE_A.replace(joint2_angle='relative')          # a file's default
    assert tr_arm(parameter_file(tmp_path, good)) == as_in_a_file
    assert tr_arm(parameter_file(tmp_path, good), 'simulator') == as_in_a_file
    wrong = dict(good, reach_server={'publish_rate': 50.0, 'colour': 'red'})
    with pytest.raises(ValueError, match=r'unknown parameters publish_rate \(a parameter of '
                                         r'simulator, not of reach_server\), colour '
                                         r'\(reach_server has no such parameter\) in section '
                                         r'reach_server of '):
        tr_arm(parameter_file(tmp_path, wrong))
    # a node reading the file checks the sections that reach it, under its own names
    assert read_parameter_file(parameter_file(tmp_path, wrong), 'simulator')
    with pytest.raises(ParameterError, match='colour'):
        read_parameter_file(parameter_file(tmp_path, wrong), 'reach_server')
    renamed = {'/**': GOOD, 'left_server': {'publish_rate': 50.0}}
    with pytest.raises(ParameterError, match=r'publish_rate \(a parameter of simulator, not '
                                             r'of left_server\)'):
        read_parameter_file(parameter_file(tmp_path, renamed), 'left_server',
                            own=list(GOOD) + ['sample_period'])


def test_nested_keys_are_the_dotted_names_rcl_makes_of_them(tmp_path):
    nested = dict(GOOD, qos_overrides={'/twolink/verdict': {'publisher': {'depth': 5}}})
    with pytest.raises(ParameterError, match=r'qos_overrides\./twolink/verdict\.publisher'
                                             r'\.depth \(no node of twolink_reach_ros'):
        load_parameters(parameter_file(tmp_path, {'/**': nested}))


def test_the_names_of_the_core_are_those_of_the_nodes_tables():
    """core/parameter_names.py is generated from the tables (tools/update-readme)."""
    from twolink_reach_ros.control.node_parameters import TABLES
    from twolink_reach_ros.core.parameter_names import NODE_PARAMETERS
    assert NODE_PARAMETERS == {table.node: tuple(table.names) for table in TABLES.values()}

"""Parameters, the scaling (2.6) and ROS 2 parameter files."""

import json
import math

from parameter_sets import CASE_A, CASE_B, SQRT_01
import pytest

from twolink_reach_ros.core.conventions import from_paper
from twolink_reach_ros.core.params import (ArmParameters, load_parameters, ParameterError,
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
    p = ArmParameters.from_dimensionless(0.25, 0.6, 1.7, 2.0, 3.0, link_length=0.8,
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
        ArmParameters(**values)


def test_missing_and_unknown_parameters_are_named():
    values = dict(GOOD)
    del values['inertia2']
    with pytest.raises(ParameterError, match='inertia2'):
        ArmParameters.from_mapping(values)
    with pytest.raises(ParameterError, match='colour'):
        CASE_A.replace(colour=1.0)


def test_parameters_are_immutable_values():
    with pytest.raises(AttributeError):
        CASE_A.link_length = 2.0
    assert CASE_A == ArmParameters(**GOOD) and hash(CASE_A) == hash(ArmParameters(**GOOD))


def test_ros_parameter_files(tmp_path):
    path = tmp_path / 'p.yaml'
    path.write_text('/**:\n  ros__parameters:\n' +
                    ''.join(f'    {k}: {v!r}\n' for k, v in GOOD.items()) +
                    'reach_server:\n  ros__parameters:\n    max_velocity1: 0.5\n')
    assert load_parameters(path) == CASE_A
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
    assert load_parameters(config / 'params.yaml') == a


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
    # the keyword form is the paper's, and equality is the arm's, however it is written
    assert ArmParameters(**GOOD).joint2_angle == 'absolute' and relative == absolute

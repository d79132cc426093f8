"""
The Python API of ``import twolink_reach_ros``: what it exports, what it costs, what it means.

Its answers are checked against the core's own path in the paper's angles
(an arm whose file says joint2_angle: absolute), so a convention mistake in
the API cannot hide behind its own numbers.
"""

import inspect
import json
import math
from pathlib import Path
import subprocess
import sys

import numpy as np
from parameter_sets import CASE_A
import pytest

import twolink_reach_ros as tr
from twolink_reach_ros.core.conventions import from_paper
from twolink_reach_ros.core.domain import verdict

ROOT = Path(__file__).resolve().parents[1]
RELATIVE = ROOT / 'config' / 'params.yaml'          # the paper's arm, joint2_angle relative
ABSOLUTE = ROOT / 'config' / 'paper_case_a.yaml'    # the same arm in the paper's angles


def _modules_after(statement):
    """Return the modules of the package (and numpy's presence) after ``statement``."""
    code = (f'import sys; {statement}; print(sorted(m for m in sys.modules '
            "if m.startswith('twolink') or m == 'numpy'))")
    done = subprocess.run([sys.executable, '-c', code], capture_output=True, text=True,
                          timeout=60, check=True)
    return set(json.loads(done.stdout.replace("'", '"')))


def test_the_package_exports_a_small_api_and_imports_it_only_when_used():
    assert tr.__all__ == ['Arm', 'Motion', 'Plan', 'plan', 'stop']
    assert set(tr.__all__) <= set(dir(tr))
    assert _modules_after('import twolink_reach_ros') == {'twolink_reach_ros'}
    # a node's start-up does not pay for the API
    assert 'twolink_reach_ros.core.api' not in _modules_after(
        'import twolink_reach_ros.ros.recorder')
    assert 'twolink_reach_ros.core.api' in _modules_after(
        'from twolink_reach_ros import *; plan')
    with pytest.raises(AttributeError, match='no attribute'):
        tr.planner
    assert (ROOT / 'twolink_reach_ros' / 'py.typed').is_file()


def test_every_public_function_says_its_types():
    from twolink_reach_ros.core import api
    for function in (api.plan, api.stop, api.in_joint_angles, tr.Arm.from_file,
                     *(getattr(tr.Plan, name).fget for name in (
                         'kind', 'reachable', 'T', 'time_optimal_T', 'planned_T', 'start',
                         'target')),
                     tr.Plan.state, tr.Plan.torques, tr.Plan.joint_trajectory,
                     tr.Plan.to_json):
        signature = inspect.signature(function)
        assert signature.return_annotation is not inspect.Signature.empty, function
        assert function.__doc__, function
        for name, parameter in signature.parameters.items():
            if name not in ('self', 'cls'):
                assert parameter.annotation is not inspect.Parameter.empty, (function, name)


def test_the_file_s_joint2_angle_is_the_convention_of_the_numbers():
    relative, absolute = tr.Arm.from_file(RELATIVE), tr.Arm.from_file(ABSOLUTE)
    assert (relative.joint2_angle, absolute.joint2_angle) == ('relative', 'absolute')
    # q = (0.8, 0.2) relative is phi = (0.8, 1.0): in Phi1, in R(M*), the paper's relay
    joint = tr.plan(relative, (0.8, 0.2))
    paper = tr.plan(absolute, (0.8, 1.0))
    expected = verdict(CASE_A, (0.0, 0.0), (0.8, 1.0))     # the core, in phi
    assert expected.reachable and joint.kind == paper.kind == 'relay' and joint.reachable
    assert joint.T == paper.T == expected.plan.T == joint.time_optimal_T == joint.planned_T
    assert joint.target == (0.8, 0.2) and joint.record.joint2_angle == 'relative'
    # the motion in the joint angles, exact at any instant: phi2 - phi1 of the paper's
    times = np.linspace(-0.5, joint.planned_T + 0.5, 57)
    for t in times:
        q, dq, ddq = joint.state(t)
        phi, dphi, ddphi = paper.state(t)
        for ours, theirs in ((q, phi), (dq, dphi), (ddq, ddphi)):
            assert ours == pytest.approx(from_paper(theirs, 'relative'), abs=1e-12)
    q, dq, _ = joint.state(joint.planned_T)
    assert q == pytest.approx((0.8, 0.2), abs=1e-12) and dq == (0.0, 0.0)
    positions, velocities, _ = joint.motion.sample(times)
    assert np.allclose(positions[:, 1], [joint.state(t)[0][1] for t in times], atol=1e-12)
    assert json.loads(joint.to_json()) == joint.record.to_dict()


def test_outside_the_domain_from_a_moving_start_and_the_stop():
    arm = tr.Arm(**CASE_A.as_dict())                  # keywords: the paper's angles
    assert arm.joint2_angle == 'absolute' and arm == CASE_A
    outside = tr.plan(arm, (2.0, -2.0))
    assert outside.kind == 'velocity_limited' and outside.reachable is False
    assert outside.time_optimal_T > outside.T
    peak = np.abs(outside.motion.sample(np.linspace(0, outside.planned_T, 2001))[1]).max(axis=0)
    assert peak[0] <= arm.max_velocity1 * (1 + 1e-9) and peak[1] <= arm.max_velocity2 * (1 + 1e-9)
    moving = tr.plan(arm, (0.5, 0.3), start=(0.1, 0.0), start_velocity=(0.1, -0.2))
    assert moving.kind == 'moving_start' and moving.reachable is None
    assert moving.state(0.0)[1] == pytest.approx((0.1, -0.2)) and moving.start == (0.1, 0.0)
    halt = tr.stop(arm, (0.2, 0.1), (0.1, -0.2))
    assert halt.kind == 'stop' and halt.state(halt.planned_T)[0] == pytest.approx(halt.target)
    assert halt.state(halt.planned_T)[1] == (0.0, 0.0)
    with pytest.raises(ValueError, match='beyond the limit'):
        tr.stop(arm, (0.0, 0.0), (5.0, 0.0))
    with pytest.raises(ValueError, match='finite'):
        tr.plan(arm, (float('nan'), 0.0))


def test_state_names_t_when_it_is_not_a_time():
    arm = tr.Arm.from_file(ABSOLUTE)
    for plan in (tr.plan(arm, (0.8, 1.0)), tr.plan(arm, (0.0, 0.0))):     # and T = 0
        for bad, error in ((math.nan, ValueError), ('1.0', TypeError), (None, TypeError),
                           (1j, TypeError)):
            for state in (plan.state, plan.motion.state):
                with pytest.raises(error, match=r'^t must be .*' + repr(bad)[:3]):
                    state(bad)
        # the infinities are before the start and after the end, as documented
        assert plan.state(-math.inf) == (plan.start, (0.0, 0.0), (0.0, 0.0))
        assert plan.state(math.inf) == (plan.target, (0.0, 0.0), (0.0, 0.0))

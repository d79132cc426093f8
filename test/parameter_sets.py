"""Parameter sets of the tests: the paper's two cases and two more, one with M1^0 < M2^0."""

import math

import numpy as np

from twolink_reach_ros.core.domain import boundary
from twolink_reach_ros.core.params import Arm

SQRT_01 = math.sqrt(0.1)

#: The paper's arm (4.31) with the limits (4.33) (A) and (B) in rad/s.
CASE_A = Arm(link_length=1.0, link2_mass=10.0, inertia1=10 / 3, inertia2=10 / 3,
             max_torque1=2.0, max_torque2=1.0,
             max_velocity1=1.0 * SQRT_01, max_velocity2=5.4 * SQRT_01)
CASE_B = CASE_A.replace(max_velocity2=0.75 * SQRT_01)
#: An unrelated arm with M1^0 > M2^0.
HEAVY = Arm(link_length=0.7, link2_mass=3.5, inertia1=1.9, inertia2=0.4,
            max_torque1=35.0, max_torque2=9.0,
            max_velocity1=2.5, max_velocity2=4.0)
#: M1^0 < M2^0, where the closed forms of section 4 do not apply.
WEAK_DRIVE1 = Arm(link_length=0.5, link2_mass=2.0, inertia1=0.3, inertia2=0.2,
                  max_torque1=4.0, max_torque2=6.0,
                  max_velocity1=3.0, max_velocity2=5.0)

ALL = {'case_a': CASE_A, 'case_b': CASE_B, 'heavy': HEAVY, 'weak_drive1': WEAK_DRIVE1}
CLOSED_FORM = {name: p for name, p in ALL.items() if p.M > 1.0}


def domain_box(parameters):
    """Half-widths (rad) of a box around R(M*), half again as large as its extent."""
    _, points, _, _ = boundary(parameters, 720)
    return 1.5 * np.abs(points).max(axis=0)


def random_targets(parameters, count, seed):
    """Uniform random targets (rad) in domain_box, as two arrays."""
    rng = np.random.default_rng(seed)
    box = domain_box(parameters)
    return rng.uniform(-box[0], box[0], count), rng.uniform(-box[1], box[1], count)

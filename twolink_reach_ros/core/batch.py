"""
Many goals at once: T_v for arrays of targets, and the maps of the domain pictures (no ROS).

:func:`planner_times` gives the minimum time T_v under the torque and the
velocity limits (:mod:`velocity_limited`) for every row of arrays of
starts and targets at rest: minimum_time's compiled solve row by row,
without building the path, hence plan_velocity_limited's T to the last bit.
``plan --batch --format csv`` prints it (so that its numbers are those of
the JSON lines), and the maps of the domain pictures are drawn from it:
:func:`attainable_boundary` (where T_v = T*) and :func:`time_ratio_grid`
(T_v / T*). The relay's verdicts of arrays of targets are
domain.batch_verdict's.

Angles in rad, times in s at this module's boundary.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import TYPE_CHECKING

import numpy as np
import numpy.typing as npt

from twolink_reach_ros.core import tolerances
from twolink_reach_ros.core.domain import batch_verdict, boundary
from twolink_reach_ros.core.minimum_time import rest_minimum_times
from twolink_reach_ros.core.relay import decoupled_squares
from twolink_reach_ros.core.velocity_limited import plan_velocity_limited

if TYPE_CHECKING:
    from twolink_reach_ros.core.params import Arm

#: Codes of ``VelocityLimitedTimes.critical``: what limits the time of each row.
CRITICAL_NAMES = ('psi', 'phi2', 'phi1', 'arc')
PSI, PHI2, PHI1, ARC = range(4)

#: minimum_time's names of what binds as codes (no motion: psi)
_CRITICAL_CODES = {'psi': PSI, 'phi2': PHI2, 'phi1': PHI1, 'arc': ARC, 'rest': PSI}


@dataclass
class VelocityLimitedTimes:
    """
    T_v of n targets, as arrays.

    ``T`` (s), ``T_star`` (s, the relay's T*), ``min_time_attainable``
    (T_v = T* within tolerances.ATTAINABLE) and ``critical`` (codes of
    CRITICAL_NAMES: the binding face psi, phi2, phi1 or the arc).
    """

    T: npt.NDArray[np.float64]
    T_star: npt.NDArray[np.float64]
    min_time_attainable: npt.NDArray[np.bool_]
    critical: npt.NDArray[np.int8]


def planner_times(parameters: Arm, start1: npt.ArrayLike, start2: npt.ArrayLike,
                  target1: npt.ArrayLike, target2: npt.ArrayLike) -> VelocityLimitedTimes:
    """
    T_v for arrays of starts and targets at rest (rad, finite), as the planner gives it.

    Returns VelocityLimitedTimes whose ``T`` and ``min_time_attainable`` are
    ``plan_velocity_limited(...).T`` and ``.min_time_attainable`` of every
    row to the last bit: row by row, minimum_time's compiled solve without
    its path (the minimum time is the same number as the plan's duration).
    Where that time is T* to rounding (tolerances.SEGMENT) but not T*
    itself and one of the two relays keeps the velocity limits, the planner
    may take the relay instead (T* is its duration), a choice that needs
    the whole plan: those rows are planned.
    """
    p = parameters
    s1, s2, g1, g2 = (np.asarray(a, dtype=float).ravel()
                      for a in (start1, start2, target1, target2))
    d1 = g1 - s1                                   # as plan_velocity_limited, row by row
    d2 = g2 - s2
    psi, s_psi, s_2 = decoupled_squares(p, d1, d2)
    t_star = 2.0 * np.sqrt(np.maximum(s_psi, s_2))     # (3.3), (3.6)
    dz = p.I2 * d2
    m, b, c = p.M, p.I2 * p.a2, p.J * p.a1
    solved, names = rest_minimum_times(m, b, c, psi.tolist(), dz.tolist())
    times = np.array(solved, dtype=float)
    critical = np.array([_CRITICAL_CODES[name] for name in names], dtype=np.int8)
    tau = p.time_scale
    T = times * tau
    T_star = t_star * tau
    near = np.flatnonzero((np.abs(times - t_star) <= tolerances.SEGMENT * t_star)
                          & (T != T_star))
    if near.size:
        # the planner takes the relay only where one of its two keeps the velocity limits
        # (batch_verdict's verdicts are domain.verdict's to the bit): those rows are planned
        keeps = np.zeros(near.size, dtype=bool)
        for gamma in (0, 1):
            keeps |= batch_verdict(p, g1[near], g2[near], s1[near], s2[near], gamma).reachable
        for i in near[keeps].tolist():
            T[i] = plan_velocity_limited(p, (s1[i], s2[i]), (g1[i], g2[i])).T
    attainable = np.abs(T - T_star) <= tolerances.ATTAINABLE * T_star
    return VelocityLimitedTimes(T=T, T_star=T_star, min_time_attainable=attainable,
                                critical=critical)


# ---------------------------------------------------------------------------
# The maps of the domain pictures.

def attainable_boundary(parameters: Arm, count: int = 144, iterations: int = 40
                        ) -> tuple[npt.NDArray[np.float64], npt.NDArray[np.float64]]:
    """
    Boundary of the set where T* is attainable within the velocity limits (rad).

    The problem is homogeneous: scaling a motion's time by sqrt(s) moves it
    to s times the target with velocities times sqrt(s), torques unchanged.
    So the set is star-shaped around the start and contains R(M*); its
    radius in each of ``count`` directions (domain.boundary's) is found by
    bisection on the planner's ``min_time_attainable``, every ray at once.
    Returns the angles and the points (count x 2).
    """
    angles, inner, _, _ = boundary(parameters, count)
    direction = np.column_stack([np.cos(angles), np.sin(angles)])
    zeros = np.zeros(len(angles))

    def attainable(radius: npt.NDArray[np.float64]) -> npt.NDArray[np.bool_]:
        target = radius[:, None] * direction
        return planner_times(parameters, zeros, zeros, target[:, 0],
                             target[:, 1]).min_time_attainable
    low = np.hypot(inner[:, 0], inner[:, 1])       # R(M*) lies inside
    high = 2.0 * low
    grow = attainable(high)
    while grow.any():
        low = np.where(grow, high, low)
        high = np.where(grow, 2.0 * high, high)
        grow &= attainable(high)
    for _ in range(iterations):
        middle = 0.5 * (low + high)
        inside = attainable(middle)
        low = np.where(inside, middle, low)
        high = np.where(inside, high, middle)
    return angles, low[:, None] * direction


def time_ratio_grid(parameters: Arm, xs: npt.ArrayLike, ys: npt.ArrayLike
                    ) -> npt.NDArray[np.float64]:
    """T_v / T* on the grid ``xs`` x ``ys`` of displacements (rad); 1 at the origin."""
    x, y = np.meshgrid(np.asarray(xs, dtype=float), np.asarray(ys, dtype=float))
    zeros = np.zeros(x.size)
    times = planner_times(parameters, zeros, zeros, x.ravel(), y.ravel())
    with np.errstate(invalid='ignore', divide='ignore'):
        ratio = times.T / times.T_star
    ratio = np.where(times.T_star > 0.0, ratio, 1.0)
    return np.asarray(ratio.reshape(x.shape), dtype=np.float64)

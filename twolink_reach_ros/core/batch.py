"""
Many goals at once: the verdict and the minimum time T_v for arrays of targets (pure: no ROS).

What the command line's ``plan --batch`` computes for every row, with numpy
instead of one Python call per target:

- :func:`relay_batch`: the paper's relay plan of section 3 for arrays of
  starts and targets at rest, with its verdict (is the target in R(M*)?).
  It repeats :func:`relay.plan_relay` and :func:`motion.integrate`
  operation by operation, so every number (switching times, torques,
  segment boundaries, peak velocities, hence the verdict itself) is the
  single-target path's to the last bit; the tests compare them.
- :func:`planner_times`: T_v, the minimum time under the torque and the
  velocity limits (:mod:`velocity_limited`), row by row from the one
  scalar planner (minimum_time's compiled solve, without building the
  path), hence plan_velocity_limited's to the last bit: what ``plan
  --batch --format csv`` prints, so that its numbers are those of the JSON
  lines. The maps of the domain pictures are drawn from it
  (:func:`attainable_boundary`, :func:`time_ratio_grid`).

Inside R(M*) the relay keeps the velocity limits and nothing is faster than
T*, so T_v = T exactly there and nothing else is computed.

Angles in rad, times in s and velocities in rad/s at this module's boundary.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import TYPE_CHECKING

import numpy as np
import numpy.typing as npt

from twolink_reach_ros.core import tolerances
from twolink_reach_ros.core.domain import boundary
from twolink_reach_ros.core.minimum_time import rest_minimum_times
from twolink_reach_ros.core.relay import decoupled_squares, region_codes
from twolink_reach_ros.core.velocity_limited import plan_velocity_limited

if TYPE_CHECKING:
    from twolink_reach_ros.core.params import ArmParameters

#: Codes of ``VelocityLimitedTimes.critical``: what limits the time of each row.
CRITICAL_NAMES = ('psi', 'phi2', 'phi1', 'arc')
PSI, PHI2, PHI1, ARC = range(4)

#: minimum_time's names of what binds as codes (no motion: psi)
_CRITICAL_CODES = {'psi': PSI, 'phi2': PHI2, 'phi1': PHI1, 'arc': ARC, 'rest': PSI}


# ---------------------------------------------------------------------------
# The relay of section 3, vectorised and bit-identical to relay.plan_relay.

@dataclass
class RelayBatch:
    """
    Relay plans and verdicts of n targets at rest: every field is a numpy array.

    ``region`` (0 Phi0, 1 Phi1, 2 Phi2, as relay.REGION_NAMES), ``alpha``,
    ``k`` (-1 outside Phi0), ``T`` (s), ``peak_velocity1``,
    ``peak_velocity2`` (rad/s), ``violated1``, ``violated2``, ``reachable``
    (bool); and for :meth:`plan_fields` the dimensionless switching times
    ``t0``, ``t1``, ``t2``, the duration ``T_dimensionless`` and the torque
    signs ``m1`` (sign(psi) M) and ``sign2`` (sign(phi2)).
    """

    parameters: object
    gamma: int
    region: np.ndarray
    alpha: np.ndarray
    k: np.ndarray
    T: np.ndarray
    peak_velocity1: np.ndarray
    peak_velocity2: np.ndarray
    violated1: np.ndarray
    violated2: np.ndarray
    reachable: np.ndarray
    t0: np.ndarray
    t1: np.ndarray
    t2: np.ndarray
    T_dimensionless: np.ndarray
    m1: np.ndarray
    sign2: np.ndarray

    def plan_fields(self, i):
        """
        Return (switching_times, torques, segments) of row ``i`` as the record has them.

        ``switching_times`` and ``torques`` as RelayPlan's (lists, s and N m),
        ``segments`` as Motion.segments() of the relay; the arithmetic is
        plan_relay's and integrate's.
        """
        p = self.parameters
        tau, unit = p.time_scale, p.max_torque2
        region = self.region[i]
        t0, T = float(self.t0[i]), float(self.T_dimensionless[i])
        if T == 0.0:
            return {'M1': [], 'M2': []}, {'M1': [0.0], 'M2': [0.0]}, []
        g = 1.0 if self.gamma == 0 else -1.0
        m1, s2 = float(self.m1[i]), float(self.sign2[i])
        if region == 0:
            switching = {'M1': [t0 * tau], 'M2': [t0 * tau]}
            values = {'M1': [m1 * unit, -m1 * unit], 'M2': [s2 * unit, -s2 * unit]}
            bounds = (0.0, t0, T)
            controls = ((m1, s2), (-m1, -s2))
        else:
            t1, t2 = float(self.t1[i]), float(self.t2[i])
            bounds = (0.0, t1, t0, t2, T)
            if region == 1:
                switching = {'M1': [t0 * tau], 'M2': [t1 * tau, t2 * tau]}
                values = {'M1': [m1 * unit, -m1 * unit], 'M2': [g * unit, -g * unit, g * unit]}
                controls = ((m1, g), (m1, -g), (-m1, -g), (-m1, g))
            else:
                gm = g * p.M
                switching = {'M1': [t1 * tau, t2 * tau], 'M2': [t0 * tau]}
                values = {'M1': [gm * unit, -gm * unit, gm * unit], 'M2': [s2 * unit, -s2 * unit]}
                controls = ((gm, s2), (-gm, s2), (-gm, -s2), (gm, -s2))
        segments = []
        start = 0.0
        for j, (c1, c2) in enumerate(controls):
            if bounds[j + 1] - bounds[j] <= 0.0:
                continue                            # integrate drops empty segments
            segments.append([start, c1 * unit, c2 * unit])
            start = bounds[j + 1] * tau
        return switching, values, segments


def relay_batch(parameters, start1, start2, target1, target2, gamma=0):
    """
    Plan the relay of section 3 for arrays (rad, finite, at rest); see RelayBatch.

    The arithmetic is that of relay.plan_relay and motion.integrate, in the
    same order, so the results equal theirs exactly.
    """
    p = parameters
    I2, M = p.I2, p.M
    d1 = np.asarray(target1, dtype=float) - np.asarray(start1, dtype=float)
    d2 = np.asarray(target2, dtype=float) - np.asarray(start2, dtype=float)
    psi = p.J * d1 + p.I2 * d2                             # relay.decoupled_squares
    s_psi = np.abs(psi) / p.M
    s_2 = p.I2 * np.abs(d2)
    sign_psi = np.where(psi >= 0.0, 1.0, -1.0)
    sign_2 = np.where(d2 >= 0.0, 1.0, -1.0)
    g = 1.0 if gamma == 0 else -1.0
    scale = np.maximum(s_psi, s_2)
    rest = scale == 0.0
    t0 = np.sqrt(scale)
    T = 2.0 * t0
    region = region_codes(s_psi, s_2)
    phi0, phi1, phi2 = region == 0, region == 1, region == 2
    with np.errstate(divide='ignore', invalid='ignore'):
        t1 = np.where(phi1, g * I2 * d2 / T + 0.5 * t0,           # (3.4)
                      g * psi / (M * T) + 0.5 * t0)               # (3.7)
    t2 = t1 + t0
    alpha = np.where(phi2, d2 <= 0.0, psi <= 0.0).astype(np.int8)
    alpha[rest] = 0
    k = np.where(phi0, sign_psi != sign_2, -1).astype(np.int8)
    k[rest] = 0
    m1 = sign_psi * M
    gm = g * M
    # motion.integrate on the boundaries 0, t1, t0, t2, T (on Phi0: 0, t0, t0, T, T)
    bounds = (np.zeros_like(t0), np.where(phi0, t0, t1), t0, np.where(phi0, T, t2), T)
    tau = p.time_scale
    inv_J, inv_I2 = 1.0 / p.J, 1.0 / p.I2
    v1 = np.zeros_like(t0)
    v2 = np.zeros_like(t0)
    w1 = np.zeros_like(t0)
    w2 = np.zeros_like(t0)
    lengths = [bounds[i + 1] - bounds[i] for i in range(4)]
    kept = [h > 0.0 for h in lengths]
    later = [kept[1] | kept[2] | kept[3], kept[2] | kept[3], kept[3], None]
    for i, (early, alternating) in enumerate(((1.0, 1.0), (1.0, -1.0), (-1.0, -1.0),
                                              (-1.0, 1.0))):
        c1 = np.where(phi2, gm * alternating, m1 * early)
        c2 = np.where(phi1, g * alternating, sign_2 * early)
        h = lengths[i]
        v1 = np.where(kept[i], v1 + (c1 - c2) * inv_J * h, v1)
        v2 = np.where(kept[i], v2 + c2 * inv_I2 * h, v2)
        if i < 3:
            # the velocity after the last segment is set to rest exactly
            counts = kept[i] & later[i]
            w1 = np.where(counts, np.maximum(w1, np.abs(v1 / tau)), w1)
            w2 = np.where(counts, np.maximum(w2, np.abs(v2 / tau)), w2)
    slack = 1.0 + tolerances.VELOCITY                      # domain.violated_limits
    violated1 = w1 > p.max_velocity1 * slack
    violated2 = w2 > p.max_velocity2 * slack
    return RelayBatch(parameters=p, gamma=gamma, region=region, alpha=alpha, k=k,
                      T=np.where(rest, 0.0, T * tau), peak_velocity1=w1, peak_velocity2=w2,
                      violated1=violated1, violated2=violated2,
                      reachable=~(violated1 | violated2), t0=t0, t1=t1, t2=t2,
                      T_dimensionless=T, m1=m1, sign2=sign_2)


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


def planner_times(parameters: ArmParameters, start1: npt.ArrayLike, start2: npt.ArrayLike,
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
        # (relay_batch's verdicts are plan_relay's to the bit): those rows are planned
        keeps = np.zeros(near.size, dtype=bool)
        for gamma in (0, 1):
            keeps |= relay_batch(p, s1[near], s2[near], g1[near], g2[near], gamma).reachable
        for i in near[keeps].tolist():
            T[i] = plan_velocity_limited(p, (s1[i], s2[i]), (g1[i], g2[i])).T
    attainable = np.abs(T - T_star) <= tolerances.ATTAINABLE * T_star
    return VelocityLimitedTimes(T=T, T_star=T_star, min_time_attainable=attainable,
                                critical=critical)


# ---------------------------------------------------------------------------
# The maps of the domain pictures.

def attainable_boundary(parameters: ArmParameters, count: int = 144, iterations: int = 40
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


def time_ratio_grid(parameters: ArmParameters, xs: npt.ArrayLike, ys: npt.ArrayLike
                    ) -> npt.NDArray[np.float64]:
    """T_v / T* on the grid ``xs`` x ``ys`` of displacements (rad); 1 at the origin."""
    x, y = np.meshgrid(np.asarray(xs, dtype=float), np.asarray(ys, dtype=float))
    zeros = np.zeros(x.size)
    times = planner_times(parameters, zeros, zeros, x.ravel(), y.ravel())
    with np.errstate(invalid='ignore', divide='ignore'):
        ratio = times.T / times.T_star
    ratio = np.where(times.T_star > 0.0, ratio, 1.0)
    return np.asarray(ratio.reshape(x.shape), dtype=np.float64)

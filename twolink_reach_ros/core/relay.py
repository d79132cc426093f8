"""
Time-optimal relay controls without velocity limits (section 3 of the paper).

In the dimensionless variables (2.6) the equations (2.7) decouple into two
double integrators (docs/paper-notes.md, notation):

    psi = J phi1 + I2 phi2,   psi'' = M1,   |M1| <= M,
    phi2'' = M2 / I2,         |M2| <= 1,

so the minimum time is T = max(2 sqrt(|psi^T| / M), 2 sqrt(I2 |phi2^T|)).
The coordinate with the larger time is *critical*: it moves with one
switching at t0 = T / 2 and the other moves with the two-switching relay of
(3.4) or (3.7). Comparing the two times gives the regions Phi1 (psi
critical), Phi2 (phi2 critical) and Phi0 (both), for any positive
parameters, M <= 1 included (docs/paper-notes.md, N2).

A plan is exact: torques are piecewise constant, so positions are piecewise
quadratic and are integrated in closed form over each segment.

The relay's arithmetic is written once, in :func:`_relay`: :func:`plan_relay`
calls it for one target and :func:`relay_table` for arrays of them, row by
row in the compiled kernel, so the two agree to the last bit.
"""

from __future__ import annotations

import math
from typing import Any, TYPE_CHECKING, TypeVar

import numpy as np
import numpy.typing as npt

from twolink_reach_ros.core import kernel, tolerances
from twolink_reach_ros.core.motion import at_rest, integrate, Motion

if TYPE_CHECKING:
    from twolink_reach_ros.core.params import Arm

#: The regions by their codes (RelayTable.region and the plan's own).
REGION_NAMES = ('Phi0', 'Phi1', 'Phi2')

#: Largest |angle| accepted (rad), see tolerances.MAX_ANGLE.
MAX_ANGLE = tolerances.MAX_ANGLE
_PHI0 = tolerances.PHI0
_NAN = float('nan')

#: A displacement of decoupled_squares: one float, or an array of them.
_Displacement = TypeVar('_Displacement', float, npt.NDArray[np.float64])


class TargetError(ValueError):
    """A start or target configuration that cannot be planned."""


def check_configuration(name: str, values: Any, unit: str = 'rad', limit: float = MAX_ANGLE
                        ) -> tuple[float, float]:
    """Return ``values`` as a tuple of two finite floats, or raise TargetError."""
    if type(values) is tuple or type(values) is list:
        if len(values) == 2:
            first, second = values
            if type(first) is float and type(second) is float and (
                    -limit <= first <= limit and -limit <= second <= limit):
                return first, second            # the common case, checked at once
    return _checked_configuration(name, values, unit, limit)


def _checked_configuration(name: str, values: Any, unit: str, limit: float
                           ) -> tuple[float, float]:
    """Check ``values`` one by one (check_configuration), with the reason of a refusal."""
    try:
        count = len(values)
    except TypeError:
        raise TargetError(f'{name} must be a pair of values ({unit}), got {values!r}') from None
    if count != 2:
        raise TargetError(f'{name} must have 2 values ({unit}), got {count}')
    result: list[float] = []
    for index, value in enumerate(values):
        try:
            number = float(value)
        except (TypeError, ValueError):
            raise TargetError(f'{name}[{index}] is not a number: {value!r}') from None
        if not math.isfinite(number):
            raise TargetError(f'{name}[{index}] must be finite, got {number!r}')
        if abs(number) > limit:
            raise TargetError(f'{name}[{index}] = {number!r} {unit} is beyond the '
                              f'{limit:g} {unit} this planner accepts')
        result.append(number)
    return result[0], result[1]


def decoupled_squares(parameters: Arm, d1: _Displacement, d2: _Displacement
                      ) -> tuple[_Displacement, _Displacement, _Displacement]:
    """
    Return (psi, s_psi, s_2) of a displacement (rad), scalars or arrays.

    psi = J phi1^T + I2 phi2^T (paper-notes, notation); s_psi = |psi| / M and
    s_2 = I2 |phi2^T| are t0^2 when psi (3.3) or phi2 (3.6) is critical.
    """
    psi = parameters.J * d1 + parameters.I2 * d2
    return psi, abs(psi) / parameters.M, parameters.I2 * abs(d2)


def _region_code(s_psi: float, s_2: float, tolerance: float) -> int:
    """
    Return the region of section 3 from the two squared times, as its code.

    0 (Phi0, (3.8)) where the two agree within ``tolerance`` (relative) or
    both are zero, 1 (Phi1, (3.2)) where psi is critical, 2 (Phi2, (3.5))
    where phi2 is. Comparing the two times is valid for any positive
    parameters, M <= 1 included (docs/paper-notes.md, N2).
    """
    if abs(s_psi - s_2) <= tolerance * (s_psi if s_psi > s_2 else s_2):
        return 0
    return 1 if s_psi > s_2 else 2


def region_of(s_psi: float, s_2: float, tolerance: float = tolerances.PHI0) -> str:
    """Return the region name of one target by the rule of the relay (_region_code)."""
    return REGION_NAMES[_region_code(s_psi, s_2, tolerance)]


class RelayPlan:
    """
    The time-optimal relay motion from ``start`` to ``target`` (both at rest).

    All fields are SI (s, rad, N m):

    - ``region``: 'Phi0', 'Phi1' or 'Phi2'; ``alpha`` and ``k`` its indices
      of (3.2), (3.5), (3.8) (``k`` is None outside Phi0); ``gamma`` the
      regime of the two-switching relay (3.4)/(3.7).
    - ``switching_times``: ``{'M1': (...), 'M2': (...)}``, seconds from the
      start of the motion, from the paper's formulas; ``torque_values``:
      ``{'M1': (...), 'M2': (...)}``, the torque on each interval between
      switchings (one more than times).
    - ``motion``: the exact :class:`motion.Motion`; ``T`` its duration.

    The plan is its dimensionless switching instants t0, t1, t2, its
    duration and its two torque levels (:func:`_relay` computes them); the
    Motion and the dictionaries are built from them when first asked for
    (the same numbers as if built at once). :func:`plan_relay` makes them;
    the fields are read-only.
    """

    parameters: Arm
    start: tuple[float, float]
    target: tuple[float, float]
    gamma: int
    T: float
    _code: int
    _region: int
    _alpha: int
    _k: int
    _t0: float
    _t1: float
    _t2: float
    _T: float
    _a: float
    _e: float
    _w1: float
    _w2: float
    _motion: Motion | None
    _switching: tuple[dict[str, tuple[float, ...]], dict[str, tuple[float, ...]]] | None

    @property
    def region(self) -> str:
        return REGION_NAMES[self._region]

    @property
    def alpha(self) -> int:
        return self._alpha

    @property
    def k(self) -> int | None:
        return None if self._k < 0 else self._k

    @property
    def motion(self) -> Motion:
        if self._motion is None:
            if self._code >= 0:
                bounds, controls = self._segments()
                # the end state is the target at rest; the integration reaches
                # it up to rounding (the tests check that independently)
                self._motion = integrate(self.parameters, self.start, bounds, controls,
                                         target=self.target)[0]
            else:
                self._motion = at_rest(self.start)
        return self._motion

    def _segments(self) -> tuple[tuple[float, ...], tuple[tuple[float, float], ...]]:
        """Return the dimensionless segment bounds and controls (M1, M2) of (3.1)-(3.9)."""
        a, e = self._a, self._e
        if self._code == 0:
            return (0.0, self._t0, self._T), ((a, e), (-a, -e))
        bounds = (0.0, self._t1, self._t0, self._t2, self._T)
        if self._code == 1:
            return bounds, ((a, e), (a, -e), (-a, -e), (-a, e))
        return bounds, ((a, e), (-a, e), (-a, -e), (a, -e))

    @property
    def switching_times(self) -> dict[str, tuple[float, ...]]:
        return self._switchings()[0]

    @property
    def torque_values(self) -> dict[str, tuple[float, ...]]:
        return self._switchings()[1]

    def _switchings(self) -> tuple[dict[str, tuple[float, ...]], dict[str, tuple[float, ...]]]:
        """Return the switching instants and torque values of the paper's formulas (SI)."""
        if self._switching is None:
            p = self.parameters
            tau, unit = p.time_scale, p.max_torque2
            t0, t1, t2, a, e = self._t0, self._t1, self._t2, self._a, self._e
            if self._code < 0:
                self._switching = ({'M1': (), 'M2': ()}, {'M1': (0.0,), 'M2': (0.0,)})
            elif self._code == 0:
                self._switching = ({'M1': (t0 * tau,), 'M2': (t0 * tau,)},
                                   {'M1': (a * unit, -a * unit), 'M2': (e * unit, -e * unit)})
            elif self._code == 1:
                self._switching = ({'M1': (t0 * tau,), 'M2': (t1 * tau, t2 * tau)},
                                   {'M1': (a * unit, -a * unit),
                                    'M2': (e * unit, -e * unit, e * unit)})
            else:
                self._switching = ({'M1': (t1 * tau, t2 * tau), 'M2': (t0 * tau,)},
                                   {'M1': (a * unit, -a * unit, a * unit),
                                    'M2': (e * unit, -e * unit)})
        return self._switching

    def peak_velocity(self) -> tuple[float, float]:
        """
        Return the largest |phi1'|, |phi2'| of the motion (rad/s), as Motion.peak_velocity.

        Velocities are piecewise linear: the peaks are at the segment
        boundaries, accumulated by _relay in the arithmetic of
        motion.integrate (so they equal the Motion's to the last bit), the
        last boundary at rest.
        """
        return self._w1, self._w2

    def __repr__(self) -> str:
        return (f'RelayPlan(start={self.start}, target={self.target}, region={self.region!r}, '
                f'T={self.T!r})')


def plan_relay(parameters: Arm, start: Any, target: Any, gamma: int = 0
               ) -> RelayPlan:
    """Plan the time-optimal relay motion of section 3 (see RelayPlan)."""
    if type(start) is not tuple or type(target) is not tuple or len(start) != 2 or len(
            target) != 2 or type(start[0]) is not float or type(start[1]) is not float or type(
            target[0]) is not float or type(target[1]) is not float:
        start = check_configuration('start', start)
        target = check_configuration('target', target)
    elif not (-MAX_ANGLE <= start[0] <= MAX_ANGLE and -MAX_ANGLE <= start[1] <= MAX_ANGLE
              and -MAX_ANGLE <= target[0] <= MAX_ANGLE and -MAX_ANGLE <= target[1] <= MAX_ANGLE):
        start = check_configuration('start', start)             # raises with the reason
        target = check_configuration('target', target)
    if gamma != 0 and gamma != 1:
        raise TargetError(f'gamma must be 0 or 1, got {gamma!r}')
    p = parameters
    plan = RelayPlan.__new__(RelayPlan)
    plan.parameters = p
    plan.start = start
    plan.target = target
    plan.gamma = gamma
    plan._motion = None
    plan._switching = None
    # phi_i^T of (2.6); (-1)^gamma
    _relay(plan, p.J, p.I2, p.M, p.time_scale, target[0] - start[0], target[1] - start[1],
           1.0 if gamma == 0 else -1.0)
    return plan


def _relay(plan: RelayPlan, J: float, I2: float, M: float, tau: float, d1: float, d2: float,
           g: float) -> None:
    """
    Write the relay of the displacement (d1, d2) (rad) on ``plan``: its codes, times and peaks.

    The one arithmetic of the relay plan (section 3): ``J``, ``I2``, ``M``
    are the dimensionless parameters (2.6), ``tau`` the time scale (s) and
    ``g`` = (-1)^gamma. Sets ``T`` (s) and the dimensionless fields that
    RelayPlan builds its answers from (``_code``: -1 at rest, else the
    region's code).
    """
    psi = J * d1 + I2 * d2                         # decoupled_squares
    s_psi = abs(psi) / M
    s_2 = I2 * abs(d2)
    scale = s_psi if s_psi > s_2 else s_2
    plan._t1 = plan._t2 = 0.0
    if scale == 0.0:
        # Already at the target: no motion.
        plan._code = -1
        plan._region = plan._alpha = plan._k = 0
        plan._t0 = plan._T = plan._a = plan._e = plan._w1 = plan._w2 = plan.T = 0.0
        return
    sign_psi = 1.0 if psi >= 0.0 else -1.0
    sign_2 = 1.0 if d2 >= 0.0 else -1.0
    t0 = math.sqrt(scale)
    T = 2.0 * t0
    inv_J = 1.0 / J
    inv_I2 = 1.0 / I2
    plan._t0 = t0
    plan._T = T
    plan.T = T * tau                               # integrate's last time
    region = _region_code(s_psi, s_2, _PHI0)
    plan._code = plan._region = region
    if region == 0:
        # Phi0 (3.8): both move with one switching at t0 (3.9). k = 0 on the
        # half-line where phi2 and psi have the same sign.
        m1 = sign_psi * M
        plan._alpha = 0 if psi > 0.0 else 1
        plan._k = 0 if sign_psi == sign_2 else 1
        plan._a = m1
        plan._e = sign_2
        # the velocity at t0, as motion.integrate accumulates it (2.7)
        plan._w1 = abs((m1 - sign_2) * inv_J * t0 / tau)
        plan._w2 = abs(sign_2 * inv_I2 * t0 / tau)
        return
    plan._k = -1
    if region == 1:
        # Phi1 (3.2): psi critical (3.3), phi2 by the relay (3.4).
        t1 = g * I2 * d2 / T + 0.5 * t0            # (3.4)
        m1 = sign_psi * M
        plan._alpha = 0 if psi > 0.0 else 1
        plan._a = m1
        plan._e = g
        _peaks(plan, t1, t1 + t0, m1, g, m1, -g, -m1, -g, inv_J, inv_I2, tau)
        return
    # Phi2 (3.5): phi2 critical (3.6), psi by the relay (3.7).
    t1 = g * psi / (M * T) + 0.5 * t0              # (3.7)
    gm = g * M
    plan._alpha = 0 if d2 > 0.0 else 1
    plan._a = gm
    plan._e = sign_2
    _peaks(plan, t1, t1 + t0, gm, sign_2, -gm, sign_2, -gm, -sign_2, inv_J, inv_I2, tau)


def _peaks(plan: RelayPlan, t1: float, t2: float, a1: float, b1: float, a2: float, b2: float,
           a3: float, b3: float, inv_J: float, inv_I2: float, tau: float) -> None:
    """
    Set t1, t2 and the peak |phi1'|, |phi2'| (rad/s) of a relay of four segments.

    The segments 0 - t1 - t0 - t2 - T have the controls (a, b) 1 to 4; the
    peak is over the velocity after each segment that motion.integrate
    keeps (length > 0) and that is not the last one kept (the end is set to
    rest), accumulated in integrate's arithmetic: v1 += ((M1 - M2) / J) h,
    v2 += (M2 / I2) h (2.7). So the peaks are the Motion's to the last bit.
    """
    plan._t1 = t1
    plan._t2 = t2
    h1 = t1 - 0.0
    h2 = plan._t0 - t1
    h3 = t2 - plan._t0
    h4 = plan._T - t2
    v1 = v2 = w1 = w2 = 0.0
    if h1 > 0.0:
        v1 += (a1 - b1) * inv_J * h1
        v2 += b1 * inv_I2 * h1
        if h2 > 0.0 or h3 > 0.0 or h4 > 0.0:
            w1 = abs(v1 / tau)
            w2 = abs(v2 / tau)
    if h2 > 0.0:
        v1 += (a2 - b2) * inv_J * h2
        v2 += b2 * inv_I2 * h2
        if h3 > 0.0 or h4 > 0.0:
            w1 = max(w1, abs(v1 / tau))
            w2 = max(w2, abs(v2 / tau))
    if h3 > 0.0:
        v1 += (a3 - b3) * inv_J * h3
        v2 += b3 * inv_I2 * h3
        if h4 > 0.0:
            w1 = max(w1, abs(v1 / tau))
            w2 = max(w2, abs(v2 / tau))
    plan._w1 = w1
    plan._w2 = w2


class RelayTable:
    """
    The relay plans of n displacements, as numpy arrays (:func:`relay_table`).

    ``region`` (codes of REGION_NAMES), ``alpha``, ``k`` (-1 outside Phi0)
    as int8; ``T`` (s), ``peak_velocity1``, ``peak_velocity2`` (rad/s).
    A displacement that is not finite has no plan: region, alpha and k -1,
    T and the peaks NaN.
    """

    __slots__ = ('region', 'alpha', 'k', 'T', 'peak_velocity1', 'peak_velocity2')

    def __init__(self, count: int) -> None:
        self.region: npt.NDArray[np.int8] = np.empty(count, dtype=np.int8)
        self.alpha: npt.NDArray[np.int8] = np.empty(count, dtype=np.int8)
        self.k: npt.NDArray[np.int8] = np.empty(count, dtype=np.int8)
        self.T: npt.NDArray[np.float64] = np.empty(count)
        self.peak_velocity1: npt.NDArray[np.float64] = np.empty(count)
        self.peak_velocity2: npt.NDArray[np.float64] = np.empty(count)


def relay_table(parameters: Arm, d1: npt.ArrayLike, d2: npt.ArrayLike,
                gamma: int = 0) -> RelayTable:
    """
    Plan the relay of section 3 for arrays of displacements (rad); see RelayTable.

    ``d1``, ``d2`` (target minus start, rad) broadcast against each other;
    the table is flat. Each row is :func:`plan_relay`'s plan of that
    displacement, by the same arithmetic (:func:`_relay`), so its numbers
    are the plan's to the last bit.
    """
    if gamma != 0 and gamma != 1:
        raise TargetError(f'gamma must be 0 or 1, got {gamma!r}')
    first, second = (np.ascontiguousarray(np.ravel(d), dtype=np.float64)
                     for d in np.broadcast_arrays(np.asarray(d1, dtype=np.float64),
                                                  np.asarray(d2, dtype=np.float64)))
    table = RelayTable(first.shape[0])
    p = parameters
    _relay_rows(RelayPlan.__new__(RelayPlan), p.J, p.I2, p.M, p.time_scale,
                1.0 if gamma == 0 else -1.0, first, second, table.region, table.alpha, table.k,
                table.T, table.peak_velocity1, table.peak_velocity2)
    return table


def _relay_rows(plan: RelayPlan, J: float, I2: float, M: float, tau: float, g: float,
                d1: npt.NDArray[np.float64], d2: npt.NDArray[np.float64],
                region: npt.NDArray[np.int8], alpha: npt.NDArray[np.int8],
                k: npt.NDArray[np.int8], T: npt.NDArray[np.float64],
                w1: npt.NDArray[np.float64], w2: npt.NDArray[np.float64]) -> None:
    """Fill the arrays of a RelayTable row by row, with ``plan`` as the scratch of _relay."""
    for i in range(d1.shape[0]):
        x = d1[i]
        y = d2[i]
        if x - x != 0.0 or y - y != 0.0:           # NaN or infinite: no plan
            region[i] = alpha[i] = k[i] = -1
            T[i] = w1[i] = w2[i] = _NAN
            continue
        _relay(plan, J, I2, M, tau, x, y, g)
        region[i] = plan._region
        alpha[i] = plan._alpha
        k[i] = plan._k
        T[i] = plan.T
        w1[i] = plan._w1
        w2[i] = plan._w2


#: The compiled kernel of this module, when it was built from this source (kernel.py).
KERNEL = kernel.load(globals(), ('TargetError', 'check_configuration', '_checked_configuration',
                                 'RelayPlan', 'plan_relay', 'region_of', 'RelayTable',
                                 'relay_table'))

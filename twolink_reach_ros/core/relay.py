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
"""

from dataclasses import dataclass
import math

import numpy as np

from twolink_reach_ros.core import tolerances
from twolink_reach_ros.core.motion import at_rest, integrate, Motion

#: Region codes of the vectorised classifier, index into REGION_NAMES.
REGION_NAMES = ('Phi0', 'Phi1', 'Phi2')

#: Largest |angle| accepted (rad), see tolerances.MAX_ANGLE.
MAX_ANGLE = tolerances.MAX_ANGLE


class TargetError(ValueError):
    """A start or target configuration that cannot be planned."""


def check_configuration(name, values, unit='rad', limit=MAX_ANGLE):
    """Return ``values`` as a tuple of two finite floats, or raise TargetError."""
    try:
        count = len(values)
    except TypeError:
        raise TargetError(f'{name} must be a pair of values ({unit}), got {values!r}') from None
    if count != 2:
        raise TargetError(f'{name} must have 2 values ({unit}), got {count}')
    result = []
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


def decoupled_squares(parameters, d1, d2):
    """
    Return (psi, s_psi, s_2) of a displacement (rad), scalars or arrays.

    psi = J phi1^T + I2 phi2^T (paper-notes, notation); s_psi = |psi| / M and
    s_2 = I2 |phi2^T| are t0^2 when psi (3.3) or phi2 (3.6) is critical.
    """
    psi = parameters.J * d1 + parameters.I2 * d2
    return psi, abs(psi) / parameters.M, parameters.I2 * abs(d2)


def region_codes(s_psi, s_2, tolerance=tolerances.PHI0):
    """
    Return the region of section 3 from the two squared times, vectorised.

    0 (Phi0, (3.8)) where the two agree within ``tolerance`` (relative) or
    both are zero, 1 (Phi1, (3.2)) where psi is critical, 2 (Phi2, (3.5))
    where phi2 is. Comparing the two times is valid for any positive
    parameters, M <= 1 included (docs/paper-notes.md, N2).
    """
    s_psi = np.asarray(s_psi, dtype=float)
    s_2 = np.asarray(s_2, dtype=float)
    on_phi0 = np.abs(s_psi - s_2) <= tolerance * np.maximum(s_psi, s_2)
    return np.where(on_phi0, 0, np.where(s_psi > s_2, 1, 2)).astype(np.int8)


def region_of(s_psi, s_2, tolerance=tolerances.PHI0):
    """Return the region name of one target by the rule of :func:`region_codes`."""
    if abs(s_psi - s_2) <= tolerance * max(s_psi, s_2):
        return 'Phi0'
    return 'Phi1' if s_psi > s_2 else 'Phi2'


@dataclass(frozen=True)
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
    """

    parameters: object
    start: tuple
    target: tuple
    region: str
    alpha: int
    k: object
    gamma: int
    switching_times: dict
    torque_values: dict
    motion: Motion

    @property
    def T(self):
        return self.motion.T


def plan_relay(parameters, start, target, gamma=0):
    """Plan the time-optimal relay motion of section 3 (see RelayPlan)."""
    start = check_configuration('start', start)
    target = check_configuration('target', target)
    if gamma not in (0, 1):
        raise TargetError(f'gamma must be 0 or 1, got {gamma!r}')
    p = parameters
    I2, M = p.I2, p.M
    d1 = target[0] - start[0]                      # phi_i^T of (2.6)
    d2 = target[1] - start[1]
    psi, s_psi, s_2 = decoupled_squares(p, d1, d2)
    sign_psi = 1.0 if psi >= 0.0 else -1.0
    sign_2 = 1.0 if d2 >= 0.0 else -1.0
    g = 1.0 if gamma == 0 else -1.0                # (-1)^gamma
    scale = max(s_psi, s_2)
    if scale == 0.0:
        # Already at the target: no motion.
        return RelayPlan(p, start, target, 'Phi0', 0, 0, gamma, {'M1': (), 'M2': ()},
                         {'M1': (0.0,), 'M2': (0.0,)}, at_rest(start))
    t0 = math.sqrt(scale)
    T = 2.0 * t0
    tau = p.time_scale
    unit = p.max_torque2
    region = region_of(s_psi, s_2)
    k = None
    if region == 'Phi0':
        # Phi0 (3.8): both move with one switching at t0 (3.9). k = 0 on the
        # half-line where phi2 and psi have the same sign.
        alpha = 0 if psi > 0.0 else 1
        k = 0 if sign_psi == sign_2 else 1
        m1, m2 = sign_psi * M, sign_2
        switching = {'M1': (t0 * tau,), 'M2': (t0 * tau,)}
        values = {'M1': (m1 * unit, -m1 * unit), 'M2': (m2 * unit, -m2 * unit)}
        bounds = (0.0, t0, T)
        controls = ((m1, m2), (-m1, -m2))
    elif region == 'Phi1':
        # Phi1 (3.2): psi critical (3.3), phi2 by the relay (3.4).
        alpha = 0 if psi > 0.0 else 1
        t1 = g * I2 * d2 / T + 0.5 * t0            # (3.4)
        t2 = t1 + t0
        m1 = sign_psi * M
        switching = {'M1': (t0 * tau,), 'M2': (t1 * tau, t2 * tau)}
        values = {'M1': (m1 * unit, -m1 * unit), 'M2': (g * unit, -g * unit, g * unit)}
        bounds = (0.0, t1, t0, t2, T)
        controls = ((m1, g), (m1, -g), (-m1, -g), (-m1, g))
    else:
        # Phi2 (3.5): phi2 critical (3.6), psi by the relay (3.7).
        alpha = 0 if d2 > 0.0 else 1
        t1 = g * psi / (M * T) + 0.5 * t0          # (3.7)
        t2 = t1 + t0
        gm = g * M
        switching = {'M1': (t1 * tau, t2 * tau), 'M2': (t0 * tau,)}
        values = {'M1': (gm * unit, -gm * unit, gm * unit),
                  'M2': (sign_2 * unit, -sign_2 * unit)}
        bounds = (0.0, t1, t0, t2, T)
        controls = ((gm, sign_2), (-gm, sign_2), (-gm, -sign_2), (gm, -sign_2))
    # The end state is the target at rest; the integration reaches it up to
    # rounding (the tests check that independently).
    motion, _ = integrate(p, start, bounds, controls, target=target)
    return RelayPlan(p, start, target, region, alpha, k, gamma, switching, values, motion)

"""
The reachable domain R(M*) under the velocity limits (section 4 of the paper).

A target is in R(M*) when the relay controls of section 3 keep both angular
velocities within their limits (2.5). Two ways to decide it live here:

- :func:`verdict`, one target: the exact plan of :mod:`relay`, its
  piecewise-linear velocities evaluated at every switching instant
  (docs/paper-notes.md, N5). Valid for any positive parameters.
- :func:`batch_verdict`, numpy arrays of targets: the same evaluation in
  vectorised closed form (velocities at t1, t0, t2), for maps and sweeps.

The paper's closed forms give the points A-D where R(M*) ends on the
half-lines Phi0 (:func:`paper_points`, which the pictures mark); its
closed-form verdict is an independent route that only the tests need
(test/oracles/closed_forms.py).

Angles are in rad and velocities in rad/s at this module's boundary.
"""

import math

import numpy as np

from twolink_reach_ros.core import kernel, tolerances
from twolink_reach_ros.core.relay import decoupled_squares, plan_relay, region_codes
from twolink_reach_ros.core.relay import REGION_NAMES  # noqa: F401 - re-exported

#: Relative slack on the velocity limits, see tolerances.VELOCITY.
VELOCITY_TOLERANCE = tolerances.VELOCITY
_SLACK = 1.0 + tolerances.VELOCITY

LIMIT_NAMES = ('max_velocity1', 'max_velocity2')
_FIRST = LIMIT_NAMES[:1]
_SECOND = LIMIT_NAMES[1:]


class Verdict:
    """
    Is the target in R(M*)? With the peak velocities and the plan.

    ``reachable``: bool; ``peak_velocity``: (w1, w2) in rad/s, absolute
    values; ``violated``: the parameter names of the violated limits;
    ``plan``: the :class:`relay.RelayPlan` (region, alpha, k, T,
    switching times and torques as there). The fields are read-only.
    """

    def __init__(self, reachable, peak_velocity, violated, plan):
        self.reachable = reachable
        self.peak_velocity = peak_velocity
        self.violated = violated
        self.plan = plan

    def __repr__(self):
        return (f'Verdict(reachable={self.reachable!r}, peak_velocity={self.peak_velocity!r}, '
                f'violated={self.violated!r}, plan={self.plan!r})')


def violated_limits(parameters, w1, w2):
    """Names of the velocity limits that peaks w1, w2 (rad/s) break."""
    slack = 1.0 + tolerances.VELOCITY
    violated = []
    if w1 > parameters.max_velocity1 * slack:
        violated.append(LIMIT_NAMES[0])
    if w2 > parameters.max_velocity2 * slack:
        violated.append(LIMIT_NAMES[1])
    return tuple(violated)


def verdict(parameters, start, target, gamma=0):
    """
    Decide whether ``target`` is in R(M*) from ``start`` (route a, exact).

    The peaks are the relay's velocities at its switching instants, as its
    Motion has them (RelayPlan.peak_velocity).
    """
    plan = plan_relay(parameters, start, target, gamma)
    w1, w2 = plan.peak_velocity()
    answer = Verdict.__new__(Verdict)
    answer.peak_velocity = (w1, w2)
    answer.plan = plan
    within1 = w1 <= parameters.max_velocity1 * _SLACK       # violated_limits
    within2 = w2 <= parameters.max_velocity2 * _SLACK
    answer.reachable = within1 and within2
    if answer.reachable:
        answer.violated = ()
    elif within2:
        answer.violated = _FIRST
    elif within1:
        answer.violated = _SECOND
    else:
        answer.violated = LIMIT_NAMES
    return answer


class BatchVerdict:
    """
    Verdicts for arrays of targets: every field is a numpy array.

    ``reachable`` (bool), ``region`` (int: index into REGION_NAMES), ``T``
    (s), ``peak_velocity1``, ``peak_velocity2`` (rad/s), ``violated1``,
    ``violated2`` (bool).
    """

    __slots__ = ('reachable', 'region', 'T', 'peak_velocity1', 'peak_velocity2',
                 'violated1', 'violated2')


def relay_peaks(J, I2, M, d1, d2):
    """
    Dimensionless peak velocities and t0 of the relay plan, vectorised.

    The velocities are piecewise linear with breaks at t1 <= t0 <= t2 (and
    zero at 0 and T), so the peaks are the largest of the three. With the
    critical coordinate c (psi in Phi1, phi2 in Phi2), its acceleration
    bound A_c and sign s_c, and the non-critical n with bound A_n (gamma=0):
    c'(t1, t0, t2) = s_c A_c (t1, t0, t0 - t1) and
    n'(t1, t0, t2) = A_n (t1, 2 t1 - t0, t1 - t0).
    Returns (peak1, peak2, t0, psi_critical) as arrays.
    """
    psi = J * d1 + I2 * d2
    abs_psi = np.abs(psi)
    s_psi = abs_psi / M
    s_2 = I2 * np.abs(d2)
    psi_critical = s_psi >= s_2
    t0sq = np.maximum(s_psi, s_2)
    t0 = np.sqrt(t0sq)
    safe_t0 = np.where(t0sq > 0.0, t0, 1.0)
    inv_I2 = 1.0 / I2
    # t1 = n / (2 A_n t0) + t0 / 2, (3.4) and (3.7) with gamma = 0
    n_over_a = np.where(psi_critical, I2 * d2, psi / M)
    t1 = 0.5 * (n_over_a / safe_t0 + t0)
    # accelerations: critical c, non-critical n, as the psi / phi2 pair
    sign_c = np.where(psi_critical, np.sign(psi), np.sign(d2))
    a_psi = np.where(psi_critical, sign_c * M, M)
    a_2 = np.where(psi_critical, inv_I2, sign_c * inv_I2)
    shape_c = (t1, t0, t0 - t1)                    # critical: rises to t0
    shape_n = (t1, 2.0 * t1 - t0, t1 - t0)         # non-critical relay
    peak1 = np.zeros_like(t0)
    peak2 = np.zeros_like(t0)
    inv_J = 1.0 / J
    for c, n in zip(shape_c, shape_n):
        w_psi = a_psi * np.where(psi_critical, c, n)
        w_2 = a_2 * np.where(psi_critical, n, c)
        np.maximum(peak1, np.abs((w_psi - I2 * w_2) * inv_J), out=peak1)
        np.maximum(peak2, np.abs(w_2), out=peak2)
    return peak1, peak2, t0, psi_critical


def batch_verdict(parameters, target1, target2, start1=0.0, start2=0.0, chunk=1 << 15):
    """
    Vectorised verdicts (route a) for arrays of targets (rad), any parameters.

    The arrays broadcast against each other; the result holds flat arrays.
    Non-finite inputs give False in ``reachable`` and NaN elsewhere.
    """
    d1, d2 = np.broadcast_arrays(np.asarray(target1, dtype=float) - start1,
                                 np.asarray(target2, dtype=float) - start2)
    d1 = d1.ravel()
    d2 = d2.ravel()
    n = d1.size
    p = parameters
    out = BatchVerdict()
    out.peak_velocity1 = np.empty(n)
    out.peak_velocity2 = np.empty(n)
    out.T = np.empty(n)
    out.region = np.empty(n, dtype=np.int8)
    slack = 1.0 + VELOCITY_TOLERANCE
    a1 = p.a1 * slack
    a2 = p.a2 * slack
    for lo in range(0, n, chunk):
        hi = min(lo + chunk, n)
        with np.errstate(invalid='ignore'):        # non-finite targets give NaN
            w1, w2, t0, psi_critical = relay_peaks(p.J, p.I2, p.M, d1[lo:hi], d2[lo:hi])
        out.peak_velocity1[lo:hi] = w1
        out.peak_velocity2[lo:hi] = w2
        out.T[lo:hi] = t0
    out.violated1 = ~(out.peak_velocity1 <= a1)
    out.violated2 = ~(out.peak_velocity2 <= a2)
    out.reachable = ~(out.violated1 | out.violated2)
    with np.errstate(invalid='ignore'):
        _, s_psi, s_2 = decoupled_squares(p, d1, d2)
        out.region[:] = region_codes(s_psi, s_2)
    out.T *= 2.0 * p.time_scale
    out.peak_velocity1 /= p.time_scale
    out.peak_velocity2 /= p.time_scale
    return out


# ---------------------------------------------------------------------------
# The paper's closed forms: where R(M*) ends on the half-lines Phi0.

def phi0_endpoints(parameters):
    """
    Endpoints of R0 on the half-lines Phi0^(0,0) and Phi0^(0,1) (rad).

    Returns ``{(0, 0): (name, (phi1, phi2)), (0, 1): (name, (phi1, phi2))}``
    with name 'A' or 'C' on Phi0^(0,0), (4.5)-(4.8), and 'B' or 'D' on
    Phi0^(0,1), chosen by a1 J / (M + 1) versus a2 I2 (docs/paper-notes.md, N1).
    The half-lines Phi0^(1,k) carry the centrally symmetric points.
    """
    J, I2, M, a1, a2 = (parameters.J, parameters.I2, parameters.M,
                        parameters.a1, parameters.a2)
    if M <= 1.0:
        raise ValueError('the closed forms of section 4 need max_torque1 > max_torque2')
    points = paper_points(parameters)
    first = 'A' if a1 * J / (M - 1.0) < a2 * I2 else 'C'        # (4.5) / (4.7)
    second = 'B' if a1 * J / (M + 1.0) < a2 * I2 else 'D'       # paper-notes N1
    return {(0, 0): (first, points[first]), (0, 1): (second, points[second])}


def paper_points(parameters):
    """Return the points A, B (4.6) and C, D (4.8 as corrected: paper-notes C3), in rad."""
    J, I2, M, a1, a2 = (parameters.J, parameters.I2, parameters.M,
                        parameters.a1, parameters.a2)
    return {
        'A': (a1 ** 2 * J / (M - 1.0), a1 ** 2 * J ** 2 / (I2 * (M - 1.0) ** 2)),
        'B': (a1 ** 2 * J / (M + 1.0), -a1 ** 2 * J ** 2 / (I2 * (M + 1.0) ** 2)),
        'C': (a2 ** 2 * I2 ** 2 * (M - 1.0) / J, a2 ** 2 * I2),
        'D': (a2 ** 2 * I2 ** 2 * (M + 1.0) / J, -a2 ** 2 * I2),
    }


# ---------------------------------------------------------------------------
# The boundary of R(M*) in polar form.

def boundary(parameters, count=2048):
    """
    Compute the boundary of R(M*) around the origin, exactly, for any parameters.

    Along a ray phi^T = r u every switching time scales with sqrt(r), so the
    peak velocities do too: peak(r u) = sqrt(r) peak(u). R(M*) is therefore
    star-shaped and its radius in direction u is
    min((a1 / peak1(u))^2, (a2 / peak2(u))^2). Returns the angles, the
    boundary points (count x 2, rad), the index (0 or 1) of the active limit
    and the region code of each ray.
    """
    angles = np.linspace(-math.pi, math.pi, count, endpoint=False)
    # include the Phi0 half-lines exactly, where the boundary has corners
    p = parameters
    extra = []
    for slope in (p.J / (p.I2 * (p.M - 1.0)) if p.M > 1.0 else None,
                  -p.J / (p.I2 * (p.M + 1.0))):
        if slope is not None:
            base = math.atan2(slope, 1.0)
            extra += [base, base - math.copysign(math.pi, base)]
    angles = np.sort(np.concatenate([angles, np.array(extra)]))
    u1, u2 = np.cos(angles), np.sin(angles)
    w1, w2, _, psi_critical = relay_peaks(p.J, p.I2, p.M, u1, u2)
    with np.errstate(divide='ignore'):
        r1 = (p.a1 / w1) ** 2
        r2 = (p.a2 / w2) ** 2
    radius = np.minimum(r1, r2)
    active = np.where(r1 <= r2, 0, 1)
    _, s_psi, s_2 = decoupled_squares(p, u1, u2)
    region = region_codes(s_psi, s_2, tolerances.PICTURE_PHI0)
    points = np.column_stack([radius * u1, radius * u2])
    return angles, points, active, region


#: The compiled kernel of this module, when it was built from this source (kernel.py).
KERNEL = kernel.load(globals(), ('Verdict', 'verdict'))

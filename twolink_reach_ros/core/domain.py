"""
The reachable domain R(M*) under the velocity limits (section 4 of the paper).

A target is in R(M*) when the relay controls of section 3 keep both angular
velocities within their limits (2.5): the exact plan of :mod:`relay`, its
piecewise-linear velocities evaluated at every switching instant
(docs/paper-notes.md, N5), valid for any positive parameters.
:func:`verdict` decides it for one target, :func:`batch_verdict` for arrays
of targets (the relay's own arithmetic row by row, relay.relay_table: the
same numbers). The paper's closed forms give the points A-D where R(M*)
ends on the half-lines Phi0 (:func:`paper_points`, the pictures mark them)
and, in the tests, an independent route to the verdict
(test/oracles/closed_forms.py). :func:`boundary` traces R(M*) exactly.

Angles are in rad and velocities in rad/s at this module's boundary.
"""

from __future__ import annotations

from dataclasses import dataclass
import math
from typing import Any, TYPE_CHECKING

import numpy as np
import numpy.typing as npt

from twolink_reach_ros.core import kernel, tolerances
from twolink_reach_ros.core.relay import plan_relay, relay_table, RelayPlan
from twolink_reach_ros.core.relay import REGION_NAMES  # noqa: F401 - re-exported

if TYPE_CHECKING:
    from twolink_reach_ros.core.params import Arm

#: A peak within this relative slack of its limit counts as within it (tolerances.VELOCITY).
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

    reachable: bool
    peak_velocity: tuple[float, float]
    violated: tuple[str, ...]
    plan: RelayPlan

    def __init__(self, reachable: bool, peak_velocity: tuple[float, float],
                 violated: tuple[str, ...], plan: RelayPlan) -> None:
        self.reachable = reachable
        self.peak_velocity = peak_velocity
        self.violated = violated
        self.plan = plan

    def __repr__(self) -> str:
        return (f'Verdict(reachable={self.reachable!r}, peak_velocity={self.peak_velocity!r}, '
                f'violated={self.violated!r}, plan={self.plan!r})')


def verdict(parameters: Arm, start: Any, target: Any, gamma: int = 0) -> Verdict:
    """
    Decide whether ``target`` is in R(M*) from ``start`` (rad, at rest), exactly.

    The peaks are the relay's velocities at its switching instants, as its
    Motion has them (RelayPlan.peak_velocity); a peak within the relative
    slack tolerances.VELOCITY of its limit keeps it.
    """
    plan = plan_relay(parameters, start, target, gamma)
    w1, w2 = plan.peak_velocity()
    answer = Verdict.__new__(Verdict)
    answer.peak_velocity = (w1, w2)
    answer.plan = plan
    within1 = w1 <= parameters.max_velocity1 * _SLACK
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


@dataclass
class BatchVerdict:
    """
    Verdicts for arrays of targets (:func:`batch_verdict`): every field is a numpy array.

    ``reachable``, ``violated1``, ``violated2`` (bool); ``region`` (codes of
    REGION_NAMES), ``alpha``, ``k`` (-1 outside Phi0) as int8; ``T`` (s),
    ``peak_velocity1``, ``peak_velocity2`` (rad/s). Row i holds the fields of
    ``verdict(...)`` of target i, to the last bit.
    """

    reachable: npt.NDArray[np.bool_]
    violated1: npt.NDArray[np.bool_]
    violated2: npt.NDArray[np.bool_]
    region: npt.NDArray[np.int8]
    alpha: npt.NDArray[np.int8]
    k: npt.NDArray[np.int8]
    T: npt.NDArray[np.float64]
    peak_velocity1: npt.NDArray[np.float64]
    peak_velocity2: npt.NDArray[np.float64]


def batch_verdict(parameters: Arm, target1: npt.ArrayLike, target2: npt.ArrayLike,
                  start1: npt.ArrayLike = 0.0, start2: npt.ArrayLike = 0.0,
                  gamma: int = 0) -> BatchVerdict:
    """
    Decide for arrays of targets (rad) whether each is in R(M*) from its start, at rest.

    The arrays broadcast against each other; the result holds flat arrays,
    row by row :func:`verdict`'s answer (its relay by relay.relay_table, its
    limits by the same comparison). A target that is not finite is not
    reachable (its times and peaks are NaN, its region -1).
    """
    relay = relay_table(parameters, np.subtract(target1, start1, dtype=np.float64),
                        np.subtract(target2, start2, dtype=np.float64), gamma)
    within1 = relay.peak_velocity1 <= parameters.max_velocity1 * _SLACK
    within2 = relay.peak_velocity2 <= parameters.max_velocity2 * _SLACK
    return BatchVerdict(reachable=within1 & within2, violated1=~within1, violated2=~within2,
                        region=relay.region, alpha=relay.alpha, k=relay.k, T=relay.T,
                        peak_velocity1=relay.peak_velocity1,
                        peak_velocity2=relay.peak_velocity2)


# ---------------------------------------------------------------------------
# The paper's closed forms: where R(M*) ends on the half-lines Phi0.

def phi0_endpoints(parameters: Arm
                   ) -> dict[tuple[int, int], tuple[str, tuple[float, float]]]:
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


def paper_points(parameters: Arm) -> dict[str, tuple[float, float]]:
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

def boundary(parameters: Arm, count: int = 2048
             ) -> tuple[npt.NDArray[np.float64], npt.NDArray[np.float64],
                        npt.NDArray[np.int64], npt.NDArray[np.int8]]:
    """
    Compute the boundary of R(M*) around the origin, exactly, for any parameters.

    Along a ray phi^T = r u every switching time scales with sqrt(r), so the
    peak velocities do too: peak(r u) = sqrt(r) peak(u). R(M*) is therefore
    star-shaped and its radius in direction u is
    min((a1 / peak1(u))^2, (a2 / peak2(u))^2), with the relay's peaks of the
    unit displacement u (relay.relay_table). Returns the angles, the
    boundary points (count x 2, rad), the index (0 or 1) of the active limit
    and the region code of each ray; the rays along the half-lines Phi0,
    where the boundary has corners, are among them.
    """
    angles = np.linspace(-math.pi, math.pi, count, endpoint=False)
    p = parameters
    extra: list[float] = []
    for slope in (p.J / (p.I2 * (p.M - 1.0)) if p.M > 1.0 else None,
                  -p.J / (p.I2 * (p.M + 1.0))):
        if slope is not None:
            base = math.atan2(slope, 1.0)
            extra += [base, base - math.copysign(math.pi, base)]
    angles = np.sort(np.concatenate([angles, np.array(extra)]))
    u1, u2 = np.cos(angles), np.sin(angles)
    relay = relay_table(p, u1, u2)
    with np.errstate(divide='ignore'):
        r1 = (p.max_velocity1 / relay.peak_velocity1) ** 2
        r2 = (p.max_velocity2 / relay.peak_velocity2) ** 2
    radius = np.minimum(r1, r2)
    active = np.where(r1 <= r2, 0, 1)
    points = np.column_stack([radius * u1, radius * u2])
    return angles, points, active, relay.region


#: The compiled kernel of this module, when it was built from this source (kernel.py).
KERNEL = kernel.load(globals(), ('Verdict', 'verdict'))

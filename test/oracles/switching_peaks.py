"""
The relay's peak velocities in closed form at its switching instants, vectorised.

A second route to domain.batch_verdict, which runs the relay's own
arithmetic row by row (relay.relay_table: the velocities accumulated
segment by segment, as motion.integrate does): here the velocities at t1,
t0 and t2 are written out in closed form for whole arrays at once, and
the regions and their indices alpha, k from their definitions (3.2),
(3.5), (3.8). The two agree to rounding (test_batch.py).
"""

from typing import Any

import numpy as np
import numpy.typing as npt

from twolink_reach_ros.core import tolerances
from twolink_reach_ros.core.domain import BatchVerdict
from twolink_reach_ros.core.params import Arm


def relay_peaks(J: float, I2: float, M: float, d1: Any, d2: Any) -> tuple[Any, Any, Any, Any]:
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


def peak_verdict(parameters: Arm, target1: npt.ArrayLike, target2: npt.ArrayLike,
                 start1: npt.ArrayLike = 0.0, start2: npt.ArrayLike = 0.0) -> BatchVerdict:
    """
    Return the verdicts of arrays of targets (rad) from the closed-form peaks (relay_peaks).

    The arrays broadcast against each other; the result holds flat arrays,
    in the package's record of them. Finite targets only.
    """
    d1, d2 = (d.ravel() for d in np.broadcast_arrays(np.subtract(target1, start1, dtype=float),
                                                     np.subtract(target2, start2, dtype=float)))
    p = parameters
    slack = 1.0 + tolerances.VELOCITY
    w1, w2, t0, _ = relay_peaks(p.J, p.I2, p.M, d1, d2)
    violated1 = ~(w1 <= p.a1 * slack)
    violated2 = ~(w2 <= p.a2 * slack)
    # the regions (3.2), (3.5), (3.8) by the two squared times (3.3), (3.6)
    psi = p.J * d1 + p.I2 * d2
    s_psi = np.abs(psi) / p.M
    s_2 = p.I2 * np.abs(d2)
    on_phi0 = np.abs(s_psi - s_2) <= tolerances.PHI0 * np.maximum(s_psi, s_2)
    region = np.where(on_phi0, 0, np.where(s_psi > s_2, 1, 2)).astype(np.int8)
    # alpha: the sign of the critical coordinate (psi in Phi0 and Phi1, phi2 in Phi2);
    # k on Phi0: 0 where psi and phi2 have the same sign; at rest both 0
    rest = (psi == 0.0) & (d2 == 0.0)
    alpha = np.where(region == 2, d2 <= 0.0, psi <= 0.0) & ~rest
    k = np.where(region == 0, (psi >= 0.0) != (d2 >= 0.0), -1) * ~rest
    return BatchVerdict(reachable=~(violated1 | violated2), violated1=violated1,
                        violated2=violated2, region=region, alpha=alpha.astype(np.int8),
                        k=k.astype(np.int8), T=2.0 * t0 * p.time_scale,
                        peak_velocity1=w1 / p.time_scale, peak_velocity2=w2 / p.time_scale)

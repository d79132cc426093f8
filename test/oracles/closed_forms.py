"""
The paper's closed forms of section 4: the verdict by a second, independent route.

The package decides R(M*) from the relay's exact velocities
(domain.verdict); this is the paper's own route, (4.6), (4.8),
(4.11)-(4.19), (4.22)-(4.30) with the corrections of docs/paper-notes.md,
valid for M1^0 > M2^0 only (N2). test_domain.py and test_errata.py make the
two agree. The points A-D (domain.paper_points, which the pictures mark)
stay in the package.
"""

from typing import Any

import numpy as np
import numpy.typing as npt

from twolink_reach_ros.core import tolerances
from twolink_reach_ros.core.domain import phi0_endpoints
from twolink_reach_ros.core.params import Arm

#: Relative slack on the velocity limits (boundary points count in), as the package's.
VELOCITY_TOLERANCE = tolerances.VELOCITY


def _leq(a: Any, b: Any) -> Any:
    """Test a <= b up to the relative VELOCITY_TOLERANCE (boundary points count in)."""
    return a <= b + VELOCITY_TOLERANCE * (np.abs(a) + np.abs(b))


def closed_form_verdict(parameters: Arm, target1: npt.ArrayLike,
                        target2: npt.ArrayLike, start1: npt.ArrayLike = 0.0,
                        start2: npt.ArrayLike = 0.0) -> tuple[Any, Any, Any, Any]:
    """
    Return the verdict from the paper's closed forms, vectorised.

    Only for max_torque1 > max_torque2 (docs/paper-notes.md, N2). Returns
    (reachable, region, peak_velocity1, peak_velocity2) as arrays, the
    velocities in rad/s. Regions by the inequalities (3.2), (3.5), (3.8).
    """
    p = parameters
    J, I2, M, a1, a2 = p.J, p.I2, p.M, p.a1, p.a2
    if M <= 1.0:
        raise ValueError('the closed forms of section 4 need max_torque1 > max_torque2')
    d1, d2 = np.broadcast_arrays(np.asarray(target1, dtype=float) - start1,
                                 np.asarray(target2, dtype=float) - start2)
    d1 = d1.ravel()
    d2 = d2.ravel()
    upper = J / (I2 * (M - 1.0))       # slope of Phi0^(a,0), (3.8) k = 0
    lower = -J / (I2 * (M + 1.0))      # slope of Phi0^(a,1), (3.8) k = 1
    # Central symmetry: reflect so that phi1 >= 0, then test the wedges.
    s1 = np.where(d1 < 0.0, -1.0, 1.0)
    x, y = s1 * d1, s1 * d2
    on_k0 = np.abs(y - upper * x) <= tolerances.PHI0 * (np.abs(y) + np.abs(upper * x))
    on_k1 = np.abs(y - lower * x) <= tolerances.PHI0 * (np.abs(y) + np.abs(lower * x))
    in_phi0 = (on_k0 | on_k1) & (x > 0.0)
    in_phi1 = (lower * x < y) & (y < upper * x) & (x > 0.0) & ~in_phi0   # (3.2)
    region = np.where(in_phi0, 0, np.where(in_phi1, 1, 2)).astype(np.int8)
    origin = (d1 == 0.0) & (d2 == 0.0)
    region[origin] = 0

    reachable = np.zeros(d1.shape, dtype=bool)
    w1 = np.zeros(d1.shape)
    w2 = np.zeros(d1.shape)
    with np.errstate(invalid='ignore', divide='ignore'):
        # Phi1^(0) after the reflection: (3.3), (4.11), (4.12)/(4.13) corrected.
        t0 = np.sqrt((J * x + I2 * y) / M)                            # (3.3)
        w1_phi1 = -I2 * y / (J * t0) + M * t0 / J                     # (4.11)
        w2_phi1 = 0.5 * (np.abs(y) / t0 + t0 / I2)                    # paper-notes C1
        ok_a1 = y >= M * x ** 2 / (I2 * a1 ** 2) - J * x / I2 - \
            VELOCITY_TOLERANCE * (np.abs(y) + J * x / I2)             # (4.14), (4.15)
        root = np.sqrt(np.maximum(a2 ** 2 * I2 ** 2 - I2 * np.abs(y), 0.0))
        x_plus = M / J * (a2 * I2 + root) ** 2 - I2 * y / J           # (4.17)
        x_minus = M / J * (a2 * I2 - root) ** 2 - I2 * y / J
        ok_a2 = _leq(I2 * np.abs(y), a2 ** 2 * I2 ** 2) & _leq(x_minus, x) & _leq(x, x_plus)
        sel = in_phi1
        reachable[sel] = (ok_a1 & ok_a2)[sel]                         # (4.19)
        w1[sel] = w1_phi1[sel]
        w2[sel] = w2_phi1[sel]

        # Phi2^(0): reflect so that phi2 > 0, (3.6), (4.20)-(4.30).
        s2 = np.where(d2 < 0.0, -1.0, 1.0)
        u, v = s2 * d1, s2 * d2
        t0 = np.sqrt(I2 * v)                                          # (3.6)
        psi = J * u + I2 * v
        w1_t1 = (M - 1.0) / J * (psi / (M * t0) + t0) / 2.0           # (4.22)
        w1_t2 = (M + 1.0) / J * (psi / (M * t0) - t0) / 2.0           # (4.23)
        w1_phi2 = np.where(u >= 0.0, w1_t1, -w1_t2)                   # (4.20)
        w2_phi2 = t0 / I2                                             # (4.24)
        root_v = np.sqrt(I2 * v)
        ok_pos = _leq(u, -I2 * (M + 1.0) * v / J + 2.0 * a1 * M / (M - 1.0) * root_v)  # (4.25)
        ok_neg = _leq(I2 * (M - 1.0) * v / J - 2.0 * a1 * M / (M + 1.0) * root_v, u)   # (4.26)
        ok_a1 = np.where(u >= 0.0, ok_pos, ok_neg)                    # (4.28)
        ok_a2 = _leq(v, I2 * a2 ** 2)                                 # (4.27), paper-notes C2
        sel = region == 2
        reachable[sel] = (ok_a1 & ok_a2)[sel]                         # (4.30)
        w1[sel] = w1_phi2[sel]
        w2[sel] = w2_phi2[sel]

        # Phi0^(0,k): one switching each (3.9); segments [0, endpoint].
        ends = phi0_endpoints(p)
        t0 = np.sqrt((J * x + I2 * y) / M)
        for k, on_line, gain in ((0, on_k0, M - 1.0), (1, on_k1, M + 1.0)):
            sel = in_phi0 & on_line
            reachable[sel] = _leq(x, ends[(0, k)][1][0])[sel]
            w1[sel] = (gain * t0 / J)[sel]
            w2[sel] = (t0 / I2)[sel]
    reachable[origin] = True
    w1[origin] = 0.0
    w2[origin] = 0.0
    finite = np.isfinite(d1) & np.isfinite(d2)
    reachable &= finite
    return reachable, region, w1 / p.time_scale, w2 / p.time_scale

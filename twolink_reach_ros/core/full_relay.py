"""
The full model's minimum-switching relay (no ROS): Newton's method on its switching instants.

:func:`relay_newton` finds the instants at which each drive's torque
switches, and the duration, that bring the flow (:class:`full_model.Flow`)
from a start to the target at rest; :mod:`full_domain` builds R_d(M*) on it.

Compiled by Cython with the C types of full_relay.pxd, as one group with the
other modules of the full model (kernel.py); as Python it computes the same
numbers.
"""

from __future__ import annotations

from collections.abc import Sequence

from twolink_reach_ros.core import full_linalg, full_model, kernel

_INF = float('inf')


def relay_newton(flow: full_model.Flow, signs1: list[int], signs2: list[int], z: list[float],
                 x0: Sequence[float], target: Sequence[float], iterations: int, tol_end: float,
                 tol_accept: float) -> tuple[bool, list[float], float]:
    """
    Newton's method for the minimum-switching relay: the switching instants and T.

    z = (drive 1's instants, drive 2's instants, T), dimensionless; the signs
    of each drive's torque on its pieces (one more than its instants). The
    arcs are the intervals between the sorted instants (of zero length where
    two coincide); the end conditions are the target at rest; each
    instant's column of the Jacobian is the difference of the durations'
    on its two sides (the flow's sensitivities). Backtracking on |end|, the
    steps bounded by 0.25 T + 0.05. Returns (converged, z, |end|).
    """
    count1 = len(signs1) - 1
    count2 = len(signs2) - 1
    nz = count1 + count2 + 1
    scale = 1.0 + abs(target[0] - x0[0]) + abs(target[1] - x0[1])
    z = list(z)
    result = _relay_end(flow, signs1, signs2, count1, count2, z, x0, target)
    if result is None:
        return False, z, _INF
    end, jacobian = result
    norm = max(abs(end[0]), abs(end[1]), abs(end[2]), abs(end[3]))
    m4 = [0.0] * 16
    b4 = [0.0] * 4
    for it in range(iterations):
        if norm <= tol_end * scale:
            return True, z, norm
        if nz != 4:
            return False, z, norm
        for r in range(4):
            for c in range(4):
                m4[4 * r + c] = jacobian[4 * r + c]
            b4[r] = -end[r]
        if not full_linalg._solve4(m4, b4):
            return False, z, norm
        biggest = 0.0
        for r in range(4):
            if abs(b4[r]) > biggest:
                biggest = abs(b4[r])
        alpha = 1.0
        reach = 0.25 * z[nz - 1] + 0.05
        if biggest > reach:
            alpha = reach / biggest
        moved = False
        for ls in range(20):
            trial = [z[r] + alpha * b4[r] for r in range(4)]
            got = _relay_end(flow, signs1, signs2, count1, count2, trial, x0, target)
            if got is not None:
                e = got[0]
                trial_norm = max(abs(e[0]), abs(e[1]), abs(e[2]), abs(e[3]))
                if trial_norm < norm or trial_norm <= tol_end * scale:
                    z = trial
                    end = got[0]
                    jacobian = got[1]
                    norm = trial_norm
                    moved = True
                    break
            alpha *= 0.5
        if not moved:
            return False, z, norm
    return norm <= tol_accept * scale, z, norm


def _relay_end(flow: full_model.Flow, signs1: list[int], signs2: list[int], count1: int,
               count2: int, z: list[float], x0: Sequence[float],
               target: Sequence[float]) -> tuple[list[float], list[float]] | None:
    """Return the relay's end conditions (4) and their Jacobian (4 x nz, row-major), or None."""
    events = [(z[i], 0, i) for i in range(count1)] + [
        (z[count1 + i], 1, i) for i in range(count2)]
    events.sort()
    nz = count1 + count2 + 1
    T = z[nz - 1]
    codes1 = []
    codes2 = []
    taus = []
    piece1 = 0
    piece2 = 0
    last = 0.0
    for event in events:
        codes1.append(signs1[piece1])
        codes2.append(signs2[piece2])
        taus.append(max(event[0] - last, 0.0))
        if event[0] > last:
            last = event[0]
        if event[1] == 0:
            piece1 += 1
        else:
            piece2 += 1
    codes1.append(signs1[piece1])
    codes2.append(signs2[piece2])
    taus.append(max(T - last, 0.0))
    n = len(taus)
    flow.set_arcs(n, codes1, codes2, [-1] * n, [-1] * n, n)
    if not flow.run(x0, taus, 1e-12, True, False):
        return None
    end = [flow.xs[4 * n] - target[0], flow.xs[4 * n + 1] - target[1],
           flow.xs[4 * n + 2], flow.xs[4 * n + 3]]
    jacobian = [0.0] * (4 * nz)
    base = 4 * n * n
    for position in range(len(events)):
        joint = events[position][1]
        column = events[position][2] if joint == 0 else count1 + events[position][2]
        for r in range(4):
            jacobian[nz * r + column] = (flow.jac[base + 4 * position + r]
                                         - flow.jac[base + 4 * (position + 1) + r])
    for r in range(4):
        jacobian[nz * r + nz - 1] = flow.jac[base + 4 * (n - 1) + r]
    return end, jacobian


#: The compiled kernel of this module, when it was built from this source (kernel.py).
KERNEL = kernel.load(globals(), ('relay_newton',))

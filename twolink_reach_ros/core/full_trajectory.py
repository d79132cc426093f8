"""
A planned motion of the full model, evaluated at any instant (no ROS).

:class:`Trajectory` keeps what the final integration of a plan found (the
arcs, each step and its dense output) and gives the state, accelerations
and torques at any instant from DOP853's dense output and the arc's law.

Compiled by Cython with the C types of full_trajectory.pxd, as one group with the
other modules of the full model (kernel.py); as Python it computes the same
numbers.
"""

from __future__ import annotations

from collections.abc import Sequence

from twolink_reach_ros.core import full_model, kernel

#: Whether this module runs compiled (kernel.py): its fixed arrays are then C
#: arrays, which need no list to start from.
_COMPILED = not __file__.endswith('.py')


class Trajectory:
    """
    A planned motion of the full model, evaluated at any instant (dimensionless, 2.6).

    Built by :meth:`Planner.trajectory` from the final integration: per arc
    its codes and torques (of the joints not held) and its start; per step of
    the integration its start (from the motion's start), length, state and
    the seven coefficient vectors of DOP853's dense output (order 7). The
    state between steps is the dense output, its accelerations and torques
    the arc's law at that state.
    """

    def __init__(self, J: float, I2: float, M: float, k: float,
                 arcs: Sequence[tuple[int, int, float, float, float]], T: float,
                 steps: Sequence[tuple[int, float, float, list[float]]]) -> None:
        self.J = J
        self.I2 = I2
        self.M = M
        self.k = k
        self.codes1 = [int(a[0]) for a in arcs]
        self.codes2 = [int(a[1]) for a in arcs]
        self.starts = [float(a[2]) for a in arcs]   # (the arcs' start times)
        self.m1 = [float(a[3]) for a in arcs]
        self.m2 = [float(a[4]) for a in arcs]
        self.n = len(arcs)
        self.T = T
        self.step_arc = [int(r[0]) for r in steps]
        self.step_t = [float(r[1]) for r in steps]
        self.step_h = [float(r[2]) for r in steps]
        self.coefficients = [float(v) for r in steps for v in r[3]]   # y0 (4), F (28)
        self.count = len(steps)
        if not _COMPILED:                       # (C arrays need no lists)
            self.law = [0.0] * 16
            self.out = [0.0] * 8
            self.f = [0.0] * 28

    def locate(self, t: float) -> int:
        """Return the step that holds time t (clamped to the first and the last)."""
        lo = 0
        hi = self.count - 1
        if hi < 0:
            return -1
        while hi > lo:
            mid = (lo + hi + 1) // 2
            if self.step_t[mid] <= t:
                lo = mid
            else:
                hi = mid - 1
        return lo

    def evaluate(self, t: float, k: int) -> None:
        """Write the state, accelerations and torques at t (in step k) to ``out`` (8 numbers)."""
        h = self.step_h[k]
        x = (t - self.step_t[k]) / h
        base = 32 * k
        c = self.coefficients
        out = self.out
        for j in range(4):
            self.f[j] = 0.0
        for r in range(7):
            for j in range(4):
                self.f[4 * r + j] = c[base + 4 + 4 * r + j]
        for j in range(4):
            out[j] = c[base + j] + full_model._dense_value(self.f, j, 4, x)
        i = self.step_arc[k]
        full_model._arc_law(self.J, self.I2, self.k, self.codes1[i], self.codes2[i],
                            self.m1[i], self.m2[i], out[0], out[1], out[2], out[3], False,
                            self.law)
        out[4] = self.law[2]
        out[5] = self.law[3]
        out[6] = self.law[0]
        out[7] = self.law[1]

    def at(self, t: float) -> tuple[float, ...]:
        """Return (phi1, phi2, phi1', phi2', phi1'', phi2'', M1, M2) at t."""
        k = self.locate(t)
        if k < 0:
            return (0.0,) * 8
        self.evaluate(t, k)
        return tuple([self.out[j] for j in range(8)])

    def peaks(self) -> tuple[float, float]:
        """
        Return the largest |phi1'|, |phi2'| of the motion, on each step's dense output.

        Each step at 16 points, then the largest of each joint by golden
        section between the neighbours of its best point.
        """
        out = [0.0, 0.0]
        for j in range(2):
            best = -1.0
            best_t = 0.0
            for k in range(self.count):
                for m in range(17):
                    t = self.step_t[k] + self.step_h[k] * m / 16.0
                    self.evaluate(t, k)
                    v = abs(self.out[2 + j])
                    if v > best:
                        best = v
                        best_t = t
            span = 0.0
            for k in range(self.count):
                if self.step_h[k] > span:
                    span = self.step_h[k]
            a = max(best_t - span / 16.0, 0.0)
            b = min(best_t + span / 16.0, self.T)
            g = 0.6180339887498949
            x1 = b - g * (b - a)
            x2 = a + g * (b - a)
            f1 = self._speed(x1, j)
            f2 = self._speed(x2, j)
            for it in range(60):
                if b - a <= 1e-13 * (1.0 + self.T):
                    break
                if f1 < f2:
                    a = x1
                    x1 = x2
                    f1 = f2
                    x2 = a + g * (b - a)
                    f2 = self._speed(x2, j)
                else:
                    b = x2
                    x2 = x1
                    f2 = f1
                    x1 = b - g * (b - a)
                    f1 = self._speed(x1, j)
            out[j] = max(best, f1, f2)
        return out[0], out[1]

    def _speed(self, t: float, j: int) -> float:
        self.evaluate(t, self.locate(t))
        return abs(self.out[2 + j])

    def sample(self, times: Sequence[float]) -> list[float]:
        """Return the 8 numbers of :meth:`at` at each of ``times`` (sorted or not), flat."""
        result = []
        for t in times:
            k = self.locate(t)
            self.evaluate(t, k)
            for j in range(8):
                result.append(self.out[j])
        return result


#: The compiled kernel of this module, when it was built from this source (kernel.py).
KERNEL = kernel.load(globals(), ('Trajectory',))

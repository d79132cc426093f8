"""
The full model's problem on a sequence of arcs (no ROS): its variables and constraints.

:class:`Constraints` holds a problem (the start, the target at rest or a
stop) and a sequence of arcs, lays out its variables theta (the arc
durations, then the free torques), integrates at theta and evaluates the
constraints with their gradients: the end conditions, the entry condition
of every arc that holds a velocity, and the path constraints (velocities
of the joints not held, holding torques) at each arc's largest value,
located on the dense output. :mod:`full_sqp` solves it, :mod:`full_structure`
changes the sequence.

Compiled by Cython with the C types of full_constraints.pxd, as one group with the
other modules of the full model (kernel.py); as Python it computes the same
numbers.
"""

from __future__ import annotations

from collections.abc import Sequence
import math

from twolink_reach_ros.core import full_model, full_qp, kernel

#: Whether this module runs compiled (kernel.py): its fixed arrays are then C
#: arrays, which need no list to start from.
_COMPILED = not __file__.endswith('.py')
_INF = float('inf')
#: The augmented state of the flow (full_model.NY).
_NY = full_model.NY
#: Path constraints whose value (relative) is above -PEAK_MARGIN enter the QP.
PEAK_MARGIN = 0.05


class Constraints:
    """
    A problem of the full model on a sequence of arcs, its variables and constraints.

    The fields of the whole planner live here (:class:`full_sqp.SQP` and
    :class:`full_structure.Planner` add methods only): the start ``x0``, the
    target, the sequence (``c1``, ``c2``, ``tau``, ``v1``, ``v2``), theta,
    and the constraints at the last point assembled (``E``, the path
    constraints ``pc_*``) with their gradients.
    """

    def __init__(self, J: float, I2: float, M: float, a1: float, a2: float, k: float) -> None:
        self.flow = full_model.Flow(J, I2, M, a1, a2, k)
        self.qp = full_qp.QP()
        self.J = J
        self.I2 = I2
        self.M = M
        self.a1 = a1
        self.a2 = a2
        self.k = k
        self.n = 0
        self.nt = 0
        self.stop = False
        self.objective = True
        self.neq = 0
        self.npc = 0
        self.nentry = 0
        self.tol = 1e-9
        self.rho = 1.0
        self.iterations = 0
        self.passes = 0
        self.end_error = _INF
        self.violation = _INF
        #: theta's motion was last integrated on the target (an SQP converged there; the
        #: changes of the sequence since kept the motion: arcs of zero length, cleanups)
        self.settled = False
        self.T = 0.0
        self.worst = 0.0
        self.worst_arc = -1
        self.worst_s = 0.0
        self.worst_c1 = 0
        self.worst_c2 = 0
        self.status = 0
        # (the rounds in a row without a motion after which Planner.solve gives up: set by
        # its driver, tolerances.FULL_STALL_ROUNDS)
        self.stall = 1 << 30
        self.trace = False
        # (the sequences and T of each round's solution: this solve's, and those of earlier
        # solves of the problem whose rounds ended certified; Planner.solve)
        self.trail: list[tuple[tuple[int, ...], float, tuple[float, ...]]] = []
        self.visited: list[tuple[tuple[int, ...], float, tuple[float, ...]]] = []
        # (the variables of the visited solutions of the sequence that :meth:`sqp` solves,
        # and how near (relative to 1 + T) an iterate ends it there: Planner.solve)
        self.near: list[tuple[float, ...]] = []
        self.near_tol = 0.0
        self.elastic = False
        self.curvature = True
        # (the last sqp returned 1 at its first iteration from a start not settled: the
        # same sqp again would repeat it to the last bit, nothing changed: Planner.solve)
        self.stuck = False
        self.rho_e = 100.0
        self.final_tol = 1e-12
        if not _COMPILED:                       # (C arrays need no lists)
            self.x0 = [0.0] * 4
            self.target = [0.0] * 4
            self.c1 = [0] * 64
            self.c2 = [0] * 64
            self.tau = [0.0] * 64
            self.v1 = [0.0] * 64
            self.v2 = [0.0] * 64
            self.theta = [0.0] * 96
            self.trial = [0.0] * 96
            self.B = [0.0] * 9216
            self.H = [0.0] * 9216
            self.E = [0.0] * 128
            self.entry_arc = [0] * 128
            self.entry_joint = [0] * 128
            self.pc_arc = [0] * 128
            self.pc_slot = [0] * 128
            self.pc_s = [0.0] * 128
            self.pc_value = [0.0] * 128
            self.pc_gx = [0.0] * 512
            self.pc_row = [0.0] * 12288
            self.eq_row = [0.0] * 12288
            self.gl = [0.0] * 96
            self.gl_new = [0.0] * 96
            self.s_vec = [0.0] * 96
            self.y_vec = [0.0] * 96
            self.bs = [0.0] * 96
            self.u_eq = [0.0] * 128
            self.u_pc = [0.0] * 128
            self.u_slot = [0.0] * 256
            self.m4 = [0.0] * 16
            self.v4 = [0.0] * 4
            self.lam = [0.0] * 4
            self.ell = [0.0] * 4
            self.nd_value = [0.0] * 2240
            self.nd_s = [0.0] * 2240
            self.grad = [0.0] * 5

    # -- the problem and the sequence ----------------------------------------------------

    def set_coupling(self, k: float) -> None:
        """Change the coupling k = d / L (the continuation in d)."""
        self.settled = False
        self.k = k
        self.flow.k = k

    def set_problem(self, x0: Sequence[float], target: Sequence[float], stop: bool) -> None:
        """Set the start state (4) and the target (phi1, phi2) at rest, or a stop (``stop``)."""
        self.settled = False
        for j in range(4):
            self.x0[j] = x0[j]
        self.target[0] = target[0]
        self.target[1] = target[1]
        self.target[2] = 0.0
        self.target[3] = 0.0
        self.stop = stop

    def set_arcs(self, codes1: Sequence[int], codes2: Sequence[int], taus: Sequence[float],
                 values1: Sequence[float], values2: Sequence[float]) -> None:
        """Set the sequence: per arc both codes, the duration and the free torques' values."""
        self.settled = False
        n = len(codes1)
        if n > 60:
            raise ValueError(f'full_model: {n} arcs, beyond the capacity')
        self.n = n
        for i in range(n):
            self.c1[i] = codes1[i]
            self.c2[i] = codes2[i]
            self.tau[i] = taus[i]
            self.v1[i] = values1[i]
            self.v2[i] = values2[i]
        self._layout()

    def arcs(self) -> list[tuple[int, int, float, float, float]]:
        """Return the sequence as [(code1, code2, duration, M1, M2)] (the torques if free)."""
        return [(self.c1[i], self.c2[i], self.tau[i], self.v1[i], self.v2[i])
                for i in range(self.n)]

    def _layout(self) -> None:
        """Lay the variables out (the durations, then the free torques) and fill theta."""
        n = self.n
        flow = self.flow
        nt = n
        for i in range(n):
            self.theta[i] = self.tau[i]
            if self.c1[i] == 0:
                flow.free1[i] = nt
                self.theta[nt] = self.v1[i]
                nt += 1
            else:
                flow.free1[i] = -1
            if self.c2[i] == 0:
                flow.free2[i] = nt
                self.theta[nt] = self.v2[i]
                nt += 1
            else:
                flow.free2[i] = -1
            flow.code1[i] = self.c1[i]
            flow.code2[i] = self.c2[i]
        if nt > 90:
            raise ValueError(f'full_model: {nt} variables, beyond the capacity')
        self.nt = nt
        flow.n = n
        flow.ntheta = nt
        for j in range(4):
            flow.x0[j] = self.x0[j]
        # the entry conditions: an arc holding a velocity that the arc before does not
        # (link 1's held by M1, code c1 = +-2, or by M2, c2 = +-3: the same hold)
        ne = 0
        for i in range(n):
            hold = self._hold1(i)
            if hold != 0 and (i == 0 or self._hold1(i - 1) != hold):
                self.entry_arc[ne] = i
                self.entry_joint[ne] = 0
                ne += 1
            if (self.c2[i] == 2 or self.c2[i] == -2) and (i == 0 or self.c2[i - 1] != self.c2[i]):
                self.entry_arc[ne] = i
                self.entry_joint[ne] = 1
                ne += 1
        self.nentry = ne

    def _hold1(self, i: int) -> int:
        """Return the sign of the limit at which arc i holds link 1's velocity (0: none)."""
        if self.c1[i] == 2 or self.c2[i] == 3:
            return 1
        if self.c1[i] == -2 or self.c2[i] == -3:
            return -1
        return 0

    def _store(self) -> None:
        """Copy theta back into the sequence."""
        flow = self.flow
        T = 0.0
        for i in range(self.n):
            self.tau[i] = self.theta[i]
            T += self.theta[i]
            if self.c1[i] == 0:
                self.v1[i] = self.theta[flow.free1[i]]
            if self.c2[i] == 0:
                self.v2[i] = self.theta[flow.free2[i]]
        self.T = T

    # -- the constraints at theta --------------------------------------------------------

    def _assemble(self, theta: list[float], refine: bool, jac: bool) -> bool:
        """
        Integrate at ``theta`` and evaluate the constraints; False if the integration failed.

        Equalities into E and eq_row (end conditions, then entries); path
        constraints near activity (value > -PEAK_MARGIN) into pc_*; with
        ``refine`` each located on the dense output, with its gradient.
        end_error and violation are the largest residual and path excess.
        Without ``jac`` the state alone is integrated, with no derivatives
        (eq_row and the gradients are left as they are): the same steps (their
        error is the state's) and so the same values, the merit's, at a
        fraction of the cost, for a trial point that may be rejected.
        """
        flow = self.flow
        n = self.n
        nt = self.nt
        for j in range(nt):
            flow.theta[j] = theta[j]
        self.passes += 1
        if not flow.integrate(self.tol, jac, True):
            return False
        ne = 0
        err = 0.0
        base = 4 * nt * n
        for j in range(4):
            if self.stop and j < 2:
                continue
            e = flow.xs[4 * n + j] - self.target[j]
            self.E[ne] = e
            if jac:
                for c in range(nt):
                    self.eq_row[96 * ne + c] = flow.jac[base + 4 * c + j]
            if abs(e) > err:
                err = abs(e)
            ne += 1
        for a in range(self.nentry):
            i = self.entry_arc[a]
            j = self.entry_joint[a]
            code = self._hold1(i) if j == 0 else self.c2[i]
            limit = self.a1 if j == 0 else self.a2
            e = flow.xs[4 * i + 2 + j] - (limit if code > 0 else -limit)
            self.E[ne] = e
            if jac:
                for c in range(nt):
                    self.eq_row[96 * ne + c] = flow.jac[4 * nt * i + 4 * c + 2 + j]
            if abs(e) > err:
                err = abs(e)
            ne += 1
        self.neq = ne
        self.end_error = err
        self._paths(refine, jac)
        return True

    def _paths(self, refine: bool, jac: bool) -> None:
        """
        Collect the path constraints of the last integration into pc_* (see :meth:`_assemble`).

        Again with ``refine`` after a call without: the same as :meth:`_assemble` with it.
        """
        flow = self.flow
        n = self.n
        viol = 0.0
        npc = 0
        for i in range(n):
            for q in range(4):
                v = flow.peak[4 * i + q]
                if v > viol:
                    viol = v
                if v > -PEAK_MARGIN and npc < 120:
                    self.pc_arc[npc] = i
                    self.pc_slot[npc] = q
                    self.pc_s[npc] = flow.peak_at[4 * i + q]
                    self.pc_value[npc] = v
                    if refine:
                        self._refine(npc, jac)
                        if self.pc_value[npc] > viol:
                            viol = self.pc_value[npc]
                        if q < 2 and i > 0 and self.pc_s[npc] <= 1e-9 * (1.0 + flow.theta[i]):
                            continue            # (the previous arc's end: constrained there;
                            #                      a holding torque may jump at the junction)
                    npc += 1
        self.npc = npc
        self.violation = viol

    def _step_at(self, i: int, s: float) -> int:
        """Return the recorded step of arc i that holds local time s (the last at its end)."""
        flow = self.flow
        lo = flow.first_step[i]
        hi = flow.first_step[i + 1] - 1
        if hi < lo:
            return -1
        while hi > lo:
            mid = (lo + hi + 1) // 2
            if flow.step_t[mid] <= s:
                lo = mid
            else:
                hi = mid - 1
        return lo

    def _slot_value(self, i: int, q: int, s: float) -> float:
        """Return the constraint value of slot q of arc i at local time s (dense output)."""
        flow = self.flow
        k = self._step_at(i, s)
        if k < 0:
            return -_INF
        if q < 2:                               # (a velocity: its component alone)
            return abs(flow.dense_component(k, s, 2 + q)) / (
                self.a1 if q == 0 else self.a2) - 1.0
        flow.dense_at(k, s, 4)
        x = flow.point
        flow.evaluate(i, x[0], x[1], x[2], x[3], False)
        if q == 2:
            return abs(flow.law[0]) / self.M - 1.0
        return abs(flow.law[1]) - 1.0

    def _refine(self, c: int, jac: bool) -> None:
        """Locate path constraint c's largest value on the dense output; with jac its gradient."""
        flow = self.flow
        i = self.pc_arc[c]
        q = self.pc_slot[c]
        s = self.pc_s[c]
        tau = flow.theta[i]               # (the point assembled: a trial may differ)
        k = self._step_at(i, s)
        if k >= 0 and tau > 0.0:
            lo = flow.step_t[k]
            if lo >= s and k > flow.first_step[i]:
                lo = flow.step_t[k - 1]
            hi = flow.step_t[k] + flow.step_h[k]
            if hi <= s and k + 1 < flow.first_step[i + 1]:
                hi = flow.step_t[k + 1] + flow.step_h[k + 1]
            if hi > tau:
                hi = tau
            # golden section for the largest value in [lo, hi]
            g = 0.6180339887498949
            a = lo
            b = hi
            x1 = b - g * (b - a)
            x2 = a + g * (b - a)
            f1 = self._slot_value(i, q, x1)
            f2 = self._slot_value(i, q, x2)
            for it in range(60):
                if b - a <= 1e-12 * (1.0 + tau):
                    break
                if f1 < f2:
                    a = x1
                    x1 = x2
                    f1 = f2
                    x2 = a + g * (b - a)
                    f2 = self._slot_value(i, q, x2)
                else:
                    b = x2
                    x2 = x1
                    f2 = f1
                    x1 = b - g * (b - a)
                    f1 = self._slot_value(i, q, x1)
            best = x1 if f1 > f2 else x2
            value = f1 if f1 > f2 else f2
            if value > self.pc_value[c]:
                self.pc_value[c] = value
                self.pc_s[c] = best
                s = best
        if jac:
            self._gradient(c, s)

    def _hold_gradient(self, i: int, p1: float, p2: float, w1: float, w2: float,
                       joint: int) -> None:
        """
        Write the gradient of arc ``i``'s holding torque of ``joint`` (0: M1, 1: M2) to ``grad``.

        ``grad[0:4]`` with respect to the state, ``grad[4]`` to the arc's free
        torque (the other joint's, if free).
        """
        flow = self.flow
        out = self.grad
        J = flow.J
        I2 = flow.I2
        k = flow.k
        c1 = flow.code1[i]
        c2 = flow.code2[i]
        s = math.sin(p2 - p1)
        c = math.cos(p2 - p1)
        ks = k * s
        kc = k * c
        held1 = c1 == 2 or c1 == -2
        held2 = c2 == 2 or c2 == -2
        for j in range(5):
            out[j] = 0.0
        if c2 == 3 or c2 == -3:                 # M2 = I2 phi2'' + k s w1^2 holds link 1
            den = I2 + kc
            if -1e-12 < den < 1e-12:
                den = 1e-12
            acc2 = (c1 * flow.M + ks * (w2 * w2 - w1 * w1)) / den
            g = I2 * (kc * (w2 * w2 - w1 * w1) + ks * acc2) / den + kc * w1 * w1
            out[0] = -g
            out[1] = g
            out[2] = -2.0 * ks * w1 * I2 / den + 2.0 * ks * w1
            out[3] = 2.0 * ks * w2 * I2 / den
            return
        if held1 and held2:
            if joint == 1:                      # M2 = k s w1^2
                g = kc * w1 * w1
                out[2] = 2.0 * ks * w1
            else:                               # M1 = k s (w1^2 - w2^2)
                g = kc * (w1 * w1 - w2 * w2)
                out[2] = 2.0 * ks * w1
                out[3] = -2.0 * ks * w2
            out[0] = -g
            out[1] = g
            return
        if held1:                               # M1 = M2 - k s w2^2 + k c phi2''
            m2 = flow.theta[flow.free2[i]] if c2 == 0 else float(c2)
            acc2 = (m2 - ks * w1 * w1) / I2
            g = -kc * w2 * w2 - ks * acc2 + kc * (-kc * w1 * w1 / I2)
            out[0] = -g
            out[1] = g
            out[2] = kc * (-2.0 * ks * w1 / I2)
            out[3] = -2.0 * ks * w2
            if c2 == 0:
                out[4] = 1.0 + kc / I2
            return
        # held2: M2 = k c phi1'' + k s w1^2
        m1 = flow.theta[flow.free1[i]] if c1 == 0 else c1 * flow.M
        den = J + kc
        acc1 = (m1 - ks * (w1 * w1 - w2 * w2)) / den
        g1 = (-kc * (w1 * w1 - w2 * w2) + ks * acc1) / den
        g = -ks * acc1 + kc * g1 + kc * w1 * w1
        out[0] = -g
        out[1] = g
        out[2] = kc * (-2.0 * ks * w1 / den) + 2.0 * ks * w1
        out[3] = kc * (2.0 * ks * w2 / den)
        if c1 == 0:
            out[4] = kc / den

    def _gradient(self, c: int, s: float) -> None:
        """Set the gradient (theta) of path constraint c at local time s, and its state one."""
        flow = self.flow
        nt = self.nt
        i = self.pc_arc[c]
        q = self.pc_slot[c]
        tau = flow.theta[i]               # (the point assembled)
        row = self.pc_row
        o = 96 * c
        point = flow.point
        if s <= 0.0 or tau <= 0.0:
            mode = 0
            for j in range(4):
                point[j] = flow.xs[4 * i + j]
        elif s >= tau:
            mode = 1
            for j in range(4):
                point[j] = flow.xs[4 * i + 4 + j]
        else:
            mode = 2
            flow.dense_at(self._step_at(i, s), s, _NY)
        gx = self.pc_gx
        for j in range(4):
            gx[4 * c + j] = 0.0
        extra = 0.0
        other = -1
        if q < 2:
            gx[4 * c + 2 + q] = (1.0 if point[2 + q] >= 0.0 else -1.0) / (
                self.a1 if q == 0 else self.a2)
        else:
            joint = q - 2
            flow.evaluate(i, point[0], point[1], point[2], point[3], False)
            sign = 1.0 if flow.law[joint] >= 0.0 else -1.0
            bound = self.M if joint == 0 else 1.0
            self._hold_gradient(i, point[0], point[1], point[2], point[3], joint)
            for j in range(4):
                gx[4 * c + j] = sign * self.grad[j] / bound
            extra = sign * self.grad[4] / bound
            other = flow.free1[i] if joint == 1 else flow.free2[i]
        for col in range(nt):
            acc = 0.0
            for r in range(4):
                if mode == 2:
                    # dx(s)/dtheta = Phi(s) jac[i] (+ the own free torques' columns)
                    d = 0.0
                    for m in range(4):
                        d += point[4 + 4 * m + r] * flow.jac[4 * nt * i + 4 * col + m]
                    if col == flow.free1[i] and self.c1[i] == 0:
                        d += point[20 + r]
                    if col == flow.free2[i] and self.c2[i] == 0:
                        d += point[24 + r]
                else:
                    d = flow.jac[4 * nt * (i + mode) + 4 * col + r]
                acc += gx[4 * c + r] * d
            row[o + col] = acc
        if other >= 0:
            row[o + other] += extra


#: The compiled kernel of this module, when it was built from this source (kernel.py).
KERNEL = kernel.load(globals(), ('Constraints',))

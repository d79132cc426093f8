"""
The full model's sequential quadratic programming on arc durations (no ROS).

Compiled by Cython with the C types of full_sqp.pxd, as one group with the
other modules of the full model (kernel.py); as Python it computes the same
numbers.
"""

from __future__ import annotations


from twolink_reach_ros.core import full_constraints, full_linalg, full_model, full_qp, kernel

_INF = float('inf')


class SQP(full_constraints.Constraints):
    """
    The minimum time of the full model along a given sequence of arcs.

    For a given sequence (:meth:`set_arcs`) :meth:`sqp` minimises the
    duration T = sum of the arc durations (or, with ``objective`` off, only
    solves the end conditions: Newton's method for a square system) subject
    to the end conditions (the target at rest, or rest anywhere for a stop),
    the entry condition of every arc that starts holding a velocity at its
    limit (the velocity is at the limit there), the velocity limits on every
    arc (at each arc's largest velocity, located on the dense output) and the
    torque limits of the holding torques; the durations are >= 0 and the free
    torques within their bounds. The method: sequential quadratic
    programming with the exact first derivatives of :class:`Flow`, a damped
    BFGS approximation of the Lagrangian's Hessian, Goldfarb and Idnani's
    dual method for each QP and an l1 merit function.
    """

    # -- sequential quadratic programming ------------------------------------------------

    def _merit(self, paths: bool = True) -> float:
        """
        Return the l1 merit of the last assembled point: T + rho (|E|_1 + path excess).

        Without ``paths`` the path excess is left out: a floor of the merit, to
        the last bit (each term left out is >= 0, and rounding is monotone),
        known before the path constraints are located on the dense output
        (:meth:`_paths`).
        """
        total = 0.0
        if self.objective:
            for i in range(self.n):
                total += self.flow.theta[i]
        pen = 0.0
        for j in range(self.neq):
            pen += abs(self.E[j])
        if paths:
            for c in range(self.npc):
                if self.pc_value[c] > 0.0:
                    pen += self.pc_value[c]
        return total + self.rho * pen

    def _lagrangian_gradient(self, out: list[float]) -> None:
        """Write grad T - sum of u_j grad c_j (the nonlinear constraints, the QP's u) to out."""
        nt = self.nt
        for col in range(nt):
            out[col] = 1.0 if (self.objective and col < self.n) else 0.0
        for j in range(self.neq):
            u = self.u_eq[j]
            for col in range(nt):
                out[col] -= u * self.eq_row[96 * j + col]
        for c in range(self.npc):
            u = self.u_slot[4 * self.pc_arc[c] + self.pc_slot[c]]
            if u != 0.0:
                for col in range(nt):
                    out[col] += u * self.pc_row[96 * c + col]     # c_j = -g

    def _build_qp(self, elastic: bool) -> None:
        """
        Build the QP at the assembled point: G = B, the objective's gradient, the constraints.

        With ``elastic`` each equality and path constraint gets slack variables
        (after theta: s+ and s- per equality, t per path constraint, all >= 0)
        priced rho_e each in the objective (and 1e-8 / 2 squared, for the dual
        method's positive definiteness): the l1 penalty's QP, always feasible.
        """
        qp: full_qp.QP = self.qp
        nt = self.nt
        ne = self.neq
        npc = self.npc
        nx = nt + (2 * ne + npc if elastic else 0)
        qp.n = nx
        for r in range(nx):
            for c in range(nx):
                qp.G[160 * r + c] = self.B[96 * r + c] if (r < nt and c < nt) else 0.0
            qp.g[r] = 1.0 if (self.objective and r < self.n) else 0.0
        if elastic:
            for r in range(nt, nx):
                qp.G[161 * r] = 1e-8
                qp.g[r] = self.rho_e
        m = 0
        for j in range(ne):
            for col in range(nx):
                qp.rows[160 * m + col] = self.eq_row[96 * j + col] if col < nt else 0.0
            if elastic:
                qp.rows[160 * m + nt + j] = 1.0
                qp.rows[160 * m + nt + ne + j] = -1.0
            qp.rhs[m] = -self.E[j]
            m += 1
        qp.meq = m
        for c in range(npc):
            for col in range(nx):
                qp.rows[160 * m + col] = -self.pc_row[96 * c + col] if col < nt else 0.0
            if elastic:
                qp.rows[160 * m + nt + 2 * ne + c] = 1.0
            qp.rhs[m] = self.pc_value[c]
            m += 1
        for i in range(self.n):                 # durations >= 0
            for col in range(nx):
                qp.rows[160 * m + col] = 0.0
            qp.rows[160 * m + i] = 1.0
            qp.rhs[m] = -self.theta[i]
            m += 1
        for i in range(self.n):                 # free torques within their bounds
            for joint in range(2):
                col = self.flow.free1[i] if joint == 0 else self.flow.free2[i]
                if col < 0:
                    continue
                bound = self.M if joint == 0 else 1.0
                for sign in range(2):
                    for cc in range(nx):
                        qp.rows[160 * m + cc] = 0.0
                    qp.rows[160 * m + col] = 1.0 if sign == 0 else -1.0
                    qp.rhs[m] = (-bound - self.theta[col]) if sign == 0 else (
                        self.theta[col] - bound)
                    m += 1
        if elastic:
            for col in range(nt, nx):           # the slacks >= 0
                for cc in range(nx):
                    qp.rows[160 * m + cc] = 0.0
                qp.rows[160 * m + col] = 1.0
                qp.rhs[m] = 0.0
                m += 1
        qp.m = m

    def _fd_hessian(self) -> bool:
        """
        Set B to the Lagrangian's Hessian by forward differences of its gradient (made positive).

        Each column costs one integration with sensitivities; the multipliers
        are the last QP's. The symmetric part is shifted by the least multiple
        of its largest diagonal entry (1e-10, 1e-8, ...) that makes it positive
        definite. Returns False if an integration failed (B is then left as is).
        """
        nt = self.nt
        self._lagrangian_gradient(self.gl)
        for col in range(nt):
            self.trial[col] = self.theta[col]
        for j in range(nt):
            h = 1e-7 * (1.0 + abs(self.theta[j]))
            self.trial[j] = self.theta[j] + h
            if not self._assemble(self.trial, True, True):
                self.trial[j] = self.theta[j]
                self._assemble(self.theta, True, True)
                return False
            self._lagrangian_gradient(self.gl_new)
            for r in range(nt):
                self.H[96 * r + j] = (self.gl_new[r] - self.gl[r]) / h
            self.trial[j] = self.theta[j]
        if not self._assemble(self.theta, True, True):
            return False
        big = 0.0
        for r in range(nt):
            for c in range(r + 1):
                v = 0.5 * (self.H[96 * r + c] + self.H[96 * c + r])
                self.H[96 * r + c] = v
                self.H[96 * c + r] = v
            if abs(self.H[97 * r]) > big:
                big = abs(self.H[97 * r])
        if big == 0.0:
            big = 1.0
        shift = 0.0
        for attempt in range(12):
            for j in range(nt * 96):
                self.qp.L[j] = self.H[j]
            for r in range(nt):
                self.qp.L[97 * r] += shift
            if full_linalg._cholesky(self.qp.L, nt, 96):    # (L as scratch, in B's stride)
                break
            shift = big * (1e-10 if shift == 0.0 else 100.0 * shift / big)
        for j in range(nt * 96):
            self.B[j] = self.H[j]
        for r in range(nt):
            self.B[97 * r] += shift + 1e-12 * big
        return True

    def _correct(self) -> bool:
        """
        Add to trial the least-norm step that zeroes the equalities linearised there.

        d_c = -A^T (A A^T)^-1 E at the assembled trial point; durations kept >= 0.
        Returns False if A A^T is singular.
        """
        nt = self.nt
        ne = self.neq
        if ne == 0 or ne > 60:
            return False
        for r in range(ne):
            for c in range(ne):
                acc = 0.0
                for col in range(nt):
                    acc += self.eq_row[96 * r + col] * self.eq_row[96 * c + col]
                self.H[96 * r + c] = acc
            self.y_vec[r] = -self.E[r]
        if not full_linalg._gauss(self.H, self.y_vec, ne, 96):
            return False
        for col in range(nt):
            acc = 0.0
            for r in range(ne):
                acc += self.eq_row[96 * r + col] * self.y_vec[r]
            self.trial[col] += acc
        self._clamp()
        return True

    def _clamp(self) -> None:
        """Keep the trial point's durations >= 0 and its free torques within their bounds."""
        flow: full_model.Flow = self.flow
        for i in range(self.n):
            if self.trial[i] < 0.0:
                self.trial[i] = 0.0
            if self.c1[i] == 0:
                j = flow.free1[i]
                self.trial[j] = min(max(self.trial[j], -self.M), self.M)
            if self.c2[i] == 0:
                j = flow.free2[i]
                self.trial[j] = min(max(self.trial[j], -1.0), 1.0)

    def _near(self) -> bool:
        """Return whether theta is within near_tol (1 + T) of a solution in ``near``."""
        nt = self.nt
        T = 0.0
        for i in range(self.n):
            T += self.theta[i]
        bound = self.near_tol * (1.0 + T)
        for seen in self.near:
            if len(seen) != nt:
                continue
            far = 0.0
            for j in range(nt):
                e = abs(self.theta[j] - seen[j])
                if e > far:
                    far = e
            if far <= bound:
                return True
        return False

    def _reset_hessian(self) -> None:
        nt = self.nt
        for j in range(nt * 96):
            self.B[j] = 0.0
        for col in range(nt):
            self.B[97 * col] = 1.0

    def sqp(self, max_iter: int, tol_end: float) -> int:
        """
        Solve the sequence's problem from its durations and free torques (see the class).

        Returns 0 converged, 1 not converged in ``max_iter`` iterations, 2 an
        integration failed, 3 the QP is infeasible (no motion of this sequence
        reaches the target: the linearised constraints contradict), 6 an
        iterate came within near_tol of a solution in ``near`` (the SQP would
        converge there).
        """
        nt = self.nt
        self._layout()
        self._store()                           # (T of these durations, not a last solve's)
        self._reset_hessian()
        self.rho = 1.0
        self.tol = 1e-9
        self.flow.frozen = False
        poor = 0
        slow = 0
        last_step = _INF
        self.elastic = False
        self.stuck = False
        fresh = not self.settled                # (a start that this sqp again would repeat)
        final = self.final_tol
        if len(self.near) > 0 and self._near():
            return 6                            # (at a visited solution: Planner.solve)
        if self.settled and self.tol > final:
            # (the motion ends on the target, as last integrated: at the final tolerance at
            # once, which the first iteration would switch to, not first at the coarse one)
            self.settled = False
            self.tol = final
            if not self._assemble(self.theta, True, True):
                return 2
            if self.end_error < 1e-5:
                self.flow.freeze()
            else:
                self.tol = 1e-9
                if not self._assemble(self.theta, True, True):
                    return 2
        elif not self._assemble(self.theta, True, True):
            return 2
        self.settled = False
        # (a square system needs no curvature; without ``curvature`` the first steps are
        # BFGS's from the identity, not the differences' Hessian: see Planner.solve)
        exact = self.nt <= self.neq or not self.curvature
        for it in range(max_iter):
            self.iterations += 1
            if it > 0 and len(self.near) > 0 and self._near():
                self._store()                   # (at a visited solution: Planner.solve)
                return 6
            if self.tol > final and self.end_error < 1e-5:
                self.tol = final
                if not self._assemble(self.theta, True, True):
                    return 2
                self.flow.freeze()
            elif self.flow.frozen and self.flow.frozen_err > 10.0:
                self.flow.frozen = False              # (the schedule no longer fits: again)
                if not self._assemble(self.theta, True, True):
                    return 2
                self.flow.freeze()
            self._build_qp(self.elastic)
            status = self.qp.solve()
            if status != 0 and not self.elastic:
                self._reset_hessian()
                self._build_qp(False)
                status = self.qp.solve()
                if status != 0:
                    # no step meets the linearised constraints: the l1 penalty's QP from now
                    # on (elastic mode), whose solution is the least violation
                    self.elastic = True
                    self._build_qp(True)
                    status = self.qp.solve()
            if status != 0:
                return 3
            qp: full_qp.QP = self.qp
            step = 0.0
            for col in range(nt):
                if abs(qp.d[col]) > step:
                    step = abs(qp.d[col])
            umax = 0.0
            for j in range(qp.m):
                if abs(qp.u[j]) > umax:
                    umax = abs(qp.u[j])
            for j in range(self.neq):
                self.u_eq[j] = qp.u[j]
            for c in range(4 * self.n):
                self.u_slot[c] = 0.0
            for c in range(self.npc):
                self.u_pc[c] = qp.u[self.neq + c]
                self.u_slot[4 * self.pc_arc[c] + self.pc_slot[c]] = qp.u[self.neq + c]
            if self.elastic:
                self.rho = self.rho_e           # (the merit is the penalty the QP models)
            else:
                if self.rho < 1.5 * umax + 1e-3:
                    self.rho = 1.5 * umax + 1e-3
                if self.rho > 1e6:
                    self.rho = 1e6              # (degenerate multipliers must not blind it)
            gain = 0.0                          # the decrease of T the step promises
            if self.objective:
                for i in range(self.n):
                    gain -= qp.d[i]
            if (self.tol <= final and self.end_error <= tol_end and self.violation <= 1e-12
                    and (step <= 1e-11 * (1.0 + self.T)
                         or abs(gain) <= 1e-10 * (1.0 + self.T))):
                self._store()
                self.settled = self.end_error < 1e-7
                return 0
            if self.elastic and self.tol <= final and step <= 1e-10 * (1.0 + self.T):
                self._store()                   # the least violation: this sequence cannot
                return 4                        # reach the target (certify says where it could)
            self._lagrangian_gradient(self.gl)
            phi0 = self._merit()
            slope = 0.0
            if self.objective:
                for i in range(self.n):
                    slope += qp.d[i]
            pen = 0.0
            for j in range(self.neq):
                pen += abs(self.E[j])
            for c in range(self.npc):
                if self.pc_value[c] > 0.0:
                    pen += self.pc_value[c]
            slope -= self.rho * pen
            alpha = 1.0
            reach = 0.25 * self.T + 0.05        # (a trust radius on the durations' changes)
            if step > reach:
                alpha = reach / step
            accepted = False
            if poor >= 2 or slow >= 3:
                exact = False                   # (the model fails: its curvature again)
                poor = 0
                slow = 0
            if not exact and self.nt <= 40:
                # the first step of this sequence: the Hessian by differences, then the QP again
                exact = True
                if self._fd_hessian():
                    self._build_qp(self.elastic)
                    if self.qp.solve() == 0:
                        qp = self.qp
                        for j in range(self.neq):
                            self.u_eq[j] = qp.u[j]
                        for c in range(self.npc):
                            self.u_pc[c] = qp.u[self.neq + c]
                        slope = 0.0
                        if self.objective:
                            for i in range(self.n):
                                slope += qp.d[i]
                        slope -= self.rho * pen
                        self._lagrangian_gradient(self.gl)
                    else:
                        self._reset_hessian()
            # (the first trial with the derivatives, which the correction needs where it is
            # rejected, and the accepted step; the others, mostly rejected, first without:
            # their merit is the same, and the derivatives follow where one is accepted)
            # (and the path constraints are located only where the merit's floor does not
            # reject the trial already)
            for ls in range(14):
                for col in range(nt):
                    self.trial[col] = self.theta[col] + alpha * qp.d[col]
                self._clamp()
                if self._assemble(self.trial, False, ls == 0):
                    bound = phi0 + 1e-4 * alpha * slope
                    floor = self._merit(False)
                    if floor <= bound or (pen <= 1e-10
                                          and floor <= phi0 + 1e-12 * (1.0 + abs(phi0))):
                        self._paths(True, ls == 0)
                        phi = self._merit()
                        if phi <= bound or (
                                pen <= 1e-10 and phi <= phi0 + 1e-12 * (1.0 + abs(phi0))):
                            accepted = ls == 0 or self._assemble(self.trial, True, True)
                            break
                    if ls == 0 and self._correct():
                        # the second-order correction: back onto the constraints from the
                        # full step (the tangent step leaves them quadratically)
                        if (self._assemble(self.trial, False, False)
                                and self._merit(False) <= phi0 + 1e-4 * slope):
                            self._paths(True, False)
                            phi = self._merit()
                            if phi <= phi0 + 1e-4 * slope:
                                accepted = self._assemble(self.trial, True, True)
                                break
                alpha *= 0.5
            if self.trace:
                print(f'  sqp it {it} tol {self.tol:.0e} |E| {self.end_error:.2e} viol '
                      f'{self.violation:.2e} step {step:.2e} alpha {alpha:.3g} ok {accepted} '
                      f'rho {self.rho:.3g} npc {self.npc} T {self.T:.10f} gain {gain:.2e}')
            if accepted and alpha < 0.1:
                poor += 1
            elif accepted:
                poor = 0
            if (accepted and alpha == 1.0 and 0.3 * last_step < step < last_step
                    and self.end_error < 1e-8):
                slow += 1                       # (linear convergence: a poor curvature;
                #                                  steps that grow are BFGS learning a
                #                                  small curvature, which differences undo)
            else:
                slow = 0
            last_step = step
            if not accepted:
                # no progress: at the last point (in elastic mode the least violation this
                # sequence found: a change of the sequence is due)
                if not self._assemble(self.theta, True, True):
                    return 2
                self._store()
                self.stuck = it == 0 and fresh and not self.elastic
                return 4 if self.elastic else 1
            # BFGS (Powell's damping) with the new point's constraints and the same multipliers
            self._lagrangian_gradient(self.gl_new)
            sb = 0.0
            sy = 0.0
            for col in range(nt):
                self.s_vec[col] = self.trial[col] - self.theta[col]
                self.y_vec[col] = self.gl_new[col] - self.gl[col]
                self.theta[col] = self.trial[col]
            for r in range(nt):
                acc = 0.0
                for col in range(nt):
                    acc += self.B[96 * r + col] * self.s_vec[col]
                self.bs[r] = acc
                sb += self.s_vec[r] * acc
                sy += self.s_vec[r] * self.y_vec[r]
            if sb > 1e-300:
                damp = 1.0
                if sy < 0.2 * sb:
                    damp = 0.8 * sb / (sb - sy)
                sr = 0.0
                for col in range(nt):
                    self.y_vec[col] = damp * self.y_vec[col] + (1.0 - damp) * self.bs[col]
                    sr += self.s_vec[col] * self.y_vec[col]
                if sr > 1e-300:
                    for r in range(nt):
                        for col in range(nt):
                            self.B[96 * r + col] += (self.y_vec[r] * self.y_vec[col] / sr
                                                     - self.bs[r] * self.bs[col] / sb)
            self._store()
        self._store()
        return 1


#: The compiled kernel of this module, when it was built from this source (kernel.py).
KERNEL = kernel.load(globals(), ('SQP',))

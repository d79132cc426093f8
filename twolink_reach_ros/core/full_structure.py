"""
The full model's planner (no ROS): the maximum principle's check and the sequence of arcs.

Compiled by Cython with the C types of full_structure.pxd, as one group with the
other modules of the full model (kernel.py); as Python it computes the same
numbers.
"""

from __future__ import annotations

import math

from twolink_reach_ros.core import full_linalg, full_model, full_sqp, full_trajectory, kernel

_INF = float('inf')
#: The augmented state of the flow (full_model.NY).
_NY = full_model.NY
#: The needles recorded per arc: M1's codes -2 to 2 times M2's -3 to 3.
_SLOTS = 35
#: A needle :meth:`Planner.solve` tried (the sequence's signature, the arc, the needle's
#: codes, or 9 and the slot of a hold): not tried again on that sequence.
Needle = tuple[tuple[int, ...], int, int, int]


class Planner(full_sqp.SQP):
    """
    The minimum time of the full model along a sequence of arcs, and the sequence itself.

    :meth:`certify` checks Pontryagin's maximum principle on the solution:
    the costate, integrated backwards from the multipliers of the end
    conditions (with the jumps of the entry and path constraints), must make
    no admissible control better than the arc's at any instant (the needle
    variation of the Lagrangian, lambda . (f(x, v) - f(x, u)), is >= 0).
    :meth:`solve` alternates both, changing the sequence where the principle
    fails (a needle of the better control), where a velocity touches its
    limit (an arc that holds it) and where a holding torque reaches its bound
    (an arc that lets the velocity go), until the principle holds.
    """

    # -- the maximum principle -----------------------------------------------------------

    def certify(self) -> float:
        """
        Check the maximum principle at the solution of :meth:`sqp`; return the worst needle.

        The costate lambda(t) is the adjoint of the Lagrangian: from
        lambda(T) = -u (the end conditions' multipliers; zero position
        components for a stop) backwards through each arc's transition matrix,
        jumping by -u e at each entry condition and by +mu grad g at each
        path constraint. At the start of every step and at every arc's end,
        for each admissible control v other than the arc's (the corners of
        the torque box, and on an arc holding a velocity the other bound of
        the free joint's torque with the hold kept; none that pushes a
        velocity at its limit beyond it), the needle value
        lambda . (f(x, v) - f(x, u)) is what a short needle of v changes the
        Lagrangian by, per unit of its length. The worst (most negative) one
        is left in worst, worst_arc, worst_s, worst_c1, worst_c2.
        """
        flow = self.flow
        n = self.n
        lam = self.lam
        self.worst = _INF
        self.worst_arc = -1
        for slot in range(_SLOTS * n):
            self.nd_value[slot] = _INF
        if self.stop:
            lam[0] = 0.0
            lam[1] = 0.0
            lam[2] = -self.u_eq[0]
            lam[3] = -self.u_eq[1]
        else:
            for j in range(4):
                lam[j] = -self.u_eq[j]
        m_end = 2 if self.stop else 4
        for i in range(n - 1, -1, -1):
            # path constraints at this arc's end belong to the boundary: jump there
            for c in range(self.npc):
                if self.pc_arc[c] == i and self.pc_s[c] >= self.theta[i] and self.u_pc[c] > 0.0:
                    for j in range(4):
                        lam[j] += self.u_pc[c] * self.pc_gx[4 * c + j]
            first = flow.first_step[i]
            last = flow.first_step[i + 1]
            # the needles at the arc's end
            self._needles(i, self.theta[i], flow.xs[4 * i + 4], flow.xs[4 * i + 5],
                          flow.xs[4 * i + 6], flow.xs[4 * i + 7], lam)
            # ell = Phi_i^T lambda(end) + the interior path constraints' Phi(s)^T mu grad g
            ell = self.ell
            for r in range(4):
                acc = 0.0
                for m in range(4):
                    acc += flow.phi_end[16 * i + 4 * r + m] * lam[m]
                ell[r] = acc
            for k in range(last - 1, first - 1, -1):
                sk = flow.step_t[k]
                # v4 = ell + the interior path constraints after sk, mapped to the arc start
                for r in range(4):
                    self.v4[r] = ell[r]
                for c in range(self.npc):
                    if (self.pc_arc[c] == i and self.pc_s[c] > sk and self.pc_s[c] < self.theta[i]
                            and self.pc_s[c] > 0.0 and self.u_pc[c] > 0.0):
                        flow.dense_at(self._step_at(i, self.pc_s[c]), self.pc_s[c], _NY)
                        for r in range(4):
                            acc = 0.0
                            for m in range(4):
                                acc += flow.point[4 + 4 * r + m] * self.pc_gx[4 * c + m]
                            self.v4[r] += self.u_pc[c] * acc
                # lambda(sk) = Phi(sk)^-T v4
                for r in range(4):
                    for m in range(4):
                        self.m4[4 * r + m] = flow.step_y[_NY * k + 4 + 4 * r + m]  # Phi^T row r
                if not full_linalg._solve4(self.m4, self.v4):
                    continue
                self._needles(i, sk, flow.step_y[_NY * k], flow.step_y[_NY * k + 1],
                              flow.step_y[_NY * k + 2], flow.step_y[_NY * k + 3], self.v4)
            # lambda at the arc's start: ell plus all interior path constraints
            for r in range(4):
                self.v4[r] = ell[r]
            for c in range(self.npc):
                if (self.pc_arc[c] == i and self.pc_s[c] > 0.0 and self.pc_s[c] < self.theta[i]
                        and self.u_pc[c] > 0.0):
                    flow.dense_at(self._step_at(i, self.pc_s[c]), self.pc_s[c], _NY)
                    for r in range(4):
                        acc = 0.0
                        for m in range(4):
                            acc += flow.point[4 + 4 * r + m] * self.pc_gx[4 * c + m]
                        self.v4[r] += self.u_pc[c] * acc
            for r in range(4):
                lam[r] = self.v4[r]
            # jumps at this arc's start: path constraints at s = 0, entry conditions
            for c in range(self.npc):
                if self.pc_arc[c] == i and self.pc_s[c] <= 0.0 and self.u_pc[c] > 0.0:
                    for j in range(4):
                        lam[j] += self.u_pc[c] * self.pc_gx[4 * c + j]
            for a in range(self.nentry):
                if self.entry_arc[a] == i:
                    lam[2 + self.entry_joint[a]] -= self.u_eq[m_end + a]
        return self.worst

    def _needles(self, i: int, s: float, p1: float, p2: float, w1: float, w2: float,
                 lam: list[float]) -> None:
        """Evaluate the needle values of arc i at local time s, state x, costate lam."""
        flow = self.flow
        c1 = self.c1[i]
        c2 = self.c2[i]
        flow.evaluate(i, p1, p2, w1, w2, False)
        b1 = flow.law[2]
        b2 = flow.law[3]
        held1 = c1 == 2 or c1 == -2
        held2 = c2 == 2 or c2 == -2
        cross = c2 == 3 or c2 == -3
        at1 = held1 or cross or abs(w1) >= self.a1 * (1.0 - 1e-9)
        at2 = held2 or abs(w2) >= self.a2 * (1.0 - 1e-9)
        for v in range(4):
            s1 = 1 if v < 2 else -1
            s2 = 1 if v % 2 == 0 else -1
            if s1 == c1 and s2 == c2:
                continue
            acc = full_model.accelerations(self.J, self.I2, self.k, p1, p2, w1, w2,
                                           s1 * self.M - s2, s2)
            e1 = acc[0]
            e2 = acc[1]
            if at1 and e1 * w1 > 0.0:
                continue
            if at2 and e2 * w2 > 0.0:
                continue
            self._record(lam[2] * (e1 - b1) + lam[3] * (e2 - b2), i, s, s1, s2)
        ks = self.k * math.sin(p2 - p1)
        kc = self.k * math.cos(p2 - p1)
        if held1 and not held2:                 # keep the hold, the other torque of M2
            for sgn in range(2):
                s2 = 1 if sgn == 0 else -1
                if s2 == c2:
                    continue
                e2 = (s2 - ks * w1 * w1) / self.I2
                self._record(lam[3] * (e2 - b2), i, s, c1, s2)
        if held2 and not held1:                 # keep the hold, the other torque of M1
            for sgn in range(2):
                s1 = 1 if sgn == 0 else -1
                if s1 == c1:
                    continue
                e1 = (s1 * self.M - ks * (w1 * w1 - w2 * w2)) / (self.J + kc)
                self._record(lam[2] * (e1 - b1), i, s, s1, c2)
        den = self.I2 + kc
        if (held1 and not held2) or cross:
            hold = 1 if (c1 == 2 or c2 == 3) else -1
            for sgn in range(2):
                s1 = 1 if sgn == 0 else -1
                if cross and s1 == c1 or den <= 0.0:
                    continue
                # link 1's velocity held by M2, M1 at its bound s1 (M2 within its bound)
                e2 = (s1 * self.M + ks * (w2 * w2 - w1 * w1)) / den
                if abs(self.I2 * e2 + ks * w1 * w1) <= 1.0:
                    self._record(lam[3] * (e2 - b2), i, s, s1, 3 * hold)
            if cross:
                for sgn in range(2):            # held by M1 again, M2 at its bound s2
                    s2 = 1 if sgn == 0 else -1
                    e2 = (s2 - ks * w1 * w1) / self.I2
                    if abs(s2 - ks * w2 * w2 + kc * e2) <= self.M:
                        self._record(lam[3] * (e2 - b2), i, s, 2 * hold, s2)

    def _record(self, value: float, i: int, s: float, s1: int, s2: int) -> None:
        slot = _SLOTS * i + 7 * (s1 + 2) + s2 + 3
        if value < self.nd_value[slot]:
            self.nd_value[slot] = value
            self.nd_s[slot] = s
        if value < self.worst:
            self.worst = value
            self.worst_arc = i
            self.worst_s = s
            self.worst_c1 = s1
            self.worst_c2 = s2

    def _pick(self, banned: list[Needle]) -> bool:
        """Pick the worst needle of the last certify not in ``banned`` (worst_*); False: none."""
        signature = self._signature()
        best = -1
        value = 0.0
        for slot in range(_SLOTS * self.n):
            if self.nd_value[slot] < value:
                i = slot // _SLOTS
                s1 = (slot % _SLOTS) // 7 - 2
                s2 = slot % 7 - 3
                if (signature, i, s1, s2) in banned:
                    continue
                value = self.nd_value[slot]
                best = slot
        if best < 0:
            return False
        self.worst = value
        self.worst_arc = best // _SLOTS
        self.worst_s = self.nd_s[best]
        self.worst_c1 = (best % _SLOTS) // 7 - 2
        self.worst_c2 = best % 7 - 3
        return True

    # -- changes of the sequence ---------------------------------------------------------

    def solve(self, rounds: int, tol_end: float, needle: float) -> int:
        """
        Alternate :meth:`sqp` and :meth:`certify`, changing the sequence, for ``rounds`` rounds.

        Returns 0: the maximum principle holds (no needle below -``needle``),
        1: not certified within the rounds (or the changes cycle; the last
        solution stands), 2, 3: :meth:`sqp` failed (no motion found; 3 also
        where more than ``stall`` rounds in a row found none), 5: a
        round's solution is one in ``visited`` (the same sequence and T: an
        earlier solve went on from there to its certified end, and this one
        would repeat it), or an iterate of a round's :meth:`sqp` came within
        near_tol (1 + T) of one (that SQP would converge there). ``status``
        says the same; the sequence and T are the solution's. Each round's
        solution is appended to ``trail``.
        """
        banned: list[Needle] = []
        pending = None
        last = 0
        infeasible = 0
        for rnd in range(rounds):
            # (the visited solutions of this sequence: an iterate near one ends the solve)
            signature = self._signature()
            self.near = [seen[2] for seen in self.visited if seen[0] == signature]
            status = self.sqp(80, tol_end)
            if status == 1 and not self.stuck:
                status = self.sqp(80, tol_end)  # (again from the identity, unless it would
                #                                   repeat itself exactly)
            self.near = []
            if status == 6:
                self.status = 5
                return 5
            infeasible = infeasible + 1 if status == 4 else 0
            if infeasible > self.stall:         # (no motion of these sequences: given up)
                self.status = 3
                return 3
            if status >= 2 and status != 4:
                if status == 3 and self._violated():
                    continue                    # (a hold where the velocity overshoots)
                self.status = status
                return status
            last = status
            if self.trace:
                codes = [(self.c1[i], self.c2[i], round(self.tau[i], 5)) for i in range(self.n)]
                print(f'round {rnd}: sqp {status} T {self.T!r} arcs {codes}')
                print('   path', [(self.pc_arc[c], self.pc_slot[c], round(self.pc_s[c], 5),
                                   f'{self.pc_value[c]:.2e}', f'{self.u_pc[c]:.2e}')
                                  for c in range(self.npc)])
            cleaned = self._cleanup()
            if pending is not None and (not cleaned or pending[0] == self._signature()):
                if pending[0] == self._signature():
                    banned.append(pending)      # (the change came to nothing: not again)
                pending = None
            if cleaned:
                continue
            if status == 0:
                signature = self._signature()
                for seen in self.visited:
                    if seen[0] == signature and abs(seen[1] - self.T) <= 1e-9 * (1.0 + self.T):
                        self.status = 5
                        return 5
                self.trail.append((signature, self.T, tuple([self.theta[j]
                                                             for j in range(self.nt)])))
            if status == 0 or status == 4:
                touched = self._touch(banned)
                if touched >= 0:
                    pending = (self._signature(), self.pc_arc[touched], 9, self.pc_slot[touched])
                    self._touch_at(touched)
                    continue
            if status == 4 and self._violated():
                continue                        # (a hold where the velocity overshoots)
            if status == 1:
                break
            worst = self.certify()
            if worst >= -needle and status == 0:
                self.status = 0
                return 0
            # a velocity exactly at its limit (active, if only weakly): first try holding it
            touched = -1
            for c in range(self.npc):
                if self.pc_slot[c] < 2 and self.pc_value[c] > -1e-9:
                    if (self._signature(), self.pc_arc[c], 9, self.pc_slot[c]) not in banned:
                        touched = c
                        break
            if touched >= 0:
                pending = (self._signature(), self.pc_arc[touched], 9, self.pc_slot[touched])
                if self.trace:
                    print(f'  hold where a velocity touches its limit: arc {self.pc_arc[touched]} '
                          f'slot {self.pc_slot[touched]} s {self.pc_s[touched]:.5f}')
                self._touch_at(touched)
                continue
            if not self._pick(banned) or self.worst >= -needle:
                self.status = 1
                return 1
            worst = self.worst
            pending = (self._signature(), self.worst_arc, self.worst_c1, self.worst_c2)
            if self.trace:
                print(f'  needle {worst:.3e} at arc {self.worst_arc} s {self.worst_s:.5f}: '
                      f'{self.worst_c1} {self.worst_c2}')
            self._insert(self.worst_arc, self.worst_s, self.worst_c1, self.worst_c2)
        self.status = 1 if last <= 1 else last
        return self.status

    def cleanup_public(self) -> bool:
        """:meth:`_cleanup`, for a driver (the continuation)."""
        return self._cleanup()

    def touch_public(self) -> bool:
        """:meth:`_touch` and :meth:`_touch_at`, for a driver; True if the sequence changed."""
        best = self._touch([])
        if best < 0:
            return False
        self._touch_at(best)
        return True

    def trajectory(self, tol: float) -> full_trajectory.Trajectory | None:
        """
        Integrate the sequence once more, adaptively at ``tol``, and return its Trajectory.

        Also leaves end_error (the largest deviation of the end state from the
        target at rest, or of the end velocities from rest for a stop) and
        violation (the largest path constraint value, relative) of that
        integration. None if the integration failed.
        """
        flow = self.flow
        self._layout()
        for j in range(self.nt):
            flow.theta[j] = self.theta[j]
        flow.frozen = False
        if not flow.integrate(tol, False, True):
            return None
        n = self.n
        err = 0.0
        for j in range(4):
            if self.stop and j < 2:
                continue
            e = abs(flow.xs[4 * n + j] - self.target[j])
            if e > err:
                err = e
        self.end_error = err
        viol = -_INF
        for c in range(4 * n):
            if flow.peak[c] > viol:
                viol = flow.peak[c]
        self.violation = viol
        arcs = []
        start = 0.0
        for i in range(n):
            m1 = self.v1[i] if self.c1[i] == 0 else self.c1[i] * self.M
            m2 = self.v2[i] if self.c2[i] == 0 else float(self.c2[i])
            arcs.append((self.c1[i], self.c2[i], start, m1, m2))
            start += self.theta[i]
        steps = []
        for i in range(n):
            start = arcs[i][2]
            for idx in range(flow.first_step[i], flow.first_step[i + 1]):
                flow.dense_step(idx, 4)
                row = [flow.step_y[28 * idx + j] for j in range(4)]
                for r in range(7):
                    for j in range(4):
                        row.append(flow.dense[28 * r + j])
                steps.append((i, start + flow.step_t[idx], flow.step_h[idx], row))
                # the constraints inside the step, on its dense output (a velocity may
                # peak between the steps' ends, where the integration samples them)
                for m in range(1, 16):
                    t = flow.step_t[idx] + flow.step_h[idx] * m / 16.0
                    for q in range(4):
                        v = self._slot_value(i, q, t)
                        held = (self._hold1(i) != 0) if q == 0 else (
                            (self.c2[i] == 2 or self.c2[i] == -2) if q == 1 else (
                                not (self.c1[i] == 2 or self.c1[i] == -2) if q == 2 else
                                not (self.c2[i] == 2 or self.c2[i] == -2
                                     or self.c2[i] == 3 or self.c2[i] == -3)))
                        if not held and v > viol:
                            viol = v
        self.violation = viol
        T = 0.0
        for i in range(n):
            T += self.theta[i]
        return full_trajectory.Trajectory(self.J, self.I2, self.M, self.k, arcs, T, steps)

    def pick(self, banned: list[Needle]) -> bool:
        """:meth:`_pick`: the worst needle not in ``banned``, into worst_*; False if none."""
        return self._pick(banned)

    def insert(self, i: int, s: float, c1: int, c2: int) -> None:
        """:meth:`_insert`: an arc (c1, c2) of zero length into arc i at local time s."""
        self._insert(i, s, c1, c2)

    def violated(self) -> bool:
        """:meth:`_violated`: a hold at the worst path violation; True if there was one."""
        return self._violated()

    def touch_at(self, c: int) -> None:
        """:meth:`_touch_at`: the change of the sequence at path constraint c."""
        self._touch_at(c)

    def signature(self) -> tuple[int, ...]:
        """Return the sequence's codes, as a tuple (equal sequences of codes, equal tuples)."""
        return self._signature()

    def _signature(self) -> tuple[int, ...]:
        return tuple([self.c1[i] * 8 + self.c2[i] for i in range(self.n)])

    def _cleanup(self) -> bool:
        """Drop arcs of zero length, merge equal neighbours, free torques at a bound to bangs."""
        changed = False
        m = 0
        for i in range(self.n):
            if self.c1[i] == 0 and abs(self.v1[i]) >= self.M * (1.0 - 1e-12):
                self.c1[i] = 1 if self.v1[i] > 0.0 else -1
                changed = True
            if self.c2[i] == 0 and abs(self.v2[i]) >= 1.0 - 1e-12:
                self.c2[i] = 1 if self.v2[i] > 0.0 else -1
                changed = True
            if self.tau[i] <= 1e-14 and self.n > 1:
                changed = True
                continue
            if (m > 0 and self.c1[m - 1] == self.c1[i] and self.c2[m - 1] == self.c2[i]
                    and self.c1[i] != 0 and self.c2[i] != 0):
                self.tau[m - 1] += self.tau[i]
                changed = True
                continue
            self.c1[m] = self.c1[i]
            self.c2[m] = self.c2[i]
            self.tau[m] = self.tau[i]
            self.v1[m] = self.v1[i]
            self.v2[m] = self.v2[i]
            m += 1
        self.n = m
        if changed:
            self._layout()
        return changed

    def _touch(self, banned: list[Needle]) -> int:
        """
        Return the path constraint where to change the sequence, -1 if none.

        A velocity at its limit on an arc that does not hold it: an arc that
        holds it, there. A holding torque at its bound: an arc with that torque
        at the bound (the velocity leaves its limit), there. The constraint with
        the largest multiplier first; none whose change on this sequence came to
        nothing (``banned``: the same change at the same place).
        """
        best = -1
        big = 1e-10
        signature = self._signature()
        for c in range(self.npc):
            if self.u_pc[c] > big and self.pc_value[c] > -1e-9:
                if (signature, self.pc_arc[c], 9, self.pc_slot[c]) in banned:
                    continue
                big = self.u_pc[c]
                best = c
        return best

    def _violated(self) -> bool:
        """Where the QP failed: a hold (or release) at the worst path violation; True if any."""
        best = -1
        big = 1e-9
        for c in range(self.npc):
            if self.pc_value[c] > big:
                big = self.pc_value[c]
                best = c
        if best < 0 or self.n + 2 > 60:
            return False
        self._touch_at(best)
        return True

    def _touch_at(self, best: int) -> None:
        """
        Change the sequence at path constraint ``best`` (see :meth:`_touch`).

        Where the constraint is violated, the new arc spans the interval of
        the violation (:meth:`_insert_over`), else it has zero length.
        """
        i = self.pc_arc[best]
        q = self.pc_slot[best]
        s = self.pc_s[best]
        flow = self.flow
        if s <= 0.0:
            x = 4 * i
            for j in range(4):
                self.v4[j] = flow.xs[x + j]
        elif s >= self.tau[i]:
            x = 4 * i + 4
            for j in range(4):
                self.v4[j] = flow.xs[x + j]
        else:
            flow.dense_at(self._step_at(i, s), s, 4)
            for j in range(4):
                self.v4[j] = flow.point[j]
        c1 = self.c1[i]
        c2 = self.c2[i]
        p = self.v4[1] - self.v4[0]
        ks = self.k * math.sin(p)
        kc = self.k * math.cos(p)
        w1 = self.v4[2]
        w2 = self.v4[3]
        sign1 = 1 if w1 > 0.0 else -1
        if q < 2:
            code = 2 if self.v4[2 + q] > 0.0 else -2
            if q == 0:
                if (c1 == 1 or c1 == -1) and (c2 == 1 or c2 == -1 or c2 == 0):
                    # M1 at its bound: held by M1 only within M1's bound, else by M2
                    m2 = self.v2[i] if c2 == 0 else float(c2)
                    m1 = m2 - ks * w2 * w2 + kc * (m2 - ks * w1 * w1) / self.I2
                    den = self.I2 + kc
                    if abs(m1) > self.M and den > 0.0:
                        m2 = (self.I2 * (c1 * self.M + ks * (w2 * w2 - w1 * w1)) / den
                              + ks * w1 * w1)
                        if abs(m2) <= 1.0:
                            self._insert_over(i, q, s, c1, 3 * sign1)
                            return
                self._insert_over(i, q, s, code, c2)
            else:
                self._insert_over(i, q, s, c1, code)
        else:
            flow.evaluate(i, self.v4[0], self.v4[1], self.v4[2], self.v4[3], False)
            joint = q - 2
            code = 1 if flow.law[joint] > 0.0 else -1
            if joint == 0:
                # M1 at its bound: M2 takes the hold over where it can (within its
                # bound, link 2 not held itself); else link 1 lets go of its limit
                den = self.I2 + kc
                m2 = 2.0
                if den > 0.0 and c2 != 2 and c2 != -2:
                    m2 = (self.I2 * (code * self.M + ks * (w2 * w2 - w1 * w1)) / den
                          + ks * w1 * w1)
                if abs(m2) <= 1.0 or (code != sign1 and abs(m2) < 2.0):
                    self._insert_over(i, q, s, code, 3 * sign1)
                else:
                    self._insert_over(i, q, s, code, c2)
            elif c2 == 3 or c2 == -3:
                # M2 holding link 1 at its bound: let go where that slows link 1
                # down, else M1 holds again (M2 at its bound)
                if code != sign1:
                    self._insert_over(i, q, s, c1, code)
                else:
                    self._insert_over(i, q, s, 2 * sign1, code)
            else:
                self._insert_over(i, q, s, c1, code)

    def _insert_over(self, i: int, q: int, s: float, c1: int, c2: int) -> None:
        """
        Insert an arc (c1, c2) into arc i where its path constraint q is violated, about s.

        The arc spans the interval around s where the constraint's value is
        positive (its ends by bisection on the dense output), so that the
        SQP starts from a sequence that no longer holds the violation; where
        it is not violated (or only at an end of the arc) the arc has zero
        length, at s.
        """
        tau = self.tau[i]
        if s <= 0.0 or s >= tau or self._slot_value(i, q, s) <= 1e-6:
            self._insert(i, s, c1, c2)
            return
        lo = self._edge(i, q, s, 0.0)
        hi = self._edge(i, q, s, tau)
        n = self.n
        self._insert(i, lo, c1, c2)
        if self.n == n:
            return
        at = i + 1 if self.n == n + 2 else i
        length = min(hi - lo, self.tau[at + 1])
        self.tau[at] = length
        self.tau[at + 1] -= length
        self.settled = False                    # (a motion other than the one integrated)
        self._layout()

    def _edge(self, i: int, q: int, inside: float, outside: float) -> float:
        """Return where arc i's constraint q stops being violated, from inside towards outside."""
        tol = 1e-12 * (1.0 + self.tau[i])
        for it in range(50):                    # (bisection: violated at inside, not outside)
            if abs(outside - inside) <= tol:
                break
            mid = 0.5 * (inside + outside)
            if self._slot_value(i, q, mid) > 0.0:
                inside = mid
            else:
                outside = mid
        return inside

    def _insert(self, i: int, s: float, c1: int, c2: int) -> None:
        """Insert an arc (c1, c2) of zero length into arc i at local time s (splitting it)."""
        n = self.n
        if n + 2 > 60 or self.nt + 6 > 90:     # (the capacity: 60 arcs, 90 variables)
            return
        tau = self.tau[i]
        eps = 1e-12 * (1.0 + tau)
        if s <= eps:
            at = i
            split = False
        elif s >= tau - eps:
            at = i + 1
            split = False
        else:
            at = i + 1
            split = True
        shift = 2 if split else 1
        for j in range(n - 1, at - 1, -1):
            self.c1[j + shift] = self.c1[j]
            self.c2[j + shift] = self.c2[j]
            self.tau[j + shift] = self.tau[j]
            self.v1[j + shift] = self.v1[j]
            self.v2[j + shift] = self.v2[j]
        if split:
            self.c1[at + 1] = self.c1[i]
            self.c2[at + 1] = self.c2[i]
            self.tau[at + 1] = tau - s
            self.v1[at + 1] = self.v1[i]
            self.v2[at + 1] = self.v2[i]
            self.tau[i] = s
        self.c1[at] = c1
        self.c2[at] = c2
        self.tau[at] = 0.0
        self.v1[at] = 0.0
        self.v2[at] = 0.0
        self.n = n + shift
        self._layout()


#: The compiled kernel of this module, when it was built from this source (kernel.py).
KERNEL = kernel.load(globals(), ('Planner',))

"""
The full two-link model (link 2's centre of mass off joint 2): its equations and its flow (no ROS).

The equations (derived in :mod:`plant`'s docstring; the paper's absolute
angles phi1, phi2, the horizontal plane)::

    H(phi) phi'' + h(phi, phi') = Q,   Q = (M1 - M2, M2),
    H = [[I1 + m2 L^2, k c], [k c, I2]],  h = (-k s phi2'^2, k s phi1'^2),

k = m2 d L, c = cos(phi2 - phi1), s = sin(phi2 - phi1). :func:`accelerations`
is their one home: the planner of the full model (:mod:`full_planner`) and
the simulated arm (:mod:`plant`) both call it. With k = 0 they are (2.1).

In the dimensionless variables (2.6) the inertias are J = I1 + 1 and I2, the
coupling k = d / L, the torque limits M (of M1) and 1 (of M2), the velocity
limits a1 and a2; |k| < sqrt(I2) (link 2's inertia about its centre of mass
I2 - k^2 is positive) and J I2 - k^2 c^2 > 0 always.

A motion of the planner is a sequence of **arcs**, each with a control law
per joint, its code: +-1 the torque at its bound (+-M for M1, +-1 for M2),
0 a constant torque that is a variable of the optimisation, +-2 the joint's
velocity held at its limit (+-a1 or +-a2) by the torque that keeps it there,
a function of the state (the equations solved for it; both joints held: both
torques). M2's code +-3 (M1's +-1) holds link 1's velocity at +-a1 with M2
while M1 is at its bound: through the coupling link 2's torque moves link 1
too, so where M1 saturates, M2 may keep link 1 on its limit (possible
where M1^0 / (1 + k c / I2) is within M2^0; see docs/theory.md).
:class:`Flow` integrates the model along such a sequence (DOP853,
the 8(5,3) Runge-Kutta pair of Dormand and Prince with its dense output of
order 7, error control on the state) together with the variational
equations: the state transition matrix of each arc and the sensitivities of
the end state to each arc's duration and each free torque, the derivatives
that the planner's Newton and SQP iterations need, of the very numbers the
integration produces. (The arcs' laws live with the flow: the compiler
inlines them into its steps.)

The full model's other modules, each computing one thing:
:mod:`full_trajectory` a planned motion at any instant; :mod:`full_linalg`
the small dense solves; :mod:`full_qp` the QP; :mod:`full_constraints` the
problem on a sequence of arcs (its variables, constraints and their
gradients); :mod:`full_sqp` the SQP on the arc durations;
:mod:`full_structure` the maximum principle's check and the changes of the
sequence (:class:`full_structure.Planner`); :mod:`full_relay` the
minimum-switching relay's Newton method.

Compiled by Cython with the C types of full_model.pxd, as one group with the
other modules of the full model (kernel.py); as Python it computes the same
numbers.
"""

from __future__ import annotations

from collections.abc import Sequence
import math

from twolink_reach_ros.core import kernel

#: Arc codes of a joint: torque at +-bound, a free constant torque, velocity held.
BANG_POSITIVE, BANG_NEGATIVE, FREE, HOLD_POSITIVE, HOLD_NEGATIVE = 1, -1, 0, 2, -2
#: M2's codes where it holds link 1's velocity at +-a1 (M1 at its bound, code +-1).
CROSS_POSITIVE, CROSS_NEGATIVE = 3, -3


#: Whether this module runs compiled (kernel.py): its fixed arrays are then C
#: arrays, which need no list to start from.
_COMPILED = not __file__.endswith('.py')
_INF = float('inf')
#: The most arcs of a sequence, free torques, and steps of one integration.
MAX_ARCS = 64
MAX_THETA = 96
MAX_STEPS = 8192
#: The augmented state: x (4), the transition matrix (16), two sensitivity columns (8).
NY = 28
_NY = NY
# DOP853 (Hairer, Norsett, Wanner; the coefficients of scipy.integrate's DOP853):
# the nodes, the stage matrix (nonzero entries of rows 1 to 15, row 12 = the weights
# of the 8th-order solution), the two error estimators and the dense output.
_C = (0.0, 0.05260015195876773, 0.0789002279381516, 0.1183503419072274, 0.2816496580927726,
      0.3333333333333333, 0.25, 0.3076923076923077, 0.6512820512820513, 0.6,
      0.8571428571428571, 1.0, 1.0, 0.1, 0.2, 0.7777777777777778)
_A_START = (0, 1, 3, 5, 8, 11, 15, 20, 26, 33, 41, 50, 58, 66, 74, 82)
_A_INDEX = (0, 0, 1, 0, 2, 0, 2, 3, 0, 3, 4, 0, 3, 4, 5, 0, 3, 4, 5, 6, 0, 3, 4, 5, 6, 7, 0, 3,
            4, 5, 6, 7, 8, 0, 3, 4, 5, 6, 7, 8, 9, 0, 3, 4, 5, 6, 7, 8, 9, 10, 0, 5, 6, 7, 8,
            9, 10, 11, 0, 6, 7, 8, 9, 10, 11, 12, 0, 5, 6, 7, 10, 11, 12, 13, 0, 5, 6, 7, 8,
            12, 13, 14)
#: The offsets in K of the stages of _A_INDEX (rows of NY), looked up rather than multiplied.
_A_ROW = tuple(_NY * index for index in _A_INDEX)
_A_VALUE = (
    0.05260015195876773, 0.0197250569845379, 0.0591751709536137, 0.02958758547680685,
    0.08876275643042054, 0.2413651341592667, -0.8845494793282861, 0.924834003261792,
    0.037037037037037035, 0.17082860872947386, 0.12546768756682242, 0.037109375,
    0.17025221101954405, 0.06021653898045596, -0.017578125, 0.03709200011850479,
    0.17038392571223998, 0.10726203044637328, -0.015319437748624402, 0.008273789163814023,
    0.6241109587160757, -3.3608926294469414, -0.868219346841726, 27.59209969944671,
    20.154067550477894, -43.48988418106996, 0.47766253643826434, -2.4881146199716677,
    -0.590290826836843, 21.230051448181193, 15.279233632882423, -33.28821096898486,
    -0.020331201708508627, -0.9371424300859873, 5.186372428844064, 1.0914373489967295,
    -8.149787010746927, -18.52006565999696, 22.739487099350505, 2.4936055526796523,
    -3.0467644718982196, 2.273310147516538, -10.53449546673725, -2.0008720582248625,
    -17.9589318631188, 27.94888452941996, -2.8589982771350235, -8.87285693353063,
    12.360567175794303, 0.6433927460157636, 0.054293734116568765, 4.450312892752409,
    1.8915178993145003, -5.801203960010585, 0.3111643669578199, -0.1521609496625161,
    0.20136540080403034, 0.04471061572777259, 0.056167502283047954, 0.25350021021662483,
    -0.2462390374708025, -0.12419142326381637, 0.15329179827876568, 0.00820105229563469,
    0.007567897660545699, -0.008298, 0.03183464816350214, 0.028300909672366776,
    0.053541988307438566, -0.05492374857139099, -0.00010834732869724932,
    0.0003825710908356584, -0.00034046500868740456, 0.1413124436746325,
    -0.42889630158379194, -4.697621415361164, 7.683421196062599, 4.06898981839711,
    0.3567271874552811, -0.0013990241651590145, 2.9475147891527724, -9.15095847217987)
_E3 = (-0.18980075407240762, 0.0, 0.0, 0.0, 0.0, 4.450312892752409, 1.8915178993145003,
       -5.801203960010585, -0.4226823213237919, -0.1521609496625161, 0.20136540080403034,
       0.02265179219836082)
_E5 = (0.01312004499419488, 0.0, 0.0, 0.0, 0.0, -1.2251564463762044, -0.4957589496572502,
       1.6643771824549864, -0.35032884874997366, 0.3341791187130175, 0.08192320648511571,
       -0.022355307863886294)
_D = (-8.428938276109013, 0.0, 0.0, 0.0, 0.0, 0.5667149535193777, -3.0689499459498917,
      2.38466765651207, 2.117034582445028, -0.871391583777973, 2.2404374302607883,
      0.6315787787694688, -0.08899033645133331, 18.148505520854727, -9.194632392478356,
      -4.436036387594894, 10.427508642579134, 0.0, 0.0, 0.0, 0.0, 242.28349177525817,
      165.20045171727028, -374.5467547226902, -22.113666853125306, 7.733432668472264,
      -30.674084731089398, -9.332130526430229, 15.697238121770845, -31.139403219565178,
      -9.35292435884448, 35.81684148639408, 19.985053242002433, 0.0, 0.0, 0.0, 0.0,
      -387.0373087493518, -189.17813819516758, 527.8081592054236, -11.57390253995963,
      6.8812326946963, -1.0006050966910838, 0.7777137798053443, -2.778205752353508,
      -60.19669523126412, 84.32040550667716, 11.99229113618279, -25.69393346270375, 0.0,
      0.0, 0.0, 0.0, -154.18974869023643, -231.5293791760455, 357.6391179106141,
      93.40532418362432, -37.45832313645163, 104.0996495089623, 29.8402934266605,
      -43.53345659001114, 96.32455395918828, -39.17726167561544, -149.72683625798564)


def accelerations(inertia_psi: float, inertia2: float, k: float, phi1: float, phi2: float,
                  w1: float, w2: float, q1: float, q2: float) -> tuple[float, float]:
    """
    Return (phi1'', phi2'') of the full model under the generalized forces (q1, q2).

    ``inertia_psi`` = I1 + m2 L^2, ``inertia2`` = I2 (about O2), ``k`` =
    m2 d L, in any consistent units (SI, or the dimensionless (2.6): J, I2,
    d / L); absolute angles and velocities; (q1, q2) = (M1 - M2, M2) plus any
    other joint forces mapped likewise (friction, in :mod:`plant`).
    """
    out = [0.0, 0.0]
    _solve(inertia_psi, inertia2, k * math.sin(phi2 - phi1), k * math.cos(phi2 - phi1),
           w1, w2, q1, q2, out, 0)
    return out[0], out[1]


def _solve(inertia_psi: float, inertia2: float, ks: float, kc: float, w1: float, w2: float,
           q1: float, q2: float, out: list[float], at: int) -> None:
    """
    Solve the equations (their one home): H a = q - h, by the Schur complement of I2.

    ks = k s, kc = k c (s, c of phi2 - phi1); the accelerations into
    out[at], out[at + 1].
    """
    r1 = q1 + ks * w2 * w2                               # Q1 - h1, h1 = -k s phi2'^2
    r2 = q2 - ks * w1 * w1                               # Q2 - h2, h2 = k s phi1'^2
    a1 = (r1 - kc * r2 / inertia2) / (inertia_psi - kc * kc / inertia2)
    out[at] = a1
    out[at + 1] = (r2 - kc * a1) / inertia2


def _arc_law(J: float, I2: float, k: float, c1: int, c2: int, m1: float, m2: float, p1: float,
             p2: float, w1: float, w2: float, jac: bool, law: list[float]) -> None:
    """
    Evaluate an arc's control law at a state into ``law`` (16 numbers, dimensionless).

    Codes c1, c2 (see the module docstring); m1, m2 the torques of joints
    not held (their bounds or free values). law[0:2] the torques (M1, M2),
    law[2:4] the accelerations; with ``jac``: law[4:8] and law[8:12] the
    gradients of phi1'' and phi2'' with respect to (phi1, phi2, phi1',
    phi2'), law[12:14] and law[14:16] their derivatives with respect to M1
    and M2 where those are free (code 0). A joint held at its velocity limit
    has acceleration 0 and the torque the equations give for it.
    """
    s = math.sin(p2 - p1)
    c = math.cos(p2 - p1)
    ks = k * s
    kc = k * c
    held1 = c1 == 2 or c1 == -2
    held2 = c2 == 2 or c2 == -2
    for j in range(4, 16):
        law[j] = 0.0
    if c2 == 3 or c2 == -3:                     # phi1'' = 0 held by M2, M1 = m1 at its bound:
        den = I2 + kc                           # the sum of both equations gives phi2''
        if -1e-12 < den < 1e-12:                # (M2 has no hold on link 1 there)
            den = 1e-12
        acc2 = (m1 + ks * (w2 * w2 - w1 * w1)) / den
        law[0] = m1
        law[1] = I2 * acc2 + ks * w1 * w1
        law[2] = 0.0
        law[3] = acc2
        if jac:
            g = (kc * (w2 * w2 - w1 * w1) + ks * acc2) / den     # d phi2'' / dq
            law[8] = -g
            law[9] = g
            law[10] = -2.0 * ks * w1 / den
            law[11] = 2.0 * ks * w2 / den
        return
    if held1 and held2:                         # both velocities held: the torques that hold them
        m2 = ks * w1 * w1
        law[0] = m2 - ks * w2 * w2
        law[1] = m2
        law[2] = 0.0
        law[3] = 0.0
        return
    if held1:                                   # phi1'' = 0: eq. 2 gives phi2'', eq. 1 M1
        acc2 = (m2 - ks * w1 * w1) / I2
        law[0] = m2 - ks * w2 * w2 + kc * acc2
        law[1] = m2
        law[2] = 0.0
        law[3] = acc2
        if jac:
            g = -kc * w1 * w1 / I2              # d phi2'' / dq, q = phi2 - phi1
            law[8] = -g
            law[9] = g
            law[10] = -2.0 * ks * w1 / I2
            if c2 == 0:
                law[15] = 1.0 / I2
        return
    if held2:                                   # phi2'' = 0: eq. 2 gives M2, the sum phi1''
        den = J + kc
        acc1 = (m1 - ks * (w1 * w1 - w2 * w2)) / den
        law[0] = m1
        law[1] = kc * acc1 + ks * w1 * w1
        law[2] = acc1
        law[3] = 0.0
        if jac:
            g = (-kc * (w1 * w1 - w2 * w2) + ks * acc1) / den
            law[4] = -g
            law[5] = g
            law[6] = -2.0 * ks * w1 / den
            law[7] = 2.0 * ks * w2 / den
            if c1 == 0:
                law[12] = 1.0 / den
        return
    _solve(J, I2, ks, kc, w1, w2, m1 - m2, m2, law, 2)
    law[0] = m1
    law[1] = m2
    if jac:
        acc1 = law[2]
        acc2 = law[3]
        det = J * I2 - kc * kc
        # H^-1 = [[I2, -kc], [-kc, J]] / det applied to d(Q - h - H a) / dx
        e1 = kc * w2 * w2 + ks * acc2           # d / dq
        e2 = -kc * w1 * w1 + ks * acc1
        g1 = (I2 * e1 - kc * e2) / det
        g2 = (J * e2 - kc * e1) / det
        law[4] = -g1
        law[5] = g1
        law[8] = -g2
        law[9] = g2
        e2 = -2.0 * ks * w1                     # d / dw1: (0, e2)
        law[6] = -kc * e2 / det
        law[10] = J * e2 / det
        e1 = 2.0 * ks * w2                      # d / dw2: (e1, 0)
        law[7] = I2 * e1 / det
        law[11] = -kc * e1 / det
        if c1 == 0:                             # dQ / dM1 = (1, 0)
            law[12] = I2 / det
            law[14] = -kc / det
        if c2 == 0:                             # dQ / dM2 = (-1, 1)
            law[13] = (-I2 - kc) / det
            law[15] = (kc + J) / det


class Flow:
    """
    The full model's flow along a sequence of arcs, with its sensitivities (dimensionless, 2.6).

    ``J``, ``I2``, ``k``: the inertias and the coupling; ``M``, ``a1``,
    ``a2``: the torque limit of M1 (that of M2 is 1) and the velocity
    limits. :meth:`set_arcs` gives the sequence (codes of both joints per
    arc, and the index in theta of each free torque); :meth:`run`
    integrates it from a state for the arc durations and free torques theta
    and leaves: the state at every arc boundary (``xs``), the Jacobian of
    each boundary state with respect to theta (``jac``, when asked), the
    largest constraint value of every arc on its steps (``peak``: a velocity
    of a joint not held over its limit, relative, or a holding torque over
    its bound), and every step (``steps``) for dense output and the costate.
    """

    def __init__(self, J: float, I2: float, M: float, a1: float, a2: float, k: float) -> None:
        self.J = J
        self.I2 = I2
        self.M = M
        self.a1 = a1
        self.a2 = a2
        self.k = k
        self.n = 0
        self.ntheta = 0
        self.nsteps = 0
        self.tol = 1e-12
        self.failed = 0
        self.cached = -1
        self.frozen = False
        self.frozen_err = 0.0
        self.wild1 = 10.0 * a1 + 1.0            # velocities beyond which a trial is abandoned
        self.wild2 = 10.0 * a2 + 1.0
        if not _COMPILED:                       # (C arrays need no lists)
            self.sched = [0.0] * 8192
            self.sched_first = [0] * 65
            self.code1 = [0] * 64
            self.code2 = [0] * 64
            self.free1 = [0] * 64
            self.free2 = [0] * 64
            self.theta = [0.0] * 96
            self.xs = [0.0] * 260
            self.jac = [0.0] * 24960
            self.fend = [0.0] * 256
            self.peak = [0.0] * 256
            self.peak_step = [0] * 256
            self.peak_at = [0.0] * 256
            self.first_step = [0] * 65
            self.step_t = [0.0] * 8192
            self.step_h = [0.0] * 8192
            self.step_y = [0.0] * 229376
            self.y = [0.0] * 28
            self.ynew = [0.0] * 28
            self.stage = [0.0] * 28
            self.K = [0.0] * 448
            self.dense = [0.0] * 196
            self.law = [0.0] * 16
            self.x0 = [0.0] * 4
            self.phi_end = [0.0] * 1024
            self.point = [0.0] * 28

    # -- the arcs and their control laws -------------------------------------------------

    def set_arcs(self, n: int, codes1: Sequence[int], codes2: Sequence[int], free1: Sequence[int],
                 free2: Sequence[int], ntheta: int) -> None:
        """Set the sequence: n arcs, each joint's code and free-torque index (-1: none)."""
        if n > MAX_ARCS or ntheta > MAX_THETA:
            raise ValueError(f'full_model: {n} arcs or {ntheta} variables, beyond the capacity')
        self.n = n
        self.ntheta = ntheta
        for i in range(n):
            self.code1[i] = codes1[i]
            self.code2[i] = codes2[i]
            self.free1[i] = free1[i]
            self.free2[i] = free2[i]

    def evaluate(self, i: int, p1: float, p2: float, w1: float, w2: float, jac: bool) -> None:
        """Evaluate arc ``i``'s law at a state into ``self.law`` (:func:`_arc_law`)."""
        c1 = self.code1[i]
        c2 = self.code2[i]
        if c1 == 0:
            m1 = self.theta[self.free1[i]]
        else:
            m1 = c1 * self.M
        if c2 == 0:
            m2 = self.theta[self.free2[i]]
        else:
            m2 = float(c2)
        _arc_law(self.J, self.I2, self.k, c1, c2, m1, m2, p1, p2, w1, w2, jac, self.law)

    def _width(self, i: int, ny: int) -> int:
        """
        Return how many of the first ny components of y arc ``i``'s flow changes.

        The sensitivity columns to the free torques (y[20:24] to M1's, y[24:28]
        to M2's) start each arc at zero, and an arc without that free torque
        leaves them there: their stages and right-hand sides are zeros, and
        are not computed (8 of the 28 components on a sequence of bangs and
        holds).
        """
        if ny <= 20 or self.code2[i] == 0:
            return ny
        if self.code1[i] == 0:
            return 24
        return 20

    # -- integration ---------------------------------------------------------------------

    def _rhs(self, i: int, y: list[float], row: int, ny: int) -> None:
        """Write the augmented vector field of arc ``i`` at ``y`` (ny numbers) to K's ``row``."""
        aug = ny > 4
        self.evaluate(i, y[0], y[1], y[2], y[3], aug)
        law = self.law
        out = self.K
        o = row * _NY
        out[o] = y[2]
        out[o + 1] = y[3]
        out[o + 2] = law[2]
        out[o + 3] = law[3]
        if not aug:
            return
        # the gradients of phi1'' and phi2'' and each column's entries in locals: read
        # once, where the compiler must read them again after each store to K (which
        # might overlap them)
        g10 = law[4]
        g11 = law[5]
        g12 = law[6]
        g13 = law[7]
        g20 = law[8]
        g21 = law[9]
        g22 = law[10]
        g23 = law[11]
        for col in range((ny - 4) // 4):        # (ny: 20, 24 or 28, see _width)
            b = 4 + 4 * col
            v0 = y[b]
            v1 = y[b + 1]
            v2 = y[b + 2]
            v3 = y[b + 3]
            out[o + b] = v2
            out[o + b + 1] = v3
            out[o + b + 2] = g10 * v0 + g11 * v1 + g12 * v2 + g13 * v3
            out[o + b + 3] = g20 * v0 + g21 * v1 + g22 * v2 + g23 * v3
        if ny > 20:                             # the free torques' columns: + df / dM
            out[o + 22] += law[12]
            out[o + 23] += law[14]
        if ny > 24:
            out[o + 26] += law[13]
            out[o + 27] += law[15]

    def _stages(self, i: int, y: list[float], h: float, ny: int, last: int) -> None:
        """Fill self.K with DOP853's stages 1 to ``last`` from y (stage 0 given), step h."""
        stages = self.K
        stage = self.stage
        for s in range(1, last + 1):
            lo = _A_START[s - 1]
            hi = _A_START[s]
            # eight components at a time, then four (ny is 4, 20, 24 or 28: the state, then
            # the columns of the variational equations), each sum in a register of its own:
            # the same sums in the same order as one component at a time, with an eighth
            # of the loads of the coefficients and their stages' offsets
            j = 0
            while j + 8 <= ny:
                acc0 = 0.0
                acc1 = 0.0
                acc2 = 0.0
                acc3 = 0.0
                acc4 = 0.0
                acc5 = 0.0
                acc6 = 0.0
                acc7 = 0.0
                for a in range(lo, hi):
                    coef = _A_VALUE[a]
                    at = _A_ROW[a] + j
                    acc0 += coef * stages[at]
                    acc1 += coef * stages[at + 1]
                    acc2 += coef * stages[at + 2]
                    acc3 += coef * stages[at + 3]
                    acc4 += coef * stages[at + 4]
                    acc5 += coef * stages[at + 5]
                    acc6 += coef * stages[at + 6]
                    acc7 += coef * stages[at + 7]
                stage[j] = y[j] + h * acc0
                stage[j + 1] = y[j + 1] + h * acc1
                stage[j + 2] = y[j + 2] + h * acc2
                stage[j + 3] = y[j + 3] + h * acc3
                stage[j + 4] = y[j + 4] + h * acc4
                stage[j + 5] = y[j + 5] + h * acc5
                stage[j + 6] = y[j + 6] + h * acc6
                stage[j + 7] = y[j + 7] + h * acc7
                j += 8
            if j < ny:
                acc0 = 0.0
                acc1 = 0.0
                acc2 = 0.0
                acc3 = 0.0
                for a in range(lo, hi):
                    coef = _A_VALUE[a]
                    at = _A_ROW[a] + j
                    acc0 += coef * stages[at]
                    acc1 += coef * stages[at + 1]
                    acc2 += coef * stages[at + 2]
                    acc3 += coef * stages[at + 3]
                stage[j] = y[j] + h * acc0
                stage[j + 1] = y[j + 1] + h * acc1
                stage[j + 2] = y[j + 2] + h * acc2
                stage[j + 3] = y[j + 3] + h * acc3
            self._rhs(i, stage, s, ny)

    def run(self, x0: Sequence[float], theta: Sequence[float], tol: float, with_jac: bool,
            record: bool) -> bool:
        """
        Integrate the arcs from the state ``x0`` for the durations and free torques ``theta``.

        Returns False if an integration failed (too many steps, a step too
        small, a state not finite): ``failed`` then says which arc + 1. With
        ``with_jac`` the Jacobians of the boundary states; with ``record``
        every step is kept (for dense output and the costate; the Jacobian
        must be on).
        """
        for j in range(self.ntheta):
            self.theta[j] = theta[j]
        for j in range(4):
            self.x0[j] = x0[j]
        return self.integrate(tol, with_jac, record)

    def integrate(self, tol: float, with_jac: bool, record: bool) -> bool:
        """:meth:`run` from ``x0`` and ``theta`` as they are set."""
        n = self.n
        nt = self.ntheta
        self.tol = tol
        self.failed = 0
        self.nsteps = 0
        self.cached = -1
        ny = _NY if with_jac else 4
        for j in range(4):
            self.xs[j] = self.x0[j]
        if with_jac:
            for j in range(4 * nt):
                self.jac[j] = 0.0
        h_next = 0.0
        for i in range(n):
            tau = self.theta[i]
            y = self.y
            for j in range(4):
                y[j] = self.xs[4 * i + j]
            for j in range(4, _NY):
                y[j] = 0.0
            if with_jac:
                y[4] = 1.0
                y[9] = 1.0
                y[14] = 1.0
                y[19] = 1.0
            self.first_step[i] = self.nsteps
            h_next = self._integrate_arc(i, tau, ny, h_next, record)
            if h_next < 0.0:
                self.failed = i + 1
                return False
            for j in range(4):
                self.xs[4 * (i + 1) + j] = y[j]
            self.evaluate(i, y[0], y[1], y[2], y[3], False)     # the arc's field at its end
            self.fend[4 * i] = y[2]
            self.fend[4 * i + 1] = y[3]
            self.fend[4 * i + 2] = self.law[2]
            self.fend[4 * i + 3] = self.law[3]
            if with_jac:
                for j in range(16):
                    self.phi_end[16 * i + j] = y[4 + j]
                self._propagate(i)
        self.first_step[n] = self.nsteps
        return True

    def _propagate(self, i: int) -> None:
        """jac[i + 1] = Phi_i jac[i] + the columns of arc i's duration and free torques."""
        nt = self.ntheta
        y = self.y
        src = 4 * nt * i
        dst = 4 * nt * (i + 1)
        jac = self.jac
        for col in range(nt):
            for r in range(4):
                acc = 0.0
                for m in range(4):
                    acc += y[4 + 4 * m + r] * jac[src + 4 * col + m]
                jac[dst + 4 * col + r] = acc
        for r in range(4):
            jac[dst + 4 * i + r] += self.fend[4 * i + r]
        f = self.free1[i]
        if self.code1[i] == 0:
            for r in range(4):
                jac[dst + 4 * f + r] += y[20 + r]
        f = self.free2[i]
        if self.code2[i] == 0:
            for r in range(4):
                jac[dst + 4 * f + r] += y[24 + r]

    def _integrate_arc(self, i: int, tau: float, ny: int, h: float, record: bool) -> float:
        """Integrate arc i over tau from self.y (in place); return the next step, or -1."""
        y = self.y
        ynew = self.ynew
        stages = self.K
        tol = self.tol
        t = 0.0
        width = self._width(i, ny)              # (y[width:ny] stays as it is: zeros)
        self._peaks_start(i)
        # each boundary is sampled once, as an arc's end; but a holding torque jumps where
        # its arc begins, so the start of an arc that holds a velocity is sampled too
        if i == 0 or self.code1[i] == 2 or self.code1[i] == -2 or self.code2[i] != 0 and (
                self.code2[i] != 1 and self.code2[i] != -1):
            self._sample(i, 0.0, y, self.nsteps)
        if tau <= 0.0:
            return h
        self._rhs(i, y, 0, width)
        if self.frozen and self.sched_first[i + 1] > self.sched_first[i]:
            return self._integrate_frozen(i, tau, ny, h, record)
        if h <= 0.0:
            h = _initial_step(y[2], y[3], stages[2], stages[3], tol)
        steps = 0
        while t < tau:
            last = False
            if h >= tau - t:
                h = tau - t
                last = True
            elif h > 0.5 * (tau - t) and h < tau - t:
                h = 0.5 * (tau - t)                 # two even steps rather than a sliver
            self._stages(i, y, h, width, 12)
            err = self._error(y, h)
            steps += 1
            if steps > 4 * MAX_STEPS or not (err == err):
                return -1.0
            if err <= 1.0:
                if record:
                    if self.nsteps >= MAX_STEPS:
                        return -1.0
                    idx = self.nsteps
                    self.step_t[idx] = t
                    self.step_h[idx] = h
                    for j in range(ny):
                        self.step_y[_NY * idx + j] = y[j]
                self.nsteps += 1
                for j in range(width):
                    ynew[j] = self.stage[j]
                t = tau if last else t + h
                for j in range(width):
                    y[j] = ynew[j]
                    stages[j] = stages[12 * _NY + j]       # FSAL: f at the new point is stage 12's
                self._sample(i, t, y, self.nsteps - 1)
                factor = 10.0 if err == 0.0 else min(10.0, 0.9 * math.pow(err, -0.125))
                h_new = h * factor
                if last:
                    return h_new if h_new > 0.0 else h
                h = h_new
            else:
                h *= max(0.2, 0.9 * math.pow(err, -0.125))
                if h < 1e-14 * (1.0 + tau):
                    return -1.0
            if not (abs(y[0]) < 1e15 and abs(y[1]) < 1e15 and abs(y[2]) < self.wild1
                    and abs(y[3]) < self.wild2):
                return -1.0                     # (far beyond the limits: not a motion to plan)
        return h

    def _integrate_frozen(self, i: int, tau: float, ny: int, h: float, record: bool) -> float:
        """Integrate arc i with the frozen step schedule (fractions of tau): a smooth map."""
        y = self.y
        stages = self.K
        t = 0.0
        lo = self.sched_first[i]
        hi = self.sched_first[i + 1]
        width = self._width(i, ny)              # (y[width:ny] stays as it is: zeros)
        for k in range(lo, hi):
            last = k == hi - 1
            h = tau - t if last else self.sched[k] * tau
            self._stages(i, y, h, width, 12)
            err = self._error(y, h)
            if err > 0.0:
                if err > self.frozen_err:
                    self.frozen_err = err
            if record:
                if self.nsteps >= MAX_STEPS:
                    return -1.0
                idx = self.nsteps
                self.step_t[idx] = t
                self.step_h[idx] = h
                for j in range(ny):
                    self.step_y[_NY * idx + j] = y[j]
            self.nsteps += 1
            t = tau if last else t + h
            for j in range(width):
                y[j] = self.stage[j]
                stages[j] = stages[12 * _NY + j]
            self._sample(i, t, y, self.nsteps - 1)
            if not (abs(y[0]) < 1e15 and abs(y[1]) < 1e15 and abs(y[2]) < self.wild1
                    and abs(y[3]) < self.wild2):
                return -1.0                     # (far beyond the limits: not a motion to plan)
        return h if h > 0.0 else 1e-3

    def _error(self, y: list[float], h: float) -> float:
        """Return DOP853's error estimate of the step from y (Hairer's norm), on the state."""
        stages = self.K
        tol = self.tol
        err5 = 0.0
        err3 = 0.0
        for j in range(4):
            e5 = 0.0
            e3 = 0.0
            for s in range(12):
                e5 += _E5[s] * stages[s * _NY + j]
                e3 += _E3[s] * stages[s * _NY + j]
            new = self.stage[j]                 # stage 12's argument: the 8th-order solution
            scale = tol + tol * max(abs(y[j]), abs(new))
            e5 /= scale
            e3 /= scale
            err5 += e5 * e5
            err3 += e3 * e3
        if err5 == 0.0 and err3 == 0.0:
            return 0.0
        return h * err5 / math.sqrt((err5 + 0.01 * err3) * 4.0)

    def freeze(self) -> None:
        """Freeze the last recorded run's step schedule: each step as a fraction of its arc."""
        count = 0
        for i in range(self.n):
            self.sched_first[i] = count
            tau = self.theta[i]
            if tau > 0.0:
                for k in range(self.first_step[i], self.first_step[i + 1]):
                    self.sched[count] = self.step_h[k] / tau
                    count += 1
        self.sched_first[self.n] = count
        self.frozen = True
        self.frozen_err = 0.0

    def _peaks_start(self, i: int) -> None:
        for q in range(4):
            self.peak[4 * i + q] = -_INF
            self.peak_step[4 * i + q] = -1
            self.peak_at[4 * i + q] = 0.0

    def _sample(self, i: int, t: float, y: list[float], step: int) -> None:
        """
        Record arc i's constraint values at local time t (a step's end) if they are larger.

        Slots: 4 i + 0 and + 1 the velocities of joints not held (|phi_j'| / a_j - 1),
        + 2 and + 3 the holding torques (|M_j| / bound - 1). At the arc's end the
        velocity of a joint that the next arc holds is not a constraint: the next
        arc's entry condition sets it. At the start of an arc after the first only
        the holding torques are recorded (the velocities are the last arc's end's).
        """
        c1 = self.code1[i]
        c2 = self.code2[i]
        values = self.law
        q = 4 * i
        at_end = i + 1 < self.n and t >= self.theta[i]
        at_end = at_end or (i > 0 and t <= 0.0)
        cross = c2 == 3 or c2 == -3
        if c1 == 2 or c1 == -2 or c2 == 2 or c2 == -2 or cross:
            self.evaluate(i, y[0], y[1], y[2], y[3], False)
        if c1 == 2 or c1 == -2:
            v = abs(values[0]) / self.M - 1.0           # the holding torque M1 over M
            slot = q + 2
        elif cross or (at_end and (t <= 0.0 or self.code1[i + 1] == 2
                                   or self.code1[i + 1] == -2 or self.code2[i + 1] == 3
                                   or self.code2[i + 1] == -3)):
            v = -_INF
            slot = q
        else:
            v = abs(y[2]) / self.a1 - 1.0
            slot = q
        if v > self.peak[slot]:
            self.peak[slot] = v
            self.peak_step[slot] = step
            self.peak_at[slot] = t
        if c2 == 2 or c2 == -2 or cross:
            v = abs(values[1]) - 1.0                    # the holding torque M2 over 1
            slot = q + 3
        elif at_end and (t <= 0.0 or self.code2[i + 1] == 2 or self.code2[i + 1] == -2):
            v = -_INF
            slot = q + 1
        else:
            v = abs(y[3]) / self.a2 - 1.0
            slot = q + 1
        if v > self.peak[slot]:
            self.peak[slot] = v
            self.peak_step[slot] = step
            self.peak_at[slot] = t

    # -- dense output --------------------------------------------------------------------

    def dense_step(self, idx: int, ny: int) -> None:
        """Compute the dense output of recorded step ``idx`` into self.dense (7 x ny)."""
        if self.cached == idx * 64 + ny:
            return
        i = self._arc_of(idx)
        y = self.y
        for j in range(ny):
            y[j] = self.step_y[_NY * idx + j]
        h = self.step_h[idx]
        stages = self.K
        width = self._width(i, ny)
        self._rhs(i, y, 0, width)
        self._stages(i, y, h, width, 15)
        dense = self.dense
        for j in range(width, ny):              # components the arc leaves as they are
            for r in range(7):
                dense[r * _NY + j] = 0.0
        for j in range(width):
            acc = 0.0                           # the 8th-order solution: stage 12's argument
            for a in range(_A_START[11], _A_START[12]):
                acc += _A_VALUE[a] * stages[_A_INDEX[a] * _NY + j]
            delta = h * acc
            dense[j] = delta
            dense[_NY + j] = h * stages[j] - delta
            dense[2 * _NY + j] = 2.0 * delta - h * (stages[12 * _NY + j] + stages[j])
            for r in range(4):
                acc = 0.0
                for s in range(16):
                    acc += _D[16 * r + s] * stages[s * _NY + j]
                dense[(3 + r) * _NY + j] = h * acc
        self.cached = idx * 64 + ny

    def _arc_of(self, idx: int) -> int:
        lo = 0
        hi = self.n
        while hi - lo > 1:                      # the last arc whose first step is <= idx
            mid = (lo + hi) // 2
            if self.first_step[mid] <= idx:
                lo = mid
            else:
                hi = mid
        return lo

    def dense_at(self, idx: int, t: float, ny: int) -> None:
        """Write the dense solution of step ``idx`` at local arc time ``t`` into ``point``."""
        out = self.point
        self.dense_step(idx, ny)
        x = (t - self.step_t[idx]) / self.step_h[idx]
        dense = self.dense
        for j in range(ny):
            out[j] = self.step_y[_NY * idx + j] + _dense_value(dense, j, _NY, x)

    def dense_component(self, idx: int, t: float, j: int) -> float:
        """Return component j (< 4) of :meth:`dense_at`'s point, alone (``point`` untouched)."""
        self.dense_step(idx, 4)
        x = (t - self.step_t[idx]) / self.step_h[idx]
        return self.step_y[_NY * idx + j] + _dense_value(self.dense, j, _NY, x)


def _dense_value(f: list[float], j: int, stride: int, x: float) -> float:
    """
    Return DOP853's dense output increment of component j at x in [0, 1] of the step.

    f holds the seven coefficient vectors F0 ... F6 (``stride`` apart):
    x (F0 + (1 - x) (F1 + x (F2 + (1 - x) (F3 + x (F4 + (1 - x) (F5 + x F6)))))).
    """
    acc = f[6 * stride + j]
    acc = f[5 * stride + j] + x * acc
    acc = f[4 * stride + j] + (1.0 - x) * acc
    acc = f[3 * stride + j] + x * acc
    acc = f[2 * stride + j] + (1.0 - x) * acc
    acc = f[stride + j] + x * acc
    acc = f[j] + (1.0 - x) * acc
    return x * acc


def _initial_step(w1: float, w2: float, acc1: float, acc2: float, tol: float) -> float:
    """Return a first step of the order of tol^(1/8) over the state's rate of change."""
    rate = max(abs(w1), abs(w2), math.sqrt(abs(acc1) + abs(acc2)), 1e-3)
    return 0.2 * math.pow(tol, 0.125) / rate * 10.0


#: The compiled kernel of this module, when it was built from this source (kernel.py).
KERNEL = kernel.load(globals(), ('accelerations', 'Flow'))

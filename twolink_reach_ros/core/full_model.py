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
torques). :class:`Flow` integrates the model along such a sequence (DOP853,
the 8(5,3) Runge-Kutta pair of Dormand and Prince with its dense output of
order 7, error control on the state) together with the variational
equations: the state transition matrix of each arc and the sensitivities of
the end state to each arc's duration and each free torque, the derivatives
that the planner's Newton and SQP iterations need, of the very numbers the
integration produces.

Compiled by Cython with the C types of full_model.pxd (kernel.py); as Python
it computes the same numbers.
"""

import math

from twolink_reach_ros.core import kernel

#: Whether this module runs compiled (kernel.py): its fixed arrays are then C
#: arrays, which need no list to start from.
_COMPILED = not __file__.endswith('.py')
_INF = float('inf')

#: Arc codes of a joint: torque at +-bound, a free constant torque, velocity held.
BANG_POSITIVE, BANG_NEGATIVE, FREE, HOLD_POSITIVE, HOLD_NEGATIVE = 1, -1, 0, 2, -2

#: Path constraints whose value (relative) is above -PEAK_MARGIN enter the QP.
PEAK_MARGIN = 0.05
#: The most arcs of a sequence, free torques, and steps of one integration.
MAX_ARCS = 64
MAX_THETA = 96
MAX_STEPS = 8192
#: The augmented state: x (4), the transition matrix (16), two sensitivity columns (8).
_NY = 28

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


def accelerations(inertia_psi, inertia2, k, phi1, phi2, w1, w2, q1, q2):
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


def _solve(inertia_psi, inertia2, ks, kc, w1, w2, q1, q2, out, at):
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


def _arc_law(J, I2, k, c1, c2, m1, m2, p1, p2, w1, w2, jac, law):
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

    def __init__(self, J, I2, M, a1, a2, k):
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
            self.grad = [0.0] * 5
            self.x0 = [0.0] * 4
            self.phi_end = [0.0] * 1024
            self.point = [0.0] * 28

    # -- the arcs and their control laws -------------------------------------------------

    def set_arcs(self, n, codes1, codes2, free1, free2, ntheta):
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

    def evaluate(self, i, p1, p2, w1, w2, jac):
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

    def hold_gradient(self, i, p1, p2, w1, w2, joint):
        """
        Write the gradient of arc ``i``'s holding torque of ``joint`` (0: M1, 1: M2) to ``grad``.

        ``grad[0:4]`` with respect to the state, ``grad[4]`` to the arc's free
        torque (the other joint's, if free).
        """
        out = self.grad
        J = self.J
        I2 = self.I2
        k = self.k
        c1 = self.code1[i]
        c2 = self.code2[i]
        s = math.sin(p2 - p1)
        c = math.cos(p2 - p1)
        ks = k * s
        kc = k * c
        held1 = c1 == 2 or c1 == -2
        held2 = c2 == 2 or c2 == -2
        for j in range(5):
            out[j] = 0.0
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
            m2 = self.theta[self.free2[i]] if c2 == 0 else float(c2)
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
        m1 = self.theta[self.free1[i]] if c1 == 0 else c1 * self.M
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

    # -- integration ---------------------------------------------------------------------

    def _rhs(self, i, y, row, ny):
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
        for col in range(6):
            b = 4 + 4 * col
            out[o + b] = y[b + 2]
            out[o + b + 1] = y[b + 3]
            out[o + b + 2] = (law[4] * y[b] + law[5] * y[b + 1] + law[6] * y[b + 2]
                              + law[7] * y[b + 3])
            out[o + b + 3] = (law[8] * y[b] + law[9] * y[b + 1] + law[10] * y[b + 2]
                              + law[11] * y[b + 3])
        out[o + 22] += law[12]                  # the free torques' columns: + df / dM
        out[o + 23] += law[14]
        out[o + 26] += law[13]
        out[o + 27] += law[15]

    def _stages(self, i, y, h, ny, last):
        """Fill self.K with DOP853's stages 1 to ``last`` from y (stage 0 given), step h."""
        stages = self.K
        stage = self.stage
        for s in range(1, last + 1):
            lo = _A_START[s - 1]
            hi = _A_START[s]
            for j in range(ny):
                acc = 0.0
                for a in range(lo, hi):
                    acc += _A_VALUE[a] * stages[_A_INDEX[a] * _NY + j]
                stage[j] = y[j] + h * acc
            self._rhs(i, stage, s, ny)

    def run(self, x0, theta, tol, with_jac, record):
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

    def integrate(self, tol, with_jac, record):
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

    def _propagate(self, i):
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

    def _integrate_arc(self, i, tau, ny, h, record):
        """Integrate arc i over tau from self.y (in place); return the next step, or -1."""
        y = self.y
        ynew = self.ynew
        stages = self.K
        tol = self.tol
        t = 0.0
        self._peaks_start(i)
        if i == 0:                              # (each boundary is sampled once: an arc's end)
            self._sample(i, 0.0, y, self.nsteps)
        if tau <= 0.0:
            return h
        self._rhs(i, y, 0, ny)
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
            self._stages(i, y, h, ny, 12)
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
                for j in range(ny):
                    ynew[j] = self.stage[j]
                t = tau if last else t + h
                for j in range(ny):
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

    def _integrate_frozen(self, i, tau, ny, h, record):
        """Integrate arc i with the frozen step schedule (fractions of tau): a smooth map."""
        y = self.y
        stages = self.K
        t = 0.0
        lo = self.sched_first[i]
        hi = self.sched_first[i + 1]
        for k in range(lo, hi):
            last = k == hi - 1
            h = tau - t if last else self.sched[k] * tau
            self._stages(i, y, h, ny, 12)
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
            for j in range(ny):
                y[j] = self.stage[j]
                stages[j] = stages[12 * _NY + j]
            self._sample(i, t, y, self.nsteps - 1)
            if not (abs(y[0]) < 1e15 and abs(y[1]) < 1e15 and abs(y[2]) < self.wild1
                    and abs(y[3]) < self.wild2):
                return -1.0                     # (far beyond the limits: not a motion to plan)
        return h if h > 0.0 else 1e-3

    def _error(self, y, h):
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

    def freeze(self):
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

    def _peaks_start(self, i):
        for q in range(4):
            self.peak[4 * i + q] = -_INF
            self.peak_step[4 * i + q] = -1
            self.peak_at[4 * i + q] = 0.0

    def _sample(self, i, t, y, step):
        """
        Record arc i's constraint values at local time t (a step's end) if they are larger.

        Slots: 4 i + 0 and + 1 the velocities of joints not held (|phi_j'| / a_j - 1),
        + 2 and + 3 the holding torques (|M_j| / bound - 1). At the arc's end the
        velocity of a joint that the next arc holds is not a constraint: the next
        arc's entry condition sets it.
        """
        c1 = self.code1[i]
        c2 = self.code2[i]
        values = self.law
        q = 4 * i
        at_end = i + 1 < self.n and t >= self.theta[i]
        if c1 == 2 or c1 == -2 or c2 == 2 or c2 == -2:
            self.evaluate(i, y[0], y[1], y[2], y[3], False)
        if c1 == 2 or c1 == -2:
            v = abs(values[0]) / self.M - 1.0           # the holding torque M1 over M
            slot = q + 2
        elif at_end and (self.code1[i + 1] == 2 or self.code1[i + 1] == -2):
            v = -_INF
            slot = q
        else:
            v = abs(y[2]) / self.a1 - 1.0
            slot = q
        if v > self.peak[slot]:
            self.peak[slot] = v
            self.peak_step[slot] = step
            self.peak_at[slot] = t
        if c2 == 2 or c2 == -2:
            v = abs(values[1]) - 1.0                    # the holding torque M2 over 1
            slot = q + 3
        elif at_end and (self.code2[i + 1] == 2 or self.code2[i + 1] == -2):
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

    def dense_step(self, idx, ny):
        """Compute the dense output of recorded step ``idx`` into self.dense (7 x ny)."""
        if self.cached == idx * 64 + ny:
            return
        i = self._arc_of(idx)
        y = self.y
        for j in range(ny):
            y[j] = self.step_y[_NY * idx + j]
        h = self.step_h[idx]
        stages = self.K
        self._rhs(i, y, 0, ny)
        self._stages(i, y, h, ny, 15)
        dense = self.dense
        for j in range(ny):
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

    def _arc_of(self, idx):
        lo = 0
        hi = self.n
        while hi - lo > 1:                      # the last arc whose first step is <= idx
            mid = (lo + hi) // 2
            if self.first_step[mid] <= idx:
                lo = mid
            else:
                hi = mid
        return lo

    def dense_at(self, idx, t, ny):
        """Write the dense solution of step ``idx`` at local arc time ``t`` into ``point``."""
        out = self.point
        self.dense_step(idx, ny)
        x = (t - self.step_t[idx]) / self.step_h[idx]
        dense = self.dense
        for j in range(ny):
            out[j] = self.step_y[_NY * idx + j] + _dense_value(dense, j, _NY, x)


def _cholesky(a, n, lda):
    """Factor the SPD matrix a (n x n, row stride lda) in place: lower triangle L, a = L L^T."""
    for j in range(n):
        d = a[j * lda + j]
        for k in range(j):
            d -= a[j * lda + k] * a[j * lda + k]
        if not d > 0.0:
            return False
        d = math.sqrt(d)
        a[j * lda + j] = d
        for i in range(j + 1, n):
            e = a[i * lda + j]
            for k in range(j):
                e -= a[i * lda + k] * a[j * lda + k]
            a[i * lda + j] = e / d
    return True


def _cholesky_solve(a, n, lda, b, off):
    """Solve L L^T x = b[off:off + n] in place (a from :func:`_cholesky`)."""
    for i in range(n):
        e = b[off + i]
        for k in range(i):
            e -= a[i * lda + k] * b[off + k]
        b[off + i] = e / a[i * lda + i]
    for i in range(n - 1, -1, -1):
        e = b[off + i]
        for k in range(i + 1, n):
            e -= a[k * lda + i] * b[off + k]
        b[off + i] = e / a[i * lda + i]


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

    def __init__(self, J, I2, M, k, arcs, T, steps):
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

    def locate(self, t):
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

    def evaluate(self, t, k):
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
            out[j] = c[base + j] + _dense_value(self.f, j, 4, x)
        i = self.step_arc[k]
        _arc_law(self.J, self.I2, self.k, self.codes1[i], self.codes2[i], self.m1[i],
                 self.m2[i], out[0], out[1], out[2], out[3], False, self.law)
        out[4] = self.law[2]
        out[5] = self.law[3]
        out[6] = self.law[0]
        out[7] = self.law[1]

    def at(self, t):
        """Return (phi1, phi2, phi1', phi2', phi1'', phi2'', M1, M2) at t."""
        k = self.locate(t)
        if k < 0:
            return (0.0,) * 8
        self.evaluate(t, k)
        return tuple([self.out[j] for j in range(8)])

    def peaks(self):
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

    def _speed(self, t, j):
        self.evaluate(t, self.locate(t))
        return abs(self.out[2 + j])

    def sample(self, times):
        """Return the 8 numbers of :meth:`at` at each of ``times`` (sorted or not), flat."""
        result = []
        for t in times:
            k = self.locate(t)
            self.evaluate(t, k)
            for j in range(8):
                result.append(self.out[j])
        return result


class QP:
    """
    A small dense convex QP, solved by Goldfarb and Idnani's dual active-set method.

    minimise 1/2 d^T G d + g^T d subject to N_i^T d = b_i (the first ``meq``
    rows) and N_i^T d >= b_i (the others), G positive definite. Rows of N in
    ``rows`` (row stride 160), right sides in ``rhs``; the solution in
    ``d``, the multipliers (>= 0 for inequalities) in ``u``, ``active`` the
    rows in the active set. :meth:`solve` returns 0 (solved), 1 (infeasible)
    or 2 (degenerate: a constraint dependent on the active ones).
    """

    def __init__(self):
        self.n = 0
        self.m = 0
        self.meq = 0
        self.nact = 0
        self.hnp = 0.0
        self.its = 0
        if not _COMPILED:                       # (C arrays need no lists)
            self.G = [0.0] * 25600
            self.L = [0.0] * 25600
            self.g = [0.0] * 160
            self.rows = [0.0] * 81920
            self.rhs = [0.0] * 512
            self.d = [0.0] * 160
            self.u = [0.0] * 512
            self.active = [0] * 160
            self.is_active = [0] * 512
            self.hn = [0.0] * 25600              # H N_j of the active rows (H = G^-1)
            self.nhn = [0.0] * 25600             # N^T H N, factored
            self.z = [0.0] * 160
            self.r = [0.0] * 160
            self.w = [0.0] * 160
            self.v = [0.0] * 160
            self.kkt = [0.0] * 102400
            self.kkt_rhs = [0.0] * 320
            self.hn2 = [0.0] * 25600

    def solve(self):
        n = self.n
        chol = self.L
        hess = self.G
        for j in range(n * 160):
            chol[j] = hess[j]
        if not _cholesky(chol, n, 160):
            return 2
        d = self.d
        for j in range(n):
            d[j] = -self.g[j]
        _cholesky_solve(chol, n, 160, d, 0)              # the unconstrained minimum
        self.nact = 0
        for j in range(self.m):
            self.is_active[j] = 0
            self.u[j] = 0.0
        added = 0
        for it in range(4 * (self.m + n) + 10):
            self.its += 1
            # the next constraint: an equality not yet active, else the most violated
            p = -1
            worst = 0.0
            for j in range(self.m):
                if self.is_active[j]:
                    continue
                s = self._slack(j)
                scale = 1e-12 * (1.0 + abs(self.rhs[j]) + self._row_norm(j))
                if j < self.meq:
                    p = j
                    break
                if s < -scale and s < worst:
                    worst = s
                    p = j
            if p < 0:
                self._polish()
                return 0
            sign = 1.0
            if p < self.meq and self._slack(p) > 0.0:
                sign = -1.0                          # (an equality approached from above)
            up = 0.0
            while True:
                self._directions(p, sign)
                z = self.z
                r = self.r
                # the partial step: the first active inequality whose multiplier reaches 0
                t1 = _INF
                k = -1
                for a in range(self.nact):
                    j = self.active[a]
                    if j >= self.meq and r[a] > 1e-14:
                        t = self.u[j] / r[a]
                        if t < t1:
                            t1 = t
                            k = a
                zn = 0.0
                for j in range(n):
                    zn += z[j] * self.rows[160 * p + j] * sign
                if zn > 1e-10 * self.hnp:             # (else n_p depends on the active rows)
                    t2 = -sign * self._slack(p) / zn
                else:
                    t2 = _INF
                if t1 == _INF and t2 == _INF:
                    if abs(self._slack(p)) <= 1e-9 * (1.0 + abs(self.rhs[p]) + self._row_norm(p)):
                        self.is_active[p] = 2        # dependent but satisfied: skip it
                        break
                    return 1
                t = t1 if t1 < t2 else t2
                if t2 < _INF:
                    for j in range(n):
                        d[j] += t * z[j]
                for a in range(self.nact):
                    self.u[self.active[a]] -= t * r[a]
                up += t
                if t2 <= t1:
                    self.u[p] = sign * up
                    self.active[self.nact] = p
                    self.is_active[p] = 1
                    self.nact += 1
                    added += 1
                    break
                self._drop(k)
        return 2

    def _polish(self):
        """
        Solve the KKT system of the final active set again, directly (pivoted elimination).

        The dual method starts from the unconstrained minimum, which is far away
        when G is ill-conditioned (a BFGS matrix with little curvature along the
        constraints); the subtractions then leave the active constraints
        satisfied only to that distance times the rounding. The KKT system
        [[G, -N^T], [N, 0]] (d, u) = (-g, b) of the active rows has no such
        cancellation. Kept only if it solves.
        """
        n = self.n
        q = self.nact
        size = n + q
        if size > 320:
            return
        kkt = self.kkt
        rhs = self.kkt_rhs
        for r in range(size):
            for c in range(size):
                kkt[320 * r + c] = 0.0
        for r in range(n):
            for c in range(n):
                kkt[320 * r + c] = self.G[160 * r + c]
            rhs[r] = -self.g[r]
        for a in range(q):
            j = self.active[a]
            for c in range(n):
                kkt[320 * c + n + a] = -self.rows[160 * j + c]
                kkt[320 * (n + a) + c] = self.rows[160 * j + c]
            rhs[n + a] = self.rhs[j]
        if not _gauss(kkt, rhs, size, 320):
            return
        for r in range(n):                      # (keep the dual method's d if it breaks a row)
            self.v[r] = self.d[r]
            self.d[r] = rhs[r]
        for j in range(self.m):
            if self.is_active[j] != 1 and j >= self.meq:
                if self._slack(j) < -1e-10 * (1.0 + abs(self.rhs[j]) + self._row_norm(j)):
                    for r in range(n):
                        self.d[r] = self.v[r]
                    return
        for a in range(q):
            self.u[self.active[a]] = rhs[n + a]

    def _slack(self, j):
        s = -self.rhs[j]
        for i in range(self.n):
            s += self.rows[160 * j + i] * self.d[i]
        return s

    def _row_norm(self, j):
        s = 0.0
        for i in range(self.n):
            s += abs(self.rows[160 * j + i])
        return s

    def _drop(self, k):
        j = self.active[k]
        self.is_active[j] = 0
        self.u[j] = 0.0
        for a in range(k, self.nact - 1):
            self.active[a] = self.active[a + 1]
        self.nact -= 1

    def _directions(self, p, sign):
        """Set z = H+ n_p (primal) and r = N* n_p (dual) for the active set, n_p = sign N_p."""
        n = self.n
        q = self.nact
        chol = self.L
        hn = self.hn
        w = self.w
        for a in range(q):                      # H N_j of each active row
            j = self.active[a]
            for i in range(n):
                hn[160 * a + i] = self.rows[160 * j + i]
            _cholesky_solve(chol, n, 160, hn, 160 * a)
        for i in range(n):
            w[i] = sign * self.rows[160 * p + i]
        z = self.z
        for i in range(n):
            z[i] = w[i]
        _cholesky_solve(chol, n, 160, z, 0)             # H n_p
        acc = 0.0
        for i in range(n):
            acc += w[i] * z[i]
        self.hnp = acc                              # n_p^T H n_p
        r = self.r
        nhn = self.nhn
        for a in range(q):
            for b in range(q):
                acc = 0.0
                jb = self.active[b]
                for i in range(n):
                    acc += hn[160 * a + i] * self.rows[160 * jb + i]
                nhn[160 * a + b] = acc
            acc = 0.0
            for i in range(n):
                acc += hn[160 * a + i] * w[i]
            r[a] = acc                              # N^T H n_p
        if q > 0:
            for a in range(q * 160):
                self.hn2[a] = nhn[a]
            if not _cholesky(nhn, q, 160):
                acc = 0.0                           # (dependent rows: the least change)
                for a in range(q):
                    acc += abs(self.hn2[161 * a])
                for a in range(q * 160):
                    nhn[a] = self.hn2[a]
                for a in range(q):
                    nhn[161 * a] += 1e-12 * (acc / q) + 1e-300
                if not _cholesky(nhn, q, 160):
                    for a in range(q):
                        r[a] = 0.0
                    q = 0
            _cholesky_solve(nhn, q, 160, r, 0)       # r = (N^T H N)^-1 N^T H n_p
        for a in range(q):
            for i in range(n):
                z[i] -= hn[160 * a + i] * r[a]


class Planner:
    """
    The minimum time of the full model along a sequence of arcs, and the sequence itself.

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

    def __init__(self, J, I2, M, a1, a2, k):
        self.flow = Flow(J, I2, M, a1, a2, k)
        self.qp = QP()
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
        self.T = 0.0
        self.worst = 0.0
        self.worst_arc = -1
        self.worst_s = 0.0
        self.worst_c1 = 0
        self.worst_c2 = 0
        self.status = 0
        self.trace = False
        self.elastic = False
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
            self.nd_value = [0.0] * 1600
            self.nd_s = [0.0] * 1600

    # -- the problem and the sequence ----------------------------------------------------

    def set_coupling(self, k):
        """Change the coupling k = d / L (the continuation in d)."""
        self.k = k
        self.flow.k = k

    def set_problem(self, x0, target, stop):
        """Set the start state (4) and the target (phi1, phi2) at rest, or a stop (``stop``)."""
        for j in range(4):
            self.x0[j] = x0[j]
        self.target[0] = target[0]
        self.target[1] = target[1]
        self.target[2] = 0.0
        self.target[3] = 0.0
        self.stop = stop

    def set_arcs(self, codes1, codes2, taus, values1, values2):
        """Set the sequence: per arc both codes, the duration and the free torques' values."""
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

    def arcs(self):
        """Return the sequence as [(code1, code2, duration, M1, M2)] (the torques if free)."""
        return [(self.c1[i], self.c2[i], self.tau[i], self.v1[i], self.v2[i])
                for i in range(self.n)]

    def _layout(self):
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
        ne = 0
        for i in range(n):
            if (self.c1[i] == 2 or self.c1[i] == -2) and (i == 0 or self.c1[i - 1] != self.c1[i]):
                self.entry_arc[ne] = i
                self.entry_joint[ne] = 0
                ne += 1
            if (self.c2[i] == 2 or self.c2[i] == -2) and (i == 0 or self.c2[i - 1] != self.c2[i]):
                self.entry_arc[ne] = i
                self.entry_joint[ne] = 1
                ne += 1
        self.nentry = ne

    def _store(self):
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

    def _assemble(self, theta, refine):
        """
        Integrate at ``theta`` and evaluate the constraints; False if the integration failed.

        Equalities into E and eq_row (end conditions, then entries); path
        constraints near activity (value > -PEAK_MARGIN) into pc_*; with
        ``refine`` each located on the dense output, with its gradient.
        end_error and violation are the largest residual and path excess.
        """
        flow = self.flow
        n = self.n
        nt = self.nt
        for j in range(nt):
            flow.theta[j] = theta[j]
        self.passes += 1
        if not flow.integrate(self.tol, True, True):
            return False
        ne = 0
        err = 0.0
        base = 4 * nt * n
        for j in range(4):
            if self.stop and j < 2:
                continue
            e = flow.xs[4 * n + j] - self.target[j]
            self.E[ne] = e
            for c in range(nt):
                self.eq_row[96 * ne + c] = flow.jac[base + 4 * c + j]
            if abs(e) > err:
                err = abs(e)
            ne += 1
        for a in range(self.nentry):
            i = self.entry_arc[a]
            j = self.entry_joint[a]
            code = self.c1[i] if j == 0 else self.c2[i]
            limit = self.a1 if j == 0 else self.a2
            e = flow.xs[4 * i + 2 + j] - (limit if code > 0 else -limit)
            self.E[ne] = e
            for c in range(nt):
                self.eq_row[96 * ne + c] = flow.jac[4 * nt * i + 4 * c + 2 + j]
            if abs(e) > err:
                err = abs(e)
            ne += 1
        self.neq = ne
        self.end_error = err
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
                        self._refine(npc)
                        if self.pc_value[npc] > viol:
                            viol = self.pc_value[npc]
                        if i > 0 and self.pc_s[npc] <= 1e-9 * (1.0 + self.theta[i]):
                            continue            # (the previous arc's end: constrained there)
                    npc += 1
        self.npc = npc
        self.violation = viol
        return True

    def _step_at(self, i, s):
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

    def _slot_value(self, i, q, s):
        """Return the constraint value of slot q of arc i at local time s (dense output)."""
        flow = self.flow
        k = self._step_at(i, s)
        if k < 0:
            return -_INF
        flow.dense_at(k, s, 4)
        x = flow.point
        if q < 2:
            return abs(x[2 + q]) / (self.a1 if q == 0 else self.a2) - 1.0
        flow.evaluate(i, x[0], x[1], x[2], x[3], False)
        if q == 2:
            return abs(flow.law[0]) / self.M - 1.0
        return abs(flow.law[1]) - 1.0

    def _refine(self, c):
        """Locate path constraint c's largest value on the dense output; set its gradient."""
        flow = self.flow
        i = self.pc_arc[c]
        q = self.pc_slot[c]
        s = self.pc_s[c]
        tau = self.theta[i]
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
        self._gradient(c, s)

    def _gradient(self, c, s):
        """Set the gradient (theta) of path constraint c at local time s, and its state one."""
        flow = self.flow
        nt = self.nt
        i = self.pc_arc[c]
        q = self.pc_slot[c]
        tau = self.theta[i]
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
            flow.hold_gradient(i, point[0], point[1], point[2], point[3], joint)
            for j in range(4):
                gx[4 * c + j] = sign * flow.grad[j] / bound
            extra = sign * flow.grad[4] / bound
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

    # -- sequential quadratic programming ------------------------------------------------

    def _merit(self):
        """Return the l1 merit of the last assembled point: T + rho (|E|_1 + path excess)."""
        total = 0.0
        if self.objective:
            for i in range(self.n):
                total += self.flow.theta[i]
        pen = 0.0
        for j in range(self.neq):
            pen += abs(self.E[j])
        for c in range(self.npc):
            if self.pc_value[c] > 0.0:
                pen += self.pc_value[c]
        return total + self.rho * pen

    def _lagrangian_gradient(self, out):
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

    def _build_qp(self, elastic):
        """
        Build the QP at the assembled point: G = B, the objective's gradient, the constraints.

        With ``elastic`` each equality and path constraint gets slack variables
        (after theta: s+ and s- per equality, t per path constraint, all >= 0)
        priced rho_e each in the objective (and 1e-8 / 2 squared, for the dual
        method's positive definiteness): the l1 penalty's QP, always feasible.
        """
        qp = self.qp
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

    def _fd_hessian(self):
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
            if not self._assemble(self.trial, True):
                self.trial[j] = self.theta[j]
                self._assemble(self.theta, True)
                return False
            self._lagrangian_gradient(self.gl_new)
            for r in range(nt):
                self.H[96 * r + j] = (self.gl_new[r] - self.gl[r]) / h
            self.trial[j] = self.theta[j]
        if not self._assemble(self.theta, True):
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
            if _cholesky(self.qp.L, nt, 96):    # (L as scratch, in B's stride)
                break
            shift = big * (1e-10 if shift == 0.0 else 100.0 * shift / big)
        for j in range(nt * 96):
            self.B[j] = self.H[j]
        for r in range(nt):
            self.B[97 * r] += shift + 1e-12 * big
        return True

    def _correct(self):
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
        if not _gauss(self.H, self.y_vec, ne, 96):
            return False
        for col in range(nt):
            acc = 0.0
            for r in range(ne):
                acc += self.eq_row[96 * r + col] * self.y_vec[r]
            self.trial[col] += acc
        self._clamp()
        return True

    def _clamp(self):
        """Keep the trial point's durations >= 0 and its free torques within their bounds."""
        flow = self.flow
        for i in range(self.n):
            if self.trial[i] < 0.0:
                self.trial[i] = 0.0
            if self.c1[i] == 0:
                j = flow.free1[i]
                self.trial[j] = min(max(self.trial[j], -self.M), self.M)
            if self.c2[i] == 0:
                j = flow.free2[i]
                self.trial[j] = min(max(self.trial[j], -1.0), 1.0)

    def _reset_hessian(self):
        nt = self.nt
        for j in range(nt * 96):
            self.B[j] = 0.0
        for col in range(nt):
            self.B[97 * col] = 1.0

    def sqp(self, max_iter, tol_end):
        """
        Solve the sequence's problem from its durations and free torques (see the class).

        Returns 0 converged, 1 not converged in ``max_iter`` iterations, 2 an
        integration failed, 3 the QP is infeasible (no motion of this sequence
        reaches the target: the linearised constraints contradict).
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
        final = self.final_tol
        if not self._assemble(self.theta, True):
            return 2
        exact = self.nt <= self.neq             # (a square system needs no curvature)
        for it in range(max_iter):
            self.iterations += 1
            if self.tol > final and self.end_error < 1e-5:
                self.tol = final
                if not self._assemble(self.theta, True):
                    return 2
                self.flow.freeze()
            elif self.flow.frozen and self.flow.frozen_err > 10.0:
                self.flow.frozen = False              # (the schedule no longer fits: again)
                if not self._assemble(self.theta, True):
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
            qp = self.qp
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
            for ls in range(14):
                for col in range(nt):
                    self.trial[col] = self.theta[col] + alpha * qp.d[col]
                self._clamp()
                if self._assemble(self.trial, True):
                    phi = self._merit()
                    if phi <= phi0 + 1e-4 * alpha * slope or (
                            pen <= 1e-10 and phi <= phi0 + 1e-12 * (1.0 + abs(phi0))):
                        accepted = True
                        break
                    if ls == 0 and self._correct():
                        # the second-order correction: back onto the constraints from the
                        # full step (the tangent step leaves them quadratically)
                        if self._assemble(self.trial, True):
                            phi = self._merit()
                            if phi <= phi0 + 1e-4 * slope:
                                accepted = True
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
            if accepted and alpha == 1.0 and step > 0.3 * last_step and self.end_error < 1e-8:
                slow += 1                       # (linear convergence: a poor curvature)
            else:
                slow = 0
            last_step = step
            if not accepted:
                # no progress: at the last point (in elastic mode the least violation this
                # sequence found: a change of the sequence is due)
                if not self._assemble(self.theta, True):
                    return 2
                self._store()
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

    # -- the maximum principle -----------------------------------------------------------

    def certify(self):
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
        for slot in range(25 * n):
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
                if not _solve4(self.m4, self.v4):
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

    def _needles(self, i, s, p1, p2, w1, w2, lam):
        """Evaluate the needle values of arc i at local time s, state x, costate lam."""
        flow = self.flow
        c1 = self.c1[i]
        c2 = self.c2[i]
        flow.evaluate(i, p1, p2, w1, w2, False)
        b1 = flow.law[2]
        b2 = flow.law[3]
        held1 = c1 == 2 or c1 == -2
        held2 = c2 == 2 or c2 == -2
        at1 = held1 or abs(w1) >= self.a1 * (1.0 - 1e-9)
        at2 = held2 or abs(w2) >= self.a2 * (1.0 - 1e-9)
        for v in range(4):
            s1 = 1 if v < 2 else -1
            s2 = 1 if v % 2 == 0 else -1
            if s1 == c1 and s2 == c2:
                continue
            acc = accelerations(self.J, self.I2, self.k, p1, p2, w1, w2, s1 * self.M - s2, s2)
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

    def _record(self, value, i, s, s1, s2):
        slot = 25 * i + 5 * (s1 + 2) + s2 + 2
        if value < self.nd_value[slot]:
            self.nd_value[slot] = value
            self.nd_s[slot] = s
        if value < self.worst:
            self.worst = value
            self.worst_arc = i
            self.worst_s = s
            self.worst_c1 = s1
            self.worst_c2 = s2

    def _pick(self, banned):
        """Pick the worst needle of the last certify not in ``banned`` (worst_*); False: none."""
        signature = self._signature()
        best = -1
        value = 0.0
        for slot in range(25 * self.n):
            if self.nd_value[slot] < value:
                i = slot // 25
                s1 = (slot % 25) // 5 - 2
                s2 = slot % 5 - 2
                if (signature, i, s1, s2) in banned:
                    continue
                value = self.nd_value[slot]
                best = slot
        if best < 0:
            return False
        self.worst = value
        self.worst_arc = best // 25
        self.worst_s = self.nd_s[best]
        self.worst_c1 = (best % 25) // 5 - 2
        self.worst_c2 = best % 5 - 2
        return True

    # -- changes of the sequence ---------------------------------------------------------

    def solve(self, rounds, tol_end, needle):
        """
        Alternate :meth:`sqp` and :meth:`certify`, changing the sequence, for ``rounds`` rounds.

        Returns 0: the maximum principle holds (no needle below -``needle``),
        1: not certified within the rounds (or the changes cycle; the last
        solution stands), 2, 3: :meth:`sqp` failed (no motion found).
        ``status`` says the same; the sequence and T are the solution's.
        """
        banned = []
        pending = None
        last = 0
        for rnd in range(rounds):
            status = self.sqp(80, tol_end)
            if status == 1:
                status = self.sqp(80, tol_end)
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
            if self._cleanup():
                continue
            if pending is not None:
                if pending[0] == self._signature():
                    banned.append(pending)      # (the needle came to nothing: not again)
                pending = None
            if (status == 0 or status == 4) and self._touch():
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

    def cleanup_public(self):
        """:meth:`_cleanup`, for a driver (the continuation)."""
        return self._cleanup()

    def touch_public(self):
        """:meth:`_touch`, for a driver (the continuation)."""
        return self._touch()

    def trajectory(self, tol):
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
                        held = (self.c1[i] == 2 or self.c1[i] == -2) if q == 0 else (
                            (self.c2[i] == 2 or self.c2[i] == -2) if q == 1 else (
                                not (self.c1[i] == 2 or self.c1[i] == -2) if q == 2 else
                                not (self.c2[i] == 2 or self.c2[i] == -2)))
                        if not held and v > viol:
                            viol = v
        self.violation = viol
        T = 0.0
        for i in range(n):
            T += self.theta[i]
        return Trajectory(self.J, self.I2, self.M, self.k, arcs, T, steps)

    def pick(self, banned):
        """:meth:`_pick`: the worst needle not in ``banned``, into worst_*; False if none."""
        return self._pick(banned)

    def insert(self, i, s, c1, c2):
        """:meth:`_insert`: an arc (c1, c2) of zero length into arc i at local time s."""
        self._insert(i, s, c1, c2)

    def violated(self):
        """:meth:`_violated`: a hold at the worst path violation; True if there was one."""
        return self._violated()

    def touch_at(self, c):
        """:meth:`_touch_at`: the change of the sequence at path constraint c."""
        self._touch_at(c)

    def signature(self):
        """Return the sequence's codes, as a tuple (equal sequences of codes, equal tuples)."""
        return self._signature()

    def _signature(self):
        return tuple([self.c1[i] * 8 + self.c2[i] for i in range(self.n)])

    def _cleanup(self):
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

    def _touch(self):
        """
        Change the sequence where a path constraint is active; True if it did.

        A velocity at its limit on an arc that does not hold it: an arc that
        holds it, there. A holding torque at its bound: an arc with that torque
        at the bound (the velocity leaves its limit), there. The constraint with
        the largest multiplier first.
        """
        best = -1
        big = 1e-10
        for c in range(self.npc):
            if self.u_pc[c] > big and self.pc_value[c] > -1e-9:
                big = self.u_pc[c]
                best = c
        if best < 0:
            return False
        self._touch_at(best)
        return True

    def _violated(self):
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

    def _touch_at(self, best):
        """Change the sequence at path constraint ``best`` (see :meth:`_touch`)."""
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
        if q < 2:
            code = 2 if self.v4[2 + q] > 0.0 else -2
            if q == 0:
                self._insert(i, s, code, self.c2[i])
            else:
                self._insert(i, s, self.c1[i], code)
        else:
            flow.evaluate(i, self.v4[0], self.v4[1], self.v4[2], self.v4[3], False)
            joint = q - 2
            code = 1 if flow.law[joint] > 0.0 else -1
            if joint == 0:
                self._insert(i, s, code, self.c2[i])
            else:
                self._insert(i, s, self.c1[i], code)

    def _insert(self, i, s, c1, c2):
        """Insert an arc (c1, c2) of zero length into arc i at local time s (splitting it)."""
        n = self.n
        if n + 2 > 60:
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


def _gauss(m, b, n, lda):
    """Solve m x = b (n x n, row stride lda) in place by Gaussian elimination with pivoting."""
    for col in range(n):
        piv = col
        big = abs(m[lda * col + col])
        for r in range(col + 1, n):
            if abs(m[lda * r + col]) > big:
                big = abs(m[lda * r + col])
                piv = r
        if not big > 1e-300:
            return False
        if piv != col:
            for c in range(col, n):
                t = m[lda * col + c]
                m[lda * col + c] = m[lda * piv + c]
                m[lda * piv + c] = t
            t = b[col]
            b[col] = b[piv]
            b[piv] = t
        for r in range(col + 1, n):
            f = m[lda * r + col] / m[lda * col + col]
            if f != 0.0:
                for c in range(col, n):
                    m[lda * r + c] -= f * m[lda * col + c]
                b[r] -= f * b[col]
    for r in range(n - 1, -1, -1):
        acc = b[r]
        for c in range(r + 1, n):
            acc -= m[lda * r + c] * b[c]
        b[r] = acc / m[lda * r + r]
    return True


def _solve4(m, b):
    """Solve the 4 x 4 system m x = b (row-major m) in place by Gaussian elimination."""
    for col in range(4):
        piv = col
        big = abs(m[4 * col + col])
        for r in range(col + 1, 4):
            if abs(m[4 * r + col]) > big:
                big = abs(m[4 * r + col])
                piv = r
        if not big > 1e-300:
            return False
        if piv != col:
            for c in range(4):
                t = m[4 * col + c]
                m[4 * col + c] = m[4 * piv + c]
                m[4 * piv + c] = t
            t = b[col]
            b[col] = b[piv]
            b[piv] = t
        for r in range(col + 1, 4):
            f = m[4 * r + col] / m[4 * col + col]
            for c in range(col, 4):
                m[4 * r + c] -= f * m[4 * col + c]
            b[r] -= f * b[col]
    for r in range(3, -1, -1):
        acc = b[r]
        for c in range(r + 1, 4):
            acc -= m[4 * r + c] * b[c]
        b[r] = acc / m[4 * r + r]
    return True


def relay_newton(flow, signs1, signs2, z, x0, target, iterations, tol_end, tol_accept):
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
        if not _solve4(m4, b4):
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


def _relay_end(flow, signs1, signs2, count1, count2, z, x0, target):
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


def _dense_value(f, j, stride, x):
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


def _initial_step(w1, w2, acc1, acc2, tol):
    """Return a first step of the order of tol^(1/8) over the state's rate of change."""
    rate = max(abs(w1), abs(w2), math.sqrt(abs(acc1) + abs(acc2)), 1e-3)
    return 0.2 * math.pow(tol, 0.125) / rate * 10.0


#: The compiled kernel of this module, when it was built from this source (kernel.py).
KERNEL = kernel.load(globals(), ('accelerations', 'Flow', 'QP', 'Planner', 'Trajectory',
                                 'relay_newton'))

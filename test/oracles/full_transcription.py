"""
A direct transcription of the full model's minimum-time problem (CasADi + IPOPT).

A test reference, independent of the package's planner and of its plant
(twolink_reach_ros.core.plant): only the arm's parameters are read from
:class:`Arm`. The dynamics are derived here from the Lagrangian by
CasADi's own differentiation:

- kinematics (the paper's absolute angles phi1, phi2 from the x axis):
  O2 = L (cos phi1, sin phi1), link 2's centre of mass
  C = O2 + d (cos phi2, sin phi2), with d = ``com_offset`` along link 2;
- kinetic energy T = 1/2 I1 phi1'^2 + 1/2 m2 |C'|^2 + 1/2 (I2 - m2 d^2) phi2'^2
  (I1 about O1, I2 about O2, so I2 - m2 d^2 about C), C' by CasADi's
  Jacobian of C; this is 1/2 (I1 + m2 L^2) phi1'^2 + k cos(phi2 - phi1)
  phi1' phi2' + 1/2 I2 phi2'^2 with k = m2 d L; no potential energy (the
  plane is horizontal);
- generalized forces: the gradient in the velocities of the drives' power
  M1 phi1' + M2 (phi2' - phi1'), less that of the Rayleigh function
  1/2 b1 q1'^2 + 1/2 b2 q2'^2 of optional viscous friction at the joints
  (q1' = phi1', q2' = phi2' - phi1');
- Lagrange's equations H(phi) phi'' + h(phi, phi') = Q with the mass matrix
  H the Hessian of T in the velocities and
  h = d/dphi (dT/dphi') phi' - dT/dphi.

The problem: minimise the final time T over joint torques |Mi| <= Mi^0
(2.4), with |phi_i'| <= a_i (2.5) (or without, ``velocity_limits=False``),
from a given position and velocity to a target at rest, or, without a
target (a stop), to rest anywhere.

The discretisation: N intervals of the horizon (uniform by default, or at
given fractions of T), the torques constant on each, the state on each by
Hermite-Simpson collocation (separated form: the states at the nodes and
at the intervals' middles are unknowns; the interval lengths too, tied to
T by linear constraints, which keeps the Hessian block-banded). The
velocity limits hold at the nodes and the middles (between them a
constant torque that holds a limit lets the velocity bulge, by a few 1e-6
relative). Hermite-Simpson is fourth order on each interval, where the
motion is smooth: the state error is about (T / N)^4 times the motion's
fifth derivative. The grid's own error is that of the instants that
decide T and fall inside an interval (a torque switching between its
limits, a velocity limit beginning or ending to bind), where the grid
takes an intermediate torque: about (T / N)^2 each, second order but not
smooth in N (so no Richardson extrapolation). :func:`transcribe` then
moves the nearest nodes onto those instants, estimated from the solution
(:func:`junctions`), and solves again, twice by default: measured at
com_offset 0 against the exact planner, the relative T error falls from
at most 9.2e-6 (uniform, N = 400; 2.1e-6 at N = 800) to at most 3.5e-8
(test/test_oracles_full.py). Off balance fewer junctions are found (the
optimal torques are less often at their limits on both sides of a step):
there N = 400 and N = 800 differ by up to 1.1e-5 (mostly the finer lower).
Without a guess coarser grids (COARSE_INTERVALS) are solved first, from
:func:`crude_guess`, and the last solution starts the fine one.

All numbers are SI and in the paper's absolute angles; inside, the problem
is solved in the dimensionless variables of (2.6) (time in units of
sqrt(m2 L^2 / M2^0), torques in units of their limits), which IPOPT
prefers.
"""

from __future__ import annotations

import dataclasses
from dataclasses import dataclass
import functools
import math
import time
from typing import Any, Callable, Optional, Sequence

import casadi as ca
import numpy as np
from numpy.typing import NDArray

from twolink_reach_ros.core.params import Arm

#: The default number of intervals of the grid.
DEFAULT_INTERVALS = 400

#: The grids solved first, each from the one before, when no guess is
#: given and the grid is finer: a fine grid started from a much coarser
#: one's solution (800 from 50) can take IPOPT thousands of iterations.
COARSE_INTERVALS = (50, 400)

#: How often :func:`transcribe` moves the nodes onto the switchings and solves again.
DEFAULT_REFINE = 2

#: IPOPT's iterations for each solve on a moved grid: that solve only improves
#: on the last one (off balance some take IPOPT a thousand iterations, for a
#: few 1e-7 in T); one that does not converge in these is dropped.
REFINE_ITERATIONS = 200

#: A change of a torque between neighbouring intervals, in units of its
#: limit, beyond which it is a switching (:func:`switchings`); where the
#: optimal torque varies smoothly it changes by far less per interval.
SWITCH_JUMP = 0.1

#: IPOPT's acceptable level (``acceptable_*``): on fine grids the dual
#: infeasibility can stall at a rounding floor above DUAL_TOLERANCE with T
#: converged and the constraints met; after ACCEPTABLE_ITERATIONS
#: iterations at this dual infeasibility (and 10 IPOPT_TOLERANCE on the
#: constraints and complementarity) IPOPT stops there.
ACCEPTABLE_DUAL = 1e-8
ACCEPTABLE_ITERATIONS = 10

#: How near a torque is to its limit, and an interval's acceleration to
#: zero, relative to the limit and to the largest acceleration, where
#: :func:`junctions` takes them as there: IPOPT keeps a torque that binds
#: weakly a few 1e-4 inside its limit, and a velocity on its limit's arc
#: about 1e-7 (relative) below it, which leaves accelerations of 1e-5.
ON_BOUND = 1e-3

#: How near a velocity is to its limit, relative, where :func:`junctions`
#: takes it as on the limit.
ON_LIMIT = 1e-6

#: IPOPT's tolerances of the constraints and of complementarity
#: (``constr_viol_tol``, ``compl_inf_tol``): the barrier's slack on the many
#: active torque bounds lengthens T by about 30 times this, relative, far
#: below the grid's error.
IPOPT_TOLERANCE = 1e-12

#: IPOPT's overall tolerance ``tol`` (in effect that of the dual
#: infeasibility): the optimal controls are not unique where a torque does
#: not bind, and a tighter one costs hundreds of iterations along those
#: directions without changing T.
DUAL_TOLERANCE = 1e-10

#: The statuses of IPOPT that mean a solution.
SOLVED = ('Solve_Succeeded', 'Solved_To_Acceptable_Level')

Array = NDArray[np.float64]


class TranscriptionError(RuntimeError):
    """IPOPT found no solution (infeasible, diverged or out of iterations)."""

    def __init__(self, message: str, result: 'Transcription') -> None:
        super().__init__(message)
        self.result = result


@dataclass(frozen=True)
class Guess:
    """
    An initial guess: the horizon T [s] and the motion on it.

    ``state(t)`` returns (phi1, phi2, phi1', phi2') [rad, rad/s] at t in
    [0, T]; ``torques(t)`` returns (M1, M2) [N m] (None: zero torques).
    """

    T: float
    state: Callable[[float], Sequence[float]]
    torques: Optional[Callable[[float], Sequence[float]]] = None


@dataclass(frozen=True)
class Transcription:
    """
    The grid optimum, SI units and the paper's absolute angles.

    ``T`` [s]: the minimum time on the grid; ``times`` (N + 1,) [s]: the
    nodes; ``controls`` (N, 2) [N m]: the joint torques (M1, M2), constant
    on each interval [times[i], times[i + 1]); ``states`` (N + 1, 4): (phi1,
    phi2, phi1', phi2') at the nodes, ``midpoints`` (N, 4) at the intervals'
    middles; ``status``: IPOPT's return status, ``success`` whether it is a
    solution; ``iterations``: IPOPT's, over the fine grid's solves;
    ``solve_time``, ``cpu_time`` [s]: wall and process time of the whole
    call (the coarse solve and the build included); ``switchings``: each
    torque's switching instants [s] estimated from the grid
    (:func:`switchings`); ``refinements``: how often the nodes were moved
    onto the junctions (the grid of ``times``).
    """

    T: float
    times: Array
    controls: Array
    states: Array
    midpoints: Array
    status: str
    success: bool
    iterations: int
    solve_time: float
    cpu_time: float
    switchings: tuple[tuple[float, ...], tuple[float, ...]]
    refinements: int

    @property
    def intervals(self) -> int:
        """Return the number N of intervals."""
        return int(self.controls.shape[0])

    def torques(self, t: float) -> tuple[float, float]:
        """Return (M1, M2) [N m] at ``t`` [s]: the interval's (the last one's from T on)."""
        i = int(np.searchsorted(self.times, t, side='right')) - 1
        i = min(max(i, 0), self.intervals - 1)
        return float(self.controls[i, 0]), float(self.controls[i, 1])

    def state(self, t: float) -> Sequence[float]:
        """Return (phi1, phi2, phi1', phi2') at ``t`` [s], interpolated linearly (for guesses)."""
        middles = 0.5 * (self.times[1:] + self.times[:-1])
        grid = np.empty(2 * self.intervals + 1)
        grid[0::2], grid[1::2] = self.times, middles
        values = np.empty((2 * self.intervals + 1, 4))
        values[0::2], values[1::2] = self.states, self.midpoints
        return [float(np.interp(t, grid, values[:, j])) for j in range(4)]

    def as_guess(self) -> Guess:
        """Return this solution as the initial guess of another grid."""
        return Guess(self.T, self.state, self.torques)


def lagrangian_dynamics(arm: Arm, com_offset: float,
                        viscous_friction: tuple[float, float] = (0.0, 0.0)) -> ca.Function:
    """
    Return the CasADi function f(x, M) -> x' of the full model, SI units.

    x = (phi1, phi2, phi1', phi2') [rad, rad/s], M = (M1, M2) [N m]; the
    equations are derived from the Lagrangian (module docstring).
    """
    phi = ca.SX.sym('phi', 2)
    w = ca.SX.sym('w', 2)
    torque = ca.SX.sym('M', 2)
    length, m2, d = arm.link_length, arm.link2_mass, com_offset
    o2 = length * ca.vertcat(ca.cos(phi[0]), ca.sin(phi[0]))
    centre = o2 + d * ca.vertcat(ca.cos(phi[1]), ca.sin(phi[1]))
    centre_velocity = ca.jtimes(centre, phi, w)
    kinetic = (0.5 * arm.inertia1 * w[0] ** 2
               + 0.5 * m2 * ca.dot(centre_velocity, centre_velocity)
               + 0.5 * (arm.inertia2 - m2 * d * d) * w[1] ** 2)
    joint_velocity = ca.vertcat(w[0], w[1] - w[0])                 # q' = (phi1', phi2' - phi1')
    power = torque[0] * joint_velocity[0] + torque[1] * joint_velocity[1]
    b1, b2 = viscous_friction
    rayleigh = 0.5 * b1 * joint_velocity[0] ** 2 + 0.5 * b2 * joint_velocity[1] ** 2
    generalized = ca.gradient(power, w) - ca.gradient(rayleigh, w)
    momentum = ca.gradient(kinetic, w)
    mass = ca.jacobian(momentum, w)
    velocity_products = ca.jtimes(momentum, phi, w) - ca.gradient(kinetic, phi)
    rhs = generalized - velocity_products
    det = mass[0, 0] * mass[1, 1] - mass[0, 1] * mass[1, 0]       # > 0: I2 - m2 d^2 > 0
    acceleration = ca.vertcat(mass[1, 1] * rhs[0] - mass[0, 1] * rhs[1],
                              mass[0, 0] * rhs[1] - mass[1, 0] * rhs[0]) / det
    x = ca.vertcat(phi, w)
    return ca.Function('full_model', [x, torque], [ca.vertcat(w, acceleration)],
                       ['x', 'M'], ['xdot'])


def _defects(arm: Arm, com_offset: float,
             viscous_friction: tuple[float, float]) -> ca.Function:
    """
    Return the Hermite-Simpson defects of one interval, dimensionless (2.6).

    D(y, y_mid, y_next, u, h) -> 8 residuals, zero when the quadratic
    through the three states' slopes interpolates (separated form); y =
    (phi1, phi2, tau phi1', tau phi2'), u = (M1 / M1^0, M2 / M2^0), constant
    over the interval, h its dimensionless length.
    """
    f = lagrangian_dynamics(arm, com_offset, viscous_friction)
    tau = arm.time_scale
    unit = ca.DM([arm.max_torque1, arm.max_torque2])
    y, middle, following = ca.SX.sym('y', 4), ca.SX.sym('y_mid', 4), ca.SX.sym('y_next', 4)
    u = ca.SX.sym('u', 2)
    h = ca.SX.sym('h')

    def rate(state: ca.SX) -> ca.SX:
        physical = ca.vertcat(state[0:2], state[2:4] / tau)
        xdot = f(physical, unit * u)
        return ca.vertcat(state[2:4], tau * tau * xdot[2:4])

    g0, g_mid, g1 = rate(y), rate(middle), rate(following)
    interpolation = middle - 0.5 * (y + following) - h / 8.0 * (g0 - g1)
    quadrature = following - y - h / 6.0 * (g0 + 4.0 * g_mid + g1)
    return ca.Function('hermite_simpson', [y, middle, following, u, h],
                       [ca.vertcat(interpolation, quadrature)])


def _pair(name: str, value: Sequence[float]) -> tuple[float, float]:
    pair = tuple(float(v) for v in value)
    if len(pair) != 2 or not all(math.isfinite(v) for v in pair):
        raise ValueError(f'{name} must be two finite numbers, got {value!r}')
    return pair[0], pair[1]


def _grid(grid: Optional[Sequence[float]], intervals: int) -> Array:
    if grid is None:
        if intervals < 1:
            raise ValueError(f'intervals must be positive, got {intervals!r}')
        return np.linspace(0.0, 1.0, intervals + 1)
    fractions = np.asarray(grid, dtype=float)
    if (fractions.ndim != 1 or fractions.size < 2 or fractions[0] != 0.0
            or fractions[-1] != 1.0 or not np.all(np.diff(fractions) > 0.0)):
        raise ValueError('grid must be increasing fractions of T from 0.0 to 1.0')
    return fractions


def crude_guess(arm: Arm, start: tuple[float, float],
                start_velocity: tuple[float, float],
                target: Optional[tuple[float, float]]) -> Guess:
    """
    Return a guess that knows nothing of the solution.

    T: the larger of the links' bang-bang times alone (each link as a
    double integrator under its own torque limit, inertia I1 + m2 L^2 and
    I2) and their cruise times at the velocity limits, doubled; the
    positions straight from the start to the end, the velocities their
    constant rate, zero torques.
    """
    end = start if target is None else target
    inertia = (arm.inertia_psi, arm.inertia2)
    limit = (arm.max_torque1, arm.max_torque2)
    speed = (arm.max_velocity1, arm.max_velocity2)
    times = [1e-3 * arm.time_scale]
    for i in range(2):
        distance = abs(end[i] - start[i])
        times.append(2.0 * math.sqrt(inertia[i] * distance / limit[i]))
        times.append(distance / speed[i])
        times.append(inertia[i] * abs(start_velocity[i]) / limit[i])     # braking alone
    horizon = 2.0 * max(times)
    rate = ((end[0] - start[0]) / horizon, (end[1] - start[1]) / horizon)

    def state(t: float) -> tuple[float, float, float, float]:
        return (start[0] + rate[0] * t, start[1] + rate[1] * t, rate[0], rate[1])
    return Guess(horizon, state)


@functools.lru_cache(maxsize=16)
def _solver(arm: Arm, com_offset: float, friction: tuple[float, float],
            fractions: tuple[float, ...], max_iterations: int) -> ca.Function:
    """
    Return IPOPT on the grid's program (built once per arm, d and grid).

    Unknowns: the dimensionless T, the states at the nodes and the middles,
    the controls and the interval lengths h_i (= T (f_{i+1} - f_i), linear
    constraints: each interval's defects then depend on its own unknowns
    alone, which keeps the Hessian block-banded). Start, target and limits
    are bounds, set per solve.
    """
    intervals = len(fractions) - 1
    defects = _defects(arm, com_offset, friction)
    horizon = ca.MX.sym('T')             # dimensionless T
    y = ca.MX.sym('y', 4, intervals + 1)
    middle = ca.MX.sym('y_mid', 4, intervals)
    u = ca.MX.sym('u', 2, intervals)
    steps = ca.MX.sym('h', 1, intervals)
    widths = ca.DM(np.diff(np.asarray(fractions))).T
    residuals = defects.map(intervals)(y[:, :-1], middle, y[:, 1:], u, steps)
    unknowns = ca.vertcat(horizon, ca.vec(y), ca.vec(middle), ca.vec(u), steps.T)
    problem = {'x': unknowns, 'f': horizon,
               'g': ca.vertcat(ca.vec(residuals), (steps - horizon * widths).T)}
    ipopt: dict[str, Any] = {
        'print_level': 0, 'sb': 'yes', 'tol': DUAL_TOLERANCE,
        'constr_viol_tol': IPOPT_TOLERANCE, 'compl_inf_tol': IPOPT_TOLERANCE,
        'acceptable_iter': ACCEPTABLE_ITERATIONS, 'acceptable_tol': ACCEPTABLE_DUAL,
        'acceptable_dual_inf_tol': ACCEPTABLE_DUAL,
        'acceptable_constr_viol_tol': 10.0 * IPOPT_TOLERANCE,
        'acceptable_compl_inf_tol': 10.0 * IPOPT_TOLERANCE,
        'max_iter': max_iterations, 'mu_strategy': 'adaptive',
        # the bounds are the problem's (the start, the end, the limits): not relaxed
        'bound_relax_factor': 0.0}
    return ca.nlpsol('full_transcription', 'ipopt', problem,
                     {'print_time': False, 'ipopt': ipopt})


@dataclass(frozen=True)
class _Problem:
    """The validated problem, the grid apart: dimensionless start, limits and end."""

    arm: Arm
    com_offset: float
    friction: tuple[float, float]
    start: Array                     # (phi1, phi2, tau phi1', tau phi2')
    goal: Optional[tuple[float, float]]
    limits: Optional[Array]          # (tau a1, tau a2), or None without (2.5)
    max_iterations: int


def _solve(problem: _Problem, fractions: Array, guess: Guess) -> tuple[Transcription, int]:
    """Solve on one grid from ``guess``; return the result (times unset) and IPOPT's iterations."""
    arm, tau = problem.arm, problem.arm.time_scale
    intervals = fractions.size - 1
    # bounds: the start fixed, the end at rest (at the target), torques, velocities
    inf = np.inf
    y_low = np.full((4, intervals + 1), -inf)
    y_high = np.full((4, intervals + 1), inf)
    m_low = np.full((4, intervals), -inf)
    m_high = np.full((4, intervals), inf)
    if problem.limits is not None:
        y_low[2:, :] = m_low[2:, :] = -problem.limits[:, None]
        y_high[2:, :] = m_high[2:, :] = problem.limits[:, None]
    y_low[:, 0] = y_high[:, 0] = problem.start
    y_low[2:, -1] = y_high[2:, -1] = 0.0
    if problem.goal is not None:
        y_low[0:2, -1] = y_high[0:2, -1] = problem.goal
    lower = np.concatenate(([1e-9], y_low.ravel(order='F'), m_low.ravel(order='F'),
                            -np.ones(2 * intervals), np.zeros(intervals)))
    upper = np.concatenate(([inf], y_high.ravel(order='F'), m_high.ravel(order='F'),
                            np.ones(2 * intervals), np.full(intervals, inf)))

    # the initial guess, sampled at the nodes and middles (torques at the middles)
    t_guess = max(float(guess.T), 1e-6 * tau)
    nodes = fractions * t_guess
    middles = 0.5 * (nodes[1:] + nodes[:-1])
    y_guess = np.array([guess.state(t) for t in nodes], dtype=float).T
    m_guess = np.array([guess.state(t) for t in middles], dtype=float).T
    y_guess[2:, :] *= tau
    m_guess[2:, :] *= tau
    if guess.torques is None:
        u_guess = np.zeros((2, intervals))
    else:
        u_guess = np.array([guess.torques(t) for t in middles], dtype=float).T
        u_guess /= np.array([[arm.max_torque1], [arm.max_torque2]])
    initial = np.concatenate(([t_guess / tau], y_guess.ravel(order='F'),
                              m_guess.ravel(order='F'), u_guess.ravel(order='F'),
                              np.diff(fractions) * t_guess / tau))
    initial = np.clip(initial, lower, upper)

    solver = _solver(arm, problem.com_offset, problem.friction,
                     tuple(float(f) for f in fractions), problem.max_iterations)
    solution = solver(x0=initial, lbx=lower, ubx=upper, lbg=0.0, ubg=0.0)
    stats = solver.stats()
    status = str(stats['return_status'])
    x = np.asarray(solution['x'], dtype=float).ravel()
    T = float(x[0]) * tau
    nodes_end = 1 + 4 * (intervals + 1)
    middles_end = nodes_end + 4 * intervals
    states = x[1:nodes_end].reshape((intervals + 1, 4))
    midpoints = x[nodes_end:middles_end].reshape((intervals, 4))
    states[:, 2:] /= tau
    midpoints[:, 2:] /= tau
    controls = x[middles_end:middles_end + 2 * intervals].reshape((intervals, 2))
    controls *= np.array([arm.max_torque1, arm.max_torque2])
    iterations = int(stats['iter_count'])
    result = Transcription(T=T, times=fractions * T, controls=controls, states=states,
                           midpoints=midpoints, status=status, success=status in SOLVED,
                           iterations=iterations, solve_time=0.0, cpu_time=0.0,
                           switchings=((), ()), refinements=0)
    return result, iterations


@dataclass(frozen=True)
class _Step:
    """A step of interval values: its instant [s], the values either side, their intervals."""

    instant: float
    left: float
    right: float
    before: int
    after: int


def _steps(values: Array, times: Array, jump: float) -> list[_Step]:
    """
    Return the steps of the interval values ``values`` (by more than ``jump``).

    A step is a run of changes larger than ``jump`` from one interval to the
    next, all of one sign. The grid holds an intermediate value in the
    interval where the step falls, which may differ from its neighbour by
    less than ``jump``: so the intervals of the run and one more on each
    side are the transition, between the values L of the interval before it
    and R of the one after it, and the instant is where their integral puts
    a step from L to R: t = t_first + sum h_k (u_k - R) / (L - R) over it.
    """
    widths = np.diff(times)
    change = np.diff(values)
    big = np.abs(change) > jump
    last = values.size - 1
    steps = []
    k = 0
    while k < change.size:
        if not big[k]:
            k += 1
            continue
        first = k
        while (k + 1 < change.size and big[k + 1]
               and np.sign(change[k + 1]) == np.sign(change[first])):
            k += 1
        before, after = max(first - 1, 0), min(k + 2, last)      # the plateaus' intervals
        left, right = float(values[before]), float(values[after])
        inside = slice(before + 1, after)
        share = np.clip((values[inside] - right) / (left - right), 0.0, 1.0)
        instant = float(times[before + 1]) + float(np.dot(widths[inside], share))
        instant = min(max(instant, float(times[before + 1])), float(times[after]))
        steps.append(_Step(instant, left, right, before, after))
        k += 1
    return steps


def switchings(result: Transcription, arm: Arm,
               jump: float = SWITCH_JUMP) -> tuple[tuple[float, ...], tuple[float, ...]]:
    """
    Estimate each torque's switching instants [s] from a grid solution.

    Where a torque, in units of its limit, steps by more than ``jump`` (see
    :func:`_steps`). Where the optimal torques are not unique (a torque
    that does not bind) these are the grid's choice, not the problem's.
    """
    limits = (arm.max_torque1, arm.max_torque2)
    first, second = (tuple(step.instant for step in _steps(result.controls[:, j] / limits[j],
                                                           result.times, jump))
                     for j in range(2))
    return first, second


def junctions(result: Transcription, arm: Arm, velocity_limits: bool = True,
              jump: float = SWITCH_JUMP) -> list[float]:
    """
    Estimate the instants [s] that decide T and that the grid must resolve.

    Two kinds, both steps (:func:`_steps`): a torque switching from one of
    its limits to the other (estimated from the torque, which is constant
    either side), and a link's velocity limit beginning or ending to bind
    (estimated from the intervals' mean accelerations, zero on the arc).
    A torque that does not bind may step anywhere, mostly between inner
    values, without changing T: such steps are left alone.
    """
    bound = 1.0 - ON_BOUND
    instants = []
    limits = (arm.max_torque1, arm.max_torque2)
    for j in range(2):
        for step in _steps(result.controls[:, j] / limits[j], result.times, jump):
            if abs(step.left) >= bound and abs(step.right) >= bound:
                instants.append(step.instant)
    if not velocity_limits:
        return sorted(instants)
    widths = np.diff(result.times)
    accelerations = np.diff(result.states[:, 2:], axis=0) / widths[:, None]
    speed = (arm.max_velocity1, arm.max_velocity2)
    for j in range(2):
        scale = float(np.abs(accelerations[:, j]).max())
        if scale == 0.0:
            continue
        at_limit = np.abs(result.states[:, 2 + j]) >= speed[j] * (1.0 - ON_LIMIT)
        for step in _steps(accelerations[:, j] / scale, result.times, jump):
            # the arc's interval: zero acceleration, its nodes at the limit
            for value, k in ((step.left, step.before), (step.right, step.after)):
                if abs(value) <= ON_BOUND and at_limit[k] and at_limit[k + 1]:
                    instants.append(step.instant)
                    break
    return sorted(instants)


def switching_grid(fractions: Array, instants: Sequence[float], horizon: float) -> Array:
    """
    Return the grid with a node at each instant (fractions of T).

    Instants within a tenth of an interval of each other are merged into
    their mean. The inner node nearest to each instant moves onto it when
    not moved already; else a node is added. Neighbouring intervals then
    are between half and one and a half of their length before.
    """
    nodes = fractions.copy()
    width = 1.0 / (fractions.size - 1)
    merged: list[list[float]] = []
    for f in sorted(t / horizon for t in instants):
        if merged and f - merged[-1][-1] < 0.1 * width:
            merged[-1].append(f)
        else:
            merged.append([f])
    moved = np.zeros(nodes.size, dtype=bool)
    added = []
    for group in merged:
        f = float(np.mean(group))
        if not 0.0 < f < 1.0:
            continue
        i = int(np.argmin(np.abs(nodes - f)))
        if 0 < i < nodes.size - 1 and not moved[i]:
            nodes[i], moved[i] = f, True
        elif np.min(np.abs(nodes - f)) > 0.1 * width:
            added.append(f)
    return np.unique(np.concatenate((nodes, added)))


def transcribe(arm: Arm, com_offset: float, start: Sequence[float],
               start_velocity: Sequence[float] = (0.0, 0.0),
               target: Optional[Sequence[float]] = None,
               intervals: int = DEFAULT_INTERVALS, *,
               velocity_limits: bool = True, guess: Optional[Guess] = None,
               grid: Optional[Sequence[float]] = None, refine: int = DEFAULT_REFINE,
               viscous_friction: Sequence[float] = (0.0, 0.0),
               max_iterations: int = 3000, check: bool = True) -> Transcription:
    """
    Solve the full model's minimum-time problem on an N-interval grid.

    ``arm``: masses, inertias, limits (its ``joint2_angle`` is ignored: all
    angles are the paper's absolute ones); ``com_offset`` d [m];
    ``start`` [rad], ``start_velocity`` [rad/s]; ``target`` [rad] to arrive at
    rest, or None for a stop (rest anywhere). ``velocity_limits`` False drops
    (2.5). ``guess``: an initial guess; without one the coarser grids of
    COARSE_INTERVALS are solved first, the first from :func:`crude_guess`,
    and the last solution starts this one. ``grid``: the node fractions of
    T (default ``intervals`` + 1 uniform ones; given, it sets N).
    ``refine``: how many times the grid's nodes are then moved onto the
    estimated switchings and junctions
    (:func:`junctions`, :func:`switching_grid`) and the problem solved
    again from the last solution: each time removes most of the grid's
    error (module docstring); a pass that IPOPT does not finish in
    REFINE_ITERATIONS iterations, or that does not lower T, is dropped.
    ``viscous_friction`` (b1, b2) [N m s/rad] at the joints. Raises
    :class:`TranscriptionError` (with the result) when IPOPT finds no
    solution, unless ``check`` is False; ValueError for bad arguments.
    """
    wall, cpu = time.perf_counter(), time.process_time()
    start_pair = _pair('start', start)
    velocity = _pair('start_velocity', start_velocity)
    goal = None if target is None else _pair('target', target)
    d = float(com_offset)
    if not (math.isfinite(d) and arm.inertia2 - arm.link2_mass * d * d > 0.0):
        raise ValueError(f'com_offset = {com_offset!r} m needs I2 - m2 d^2 > 0')
    friction = _pair('viscous_friction', viscous_friction)
    if refine < 0:
        raise ValueError(f'refine must be >= 0, got {refine!r}')
    fractions = _grid(grid, intervals)
    tau = arm.time_scale
    limits = np.array([arm.max_velocity1, arm.max_velocity2]) * tau
    y0 = np.array([*start_pair, velocity[0] * tau, velocity[1] * tau])
    if velocity_limits and np.any(np.abs(y0[2:]) > limits * (1.0 + 1e-12)):
        raise ValueError(f'start_velocity {velocity} is beyond the velocity limits '
                         f'({arm.max_velocity1}, {arm.max_velocity2}) rad/s')
    problem = _Problem(arm, d, friction, y0, goal, limits if velocity_limits else None,
                       max_iterations)
    if guess is None:
        guess = crude_guess(arm, start_pair, velocity, goal)
        for coarse_intervals in COARSE_INTERVALS:
            if coarse_intervals >= fractions.size - 1:
                break
            coarse, _ = _solve(problem, np.linspace(0.0, 1.0, coarse_intervals + 1), guess)
            if coarse.success:
                guess = coarse.as_guess()
    result, iterations = _solve(problem, fractions, guess)
    refinements = 0
    for _ in range(refine):
        if not result.success:
            break
        moved = switching_grid(fractions, junctions(result, arm, velocity_limits), result.T)
        if moved.size == fractions.size and np.allclose(moved, fractions, rtol=0.0,
                                                        atol=1e-6 / moved.size):
            break                            # the nodes are on the junctions already
        refined, more = _solve(dataclasses.replace(problem, max_iterations=REFINE_ITERATIONS),
                               moved, result.as_guess())
        iterations += more
        if not refined.success or refined.T > result.T:
            break                            # an improvement step only: keep the last grid
        fractions, result, refinements = moved, refined, refinements + 1
    result = dataclasses.replace(
        result, iterations=iterations, switchings=switchings(result, arm),
        refinements=refinements,
        solve_time=time.perf_counter() - wall, cpu_time=time.process_time() - cpu)
    if check and not result.success:
        raise TranscriptionError(f'IPOPT: {result.status} after {iterations} iterations '
                                 f'(start {start_pair}, velocity {velocity}, target {goal}, '
                                 f'com_offset {d} m, N = {result.intervals})', result)
    return result

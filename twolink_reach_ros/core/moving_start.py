"""
Plans from a moving start, and the minimum-time stop (no ROS).

The public side of :mod:`minimum_time`, the package's one planner of the
minimum time under the torque and the velocity limits from any state. This
module checks the start velocity against the limits (2.5) and converts the
state and the target to that module's dimensionless velocities
u = psi', z = I2 phi2' (2.6). It returns the plan as a
:class:`TimeOptimalPlan`, whose Motion is built (exactly, by integration of
the controls) when it is first asked for. The minimum-time stop (free final position) brakes along
the straight line from v0 to 0 in max(|u0| / M, |z0|): each coordinate
alone needs that long, and the line stays in the velocity limits by
convexity (proved).

Public functions take and return SI units and the paper's absolute angles.
"""

from dataclasses import dataclass
from types import ModuleType
from typing import Any, TYPE_CHECKING

from twolink_reach_ros.core import kernel, tolerances
from twolink_reach_ros.core.minimum_time import double_integrator_time, plan
from twolink_reach_ros.core.motion import at_rest, integrate, Motion, TimeOptimalPlan
from twolink_reach_ros.core.paths import end_state
from twolink_reach_ros.core.relay import check_configuration, TargetError

if TYPE_CHECKING:
    from twolink_reach_ros.core.params import Arm


class StartVelocityError(TargetError):
    """A start velocity beyond a velocity limit (2.5)."""


def check_start_velocity(parameters: 'Arm', velocity: Any) -> tuple[float, float]:
    """
    Return the start velocity (rad/s, paper's phi) within the limits (2.5).

    A velocity beyond a limit by at most tolerances.START_VELOCITY (relative)
    is clipped to it; beyond that, raise :class:`StartVelocityError` whose
    one-line reason names the link and both numbers.
    """
    values = check_configuration('start_velocity', velocity, unit='rad/s')
    first, second = values
    limit1, limit2 = parameters.max_velocity1, parameters.max_velocity2
    if -limit1 <= first <= limit1 and -limit2 <= second <= limit2:
        return values                           # within the limits: nothing to clip
    limits = (limit1, limit2)
    result = []
    for index, (value, limit) in enumerate(zip(values, limits)):
        if abs(value) > limit * (1.0 + tolerances.START_VELOCITY):
            raise StartVelocityError(
                f"start velocity phi{index + 1}' = {value:.9g} rad/s is beyond the limit "
                f'a{index + 1} = {limit:.9g} rad/s of link {index + 1} (2.5)')
        result.append(min(max(value, -limit), limit))
    return result[0], result[1]


# ---------------------------------------------------------------------------
# Dimensionless state (section 3, moving start)


def _dimensionless(parameters: 'Arm', start: tuple[float, float],
                   start_velocity: tuple[float, float], target: tuple[float, float]
                   ) -> tuple[float, float, float, float]:
    """Return (u0, z0, D_u, D_z): the state and target in the velocities of minimum_time (2.6)."""
    p = parameters
    tau = p.time_scale
    w1, w2 = start_velocity[0] * tau, start_velocity[1] * tau      # (2.6)
    b, c = p.I2 * p.a2, p.J * p.a1
    z0 = min(max(p.I2 * w2, -b), b)                                # z = I2 phi2'
    u0 = z0 + min(max(p.J * w1, -c), c)                            # u = J phi1' + I2 phi2'
    d1 = target[0] - start[0]                                      # phi_i^T of (2.6)
    d2 = target[1] - start[1]
    return u0, z0, p.J * d1 + p.I2 * d2, p.I2 * d2


# ---------------------------------------------------------------------------
# Public plans


def plan_from_state(parameters: 'Arm', start: Any, start_velocity: Any, target: Any
                    ) -> TimeOptimalPlan:
    """
    Plan the minimum-time motion from ``start`` moving at ``start_velocity`` to ``target``.

    Angles in rad, velocities in rad/s (paper's phi); the target is reached
    at rest. Returns a :class:`TimeOptimalPlan`; both torque limits (2.4)
    and both velocity limits (2.5) hold at every instant. The start velocity
    is checked by :func:`check_start_velocity`.
    """
    start = check_configuration('start', start)
    target = check_configuration('target', target)
    velocity = check_start_velocity(parameters, start_velocity)
    p = parameters
    u0, z0, du, dz = _dimensionless(p, start, velocity, target)
    m = p.M
    t_unc = max(double_integrator_time(u0, m, du),
                double_integrator_time(z0, 1.0, dz)) * p.time_scale
    b, c = p.I2 * p.a2, p.J * p.a1
    T, critical, bounds, rates = plan(m, b, c, u0, z0, du, dz)
    if not rates:
        return TimeOptimalPlan(p, start, velocity, target, 0.0, True, 'rest')
    check_end(bounds, rates, (u0, z0, du, dz), 1.0 + abs(du) + abs(dz) + (b + c) * T,
              (start, velocity, target))
    T_planned = bounds[-1] * p.time_scale
    attainable = abs(T_planned - t_unc) <= tolerances.ATTAINABLE * max(t_unc, T_planned)
    return TimeOptimalPlan(p, start, velocity, target, t_unc, attainable, critical, bounds,
                           rates)


def check_end(bounds: list[float], rates: list[tuple[float, float]],
              problem: tuple[float, float, float, float], reach: float,
              state: tuple[tuple[float, float], tuple[float, float], tuple[float, float]]
              ) -> None:
    """
    Raise RuntimeError unless the dimensionless controls reach the target at rest.

    ``problem`` is (u0, z0, D_u, D_z); the controls are integrated exactly
    (paths.end_state) and compared with the target, relative to the
    motion's ``reach`` (1 + |D| + (b + c) T): the mathematics reaches it up
    to rounding (1e-14 of the reach measured), so this only catches a
    failure (tolerances.END_STATE). ``state`` (start, velocity, target) is
    for the message.
    """
    u0, z0, du, dz = problem
    x, y, u_end, z_end = end_state(u0, z0, bounds, rates)
    error = max(abs(x - du), abs(y - dz), abs(u_end), abs(z_end))
    if not error <= tolerances.END_STATE * reach:
        start, velocity, target = state
        raise RuntimeError(f'minimum_time: the plan ends {error:.3g} from the target '
                           f'(start {start}, velocity {velocity}, target {target})')


@dataclass(frozen=True)
class StopPlan:
    """
    The minimum-time stop from a moving state, to rest anywhere (SI units).

    ``motion``: one segment of constant torques braking along the straight
    line in the velocity plane; ``T`` its duration (s); ``final_position``
    where the arm comes to rest (rad, paper's phi).
    """

    parameters: 'Arm'
    start: tuple[float, float]
    start_velocity: tuple[float, float]
    final_position: tuple[float, float]
    motion: Motion

    @property
    def T(self) -> float:
        return self.motion.T


def plan_stop(parameters: 'Arm', start: Any, start_velocity: Any) -> StopPlan:
    """
    Plan the minimum-time stop from ``start`` moving at ``start_velocity``.

    Each decoupled coordinate alone needs |u0| / M and |z0| to stop (2.10),
    so no stop is faster than T = max(|u0| / M, |z0|); braking along the
    straight line from v0 to 0 takes exactly T with torques within the box
    and stays in the velocity parallelogram P by convexity (2.11): it is a
    minimum-time stop (proved). Returns a :class:`StopPlan`.
    """
    start = check_configuration('start', start)
    velocity = check_start_velocity(parameters, start_velocity)
    p = parameters
    u0, z0, _, _ = _dimensionless(p, start, velocity, start)
    T = max(abs(u0) / p.M, abs(z0))
    if T == 0.0:
        return StopPlan(p, start, velocity, start, at_rest(start))
    motion, _ = integrate(p, start, (0.0, T), ((-u0 / T, -z0 / T),),
                          start_velocity=velocity)
    return StopPlan(p, start, velocity, motion.end, motion)


#: The compiled kernel of this module, when it was built from this source (kernel.py).
KERNEL: ModuleType | None = kernel.load(globals(), (
    'StartVelocityError', 'check_start_velocity', '_dimensionless', 'plan_from_state',
    'check_end'))

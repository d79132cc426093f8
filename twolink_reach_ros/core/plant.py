"""
The simulated arm as it really is, which may differ from the planner's model (no ROS).

The planner assumes (2.1): link 2 statically balanced, the nominal masses and
inertias and no friction. :class:`PlantModel` is the arm with the model errors
a real one has: the centre of mass C of link 2 off the joint-2 axis by
``com_offset`` = d along link 2, ``mass_scale`` on m2, ``inertia_scale`` on I1
and I2 and viscous friction on the joint velocities. Its equations are the full
two-link dynamics with the Coriolis and centrifugal coupling; with every error
at its default they are (2.1) exactly. :class:`Plant` integrates them (RK4,
torques held over each step) with optional torque and sensor noise, and falls
back to the exact piecewise-quadratic integration of :mod:`dynamics` when the
plant is exact and noise-free.

Derivation (Lagrange, the paper's absolute angles phi1, phi2 from the x axis).
O2 = L (cos phi1, sin phi1), C = O2 + d (cos phi2, sin phi2), so
|v_C|^2 = L^2 phi1'^2 + d^2 phi2'^2 + 2 L d cos(phi2 - phi1) phi1' phi2'.
With I1 about O1, I2 about O2 (I2 = I_C + m2 d^2) the kinetic energy is

    T = 1/2 (I1 + m2 L^2) phi1'^2 + k cos(phi2 - phi1) phi1' phi2' + 1/2 I2 phi2'^2,

k = m2 d L; the plane is horizontal, so there is no potential energy. Drive 1
does the virtual work M1 dphi1, drive 2 (on link 2, its reaction on link 1)
M2 (dphi2 - dphi1): the generalized forces are Q = (M1 - M2, M2). With
s = sin(phi2 - phi1), c = cos(phi2 - phi1) the Lagrange equations are

    (I1 + m2 L^2) phi1'' + k c phi2'' - k s phi2'^2 = M1 - M2,
    k c phi1'' + I2 phi2''            + k s phi1'^2 = M2,

i.e. H(phi) phi'' + h(phi, phi') = Q; with d = 0 (k = 0) they are (2.1).
Viscous friction acts at the joints like drive torques: -b1 q1' at joint 1 and
-b2 q2' at joint 2, with the joint (relative) velocities q1' = phi1',
q2' = phi2' - phi1'.

Conventions. ``'absolute'``: q = (phi1, phi2), the paper's angles; the mass
matrix and the velocity-product vector are H and h above, whose generalized
forces are Q = (M1 - M2, M2). ``'relative'``: q = (q1, q2) = (phi1,
phi2 - phi1), the joint angles of the URDF and of real arms; with phi = A q,
A = [[1, 0], [1, 1]], the mass matrix is A^T H A and the velocity-product
vector A^T h (Pinocchio's crba and nle without gravity), whose generalized
forces are the joint torques (M1, M2) themselves. Torques are the joint
torques (M1, M2) in both conventions; accelerations and velocities are those
of the chosen convention.
"""

from __future__ import annotations

from collections.abc import Iterable, Sequence
import dataclasses
import functools
import math
from typing import Any

import numpy as np
import numpy.typing as npt

from twolink_reach_ros.core import dynamics
from twolink_reach_ros.core.conventions import check_convention, Values
from twolink_reach_ros.core.full_model import accelerations
from twolink_reach_ros.core.params import Arm

FloatArray = npt.NDArray[np.float64]

#: The default integration step of :class:`Plant` [s] (1 kHz).
DEFAULT_STEP = 1e-3


def _pair(name: str, value: Any) -> tuple[float, float]:
    """Return ``value`` as two floats, or raise ValueError naming ``name``."""
    try:
        pair = np.asarray(value, dtype=float)
    except (TypeError, ValueError):
        raise ValueError(f'{name} must be two numbers, got {value!r}') from None
    if pair.shape != (2,):
        raise ValueError(f'{name} must be two numbers, got {value!r}')
    return float(pair[0]), float(pair[1])


def _real(name: str, value: Any, unit: str) -> float:
    """Return ``value`` as a finite float (not a bool), or raise ValueError naming ``name``."""
    if isinstance(value, bool):
        raise ValueError(f'{name} must be a number [{unit}], got {value!r}')
    try:
        number = float(value)
    except (TypeError, ValueError):
        raise ValueError(f'{name} must be a number [{unit}], got {value!r}') from None
    if not math.isfinite(number):
        raise ValueError(f'{name} must be finite [{unit}], got {value!r}')
    return number


def _to_absolute(q: tuple[float, float], qd: tuple[float, float]
                 ) -> tuple[tuple[float, float], tuple[float, float]]:
    """(phi, phi') from joint angles and velocities: phi = A q."""
    return (q[0], q[0] + q[1]), (qd[0], qd[0] + qd[1])


def nominal_inverse_dynamics(parameters: Arm, accelerations: npt.ArrayLike
                             ) -> tuple[float, float] | FloatArray:
    """
    Return the torques (M1, M2) [N m] that the planner's model (2.1) needs.

    ``accelerations`` are the link accelerations (phi1'', phi2'') [rad/s^2]
    (absolute, as the planner's trajectories carry them): a pair gives a pair
    of floats, an array of shape (..., 2) an array of the same shape. Exact
    for the piecewise-constant relay, whose accelerations are constant.
    """
    a = np.asarray(accelerations, dtype=float)
    if a.ndim == 0 or a.shape[-1] != 2:
        raise ValueError(f"accelerations must be pairs (phi1'', phi2''), got shape {a.shape}")
    m2 = parameters.inertia2 * a[..., 1]                     # (2.1) I2 phi2'' = M2
    m1 = parameters.inertia_psi * a[..., 0] + m2             # (2.1) (I1 + m2 L^2) phi1'' = M1 - M2
    if a.ndim == 1:
        return float(m1), float(m2)
    return np.stack([m1, m2], axis=-1)


def model_inverse_dynamics(parameters: Arm, position: Values, velocity: Values,
                           acceleration: Values) -> tuple[float, float]:
    """
    Return the torques (M1, M2) [N m] that the planner's model needs at a state.

    The model of ``parameters``: (2.1) (:func:`nominal_inverse_dynamics`, which
    needs the accelerations alone) when its com_offset is 0, else its full
    model (:class:`PlantModel` with that com_offset). Absolute angles
    phi [rad], phi' [rad/s], phi'' [rad/s^2].
    """
    if parameters.com_offset == 0.0:
        m1, m2 = nominal_inverse_dynamics(parameters, acceleration)
        return float(m1), float(m2)
    torques = _full_model(parameters).inverse_dynamics(position, velocity, acceleration)
    return float(torques[0]), float(torques[1])


@functools.lru_cache(maxsize=8)
def _full_model(parameters: Arm) -> PlantModel:
    """Return the full model of an arm, link 2's centre of mass at its com_offset."""
    return PlantModel(parameters, com_offset=parameters.com_offset)


@dataclasses.dataclass(frozen=True)
class PlantModel:
    """
    The arm as it really is: the nominal model plus its errors.

    ``parameters`` is the planner's model (:class:`Arm`, SI);
    ``com_offset`` d [m] puts link 2's centre of mass on link 2 at d from
    joint O2 (negative: behind the joint); ``mass_scale`` multiplies m2,
    ``inertia_scale`` multiplies I1 (about O1) and I2 (about O2), each
    independently; ``viscous_friction`` (b1, b2) [N m s/rad] acts on the joint
    velocities q1', q2'. The true values are the read-only attributes
    ``link2_mass``, ``inertia1``, ``inertia2``, ``inertia_psi``
    (= I1 + m2 L^2), ``coupling`` (k = m2 d L) and ``inertia2_com``
    (I2 - m2 d^2, link 2 about its centre of mass, which must be positive).
    The torque limits and velocity limits stay those of ``parameters``.
    """

    parameters: Arm
    com_offset: float = 0.0
    mass_scale: float = 1.0
    inertia_scale: float = 1.0
    viscous_friction: tuple[float, float] = (0.0, 0.0)
    link2_mass: float = dataclasses.field(init=False, repr=False, compare=False)
    inertia1: float = dataclasses.field(init=False, repr=False, compare=False)
    inertia2: float = dataclasses.field(init=False, repr=False, compare=False)
    inertia_psi: float = dataclasses.field(init=False, repr=False, compare=False)
    coupling: float = dataclasses.field(init=False, repr=False, compare=False)
    inertia2_com: float = dataclasses.field(init=False, repr=False, compare=False)

    def __post_init__(self) -> None:
        p = self.parameters
        if not isinstance(p, Arm):
            raise TypeError(f'parameters must be Arm, got {type(p).__name__}')
        d = _real('com_offset', self.com_offset, 'm')
        scales = {}
        for name in ('mass_scale', 'inertia_scale'):
            scale = _real(name, getattr(self, name), 'factor')
            if scale <= 0.0:
                raise ValueError(f'{name} must be positive, got {getattr(self, name)!r}')
            scales[name] = scale
        try:
            friction = _pair('viscous_friction', self.viscous_friction)
        except ValueError:
            raise ValueError('viscous_friction must be two numbers (b1, b2) [N m s/rad], '
                             f'got {self.viscous_friction!r}') from None
        if not all(math.isfinite(b) and b >= 0.0 for b in friction):
            raise ValueError('viscous_friction (b1, b2) must be finite and >= 0 '
                             f'[N m s/rad], got {self.viscous_friction!r}')
        m2 = scales['mass_scale'] * p.link2_mass
        inertia1 = scales['inertia_scale'] * p.inertia1
        inertia2 = scales['inertia_scale'] * p.inertia2
        if scales['mass_scale'] == 1.0 and scales['inertia_scale'] == 1.0:
            inertia_psi = p.inertia_psi                      # bit for bit the planner's
        else:
            inertia_psi = inertia1 + m2 * p.link_length ** 2
        derived = {'link2_mass': m2, 'inertia1': inertia1, 'inertia2': inertia2,
                   'inertia_psi': inertia_psi,
                   'coupling': m2 * d * p.link_length,       # k = m2 d L
                   'inertia2_com': inertia2 - m2 * d * d}    # I_C = I2 - m2 d^2
        if not all(math.isfinite(v) for v in derived.values()) or not (
                m2 > 0.0 and inertia1 > 0.0 and inertia2 > 0.0):
            raise ValueError('mass_scale and inertia_scale overflow or underflow the '
                             f'masses and inertias: {derived}')
        if not derived['inertia2_com'] > 0.0:
            raise ValueError(
                f'com_offset = {d!r} m puts the centre of mass of link 2 too far from joint O2: '
                f'its inertia about the centre of mass I2 - m2 d^2 = {derived["inertia2_com"]!r} '
                f'kg m^2 (I2 = {inertia2!r} kg m^2, m2 = {m2!r} kg) must be positive, so '
                f'|com_offset| < sqrt(I2 / m2) = {math.sqrt(inertia2 / m2)!r} m')
        values: dict[str, float | tuple[float, float]] = {
            'com_offset': d, **scales, 'viscous_friction': friction, **derived}
        for name, value in values.items():
            object.__setattr__(self, name, value)

    @property
    def is_exact(self) -> bool:
        """Tell whether every model error is at its default, i.e. the plant is (2.1)."""
        return (self.com_offset == 0.0 and self.mass_scale == 1.0
                and self.inertia_scale == 1.0 and self.viscous_friction == (0.0, 0.0))

    # The scalar core: absolute angles, floats, no numpy (it runs 4000 times per s).
    def link_accelerations(self, phi1: float, phi2: float, w1: float, w2: float, m1: float,
                           m2: float) -> tuple[float, float]:
        """
        Return (phi1'', phi2'') [rad/s^2] of the full model under joint torques m1, m2.

        Absolute angles phi1, phi2 [rad] and velocities w1, w2 [rad/s]. With
        k = 0 and no friction the arithmetic is that of (2.1), bit for bit.
        """
        r1 = m1 - m2                                         # Q1 = M1 - M2
        r2 = m2                                              # Q2 = M2
        b1, b2 = self.viscous_friction
        if b1 or b2:
            f1 = -b1 * w1                                    # joint 1: -b1 q1'
            f2 = -b2 * (w2 - w1)                             # joint 2: -b2 q2'
            r1 += f1 - f2                                    # Q = A^-T tau
            r2 += f2
        k = self.coupling
        if not k:
            return r1 / self.inertia_psi, r2 / self.inertia2     # (2.1)
        # the equations' one home (full_model.py): H phi'' = Q - h, Schur complement of I2
        return accelerations(self.inertia_psi, self.inertia2, k, phi1, phi2, w1, w2, r1, r2)

    # The public functions, in either convention, on arrays.
    def mass_matrix(self, q: Values, convention: str = 'absolute') -> FloatArray:
        """
        Return the 2x2 mass matrix at the angles ``q`` [rad].

        ``'absolute'``: H = [[I1 + m2 L^2, k c], [k c, I2]] with
        c = cos(phi2 - phi1); ``'relative'``: A^T H A, the joint-space matrix.
        """
        check_convention(convention, 'convention')
        q = _pair('q', q)
        rel = q[1] if convention == 'relative' else q[1] - q[0]
        kc = self.coupling * math.cos(rel)
        h = np.array([[self.inertia_psi, kc], [kc, self.inertia2]])
        if convention == 'absolute':
            return h
        i2 = self.inertia2
        return np.array([[self.inertia_psi + 2.0 * kc + i2, kc + i2], [kc + i2, i2]])

    def coriolis(self, q: Values, qd: Values, convention: str = 'absolute') -> FloatArray:
        """
        Return the velocity-product (Coriolis and centrifugal) vector [N m].

        ``'absolute'``: h = (-k s phi2'^2, k s phi1'^2), s = sin(phi2 - phi1);
        ``'relative'``: A^T h = (h1 + h2, h2), at joint angles and velocities.
        """
        check_convention(convention, 'convention')
        q, qd = _pair('q', q), _pair('qd', qd)
        if convention == 'relative':
            q, qd = _to_absolute(q, qd)
        ks = self.coupling * math.sin(q[1] - q[0])
        h1, h2 = -ks * qd[1] ** 2, ks * qd[0] ** 2
        if convention == 'absolute':
            return np.array([h1, h2])
        return np.array([h1 + h2, h2])

    def friction_torques(self, qd: Values, convention: str = 'absolute') -> FloatArray:
        """Return the joint friction torques (-b1 q1', -b2 q2') [N m] at velocities ``qd``."""
        check_convention(convention, 'convention')
        qd = _pair('qd', qd)
        if convention == 'absolute':
            qd = (qd[0], qd[1] - qd[0])
        b1, b2 = self.viscous_friction
        return np.array([-b1 * qd[0], -b2 * qd[1]])

    def forward_dynamics(self, q: Values, qd: Values, torques: Values,
                         convention: str = 'absolute') -> FloatArray:
        """
        Return the accelerations [rad/s^2] under the joint torques (M1, M2) [N m].

        Positions ``q`` [rad], velocities ``qd`` [rad/s] and the result are in
        ``convention``; friction is included.
        """
        check_convention(convention, 'convention')
        q, qd, (m1, m2) = _pair('q', q), _pair('qd', qd), _pair('torques', torques)
        if convention == 'relative':
            q, qd = _to_absolute(q, qd)
        a1, a2 = self.link_accelerations(q[0], q[1], qd[0], qd[1], m1, m2)
        if convention == 'absolute':
            return np.array([a1, a2])
        return np.array([a1, a2 - a1])

    def inverse_dynamics(self, q: Values, qd: Values, qdd: Values,
                         convention: str = 'absolute') -> FloatArray:
        """
        Return the joint torques (M1, M2) [N m] that give the accelerations ``qdd``.

        All of ``q``, ``qd``, ``qdd`` in ``convention``; friction is included
        (the drives overcome it).
        """
        check_convention(convention, 'convention')
        q, qd, qdd = _pair('q', q), _pair('qd', qd), _pair('qdd', qdd)
        generalized: FloatArray = (self.mass_matrix(q, convention) @ np.array(qdd)
                                   + self.coriolis(q, qd, convention))
        if convention == 'absolute':
            generalized = np.array([generalized[0] + generalized[1], generalized[1]])  # A^T Q
        return generalized - self.friction_torques(qd, convention)

    def kinetic_energy(self, q: Values, qd: Values, convention: str = 'absolute') -> float:
        """Return the kinetic energy 1/2 qd^T H qd [J], the whole energy of the horizontal arm."""
        qd = np.array(_pair('qd', qd))
        return 0.5 * float(qd @ self.mass_matrix(q, convention) @ qd)


def rk4_step(model: PlantModel, state: Sequence[float],
             torques: tuple[float, float], h: float) -> tuple[float, float, float, float]:
    """
    Advance ``state`` (phi1, phi2, phi1', phi2') by one classic RK4 step of ``h`` s.

    The joint torques (M1, M2) [N m] are held constant over the step
    (zero-order hold); returns the new state as a tuple of four floats.
    """
    acc = model.link_accelerations
    m1, m2 = torques
    p1, p2, w1, w2 = state
    g = 0.5 * h
    a1, a2 = acc(p1, p2, w1, w2, m1, m2)
    v1, v2 = w1 + g * a1, w2 + g * a2
    b1, b2 = acc(p1 + g * w1, p2 + g * w2, v1, v2, m1, m2)
    u1, u2 = w1 + g * b1, w2 + g * b2
    c1, c2 = acc(p1 + g * v1, p2 + g * v2, u1, u2, m1, m2)
    z1, z2 = w1 + h * c1, w2 + h * c2
    d1, d2 = acc(p1 + h * u1, p2 + h * u2, z1, z2, m1, m2)
    s = h / 6.0
    return (p1 + s * (w1 + 2.0 * (v1 + u1) + z1), p2 + s * (w2 + 2.0 * (v2 + u2) + z2),
            w1 + s * (a1 + 2.0 * (b1 + c1) + d1), w2 + s * (a2 + 2.0 * (b2 + c2) + d2))


def step_lengths(duration: float, step: float) -> tuple[int, float]:
    """
    Return (n, last): ``duration`` is n - 1 steps of ``step`` s and one of ``last`` s.

    n = 0 for a zero duration; ``last`` is in (0, step] up to a relative
    rounding of 1e-9 (no sliver step when ``duration`` is a multiple of ``step``).
    """
    if not (math.isfinite(duration) and duration >= 0.0):
        raise ValueError(f'duration must be finite and >= 0 [s], got {duration!r}')
    if duration == 0.0:
        return 0, 0.0
    n = max(1, math.ceil(duration / step - 1e-9))
    return n, duration - (n - 1) * step


def integrate(model: PlantModel, state: Iterable[float], torques: tuple[float, float],
              duration: float, step: float = DEFAULT_STEP) -> tuple[float, ...]:
    """
    Integrate the full model over ``duration`` s under constant torques, by RK4.

    ``state`` is (phi1, phi2, phi1', phi2') (absolute, rad and rad/s); steps of
    ``step`` s, the last one shortened. No clipping and no noise: the pure
    integrator. Returns the new state as a tuple.
    """
    n, last = step_lengths(duration, step)
    state = tuple(float(x) for x in state)
    for i in range(n):
        state = rk4_step(model, state, torques, step if i < n - 1 else last)
    return state


class Plant:
    """
    The simulated arm: a :class:`PlantModel`, its integrator and its noise.

    ``step`` [s] is the RK4 step (default 1 kHz); ``torque_noise`` [N m] the
    standard deviation of a gaussian disturbance added to each applied torque
    and drawn anew for every step (also the shortened last one);
    ``position_noise`` [rad] that of the sensor (:meth:`measure`). Both come
    from numpy Generators seeded by ``noise_seed`` (two independent streams
    spawned from it, so that the torque noise does not depend on how often the
    sensor is read; ``None`` takes fresh entropy). When the model is exact and
    there is no torque noise, :meth:`advance` integrates (2.1) exactly
    (``exact`` is then true), as :func:`dynamics.advance` does.
    """

    def __init__(self, model: PlantModel, step: float = DEFAULT_STEP, torque_noise: float = 0.0,
                 position_noise: float = 0.0,
                 noise_seed: int | np.integer[Any] | None = 0) -> None:
        if not isinstance(model, PlantModel):
            raise TypeError(f'model must be a PlantModel, got {type(model).__name__}')
        self.model = model
        self.step = _real('step', step, 's')
        if self.step <= 0.0:
            raise ValueError(f'step must be positive [s], got {step!r}')
        self.torque_noise = _real('torque_noise', torque_noise, 'N m')
        self.position_noise = _real('position_noise', position_noise, 'rad')
        for name in ('torque_noise', 'position_noise'):
            if getattr(self, name) < 0.0:
                raise ValueError(f'{name} must be >= 0 (a standard deviation), '
                                 f'got {getattr(self, name)!r}')
        if noise_seed is not None and (isinstance(noise_seed, bool) or not isinstance(
                noise_seed, (int, np.integer)) or noise_seed < 0):
            raise ValueError(f'noise_seed must be an integer >= 0 or None, got {noise_seed!r}')
        self.noise_seed = noise_seed
        torque_seed, position_seed = np.random.SeedSequence(noise_seed).spawn(2)
        self.torque_rng = np.random.default_rng(torque_seed)
        self.position_rng = np.random.default_rng(position_seed)

    @property
    def exact(self) -> bool:
        """Tell whether :meth:`advance` uses the exact piecewise-quadratic integration."""
        return self.model.is_exact and self.torque_noise == 0.0

    def advance(self, state: dynamics.ArmState, m1: float, m2: float, duration: float) -> None:
        """
        Advance ``state`` (:class:`dynamics.ArmState`, absolute) by ``duration`` s, in place.

        The torques m1, m2 [N m] are clipped to the limits (2.4) by
        :func:`dynamics.clip_torques`, then held over the whole ``duration``
        (plus the torque noise of each step); ``state.effort`` becomes the
        clipped commanded torques (the noise is a disturbance no drive reports).
        """
        if not (math.isfinite(duration) and duration >= 0.0):
            raise ValueError(f'duration must be finite and >= 0 [s], got {duration!r}')
        parameters = self.model.parameters
        m1, m2 = dynamics.clip_torques(parameters, m1, m2)
        if self.exact:
            dynamics.advance(parameters, state, m1, m2, duration)
            return
        n, last = step_lengths(duration, self.step)
        x = (*state.position, *state.velocity)
        if self.torque_noise and n:
            noise = (self.torque_rng.standard_normal((n, 2)) * self.torque_noise).tolist()
            for i, (n1, n2) in enumerate(noise):
                x = rk4_step(self.model, x, (m1 + n1, m2 + n2), self.step if i < n - 1 else last)
        else:
            for i in range(n):
                x = rk4_step(self.model, x, (m1, m2), self.step if i < n - 1 else last)
        state.position = [x[0], x[1]]
        state.velocity = [x[2], x[3]]
        state.effort = [m1, m2]

    def measure(self, state: dynamics.ArmState) -> FloatArray:
        """Return the positions a sensor publishes [rad]: ``state``'s plus the position noise."""
        position = np.array(state.position, dtype=float)
        if self.position_noise:
            position += self.position_rng.standard_normal(2) * self.position_noise
        return position

"""
Forward integration of any plan of the full model under its own torques (Pinocchio + SciPy).

A test reference, independent of the planner and of the package's plant
equations: the forward dynamics are Pinocchio's articulated-body algorithm
(``aba``) on the model that Pinocchio builds from the arm's URDF
(twolink_reach_ros.viz.urdf, link 2's centre of mass at ``com_offset``
along the link), and the integration is SciPy's DOP853 with error control
(rtol = atol = 1e-12 by default), piece by piece between the plan's
breakpoints, where the torques may jump. Between breakpoints the torques
may be constant, a function of time, or of time and the state (a torque
that holds a velocity limit, say).

The URDF measures joint 2 relatively, q2 = phi2 - phi1; this module takes
and returns the paper's absolute angles (phi1, phi2) and link velocities
(phi1', phi2'); torques are the joint torques (M1, M2) in both. The plane
is horizontal: gravity (Pinocchio's default, along -z) is along the joint
axes and does no work.
"""

from __future__ import annotations

from dataclasses import dataclass
import inspect
from typing import Callable, Sequence, Union

import numpy as np
from numpy.typing import ArrayLike, NDArray
import pinocchio                                  # type: ignore[import-untyped]
from scipy.integrate import solve_ivp             # type: ignore[import-untyped]

from twolink_reach_ros.core.params import Arm
from twolink_reach_ros.core.plant import PlantModel
from twolink_reach_ros.viz.urdf import urdf_text

Array = NDArray[np.float64]

#: A plan's torques: (M1, M2) [N m] of t [s], or of t and the state
#: (phi1, phi2, phi1', phi2') [rad, rad/s].
Torques = Union[Callable[[float], ArrayLike], Callable[[float, Array], ArrayLike]]

#: The default relative and absolute tolerances of DOP853.
TOLERANCE = 1e-12

#: Dense samples per piece for the largest velocities and torques (besides its ends).
SAMPLES_PER_PIECE = 64

#: How far inside a piece (relative to its length) its torques are read at
#: its ends: at a breakpoint the plan's torques(t) may give the next
#: piece's value, which is not this piece's.
INSIDE = 1e-9

#: phi = A q: absolute angles from the URDF's joint angles.
A = np.array([[1.0, 0.0], [1.0, 1.0]])
A_INV = np.array([[1.0, 0.0], [-1.0, 1.0]])


@dataclass(frozen=True)
class Integration:
    """
    The motion under a plan's torques (SI, the paper's absolute angles).

    ``end``: the state (phi1, phi2, phi1', phi2') at the last breakpoint;
    ``max_velocity``: the largest |phi1'|, |phi2'| [rad/s] over the samples;
    ``max_torque``: the largest |M1|, |M2| [N m] over the samples; ``times``
    and ``states`` (n, 4), ``torques`` (n, 2): the samples (every piece's
    ends and SAMPLES_PER_PIECE points inside; a breakpoint appears twice,
    as the end of one piece and the start of the next); ``evaluations``:
    the right-hand sides DOP853 computed.
    """

    end: Array
    max_velocity: Array
    max_torque: Array
    times: Array
    states: Array
    torques: Array
    evaluations: int


class PinocchioArm:
    """
    The arm's forward dynamics by Pinocchio, from the URDF of viz/urdf.py.

    ``com_offset`` d [m] puts link 2's centre of mass at d along link 2
    from joint O2; ``viscous_friction`` (b1, b2) [N m s/rad] acts on the
    joint velocities (Pinocchio's ``aba`` ignores the URDF's damping, so it
    is applied here as a joint torque).
    """

    def __init__(self, arm: Arm, com_offset: float = 0.0,
                 viscous_friction: Sequence[float] = (0.0, 0.0)) -> None:
        plant = PlantModel(arm, com_offset=com_offset,
                           viscous_friction=tuple(viscous_friction))
        urdf = urdf_text(arm, plant)                  # type: ignore[no-untyped-call]
        self.model = pinocchio.buildModelFromXML(urdf)
        self.data = self.model.createData()
        self.damping = np.array(plant.viscous_friction, dtype=float)

    def accelerations(self, state: Array, torques: ArrayLike) -> Array:
        """Return (phi1'', phi2'') [rad/s^2] at the absolute ``state`` under joint ``torques``."""
        q = A_INV @ state[:2]
        qd = A_INV @ state[2:]
        tau = np.asarray(torques, dtype=float) - self.damping * qd
        qdd = pinocchio.aba(self.model, self.data, q, qd, tau)
        return np.asarray(A @ qdd, dtype=float)


def _takes_state(torques: Torques) -> bool:
    """Tell whether ``torques`` takes (t, state) rather than t alone."""
    try:
        parameters = inspect.signature(torques).parameters.values()
    except (TypeError, ValueError):
        return False
    positional = [p for p in parameters if p.kind in (p.POSITIONAL_ONLY, p.POSITIONAL_OR_KEYWORD)]
    return len(positional) >= 2 or any(p.kind == p.VAR_POSITIONAL for p in parameters)


def piecewise_constant(times: ArrayLike, controls: ArrayLike
                       ) -> Callable[[float], tuple[float, float]]:
    """Return torques(t): ``controls[i]`` on [times[i], times[i + 1]) (the last one after)."""
    bounds = np.asarray(times, dtype=float)
    values = np.asarray(controls, dtype=float)
    if values.shape != (bounds.size - 1, 2):
        raise ValueError(f'controls must be (len(times) - 1, 2), got {values.shape}')

    def torques(t: float) -> tuple[float, float]:
        i = int(np.searchsorted(bounds, t, side='right')) - 1
        i = min(max(i, 0), values.shape[0] - 1)
        return float(values[i, 0]), float(values[i, 1])
    return torques


def integrate(arm: Arm, com_offset: float, start: ArrayLike,
              start_velocity: ArrayLike, torques: Torques,
              breakpoints: ArrayLike, *, tolerance: float = TOLERANCE,
              samples: int = SAMPLES_PER_PIECE,
              viscous_friction: Sequence[float] = (0.0, 0.0)) -> Integration:
    """
    Integrate the full model from ``start`` under ``torques`` over the breakpoints.

    ``start`` [rad] and ``start_velocity`` [rad/s]: the paper's absolute
    angles and link velocities at breakpoints[0]; ``torques``: (M1, M2)
    [N m] of t, or of (t, state); ``breakpoints``: increasing instants [s],
    the first the start and the last the end, with every instant where the
    torques may jump among them. On each piece the torques are read at
    instants inside it (its ends moved inside by INSIDE of its length), so
    a plan whose torques(t) takes the next piece's value at a breakpoint is
    integrated with each piece's own. Raises RuntimeError if DOP853 fails.
    """
    bounds = np.asarray(breakpoints, dtype=float)
    if bounds.ndim != 1 or bounds.size < 2 or not np.all(np.diff(bounds) > 0.0):
        raise ValueError('breakpoints must be at least two increasing instants')
    dynamics = PinocchioArm(arm, com_offset, viscous_friction)
    with_state = _takes_state(torques)

    def torque_at(t: float, state: Array) -> Array:
        value = torques(t, state) if with_state else torques(t)    # type: ignore[call-arg]
        return np.asarray(value, dtype=float)

    state = np.concatenate((np.asarray(start, dtype=float).ravel(),
                            np.asarray(start_velocity, dtype=float).ravel()))
    if state.shape != (4,):
        raise ValueError('start and start_velocity must be two numbers each')
    times: list[float] = []
    states: list[Array] = []
    applied: list[Array] = []
    evaluations = 0
    for lo, hi in zip(bounds[:-1], bounds[1:]):
        inset = INSIDE * (hi - lo)
        first, last = lo + inset, hi - inset

        def rate(t: float, x: Array, first: float = first, last: float = last) -> Array:
            m = torque_at(min(max(t, first), last), x)
            return np.concatenate((x[2:], dynamics.accelerations(x, m)))
        piece = solve_ivp(rate, (lo, hi), state, method='DOP853', rtol=tolerance,
                          atol=tolerance, dense_output=True)
        if not piece.success:
            raise RuntimeError(f'DOP853 failed on [{lo}, {hi}] s: {piece.message}')
        evaluations += int(piece.nfev)
        sample_times = np.linspace(lo, hi, samples + 2)
        values = piece.sol(sample_times).T
        values[-1] = piece.y[:, -1]
        for t, x in zip(sample_times, values):
            times.append(float(t))
            states.append(x)
            applied.append(torque_at(min(max(float(t), first), last), x))
        state = piece.y[:, -1].copy()
    state_array = np.array(states)
    torque_array = np.array(applied)
    return Integration(end=state, max_velocity=np.abs(state_array[:, 2:]).max(axis=0),
                       max_torque=np.abs(torque_array).max(axis=0), times=np.array(times),
                       states=state_array, torques=torque_array, evaluations=evaluations)


def end_error(result: Integration, target: ArrayLike) -> float:
    """Return the largest of |phi_i(T) - target_i| [rad] and |phi_i'(T)| [rad/s]."""
    goal = np.asarray(target, dtype=float)
    return float(max(np.abs(result.end[:2] - goal).max(), np.abs(result.end[2:]).max()))

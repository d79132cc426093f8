"""
The exact integrator of (2.1) in physical units, for the simulator (no ROS).

Independent of the planner: it knows nothing of regions or switching times,
only torques held constant over an interval and clipped to the torque
limits. Under a constant torque (2.1) gives constant accelerations, so each
interval is integrated exactly. plant.py builds the imperfect arm on it.
"""

from __future__ import annotations

from collections.abc import Sequence
from typing import TYPE_CHECKING

if TYPE_CHECKING:
    from twolink_reach_ros.core.params import Arm


class ArmState:
    """Positions (rad) and velocities (rad/s) of both joints, and the torques (N m)."""

    __slots__ = ('position', 'velocity', 'effort')

    def __init__(self, position: Sequence[float] = (0.0, 0.0),
                 velocity: Sequence[float] = (0.0, 0.0)) -> None:
        self.position = [float(position[0]), float(position[1])]
        self.velocity = [float(velocity[0]), float(velocity[1])]
        self.effort = [0.0, 0.0]


def accelerations(parameters: Arm, m1: float, m2: float) -> tuple[float, float]:
    """(phi1'', phi2'') of (2.1) for torques m1, m2 (N m)."""
    return (m1 - m2) / parameters.inertia_psi, m2 / parameters.inertia2


def clip_torques(parameters: Arm, m1: float, m2: float) -> tuple[float, float]:
    """Clip the torques to the limits (2.4)."""
    return (min(max(m1, -parameters.max_torque1), parameters.max_torque1),
            min(max(m2, -parameters.max_torque2), parameters.max_torque2))


def advance(parameters: Arm, state: ArmState, m1: float, m2: float, h: float) -> None:
    """Integrate (2.1) over ``h`` seconds under constant torques, in place."""
    m1, m2 = clip_torques(parameters, m1, m2)
    c1, c2 = accelerations(parameters, m1, m2)
    x, v = state.position, state.velocity
    x[0] += v[0] * h + 0.5 * c1 * h * h
    x[1] += v[1] * h + 0.5 * c2 * h * h
    v[0] += c1 * h
    v[1] += c2 * h
    state.effort = [m1, m2]

"""
Joint angles as a real arm measures them, and as the paper writes them (no ROS).

The paper's phi2 is the absolute angle of link 2 from the x axis (section
2); a URDF joint, an encoder and every ros2_control arm measure the relative
angle q2 = phi2 - phi1 (q1 = phi1). The torques M1, M2 are the joint torques
in both. The core, the verdict's paper fields and the pictures work in the
paper's phi; the nodes and the command line convert at the ROS boundary only,
with the parameter ``joint2_angle``. The map is linear, so velocities and
accelerations convert the same way as positions.
"""

from typing import Any, Sequence, TYPE_CHECKING, TypeAlias, Union

if TYPE_CHECKING:           # numpy only where arrays are converted: the parameter tables
    import numpy as np      # (every node's start-up check) read CONVENTIONS without it
    from numpy.typing import ArrayLike, NDArray

#: The values of the parameter ``joint2_angle``; the first is the default.
CONVENTIONS = ('relative', 'absolute')

#: Two joint values (q1, q2) or (phi1, phi2): a pair, a list, an array.
Values: TypeAlias = Union[Sequence[float], 'NDArray[Any]']


def check_convention(name: str, argument: str = 'joint2_angle') -> str:
    """Return ``name`` if it is a known convention, else raise ValueError naming ``argument``."""
    if name not in CONVENTIONS:
        raise ValueError(f'{argument} must be one of {list(CONVENTIONS)}, got {name!r}')
    return name


def to_paper(values: Values, convention: str) -> tuple[float, float]:
    """Return the paper's (phi1, phi2) of joint values (q1, q2) in ``convention``."""
    if convention == 'absolute':
        return (float(values[0]), float(values[1]))
    check_convention(convention)
    return (float(values[0]), float(values[0]) + float(values[1]))


def from_paper(values: Values, convention: str) -> tuple[float, float]:
    """Return the joint values (q1, q2) in ``convention`` of the paper's (phi1, phi2)."""
    if convention == 'absolute':
        return (float(values[0]), float(values[1]))
    check_convention(convention)
    return (float(values[0]), float(values[1]) - float(values[0]))


def array_from_paper(values: 'ArrayLike', convention: str) -> 'NDArray[np.float64]':
    """Return :func:`from_paper` of an (n x 2) array, vectorised (a new array)."""
    import numpy as np
    values = np.array(values, dtype=float)
    if convention == 'relative':
        values[..., 1] -= values[..., 0]
    else:
        check_convention(convention)
    return values


def array_to_paper(values: 'ArrayLike', convention: str) -> 'NDArray[np.float64]':
    """Return :func:`to_paper` of an (n x 2) array, vectorised (a new array)."""
    import numpy as np
    values = np.array(values, dtype=float)
    if convention == 'relative':
        values[..., 1] += values[..., 0]
    else:
        check_convention(convention)
    return values

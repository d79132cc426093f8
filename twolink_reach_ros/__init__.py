"""
twolink_reach_ros: time-optimal motions of a planar two-link arm, exactly, with ROS 2 nodes.

The Python API (docs/python-api.md), exported here lazily so that importing
a node of the package costs nothing of it::

    import twolink_reach_ros as tr
    arm = tr.Arm.from_file('config/params.yaml')
    plan = tr.plan(arm, (0.8, 0.2))
    print(plan.kind, plan.time_optimal_T, plan.motion.state(1.0))

- :class:`Arm`: the eight parameters of the arm, its com_offset and how joint 2 is measured
  (``Arm.from_file(path)``, ``Arm(link_length=..., ...)``);
- :func:`plan`: the minimum-time motion to a target, from rest or moving;
- :func:`stop`: the minimum-time stop;
- :class:`Plan`: the answer of both, its verdict record and its motion;
- :class:`Motion`: a motion under piecewise-constant torques, exact at any instant.

The layers below are folders: ``core`` (the mathematics), ``control`` (the
nodes' pure decisions), ``recording``, ``viz``, ``ros`` (the nodes) and
``apps`` (the command-line tools); docs/design.md.
"""

from typing import TYPE_CHECKING

if TYPE_CHECKING:                      # what type checkers see (Arm, Motion from their homes)
    from twolink_reach_ros.core.api import Plan, plan, stop  # noqa: F401
    from twolink_reach_ros.core.motion import Motion  # noqa: F401
    from twolink_reach_ros.core.params import Arm  # noqa: F401

__all__ = ['Arm', 'Motion', 'Plan', 'plan', 'stop']
__version__ = '0.2.0'


def __getattr__(name: str) -> object:
    """Import the API on first use (core/api.py), not with every node."""
    if name in __all__:
        from twolink_reach_ros.core import api
        return getattr(api, name)
    raise AttributeError(f'module {__name__!r} has no attribute {name!r}')


def __dir__() -> list[str]:
    """Name the module's attributes and the API that it imports on first use."""
    return sorted(set(globals()) | set(__all__))

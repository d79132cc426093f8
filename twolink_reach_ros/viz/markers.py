"""
The arm as 3D shapes: forward kinematics and the marker scene (pure: no ROS).

Everything here is in the paper's absolute angles phi1, phi2 (section 2)
and SI units; the visualizer node converts joint states with
``conventions.to_paper`` and turns each :class:`Shape` into a
visualization_msgs/Marker in the frame ``base`` (z up, the arm moves in the
plane z = 0).

The scene of one joint state (:func:`arm_shapes`) is: both links as
cylinders from joint to joint with their real lengths, the joints and the
tip as spheres, and the counterweight that balances link 2. The second link
is statically balanced (its centre of mass is on the joint-2 axis), so a
mass sits behind joint 2, on the far side of link 2: it is drawn on a short
rod from O2 away from the tip. Where exactly that mass is, the model does
not say (only m2 and I2 enter (2.1)); its drawing offset is
``COUNTERWEIGHT_OFFSET`` of link 2's length.

A goal adds a translucent ghost arm at its target (:func:`ghost_shapes`),
coloured by its verdict (:func:`verdict_class`), and one text
(:func:`text_shape`) with the goal id, its planned_T and the remaining
time. Namespaces and ids are fixed, so that each marker replaces its
previous version: ``TEXT_NS`` id 0 comes first in every array, then
``ARM_NS`` ids 0-6, then ``GHOST_NS`` ids 0-4.
"""

from collections import deque, OrderedDict
from dataclasses import dataclass
import math
from typing import Any, Mapping, Sequence

from twolink_reach_ros.control.goals import short_id
from twolink_reach_ros.core.conventions import to_paper
from twolink_reach_ros.core.records import ResultRecord, StatusRecord, VerdictRecord
from twolink_reach_ros.core.units import NS

#: A point (x, y, z) in m, frame base.
Point = tuple[float, float, float]
#: An RGBA colour, each in 0..1.
Colour = tuple[float, float, float, float]

#: Marker namespaces (fixed, with fixed ids: markers replace each other).
ARM_NS = 'arm'
GHOST_NS = 'goal'
TEXT_NS = 'goal_text'

#: ids within ARM_NS and GHOST_NS.
ARM_IDS = {'link1': 0, 'link2': 1, 'joint1': 2, 'joint2': 3, 'tip': 4,
           'counterweight_rod': 5, 'counterweight': 6}
GHOST_IDS = {'link1': 0, 'link2': 1, 'joint2': 2, 'tip': 3, 'counterweight': 4}

#: Drawing sizes, as fractions of link 1's length L.
LINK_DIAMETER = 0.08          # the URDF's visual radius 0.04 L
JOINT_DIAMETER = 0.14
TIP_DIAMETER = 0.10
COUNTERWEIGHT_DIAMETER = 0.22
TEXT_HEIGHT = 0.12
#: The counterweight's centre behind O2, as a fraction of link 2's length.
COUNTERWEIGHT_OFFSET = 0.25

#: RGBA colours (0..1): the URDF's materials for the links.
LINK1_COLOUR = (0.2, 0.4, 0.8, 1.0)
LINK2_COLOUR = (0.9, 0.5, 0.1, 1.0)
JOINT_COLOUR = (0.3, 0.3, 0.3, 1.0)
COUNTERWEIGHT_COLOUR = (0.15, 0.15, 0.15, 1.0)
TEXT_COLOUR = (1.0, 1.0, 1.0, 1.0)
GHOST_ALPHA = 0.35
#: Ghost colour by verdict class: in R(M*), velocity-limited, refused.
VERDICT_COLOURS = {
    'reachable': (0.1, 0.8, 0.2, GHOST_ALPHA),
    'velocity_limited': (1.0, 0.75, 0.0, GHOST_ALPHA),
    'refused': (0.9, 0.1, 0.1, GHOST_ALPHA),
}


@dataclass(frozen=True)
class Shape:
    """
    One marker: what, where, how big, which colour.

    ``kind`` is 'cylinder', 'sphere' or 'text'; ``position`` the centre
    (m, frame base); ``orientation`` a unit quaternion (x, y, z, w) that
    turns the shape's z axis (a cylinder's axis) where it points; ``scale``
    (x, y, z) in m as visualization_msgs/Marker has it (a cylinder's
    diameters and length; a sphere's diameters; a text's height in z);
    ``colour`` RGBA in 0..1; ``ends`` the two end points of a cylinder
    (None otherwise), for the reader's convenience.
    """

    ns: str
    id: int  # noqa: A003 - the field of visualization_msgs/Marker
    kind: str
    position: tuple[float, ...]
    orientation: tuple[float, float, float, float]
    scale: tuple[float, float, float]
    colour: Colour
    text: str = ''
    ends: tuple[tuple[float, ...], tuple[float, ...]] | None = None


def forward_kinematics(phi: Sequence[float], link_length: float,
                       link2_length: float | None = None) -> tuple[Point, Point, Point]:
    """
    Return the joint points O1, O2 and the tip O3 (x, y, 0) of the paper's angles.

    ``phi`` = (phi1, phi2), both absolute (from the x axis); O1 is the
    origin, O2 = L (cos phi1, sin phi1), O3 = O2 + L2 (cos phi2, sin phi2)
    with L2 = ``link2_length`` (default: L).
    """
    length2 = link_length if link2_length is None else link2_length
    phi1, phi2 = float(phi[0]), float(phi[1])
    o2 = (link_length * math.cos(phi1), link_length * math.sin(phi1), 0.0)
    o3 = (o2[0] + length2 * math.cos(phi2), o2[1] + length2 * math.sin(phi2), 0.0)
    return (0.0, 0.0, 0.0), o2, o3


def axis_quaternion(angle: float) -> tuple[float, float, float, float]:
    """
    Return the quaternion (x, y, z, w) that turns the z axis onto (cos a, sin a, 0).

    A quarter turn about y (z onto x) followed by ``angle`` about z.
    """
    r = math.sqrt(0.5)
    c, s = math.cos(angle / 2.0), math.sin(angle / 2.0)
    return (-s * r, c * r, s * r, c * r)


def cylinder(ns: str, id_: int, start: Sequence[float], end: Sequence[float], diameter: float,
             colour: Colour) -> Shape:
    """Return a cylinder Shape from ``start`` to ``end`` (points in the plane z = 0)."""
    dx, dy = end[0] - start[0], end[1] - start[1]
    length = math.hypot(dx, dy)
    centre = ((start[0] + end[0]) / 2.0, (start[1] + end[1]) / 2.0,
              (start[2] + end[2]) / 2.0)
    return Shape(ns, id_, 'cylinder', centre, axis_quaternion(math.atan2(dy, dx)),
                 (diameter, diameter, length), colour, ends=(tuple(start), tuple(end)))


def sphere(ns: str, id_: int, centre: Sequence[float], diameter: float, colour: Colour
           ) -> Shape:
    """Return a sphere Shape."""
    return Shape(ns, id_, 'sphere', tuple(centre), (0.0, 0.0, 0.0, 1.0),
                 (diameter, diameter, diameter), colour)


def _arm(ns: str, ids: Mapping[str, int], phi: Sequence[float], link_length: float,
         link2_length: float | None, colours: tuple[Colour, Colour, Colour, Colour],
         ghost: bool) -> list[Shape]:
    length2 = link_length if not link2_length else link2_length
    o1, o2, o3 = forward_kinematics(phi, link_length, length2)
    length = link_length
    back = COUNTERWEIGHT_OFFSET * length2
    weight = (o2[0] - back * math.cos(phi[1]), o2[1] - back * math.sin(phi[1]), 0.0)
    link1, link2, joint, counterweight = colours
    shapes = [cylinder(ns, ids['link1'], o1, o2, LINK_DIAMETER * length, link1),
              cylinder(ns, ids['link2'], o2, o3, LINK_DIAMETER * length, link2)]
    if not ghost:
        shapes.append(sphere(ns, ids['joint1'], o1, JOINT_DIAMETER * length, joint))
    shapes += [sphere(ns, ids['joint2'], o2, JOINT_DIAMETER * length, joint),
               sphere(ns, ids['tip'], o3, TIP_DIAMETER * length, joint)]
    if not ghost:
        shapes.append(cylinder(ns, ids['counterweight_rod'], o2, weight,
                               0.6 * LINK_DIAMETER * length, link2))
    shapes.append(sphere(ns, ids['counterweight'], weight, COUNTERWEIGHT_DIAMETER * length,
                         counterweight))
    return shapes


def arm_shapes(phi: Sequence[float], link_length: float, link2_length: float | None = None
               ) -> list[Shape]:
    """
    Return the Shapes of the arm at the paper's angles ``phi`` (namespace ARM_NS).

    Link 1 from O1 to O2, link 2 from O2 to O3 (cylinders), the joints and
    the tip (spheres), the counterweight on a rod behind O2.
    """
    return _arm(ARM_NS, ARM_IDS, phi, link_length, link2_length,
                (LINK1_COLOUR, LINK2_COLOUR, JOINT_COLOUR, COUNTERWEIGHT_COLOUR), False)


def verdict_class(verdict: VerdictRecord | dict[str, Any]) -> str:
    """
    Return how a verdict is drawn: 'reachable', 'velocity_limited' or 'refused'.

    Refused: not accepted, or no trajectory; reachable: in R(M*)
    (``reachable`` true); velocity-limited: accepted with another plan
    (velocity_limited, moving_start, or a stop). ``verdict`` is a
    records.VerdictRecord or a dict of its fields.
    """
    def get(key: str) -> Any:
        return verdict.get(key) if isinstance(verdict, dict) else getattr(verdict, key, None)
    if not get('accepted') or not get('trajectory'):
        return 'refused'
    if get('reachable') is True:
        return 'reachable'
    return 'velocity_limited'


def ghost_shapes(phi: Sequence[float], link_length: float, link2_length: float | None,
                 verdict_kind: str) -> list[Shape]:
    """Return the translucent ghost arm at the target ``phi`` (namespace GHOST_NS)."""
    colour = VERDICT_COLOURS[verdict_kind]
    return _arm(GHOST_NS, GHOST_IDS, phi, link_length, link2_length,
                (colour, colour, colour, colour), True)


def ghost_ids() -> list[tuple[str, int]]:
    """Return the (ns, id) of every ghost marker: what a DELETE must name."""
    return [(GHOST_NS, i) for i in sorted(GHOST_IDS.values())]


def goal_text(goal_id: object, planned_T: float | None, remaining: float | None,
              verdict_kind: str, error: object = None) -> str:
    """
    Return the text of a goal: its id (shortened), its planned_T and the time left.

    ``planned_T`` and ``remaining`` in s (None when unknown); a refused goal
    shows why (shortened).
    """
    words = f'goal {short_id(goal_id, 24)}'
    if verdict_kind == 'refused':
        reason = str(error) if error else 'no trajectory'
        reason = reason if len(reason) <= 48 else reason[:45] + '...'
        return f'{words}\nrefused: {reason}'
    planned = 'planned_T n/a' if planned_T is None else f'planned_T {planned_T:.3f} s'
    left = '' if remaining is None else f'\nremaining {max(remaining, 0.0):.2f} s'
    kind = 'in R(M*)' if verdict_kind == 'reachable' else 'velocity-limited'
    return f'{words} ({kind})\n{planned}{left}'


#: The text when no goal is pending.
IDLE_TEXT = 'no goal'


def text_shape(text: str, link_length: float, anchor: Sequence[float] | None = None) -> Shape:
    """
    Return the text Shape (namespace TEXT_NS, id 0) above ``anchor`` (default the base).

    The text is always the first marker of an array, so that a message path
    ``/twolink/markers.markers[0].text`` names it.
    """
    length = link_length
    x, y = (0.0, 0.0) if anchor is None else (anchor[0], anchor[1])
    return Shape(TEXT_NS, 0, 'text', (x, y + 0.25 * length, 0.3 * length),
                 (0.0, 0.0, 0.0, 1.0), (0.0, 0.0, TEXT_HEIGHT * length), TEXT_COLOUR,
                 text=text)


@dataclass
class _Goal:
    goal_id: str
    kind: str                             # verdict_class()
    target: tuple[float, float] | None    # paper's phi, or None
    planned_T: float | None
    error: object
    received_ns: int                      # the arm's clock when the verdict arrived
    start_ns: int | None = None           # start of the motion in the arm's clock, when known
    end_ns: int | None = None             # end of the motion (from its result), when known


class Scene:
    """
    What the visualizer draws, from the events it has seen (pure; see the module docstring).

    The ghost shows the oldest goal that has a verdict and no result yet
    (the one the arm executes: queued goals follow in order, a preempted one
    gets its result when the next takes over). It is deleted when that
    goal's result has arrived and the drawn joint state has reached the
    result's ``end_stamp_ns`` (at once without one): a fast simulator's
    joint states can still be queued when the result is taken, and the
    ghost must not go before the drawn arm is there. Results come in the
    order of execution, so a result also ends every goal before its own
    (whose result was lost); a goal still without a result ``stale_after``
    s of the arm's clock after its planned end is dropped too. A refused
    goal gets its result at once, so its red ghost is held ``refused_hold``
    s of the arm's clock after its verdict (0: deleted with its result like
    every other).

    The start of a motion is the verdict's ``start_stamp_ns``, else the
    simulator's "moving" status (a hint: a real arm has none), else the end
    of the previous goal's motion or the arrival of the verdict; the
    remaining time is the planned T less the time since that start.
    """

    #: Results remembered to recognise a verdict that arrives after its result.
    FINISHED_MEMORY = 1000

    def __init__(self, link_length: float, link2_length: float = 0.0, refused_hold: float = 2.0,
                 stale_after: float = 10.0) -> None:
        self.link_length = link_length
        self.link2_length = link2_length or link_length
        self.refused_hold = refused_hold
        self.stale_after = stale_after
        self.pending: OrderedDict[str, _Goal] = OrderedDict()
        self.finished: deque[str] = deque(maxlen=self.FINISHED_MEMORY)
        self.refused: _Goal | None = None
        self.ghost_shown = False

    def _goal(self, verdict: VerdictRecord, now_ns: int) -> _Goal:
        kind = verdict_class(verdict)
        target = None
        if isinstance(verdict.target, (list, tuple)) and len(verdict.target) == 2:
            try:
                target = to_paper(verdict.target, verdict.joint2_angle)
            except (TypeError, ValueError):
                target = None
            if target is not None and not all(math.isfinite(x) for x in target):
                target = None
        planned = verdict.planned_T if isinstance(verdict.planned_T, (int, float)) else None
        start = verdict.start_stamp_ns if isinstance(verdict.start_stamp_ns, int) else None
        return _Goal(str(verdict.goal_id), kind, target, planned, verdict.error, now_ns,
                     start)

    def on_verdict(self, verdict: VerdictRecord, now_ns: int) -> None:
        """Take a records.VerdictRecord that arrived at ``now_ns`` (the arm's clock)."""
        goal = self._goal(verdict, now_ns)
        if goal.kind == 'refused':
            self.refused = goal
        elif goal.goal_id not in self.finished:
            self.pending[goal.goal_id] = goal

    def on_status(self, status: StatusRecord) -> None:
        """Take a records.StatusRecord: a "moving" one gives the exact start."""
        goal_id = status.goal_id                      # the pending goals' ids are str
        goal = self.pending.get(goal_id) if isinstance(goal_id, str) else None
        if goal is not None and status.state == 'moving' and isinstance(status.stamp_ns, int):
            goal.start_ns = status.stamp_ns

    def on_result(self, result: ResultRecord, now_ns: int) -> None:
        """Take a records.ResultRecord: its goal's ghost goes at the result's end."""
        goal_id = str(result.goal_id)
        self.finished.append(goal_id)
        if goal_id not in self.pending:
            return
        for key, goal in self.pending.items():
            if key == goal_id:
                goal.end_ns = (result.end_stamp_ns if isinstance(result.end_stamp_ns, int)
                               else -1)
                break
            if goal.end_ns is None:       # executed before: its result was lost
                goal.end_ns = -1

    def _expire(self, stamp_ns: int) -> None:
        """Drop the goals whose result has come and whose end the arm has reached."""
        while self.pending:
            goal = next(iter(self.pending.values()))
            start = goal.start_ns if goal.start_ns is not None else goal.received_ns
            stale = stamp_ns - start > ((goal.planned_T or 0.0) + self.stale_after) * NS
            if not stale and (goal.end_ns is None or 0 <= stamp_ns < goal.end_ns):
                return
            self.pending.popitem(last=False)
            end = goal.end_ns if goal.end_ns is not None and goal.end_ns >= 0 else stamp_ns
            for following in self.pending.values():
                following.received_ns = max(following.received_ns, end)
                break

    def current(self, stamp_ns: int) -> _Goal | None:
        """Return the goal whose ghost is drawn at ``stamp_ns``, or None."""
        self._expire(stamp_ns)
        if self.pending:
            return next(iter(self.pending.values()))
        refused = self.refused
        if refused is not None and stamp_ns - refused.received_ns < self.refused_hold * NS:
            return refused
        return None

    def remaining(self, goal: _Goal, stamp_ns: int) -> float | None:
        """Return the time left of ``goal``'s motion at ``stamp_ns`` (s), or None."""
        if goal.planned_T is None:
            return None
        start = goal.start_ns if goal.start_ns is not None else goal.received_ns
        return max(goal.planned_T - max(stamp_ns - start, 0) / NS, 0.0)

    def draw(self, phi: Sequence[float], stamp_ns: int
             ) -> tuple[list[Shape], list[tuple[str, int]]]:
        """
        Return (shapes, deletes) of the arm at the paper's ``phi`` at ``stamp_ns``.

        ``shapes``: the text first, then the arm, then the ghost (when a goal
        is shown); ``deletes``: the (ns, id) of the ghost markers, once,
        in the first array after the ghost went.
        """
        goal = self.current(stamp_ns)
        length = self.link_length
        shapes: list[Shape] = []
        deletes: list[tuple[str, int]] = []
        ghost: list[Shape] = []
        anchor = None
        if goal is None:
            text = IDLE_TEXT
        else:
            text = goal_text(goal.goal_id, goal.planned_T, self.remaining(goal, stamp_ns),
                             goal.kind, goal.error)
            if goal.target is not None:
                ghost = ghost_shapes(goal.target, length, self.link2_length, goal.kind)
                anchor = forward_kinematics(goal.target, length, self.link2_length)[2]
        shapes.append(text_shape(text, length, anchor))
        shapes += arm_shapes(phi, length, self.link2_length)
        shapes += ghost
        if ghost:
            self.ghost_shown = True
        elif self.ghost_shown:
            deletes = ghost_ids()
            self.ghost_shown = False
        return shapes, deletes

"""
The package's Python API: an arm, a plan to a target, a stop, the exact motion (no ROS).

Exported by ``import twolink_reach_ros`` (docs/python-api.md)::

    import twolink_reach_ros as tr

    arm = tr.Arm.from_file('config/params.yaml')   # the file the nodes read
    plan = tr.plan(arm, (0.8, 0.2))                # from rest at (0, 0)
    plan.kind, plan.reachable, plan.time_optimal_T  # 'relay', True, 5.29 s
    position, velocity, acceleration = plan.motion.state(2.0)
    m1, m2 = plan.torques(2.0)                      # the joint torques (N m)
    trajectory = plan.joint_trajectory()            # trajectory_msgs/JointTrajectory

    real = tr.plan(arm.replace(com_offset=0.1), (0.8, 0.2))   # link 2 not balanced
    real.kind, real.time_optimal_T                  # 'full_model', 5.57 s

Numbers are SI (rad, rad/s, rad/s^2, N m, s), and angles are in the arm's
``joint2_angle``: 'relative' (q2 = phi2 - phi1, as a URDF joint, an encoder
and ros2_control measure joint 2; the default of a parameter file) or
'absolute' (the paper's phi2; the default of ``Arm(...)`` by keywords). The
torques are the joint torques (M1 at joint 1, M2 at joint 2) in both, and
the velocity limits always bound the links' absolute velocities, as in the
paper. An arm whose ``com_offset`` is not zero (link 2's centre of mass off
joint 2) is planned with its full model (full_planner): the plan's kind is
'full_model' (or 'full_stop'), its state integrated with error control.

This is a thin layer over :func:`planner.plan_goal` and
:func:`planner.plan_stop_answer`, the one answer that the command line
prints and the reach_server publishes: ``plan.record`` is that verdict
record, field for field.
"""

from dataclasses import dataclass
from typing import Mapping, Optional, Sequence, Tuple, TYPE_CHECKING, TypeVar, Union

import numpy as np
from numpy.typing import ArrayLike

from twolink_reach_ros.core.conventions import array_from_paper, from_paper
from twolink_reach_ros.core.full_planner import FullMotion
from twolink_reach_ros.core.motion import FloatArray, Motion, PlannedMotion
from twolink_reach_ros.core.params import Arm
from twolink_reach_ros.core.planner import Answer, plan_goal, plan_stop_answer, Stop
from twolink_reach_ros.core.records import VerdictRecord
from twolink_reach_ros.core.sampling import joint_trajectory

if TYPE_CHECKING:                       # the message type, for the annotation only
    from trajectory_msgs.msg import JointTrajectory

Pair = Tuple[float, float]

_T = TypeVar('_T')


def _set(value: Optional[_T]) -> _T:
    """Return a field of a plan's record that every plan sets (never None there)."""
    assert value is not None
    return value


@dataclass(frozen=True)
class Plan:
    """
    One answer: the verdict record and the exact motion, in the arm's joint angles.

    ``record``: the :class:`records.VerdictRecord` (every field, null where it
    does not apply; docs/nodes-and-messages.md), the same the command line
    prints; ``motion``: the :class:`Motion` to execute, from t = 0 at the
    start to ``planned_T`` at rest, exact at any instant (a :class:`Motion`;
    of the full model a motion with the same members, its state integrated
    with error control); ``joint2_angle``: how joint 2 is measured in both;
    ``answer``: the core's own answer (planner.GoalPlan, planner.StopAnswer
    or, of the full model, planner.FullAnswer; in the paper's phi).
    """

    record: VerdictRecord
    motion: PlannedMotion
    joint2_angle: str
    answer: Union[Answer, Stop]

    @property
    def kind(self) -> str:
        """
        What the motion is: 'relay', 'velocity_limited', 'moving_start' or 'stop'.

        With the arm's com_offset not zero: 'full_model' (to a target) or
        'full_stop', the full model's minimum-time motions.
        """
        return _set(self.record.plan)

    @property
    def reachable(self) -> Optional[bool]:
        """Whether the target is in R(M*) (the paper's relay keeps both limits); None if moving."""
        return self.record.reachable

    @property
    def T(self) -> Optional[float]:
        """
        T: the minimum time under the torque limits alone (s), T* from rest (3.3), (3.6).

        None for the full model (not computed: its minimum time is time_optimal_T).
        """
        return self.record.T

    @property
    def time_optimal_T(self) -> float:
        """T_v: the minimum time under the torque and the velocity limits (s), >= T."""
        return _set(self.record.time_optimal_T)

    @property
    def planned_T(self) -> float:
        """The duration of ``motion`` (s): T_v (a torque_margin of the nodes makes it longer)."""
        return _set(self.record.planned_T)

    @property
    def switching_times(self) -> Mapping[str, Tuple[float, ...]]:
        """
        The switching instants of each drive ('M1', 'M2'): s from the start, of ``motion``.

        Where that drive's torque changes: another value, or (full model) the
        start or the end of an arc where it holds a velocity at its limit.
        """
        arm = self.answer.parameters
        return self.answer.motion.switching((arm.max_torque1, arm.max_torque2))[0]

    @property
    def start(self) -> Pair:
        """The start configuration (rad)."""
        x, y = _set(self.record.start)
        return x, y

    @property
    def target(self) -> Pair:
        """The target at rest (rad); of a stop, where the arm comes to rest."""
        x, y = _set(self.record.target)
        return x, y

    def state(self, t: float) -> Tuple[Pair, Pair, Pair]:
        """
        Return (positions, velocities, accelerations) at ``t`` s after the start, exactly.

        Before 0 the start (no acceleration), from ``planned_T`` on the end at
        rest. Raises TypeError for a ``t`` that is not a real number (an
        array too: ``motion.sample(times)`` takes many), ValueError for NaN.
        """
        return self.motion.state(t)

    def torques(self, t: float) -> Pair:
        """
        Return (M1, M2) in N m: the joint torques the plan applies ``t`` s after the start.

        M1 is drive 1's torque at joint 1 (base to link 1), M2 drive 2's at
        joint 2 (link 1 to link 2): the motors' torques, the same numbers in
        both joint2_angle conventions (with 'relative' they are also the
        generalized forces of (q1, q2)). Piecewise constant: at a switching
        instant the torque that starts there (right-continuous); before 0
        and from ``planned_T`` on (0, 0), as the accelerations of
        :meth:`state` there; on a velocity-limited arc the torque that holds
        the limit. Checks ``t`` as :meth:`state` does (TypeError, ValueError
        for NaN); ``motion.efforts(times)`` is the same for an array.
        """
        return self.motion.torques_at(t)

    def joint_trajectory(self, joint_names: Sequence[str] = ('joint1', 'joint2'),
                         sample_period: float = 0.0, *, effort: bool = False,
                         goal_id: str = '', stamp_ns: int = 0) -> 'JointTrajectory':
        """
        Return the trajectory_msgs/msg/JointTrajectory of the motion, as the reach_server sends it.

        The same message, point for point and bit for bit, that a reach_server
        with these ``joint_names`` (link 1 first), ``sample_period`` (s) and
        ``trajectory_effort`` (``effort``) publishes for this plan, in the
        arm's joint2_angle: publish it to a joint_trajectory_controller's
        ``joint_trajectory`` topic. ``goal_id`` is its header.frame_id,
        ``stamp_ns`` its header.stamp (0: the controller starts it on
        receipt). A full model's motion (a com_offset) also has a point at
        least every sampling.full_sample_period (the spline follows it within
        tolerances.FULL_INTERPOLATION). Needs the message packages
        (trajectory_msgs), not rclpy.
        Raises ValueError for a negative ``sample_period`` and for a motion
        longer than time_from_start holds (2^31 s).
        """
        return joint_trajectory(self.answer.motion, tuple(joint_names), sample_period,
                                self.joint2_angle, goal_id, stamp_ns, effort)

    def to_json(self) -> str:
        """Return the verdict record as one line of JSON (as ``twolink_reach plan`` prints it)."""
        return self.record.to_json()


class FullMotionInJointAngles:
    """
    A full model's motion (full_planner.FullMotion, the paper's phi) in a joint convention.

    The members of the motion, with positions, velocities and accelerations
    converted (q2 = phi2 - phi1 is linear); times and torques are the same.
    :meth:`peak_velocity` is the largest of the samples at every boundary and
    at 64 instants per arc between them.
    """

    def __init__(self, motion: FullMotion, convention: str) -> None:
        self.motion = motion
        self.convention = convention
        self.times = motion.times
        self.torques = motion.torques
        self.codes = motion.codes
        self.positions = tuple(from_paper(p, convention) for p in motion.positions)
        self.velocities = tuple(from_paper(v, convention) for v in motion.velocities)

    @property
    def T(self) -> float:
        """Duration of the motion (s)."""
        return self.motion.T

    @property
    def time_scale(self) -> float:
        """The arm's time scale (s, (2.6)), as FullMotion's."""
        return self.motion.time_scale

    @property
    def start(self) -> Pair:
        """The position at 0 (rad), in the convention."""
        return from_paper(self.motion.start, self.convention)

    @property
    def start_velocity(self) -> Pair:
        """The velocity at 0 (rad/s), in the convention."""
        return from_paper(self.motion.start_velocity, self.convention)

    @property
    def end(self) -> Pair:
        """The position at T (rad), where the arm rests, in the convention."""
        return from_paper(self.motion.end, self.convention)

    def state(self, t: float) -> Tuple[Pair, Pair, Pair]:
        """Return (positions, velocities, accelerations) at ``t`` s (FullMotion.state)."""
        convention = self.convention
        position, velocity, acceleration = self.motion.state(t)
        return (from_paper(position, convention), from_paper(velocity, convention),
                from_paper(acceleration, convention))

    def sample(self, times: ArrayLike) -> Tuple[FloatArray, FloatArray, FloatArray]:
        """Positions, velocities and accelerations at ``times`` (s), three (n x 2) arrays."""
        values = self.motion.sample(times)
        positions, velocities, accelerations = (array_from_paper(v, self.convention)
                                                for v in values)
        return positions, velocities, accelerations

    def efforts(self, times: ArrayLike) -> FloatArray:
        """Return the torques (N m) at ``times`` (the same in every convention)."""
        return self.motion.efforts(times)

    def torques_at(self, t: float) -> Pair:
        """Return the joint torques (M1, M2) [N m] at ``t`` s."""
        return self.motion.torques_at(t)

    def peak_velocity(self) -> Pair:
        """Return the largest |velocity| of each joint (rad/s), sampled (see the class)."""
        bounds = np.asarray(self.times)
        inside = (bounds[:-1, None] + np.outer(np.diff(bounds), np.arange(64) / 64.0)).ravel()
        _, velocities, _ = self.sample(np.concatenate((inside, bounds[-1:])))
        peak = np.max(np.abs(velocities), axis=0)
        return float(peak[0]), float(peak[1])

    def after(self, t: float) -> 'FullMotionInJointAngles':
        """Return the rest of the motion from ``t`` s on, as a motion starting at 0."""
        return FullMotionInJointAngles(self.motion.after(t), self.convention)

    def segments(self) -> Sequence[Sequence[Optional[float]]]:
        """Return the arcs as ``[[t_start, M1, M2], ...]`` (FullMotion.segments)."""
        return self.motion.segments()

    def switching(self, scale: Pair = (1.0, 1.0)) -> Tuple[
            Mapping[str, Tuple[float, ...]], Mapping[str, Tuple[Optional[float], ...]]]:
        """Return (switching_times, torque_values) per drive (FullMotion.switching)."""
        return self.motion.switching(scale)


def in_joint_angles(motion: PlannedMotion, convention: str) -> PlannedMotion:
    """
    Return a planner's motion (the paper's phi) with joint 2 measured in ``convention``.

    The map q2 = phi2 - phi1 is linear, so positions, velocities and
    accelerations convert alike and the motion stays exact; torques and times
    are the same. A Motion stays a Motion; a full model's motion
    (full_planner.FullMotion) is read through :class:`FullMotionInJointAngles`.
    """
    if convention == 'absolute':
        return motion
    if isinstance(motion, FullMotion):
        return FullMotionInJointAngles(motion, convention)
    assert isinstance(motion, Motion)

    def convert(values: Tuple[Pair, ...]) -> Tuple[Pair, ...]:
        return tuple(from_paper(v, convention) for v in values)
    return Motion(times=motion.times, torques=motion.torques,
                  accelerations=convert(motion.accelerations),
                  positions=convert(motion.positions), velocities=convert(motion.velocities))


def _answer(answer: Union[Answer, Stop], arm: Arm) -> Plan:
    convention = arm.joint2_angle
    return Plan(record=answer.record(), motion=in_joint_angles(answer.motion, convention),
                joint2_angle=convention, answer=answer)


def plan(arm: Arm, target: Sequence[float], *, start: Sequence[float] = (0.0, 0.0),
         start_velocity: Sequence[float] = (0.0, 0.0), gamma: int = 0) -> Plan:
    """
    Plan the minimum-time motion of ``arm`` to ``target`` (rad), to arrive at rest.

    From ``start`` (rad) at rest the answer is the paper's verdict: inside
    R(M*) its relay ('relay', T_v = T*), outside it the motion that keeps
    both velocity limits ('velocity_limited', T_v > T* or = T*); from a moving
    start (``start_velocity`` in rad/s, within the limits) 'moving_start'.
    ``gamma`` (0 or 1) picks the regime of the two-switching relay (3.4),
    (3.7). With the arm's ``com_offset`` not zero the plan is the full
    model's minimum-time motion ('full_model', from rest or moving), and
    ``gamma`` must be 0 (it has no meaning there). Raises ValueError
    (relay.TargetError; full_planner.FullModelError when the full-model
    planner finds no motion) for a target or start that cannot be planned,
    with the reason.
    """
    answer = plan_goal(arm, start, target, gamma, start_velocity=start_velocity)
    return _answer(answer, arm)


def stop(arm: Arm, start: Sequence[float], start_velocity: Sequence[float]) -> Plan:
    """
    Plan the minimum-time stop of ``arm`` moving at ``start_velocity`` (rad/s) from ``start``.

    The arm comes to rest anywhere ('stop'; 'full_stop' with the arm's
    ``com_offset`` not zero): ``target`` is where. Raises ValueError for a
    velocity beyond a limit.
    """
    return _answer(plan_stop_answer(arm, start, start_velocity), arm)

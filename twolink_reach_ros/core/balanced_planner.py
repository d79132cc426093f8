"""
One goal with the paper's model (link 2 balanced): its verdict and the velocity-limited plan.

Pure (no ROS). :func:`plan_balanced` is the paper's verdict of section 4 (is
the target in R(M*)?) together with the true minimum time under the torque
and velocity limits (:mod:`velocity_limited`), and the plan to execute: the
paper's relay inside R(M*), the velocity-limited plan outside it. From a
moving start the paper's relay does not apply (it starts at rest): the plan
is :mod:`moving_start`'s. :func:`plan_stop_balanced` is the minimum-time
stop, to rest anywhere. These plans take the arm as balanced whatever its
com_offset: :mod:`planner` answers the goals of every arm (the full model's
when its com_offset is not zero) and the full-model planner starts from
these.
"""

from __future__ import annotations

from dataclasses import dataclass
import enum
import math
from typing import Any, Protocol

from twolink_reach_ros.core.conventions import from_paper, to_paper, Values
from twolink_reach_ros.core.domain import Verdict, verdict
from twolink_reach_ros.core.motion import Motion, Pair, TimeOptimalPlan
from twolink_reach_ros.core.moving_start import (check_start_velocity, plan_from_state, plan_stop,
                                                 StopPlan)
from twolink_reach_ros.core.params import Arm, OUTSIDE_DOMAIN_MODES
from twolink_reach_ros.core.records import VerdictRecord
from twolink_reach_ros.core.relay import check_configuration, RelayPlan, TargetError
from twolink_reach_ros.core.velocity_limited import plan_velocity_limited

#: (start, target, start_velocity) as a caller gave them, in the arm's joint2_angle.
Given = tuple[Pair, Pair, Pair]


class _Unplanned(enum.Enum):
    """GoalPlan.velocity_limited before it is planned (a sentinel of its own type)."""

    NOT_PLANNED = enum.auto()


_NOT_PLANNED = _Unplanned.NOT_PLANNED

#: A start at rest, which needs no check (check_start_velocity).
_AT_REST = (0.0, 0.0)


class GoalPlan:
    """
    The answer for one target (the result of planning, in Ruckig's terms).

    ``verdict``: the :class:`domain.Verdict` of the paper's relay (None from
    a moving start); ``velocity_limited``: the
    :class:`motion.TimeOptimalPlan` (planned when first asked
    for: inside R(M*) the relay is already time-optimal within the limits,
    T_v = T*, and the record needs no more; None from a moving start);
    ``moving_start``: the :class:`motion.TimeOptimalPlan` from a moving
    start (else None); ``plan``: 'relay' in R(M*), else 'velocity_limited'
    (the controls that reach the target in ``time_optimal_T`` within every
    limit), 'moving_start' from a moving start; ``execute``: whether the plan
    is to be executed (false outside R(M*) with ``outside_domain='reject'``,
    and so from every moving start: 'reject' executes the paper's relay
    only); ``given``: (start, target, start_velocity) as the caller gave
    them, in the arm's ``joint2_angle`` (the record repeats them exactly).
    Everything else is in the paper's phi. The fields are read-only.
    """

    __slots__ = ('verdict', 'plan', 'execute', 'moving_start', 'given', '_velocity_limited')

    def __init__(self, verdict: Verdict | None, plan: str, execute: bool,
                 moving_start: TimeOptimalPlan | None = None, given: Given | None = None) -> None:
        self.verdict = verdict
        self.plan = plan
        self.execute = execute
        self.moving_start = moving_start
        self.given = given
        self._velocity_limited: TimeOptimalPlan | None | _Unplanned = _NOT_PLANNED

    def __repr__(self) -> str:
        return (f'GoalPlan(verdict={self.verdict!r}, plan={self.plan!r}, '
                f'execute={self.execute!r}, moving_start={self.moving_start!r})')

    @property
    def velocity_limited(self) -> TimeOptimalPlan | None:
        """Return the velocity-limited plan (planned when first asked for; None if moving)."""
        planned = self._velocity_limited
        if isinstance(planned, _Unplanned):
            if self.verdict is None:
                planned = None
            else:
                relay = self.verdict.plan
                planned = plan_velocity_limited(relay.parameters, relay.start, relay.target)
            self._velocity_limited = planned
        return planned

    @property
    def chosen(self) -> RelayPlan | TimeOptimalPlan:
        """Return the plan of ``plan``: RelayPlan or TimeOptimalPlan."""
        chosen: RelayPlan | TimeOptimalPlan | None
        if self.plan == 'moving_start':
            chosen = self.moving_start
        else:
            chosen = self._rest().plan if self.plan == 'relay' else self.velocity_limited
        assert chosen is not None               # (every plan has its answer)
        return chosen

    @property
    def motion(self) -> Motion:
        """Return the :class:`motion.Motion` of ``plan``."""
        return self.chosen.motion

    @property
    def executed(self) -> Motion | None:
        """Return the Motion to execute, or None."""
        return self.motion if self.execute else None

    @property
    def parameters(self) -> Arm:
        """Return the arm this goal was planned for (params.Arm)."""
        return (self.verdict.plan if self.verdict is not None else self.chosen).parameters

    def _rest(self) -> Verdict:
        """Return the verdict of a rest start (there is one unless the plan is moving_start)."""
        assert self.verdict is not None
        return self.verdict

    def record(self, convention: str | None = None, **fields: Any) -> VerdictRecord:
        """
        Return the :class:`records.VerdictRecord` of this answer.

        Start, its velocity and target are given in ``convention``
        (conventions.py; by default the arm's ``joint2_angle``, and then as
        they were given); the paper's fields stay in its phi. ``fields`` are
        the server's own (goal_id, trajectory, ...). From a moving start the
        fields of the paper's relay (reachable, region, alpha, k,
        switching_times, torques, peak_velocity, violated) are null and ``T``
        is the minimum time under the torque limits alone from that state.
        (Any: the fields of the record by name, each of its own type.)
        """
        convention, fields = given_fields(self, convention, fields)
        if self.plan == 'moving_start':
            return self._moving_record(convention, fields)
        result = self._rest()
        relay = result.plan
        if self.plan == 'relay':
            # the relay keeps the limits and nothing is faster than T*
            motion, time_optimal, attainable = relay.motion, relay.T, True
            switching = relay.switching_times
        else:
            chosen = self.velocity_limited
            assert chosen is not None
            motion, time_optimal = chosen.motion, chosen.T
            attainable, switching = chosen.min_time_attainable, chosen.switching_times
        values: dict[str, Any] = {
            **accepted_fields(convention, relay.start, (0.0, 0.0), relay.target),
            'reachable': result.reachable, 'region': relay.region, 'alpha': relay.alpha,
            'k': relay.k, 'T': relay.T,
            'switching_times': {k: list(v) for k, v in relay.switching_times.items()},
            'torques': {k: list(v) for k, v in relay.torque_values.items()},
            'peak_velocity': list(result.peak_velocity), 'violated': list(result.violated),
            'T_unconstrained': relay.T, 'time_optimal_T': time_optimal,
            'min_time_attainable': attainable, 'plan': self.plan, 'planned_T': motion.T,
            'switching_count': len(switching['M1']) + len(switching['M2']),
            'segments': motion.segments()}
        values.update(fields)
        return VerdictRecord(**values)

    def _moving_record(self, convention: str, fields: dict[str, Any]) -> VerdictRecord:
        """Return the record of a plan from a moving start (its relay fields null)."""
        plan = self.moving_start
        assert plan is not None
        motion = plan.motion
        values: dict[str, Any] = {
            **accepted_fields(convention, plan.start, plan.start_velocity, plan.target),
            'reachable': None, 'region': None, 'alpha': None, 'k': None,
            'T': plan.T_unconstrained, 'switching_times': None, 'torques': None,
            'peak_velocity': None, 'violated': None,
            'T_unconstrained': plan.T_unconstrained, 'time_optimal_T': plan.T,
            'min_time_attainable': plan.min_time_attainable, 'plan': self.plan,
            'planned_T': motion.T, 'switching_count': plan.switching_count,
            'segments': motion.segments()}
        values.update(fields)
        return VerdictRecord(**values)


@dataclass(frozen=True)
class StopAnswer:
    """
    The minimum-time stop from a moving state (:func:`moving_start.plan_stop`).

    ``stop``: the :class:`moving_start.StopPlan`; ``motion`` its Motion, to
    execute; ``final_position`` where the arm comes to rest (rad, phi).
    """

    stop: StopPlan
    given: Given | None = None

    @property
    def parameters(self) -> Arm:
        """Return the arm the stop was planned for (params.Arm)."""
        return self.stop.parameters

    @property
    def motion(self) -> Motion:
        """Return the stop's :class:`motion.Motion`, the Motion to execute (``executed``)."""
        return self.stop.motion

    #: The Motion to execute (GoalPlan's may be None): a stop's is always its motion.
    executed = motion

    @property
    def final_position(self) -> Pair:
        """Return where the arm comes to rest (rad, phi)."""
        return self.stop.final_position

    def record(self, convention: str | None = None, **fields: Any) -> VerdictRecord:
        """
        Return the :class:`records.VerdictRecord` of the stop (plan 'stop').

        In ``convention``, by default the arm's ``joint2_angle`` (as GoalPlan's).

        ``target`` is the final position; ``T``, ``T_unconstrained``,
        ``time_optimal_T`` and ``planned_T`` are the stop time (the velocity
        limits do not lengthen a stop); the paper's relay fields are null.
        """
        convention, fields = given_fields(self, convention, fields)
        fields.pop('target', None)                  # where it stops is computed
        stop = self.stop
        motion = stop.motion
        switching, _ = motion.switching((stop.parameters.max_torque1,
                                         stop.parameters.max_torque2))
        values: dict[str, Any] = {
            **accepted_fields(convention, stop.start, stop.start_velocity, stop.final_position),
            'T': stop.T, 'T_unconstrained': stop.T, 'time_optimal_T': stop.T,
            'min_time_attainable': True, 'plan': 'stop', 'planned_T': motion.T,
            'switching_count': len(switching['M1']) + len(switching['M2']),
            'segments': motion.segments()}
        values.update(fields)
        return VerdictRecord(**values)


class Answered(Protocol):
    """What :func:`given_fields` reads of an answer: its arm and the values as given."""

    @property
    def parameters(self) -> Arm: ...

    @property
    def given(self) -> Given | None: ...


def accepted_fields(convention: str, start: Pair, start_velocity: Pair,
                    target: Pair) -> dict[str, Any]:
    """Return the fields every accepted record opens with, the paper's phi in ``convention``."""
    return {'accepted': True, 'joint2_angle': convention,
            'start': list(from_paper(start, convention)),
            'start_velocity': list(from_paper(start_velocity, convention)),
            'target': list(from_paper(target, convention))}


def given_fields(answer: Answered, convention: str | None,
                 fields: dict[str, Any]) -> tuple[str, dict[str, Any]]:
    """Return the record's convention and fields: the given values in the arm's own."""
    own = answer.parameters.joint2_angle
    if convention is None:
        convention = own
    if convention == own and answer.given is not None:
        start, target, velocity = answer.given
        fields = dict({'start': list(start), 'target': list(target),
                       'start_velocity': list(velocity)}, **fields)
    return convention, fields


def given_in_paper(parameters: Arm, start: Values, target: Values,
                   start_velocity: Values) -> tuple[Given, tuple[Pair, ...]]:
    """Return the given values (the arm's joint2_angle) and the paper's phi of them."""
    convention = parameters.joint2_angle
    given = (check_configuration('start', start), check_configuration('target', target),
             check_configuration('start_velocity', start_velocity, 'rad/s', math.inf))
    return given, tuple(to_paper(values, convention) for values in given)


def plan_stop_balanced(parameters: Arm, start: Values, start_velocity: Values) -> StopAnswer:
    """
    Plan the minimum-time stop from ``start`` (rad) moving at ``start_velocity`` (rad/s).

    Both in the arm's ``joint2_angle`` (params.Arm); link 2 balanced.
    """
    given = None
    if parameters.joint2_angle != 'absolute':       # joint angles -> the paper's phi
        given, (start, _, start_velocity) = given_in_paper(parameters, start, (0.0, 0.0),
                                                           start_velocity)
    return StopAnswer(plan_stop(parameters, start, start_velocity), given)


def check_mode(outside_domain: str) -> None:
    """Raise ValueError for an outside_domain that is not one of OUTSIDE_DOMAIN_MODES."""
    if outside_domain not in OUTSIDE_DOMAIN_MODES:
        raise ValueError(f'outside_domain must be one of {OUTSIDE_DOMAIN_MODES}, '
                         f'got {outside_domain!r}')


def plan_balanced(parameters: Arm, start: Values, target: Values, gamma: int = 0,
                  outside_domain: str = 'velocity_limited',
                  start_velocity: Values = (0.0, 0.0)) -> GoalPlan:
    """
    Plan one goal (rad) to the target at rest with the paper's model; return a GoalPlan.

    Link 2 balanced, (2.1), whatever the arm's ``com_offset`` (the full-model
    planner starts from these plans). ``start``, ``target`` and
    ``start_velocity`` (rad/s) are in the arm's ``joint2_angle``, as
    :func:`plan_goal`'s. ``start_velocity`` is checked against the limits
    (2.5) (:func:`moving_start.check_start_velocity`). At rest (exactly zero)
    the answer is the paper's verdict with its relay or the velocity-limited
    plan, as always; from a moving start it is :mod:`moving_start`'s plan.
    """
    check_mode(outside_domain)
    given = None
    if parameters.joint2_angle != 'absolute':       # joint angles -> the paper's phi
        given, (start, target, start_velocity) = given_in_paper(parameters, start, target,
                                                                start_velocity)
    if type(start_velocity) is not tuple or start_velocity != _AT_REST:
        velocity = check_start_velocity(parameters, start_velocity)
        if velocity[0] != 0.0 or velocity[1] != 0.0:
            if gamma not in (0, 1):
                raise TargetError(f'gamma must be 0 or 1, got {gamma!r}')
            moving = plan_from_state(parameters, start, velocity, target)
            return GoalPlan(None, 'moving_start', outside_domain == 'velocity_limited', moving,
                            given)
    answer = verdict(parameters, start, target, gamma)
    if answer.reachable:
        return GoalPlan(answer, 'relay', True, given=given)
    return GoalPlan(answer, 'velocity_limited', outside_domain == 'velocity_limited',
                    given=given)

"""
One goal, the whole answer: the paper's verdict and the velocity-limited plan.

Pure (no ROS). :func:`plan_goal` is what the CLI and the reach_server call:
the verdict of section 4 (is the target in R(M*)?) together with the true
minimum time under the torque and velocity limits (:mod:`velocity_limited`),
and the plan to execute: the paper's relay inside R(M*), the
velocity-limited plan outside it. From a moving start the paper's relay
does not apply (it starts at rest): the plan is :mod:`moving_start`'s.
:func:`plan_stop_answer` is the minimum-time stop, to rest anywhere.

An arm whose ``com_offset`` is not zero (link 2 not balanced) is not the
paper's model: both plan its full model (:mod:`full_planner`), from rest and
from a moving start alike, and answer a :class:`FullAnswer` (plan
'full_model' or 'full_stop').
"""

from __future__ import annotations

from dataclasses import dataclass, replace
import functools
from typing import Any

from twolink_reach_ros.core.balanced_planner import (accepted_fields, check_mode, Given,
                                                     given_fields, given_in_paper, GoalPlan,
                                                     plan_balanced, plan_stop_balanced,
                                                     StopAnswer)
from twolink_reach_ros.core.conventions import Values
from twolink_reach_ros.core.domain import LIMIT_NAMES
from twolink_reach_ros.core.full_domain import FullRelay, relay_full
from twolink_reach_ros.core.full_planner import FullMotion, FullPlan, plan_full, stop_full
from twolink_reach_ros.core.motion import at_rest, Motion, Pair
from twolink_reach_ros.core.params import Arm, OUTSIDE_DOMAIN_MODES
from twolink_reach_ros.core.records import VerdictRecord
from twolink_reach_ros.core.relay import TargetError

__all__ = ['Answer', 'FullAnswer', 'GoalPlan', 'OUTSIDE_DOMAIN_MODES', 'plan_balanced',
           'plan_goal', 'plan_stop_answer', 'Stop', 'StopAnswer']


@dataclass(frozen=True)
class FullRest:
    """
    A problem of the full model that needs no motion: at rest at its target (T = 0).

    The members of :class:`full_planner.FullPlan` that an answer reads; its
    motion the arm at rest (:func:`motion.at_rest`).
    """

    kind: str
    start: Pair
    start_velocity: Pair = (0.0, 0.0)
    T: float = 0.0
    switching_count: int = 0

    @property
    def target(self) -> Pair:
        return self.start

    @property
    def motion(self) -> Motion:
        return at_rest(self.start)

    @property
    def switching_times(self) -> dict[str, tuple[float, ...]]:
        return {'M1': (), 'M2': ()}

    @property
    def torque_values(self) -> dict[str, tuple[float, ...]]:
        return {'M1': (0.0,), 'M2': (0.0,)}


@dataclass(frozen=True)
class FullAnswer:
    """
    The answer of the full model (an arm with ``com_offset`` != 0): a goal's or a stop's.

    ``full``: the :class:`full_planner.FullPlan` (the paper's phi, SI; a
    :class:`FullRest` for a goal where the arm rests and a stop at rest);
    ``parameters``: the arm as given (its com_offset and joint2_angle);
    ``execute``: whether the plan is to be executed (false with
    ``outside_domain='reject'``, which executes the paper's relay only);
    ``given``: as GoalPlan's. ``plan`` is the FullPlan's kind, 'full_model'
    (to a target at rest) or 'full_stop' (to rest anywhere); the paper's
    verdict does not apply (``verdict`` None), nor gamma.
    """

    full: FullPlan | FullRest
    parameters: Arm
    execute: bool = True
    given: Given | None = None
    #: From rest: the full model's minimum-switching relay to the target (R_d(M*)'s verdict)
    relay: FullRelay | None = None

    #: No verdict of the paper's relay (it is the balanced model's).
    verdict = None
    #: No plan of the balanced model.
    velocity_limited = None
    moving_start = None

    @property
    def plan(self) -> str:
        """Return the kind of plan: 'full_model' or 'full_stop'."""
        return self.full.kind

    @property
    def chosen(self) -> FullPlan | FullRest:
        """Return the plan (full_planner.FullPlan; FullRest when no motion is needed)."""
        return self.full

    @property
    def motion(self) -> FullMotion | Motion:
        """Return the :class:`full_planner.FullMotion` (the paper's phi; at rest a Motion)."""
        return self.full.motion

    @property
    def executed(self) -> FullMotion | Motion | None:
        """Return the motion to execute, or None."""
        return self.motion if self.execute else None

    @property
    def final_position(self) -> Pair:
        """Return where the arm comes to rest (rad, phi): the target, or where a stop ends."""
        return self.full.target

    def record(self, convention: str | None = None, **fields: Any) -> VerdictRecord:
        """
        Return the :class:`records.VerdictRecord` of the plan (plan 'full_model' or 'full_stop').

        In ``convention``, by default the arm's ``joint2_angle`` (as
        GoalPlan's). ``time_optimal_T`` and ``planned_T`` are the full model's
        minimum time; ``switching_times`` and ``torques`` the plan's, per
        drive (a torque that holds a velocity at its limit is null). From
        rest, ``reachable``, ``peak_velocity`` and ``violated`` are those of
        the full model's minimum-switching relay (:mod:`full_domain`: is the
        target in R_d(M*)?). ``region``, ``alpha``, ``k``, ``T``,
        ``T_unconstrained`` and ``min_time_attainable`` (the full model's
        minimum time under the torque limits alone is not computed) are null.
        """
        convention, fields = given_fields(self, convention, fields)
        full = self.full
        if full.kind == 'full_stop':
            fields.pop('target', None)              # where it stops is computed
        motion = full.motion
        values: dict[str, Any] = {
            **accepted_fields(convention, full.start, full.start_velocity, full.target),
            'switching_times': {k: list(v) for k, v in full.switching_times.items()},
            'torques': {k: list(v) for k, v in full.torque_values.items()},
            'time_optimal_T': full.T, 'plan': full.kind, 'planned_T': motion.T,
            'switching_count': full.switching_count, 'segments': motion.segments()}
        relay = self.relay
        if relay is not None and relay.exists:
            # R_d(M*): the full model's minimum-switching relay keeps both velocity limits
            values.update(reachable=relay.in_domain, peak_velocity=list(relay.peak_velocity),
                          violated=[name for name, broken in zip(LIMIT_NAMES, relay.violated)
                                    if broken])
        values.update(fields)
        return VerdictRecord(**values)


#: What plan_goal answers: the balanced model's GoalPlan, or the full model's.
Answer = GoalPlan | FullAnswer

#: What plan_stop_answer answers.
Stop = StopAnswer | FullAnswer


@functools.lru_cache(maxsize=16)
def _balanced(parameters: Arm) -> Arm:
    """Return the arm the full-model planner takes: the paper's angles, link 2 balanced."""
    return replace(parameters, joint2_angle='absolute', com_offset=0.0)


def plan_stop_answer(parameters: Arm, start: Values, start_velocity: Values) -> Stop:
    """
    Plan the minimum-time stop from ``start`` (rad) moving at ``start_velocity`` (rad/s).

    Both in the arm's ``joint2_angle`` (params.Arm). With the arm's
    ``com_offset`` not zero the full model's stop (:func:`full_planner.stop_full`,
    a :class:`FullAnswer`; full_planner.FullModelError, a TargetError, when
    it finds none).
    """
    if parameters.com_offset == 0.0:
        return plan_stop_balanced(parameters, start, start_velocity)
    given, (start_, _, velocity) = given_in_paper(parameters, start, (0.0, 0.0), start_velocity)
    full: FullPlan | FullRest
    if velocity == (0.0, 0.0):
        full = FullRest('full_stop', start_)
    else:
        full = stop_full(_balanced(parameters), parameters.com_offset, start_, velocity)
    return FullAnswer(full, parameters, True,
                      given if parameters.joint2_angle != 'absolute' else None)


def plan_goal(parameters: Arm, start: Values, target: Values, gamma: int = 0,
              outside_domain: str = 'velocity_limited',
              start_velocity: Values = (0.0, 0.0),
              running: tuple[Any, float] | None = None) -> Answer:
    """
    Plan one goal (rad) to the target at rest; return a GoalPlan (FullAnswer).

    ``start``, ``target`` and ``start_velocity`` (rad/s) are in the arm's
    ``joint2_angle`` (params.Arm: the paper's absolute phi unless
    it says 'relative', as a file read by params.load_parameters may).
    With the arm's ``com_offset`` zero (the paper's model) the answer is
    :func:`plan_balanced`'s. Otherwise it is the full model's
    (:func:`full_planner.plan_full`, a :class:`FullAnswer`, from rest and
    from a moving start alike, executed unless ``outside_domain`` is
    'reject', as from a moving start): gamma, a regime of the paper's relay,
    has no meaning there and must be 0 (TargetError otherwise); a plan the
    full-model planner does not find is refused with
    full_planner.FullModelError, a TargetError. ``running``: (the motion that
    runs, the instant of the start on it, s); a full model's search starts
    from its arcs from there on (a streamed target; the paper's model needs
    no start).
    """
    if parameters.com_offset == 0.0:
        return plan_balanced(parameters, start, target, gamma, outside_domain, start_velocity)
    check_mode(outside_domain)
    given, (start_, target_, velocity) = given_in_paper(parameters, start, target,
                                                        start_velocity)
    if gamma != 0:
        raise TargetError(f'gamma must be 0 with com_offset {parameters.com_offset!r} m: it '
                          "picks a regime of the paper's relay, and the full model's plan "
                          f'is the fastest of all, got gamma {gamma!r}')
    full: FullPlan | FullRest
    arm = _balanced(parameters)
    if start_ == target_ and velocity == (0.0, 0.0):
        full = FullRest('full_model', start_)
    else:
        warm = None
        if running is not None and isinstance(running[0], FullMotion):
            warm = running[0].arcs_after(running[1])
        full = plan_full(arm, parameters.com_offset, target_, start_, velocity, warm)
    relay = (relay_full(arm, parameters.com_offset, target_, start_)
             if velocity == (0.0, 0.0) else None)
    return FullAnswer(full, parameters, outside_domain == 'velocity_limited',
                      given if parameters.joint2_angle != 'absolute' else None, relay)

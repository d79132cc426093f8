"""
The reach_server's streamed targets (``twolink/target``), without ROS.

:class:`Streams` holds what the server knows of its streams and decides
what each target does; it plans, preempts and reads the arm's state through
the server core, :class:`StreamHost` (:class:`server_core.ServerCore` is
one), and returns the same actions as the core. The live stream's motion is
the core's active motion (kind ``stream``): the core checks its completion
as it checks a goal's and tells :meth:`Streams.note_end` when it ends.

Rules (docs/nodes-and-messages.md says the same):

- A target (the frame id names the stream, ``target-N`` when empty)
  replaces the stream's last one. It is planned from the exact state of the
  running plan at t_s = now + ``preempt_lead`` (from the measured state when
  the arm is idle) to the target at rest, and sent stamped t_s, at most once
  per ``target_period``: targets that come faster wait, only the latest is
  planned, and one equal to the last planned is ignored.
- Every trajectory is sent with at least half the lead (``TRANSPORT_SHARE``)
  left before its stamp, for its way to the arm: a plan done later, while
  the running plan goes on at t_s, is not sent (its target waits
  ``target_period`` and is planned from a later instant); one from rest
  (the running plan has ended by t_s, or the arm is idle) is stamped a whole
  lead after it was done. Sent closer, it could reach the arm after its
  stamp, or after its end, when the arm drops it (as JTC does) while the
  server plans on from it.
- The first target starts the stream: one verdict, and the running motion
  is preempted (on_busy ``reject`` refuses a stream while the arm moves).
  A stream whose first target is refused does not start (a verdict and a
  ``rejected`` result).
- A refused target gets a verdict with the reason (not again for the same
  reason in a row), and the stream goes on.
- The stream gets one result: ``succeeded`` when the arm rests within
  ``goal_tolerance`` of its last target after the last plan's end, as a
  goal does; ``preempted`` when a goal, a stop or another stream replaces
  it; ``aborted`` as a goal would be.
- A stream replaced by a goal or a stop stays closed while that motion
  runs; an aborted one until its last trajectory has ended and the arm is
  at rest. Its targets are ignored meanwhile (one verdict says so).
- After its result, a target of the same stream within ``goal_tolerance``
  of the last one (a held target) is ignored; another one starts the
  stream again, with a new verdict and result.
"""

from dataclasses import dataclass
from typing import Any, Callable, Protocol, Sequence, Sized

from twolink_reach_ros.control.goals import goal_target, GoalError, short_id
from twolink_reach_ros.control.server_state import (Action, Active, error_verdict, Log,
                                                    Measurement, Pair, PublishTrajectory,
                                                    PublishVerdict, result_action,
                                                    sent_in_time, Stream, verdict_actions,
                                                    why_not)
from twolink_reach_ros.core.conventions import to_paper
from twolink_reach_ros.core.motion import PlannedMotion
from twolink_reach_ros.core.planner import Answer
from twolink_reach_ros.core.records import VerdictRecord
from twolink_reach_ros.core.units import NS


class StreamHost(Protocol):
    """What :class:`Streams` needs of the server core."""

    #: The motion being executed: the live stream's when its kind is 'stream'.
    active: Active | None
    #: What times a plan (s): the wall time it takes counts against its lead.
    clock: Callable[[], float]

    @property
    def settings(self) -> Any:
        """The server's validated settings, of the table node_parameters.SERVER."""

    @property
    def measured(self) -> Measurement | None:
        """The latest joint state."""

    @property
    def queue(self) -> Sized:
        """The goals waiting in queue mode."""

    @property
    def convention(self) -> str:
        """The message convention of joint 2 (``joint2_angle``)."""

    def state_problem(self, wall: float) -> str:
        """Return why the arm's state is unknown now, or '' when it is fresh."""

    def listening(self, wall: float) -> bool:
        """Tell whether a stale joint state now means a silent arm (not just after a hold-up)."""

    def arm_now(self, wall: float) -> int:
        """Return the arm's clock now (ns)."""

    def switch_state(self, wall: float) -> tuple[int, Pair, Pair]:
        """Return t_s = now + preempt_lead (ns) and the arm's state then (phi)."""

    def plan(self, goal_id: str, start: Pair, velocity: Pair, goal: Pair,
             **fields: Any) -> tuple[VerdictRecord, PlannedMotion | None]:
        """Plan to ``goal`` from a state; return the verdict and the motion to send."""

    def plan_answer(self, start: Pair, velocity: Pair, goal: Pair,
                    running: tuple[PlannedMotion, float] | None = None
                    ) -> tuple[Answer | None, PlannedMotion | None, str | None]:
        """Plan to ``goal`` from a state (on ``running``: motion, s); answer, motion, why not."""

    def plan_switch(self, goal_id: str, goal: Pair, wall: float, **fields: Any
                    ) -> tuple[int, Pair, Pair, VerdictRecord, PlannedMotion | None, list[Action]]:
        """Plan to ``goal`` (phi) from the running plan at t_s, in time for the arm."""

    def give_way(self, stream_id: str, switch: int, position: Pair,
                 velocity: Pair) -> list[Action]:
        """End what runs and waits for a stream that starts at ``switch``."""


@dataclass
class EndedStream:
    """The last stream that got its result: what its later targets are compared with."""

    stream_id: str
    anonymous: bool
    joint_target: list[float]       # its last planned target, message convention
    replaced_by: str | None = None  # the goal or stop that replaced it, or None
    aborted: bool = False           # it ended aborted (the arm may still move)
    end_ns: int = 0                 # when its last trajectory ends (arm's clock)
    told: bool = False              # a verdict said that its targets are ignored


class Streams:
    """The streams of one reach_server (see the module docstring)."""

    def __init__(self, host: StreamHost) -> None:
        self.host = host
        self.count = 0              # anonymous streams started (target-N)
        self.ended: EndedStream | None = None     # the last stream that got its result
        # (stream id, reason) of the last refused first target
        self.refused_start: tuple[str, str] | None = None

    @property
    def live(self) -> Active | None:
        """Return the active motion when it is a stream's, else None."""
        active = self.host.active
        return active if active is not None and active.kind == 'stream' else None

    @property
    def pending(self) -> bool:
        """Tell whether a target of the live stream waits for target_period."""
        live = self.live
        return live is not None and live.stream is not None and live.stream.pending is not None

    def on_target(self, frame_id: str, names: Sequence[str], positions: Sequence[float],
                  wall: float) -> list[Action]:
        """Take a streamed target; return the actions (see the module docstring)."""
        host = self.host
        live = self.live
        anonymous = not frame_id
        if anonymous:
            if live is not None and live.stream is not None and live.stream.anonymous:
                stream_id = live.goal_id
            elif self.ended is not None and self.ended.anonymous:
                stream_id = self.ended.stream_id
            else:
                stream_id = f'target-{self.count + 1}'
        else:
            stream_id = frame_id
        ongoing = live is not None and live.goal_id == stream_id
        try:
            target_q = goal_target(names, positions, host.settings.joint_names)
        except GoalError as error:
            return self._refuse(stream_id, str(error), ongoing)
        target = to_paper(target_q, host.convention)
        if live is not None and live.stream is not None and ongoing:
            stream = live.stream
            latest = stream.pending[0] if stream.pending is not None else live.target
            if target == latest:
                return []
            stream.pending = (target, list(target_q))
            return self.flush(wall)
        ended = self.ended
        if ended is not None and ended.stream_id == stream_id:
            why = None
            measured = host.measured
            if ended.replaced_by is not None and (
                    (host.active is not None and host.active.kind != 'stream') or host.queue):
                why = (f'stream {stream_id} was replaced by {ended.replaced_by}: its targets '
                       'are ignored while goals or stops run')
            elif ended.aborted and host.active is None and measured is not None and (
                    max(abs(v) for v in measured.velocity) > host.settings.rest_velocity
                    or host.arm_now(wall) < ended.end_ns):
                # the arm may still run trajectories of the stream sent before the abort
                why = (f'stream {stream_id} was aborted: its targets are ignored until its '
                       'last trajectory has ended and the arm is at rest')
            if why is not None:
                if ended.told:
                    return []
                ended.told = True
                return self._refuse(stream_id, why, None, target)
            tolerance = host.settings.goal_tolerance
            if all(abs(a - b) <= t for a, b, t in zip(target_q, ended.joint_target, tolerance)):
                return []           # held where it ended: nothing to do
            if anonymous:
                stream_id = f'target-{self.count + 1}'
        return self._start(stream_id, anonymous, target, list(target_q), wall)

    def refuse(self, frame_id: str, reason: str) -> list[Action]:
        """Refuse a target that could not be taken (an internal error); return the actions."""
        live = self.live
        stream_id = frame_id or (
            live.goal_id if live is not None and live.stream is not None and
            live.stream.anonymous else f'target-{self.count + 1}')
        ongoing = live is not None and live.goal_id == stream_id
        return self._refuse(stream_id, reason, ongoing)

    def flush(self, wall: float) -> list[Action]:
        """Plan the live stream's waiting target if target_period has passed since the last."""
        host = self.host
        live = self.live
        if live is None or live.stream is None:
            return []
        stream = live.stream
        if stream.pending is None or wall < stream.sent_wall + host.settings.target_period:
            return []
        target, target_q = stream.pending
        problem = host.state_problem(wall)
        if problem and not host.listening(wall):
            # this server was held up, and the joint states sent meanwhile wait in its queue:
            # the target waits for them (the stream goes on, not ended at rest meanwhile)
            return []
        stream.pending = None
        if problem:
            return self._refuse(live.goal_id, problem, True, target)
        switch, position, velocity = host.switch_state(wall)
        started = self.host.clock()
        # (the state at the switch is the running motion's: its arcs start the search)
        running = (live.motion, (switch - live.start_ns) / NS)
        answer, motion, error = host.plan_answer(position, velocity, target, running)
        seconds = self.host.clock() - started
        lead = int(round(host.settings.preempt_lead * NS))
        done = host.arm_now(wall + seconds)
        if motion is not None and not sent_in_time(done, switch, lead):
            if switch >= live.start_ns + int(round(live.motion.T * NS)):
                # from rest where the running motion has ended: the same motion starts at any
                # later instant; stamped a whole lead after now, it reaches the arm in time
                # (stamped t_s, past or close, it would come late, or after its own end:
                # dropped by the arm while this server planned on from it)
                switch = done + lead
            else:
                # done too close to (or after) its switch instant while the running motion
                # goes on: sent, it could reach the arm late, and start from a state the arm
                # has left; the target waits for the next plan, from a later instant,
                # target_period on
                stream.pending = (target, target_q)
                stream.sent_wall = wall
                stream.late_plans += 1
                return [Log('warning',
                            f'stream {short_id(live.goal_id)}: a plan took '
                            f'{seconds * 1e3:.0f} ms, too close to its switch instant for its '
                            f'trajectory to reach the arm in time (preempt_lead '
                            f'{host.settings.preempt_lead:g} s): planned again '
                            f'({stream.late_plans} so far)')]
        if motion is None:
            if error is None and answer is not None:
                error = why_not(answer.record(host.convention))
            return self._refuse(live.goal_id, error or '', True, target, start=position)
        stream.plan_seconds.append(seconds)
        stream.sent_wall = wall
        live.motion, live.start_ns, live.start_known = motion, switch, True
        live.target, live.joint_target = target, target_q
        live.planned_T = (switch - live.first_start_ns) / NS + motion.T
        actions: list[Action] = [PublishTrajectory(live.goal_id, motion, switch)]
        if stream.refusal is not None and answer is not None:
            stream.refusal = None           # accepted again after refusals: say so
            actions.append(PublishVerdict(answer.record(
                host.convention, goal_id=live.goal_id, trajectory=True, stream=True,
                target=target_q, start_stamp_ns=switch)))
        return actions

    def note_end(self, active: Active, replaced_by: str | None = None,
                 aborted: bool = False) -> None:
        """Note the end (the result) of a motion: a stream's later targets are compared with it."""
        if active.kind == 'stream' and active.stream is not None:
            end = active.start_ns + int(round(active.motion.T * NS))
            self.ended = EndedStream(active.goal_id, active.stream.anonymous,
                                     list(active.joint_target or ()), replaced_by, aborted, end)

    def _start(self, stream_id: str, anonymous: bool, target: Pair, target_q: list[float],
               wall: float) -> list[Action]:
        host = self.host
        problem = host.state_problem(wall)
        if problem:
            return self._refuse(stream_id, problem, False, target)
        active = host.active
        if active is not None and host.settings.on_busy == 'reject':
            return self._refuse(stream_id, 'the arm is moving (on_busy: reject)', False, target)
        fields = {'stream': True, 'target': target_q,
                  'preempts': active.goal_id if active is not None else None}
        m = host.measured
        at_rest = m is not None and active is None and max(abs(v) for v in m.velocity) <= \
            host.settings.rest_velocity
        started = host.clock()
        logs: list[Action] = []
        if m is not None and at_rest:   # from rest, where it is, stamped t_s like every target
            switch, _, _ = host.switch_state(wall)
            position, velocity = m.position, (0.0, 0.0)
            record, motion = host.plan(stream_id, position, velocity, target,
                                       start_stamp_ns=switch, **fields)
        else:                           # from the running plan (or the moving arm) at t_s
            switch, position, velocity, record, motion, logs = host.plan_switch(
                stream_id, target, wall, **fields)
        seconds = host.clock() - started
        if m is not None and at_rest and record.accepted:
            record = record.replace(start=list(m.joint_position), start_velocity=[0.0, 0.0])
            lead = int(round(host.settings.preempt_lead * NS))
            done = host.arm_now(wall + seconds)
            if not sent_in_time(done, switch, lead):
                # a long plan from rest (the full model's search): stamped a whole lead
                # after it was done, so that its trajectory reaches the arm in time
                switch = done + lead
                record = record.replace(start_stamp_ns=switch)
        if motion is None:
            reason = why_not(record)
            if self.refused_start == (stream_id, reason):
                return []
            self.refused_start = (stream_id, reason)
            return logs + verdict_actions(record) + [
                result_action(stream_id, 'rejected', reason, host.convention)]
        actions: list[Action] = [PublishTrajectory(stream_id, motion, switch), *logs,
                                 PublishVerdict(record)]
        actions += host.give_way(stream_id, switch, position, velocity)
        if anonymous:
            self.count += 1
        self.refused_start = None
        host.active = Active(stream_id, target, motion, switch, True, switch, motion.T,
                             kind='stream', joint_target=target_q,
                             stream=Stream(anonymous, wall, plan_seconds=[seconds]))
        actions.append(Log('info', f'stream {short_id(stream_id)} started at '
                                   f'{switch / NS:.6f} s'))
        return actions

    def _refuse(self, stream_id: str, reason: str, ongoing: bool | None,
                target: Pair | None = None, start: Pair | None = None) -> list[Action]:
        """
        Refuse one target: a verdict with the reason (not twice in a row).

        A target of the live stream (``ongoing`` true) leaves the stream
        going on; a first target (``ongoing`` false) gets a ``rejected``
        result too (the stream does not start); ``ongoing`` None: a verdict
        only, the caller decides when.
        """
        actions: list[Action] = []
        live = self.live
        if ongoing and live is not None and live.stream is not None:
            if live.stream.refusal == reason:
                return []
            live.stream.refusal = reason
        elif ongoing is not None and not ongoing:
            if self.refused_start == (stream_id, reason):
                return []
            self.refused_start = (stream_id, reason)
            actions = [result_action(stream_id, 'rejected', reason, self.host.convention)]
        record = error_verdict(stream_id, reason, self.host.convention, start=start,
                               target=target).replace(stream=True)
        refused: list[Action] = [
            Log('warning', f'target of stream {short_id(stream_id)}: {reason}'),
            PublishVerdict(record)]
        return refused + actions

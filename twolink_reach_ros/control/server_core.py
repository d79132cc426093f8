"""
The reach_server's decisions, without ROS: goals in, verdicts, trajectories and results out.

:class:`ServerCore` keeps what the server knows of the arm (the latest
measured state and the arm's clock) and of its motions (the one being
executed, the queue), and turns every event into a list of actions
(:mod:`server_state`) that the node carries out: publish a verdict, publish
a trajectory, publish a result, log a line. The node only translates
messages and parameters. The streamed targets are :mod:`stream`'s: the core
hands them to its :class:`stream.Streams` and serves it as its
:class:`stream.StreamHost`.

Rules (docs/nodes-and-messages.md says the same):

- Every goal gets exactly one verdict and exactly one result: ``succeeded``,
  ``aborted`` or ``preempted`` when a trajectory was sent for it,
  ``rejected`` otherwise (the verdict says why).
- The arm's clock is that of its joint states: "now" is the stamp of the
  latest one plus the wall time since it arrived.
- A goal while the arm is idle is planned from the measured state (from
  rest, the paper's verdict, when every joint speed is within
  ``rest_velocity``; otherwise from the moving state) and its trajectory
  starts on receipt (``header.stamp`` zero). While the arm moves,
  ``on_busy`` decides: ``preempt`` plans from the exact state of the running
  plan at t_s = now + ``preempt_lead`` and stamps the trajectory t_s (the
  running goal ends ``preempted`` there); ``queue`` plans from the previous
  target at once and executes it next; ``reject`` refuses it.
- A motion succeeds, as joint_trajectory_controller decides, once the arm's
  time is past the plan's end and every joint is within ``goal_tolerance``
  of the target and within ``stopped_velocity_tolerance`` of rest; at rest
  outside the tolerance it is corrected (planned again from the measured
  state, at most ``max_corrections`` times) or aborted; not at rest by the
  end plus ``goal_time_tolerance`` it is aborted. A trajectory stamped zero
  that the arm, at rest at its start by then, has not started is waited for
  (its start counted from the latest such state) until its end plus
  ``goal_time_tolerance`` after it was sent. The simulator's status is
  only a hint (its "moving" stamp is the exact start, its "done" state a
  fresh measurement); a foreign arm needs none of it.
- Stale or restarted joint states abandon the motion and the queue.
"""

from collections import deque
import time
from typing import Any, Callable, Sequence

from twolink_reach_ros.control.goals import goal_target, GoalError, short_id
from twolink_reach_ros.control.server_state import (Action, Active, error_verdict, Log,
                                                    Measurement, Pair, PublishResult,
                                                    PublishTrajectory, PublishVerdict,
                                                    result_action, sent_in_time,
                                                    verdict_actions, why_not)
from twolink_reach_ros.control.stream import Streams
from twolink_reach_ros.core.conventions import from_paper, to_paper
from twolink_reach_ros.core.motion import PlannedMotion
from twolink_reach_ros.core.params import Arm
from twolink_reach_ros.core.planner import Answer, plan_goal, plan_stop_answer
from twolink_reach_ros.core.records import ResultRecord, StatusRecord, VerdictRecord
from twolink_reach_ros.core.relay import TargetError
from twolink_reach_ros.core.sampling import duration_problem, point_spacing
from twolink_reach_ros.core.units import NS

#: Wall seconds after our own long callback in which the timer lets the joint states
#: queued meanwhile be taken before it calls the arm silent.
LISTEN_GRACE = 0.25

#: A timer tick this long (s) after the one before: this node was held up (stopped or
#: starved), and the joint states sent meanwhile wait in its queue, as after a long
#: callback of its own (the node's timer ticks every 0.1 s).
HELD_UP = LISTEN_GRACE

#: How many times a preempting plan done too late for its switch instant is planned
#: again from a later one before it is sent as it is (ServerCore.plan_switch).
LATE_REPLANS = 3

#: A goal waiting in queue mode: its id, its target (phi) and as given (message convention).
Queued = tuple[str, Pair, list[float]]


class ServerCore:
    """The state and the decisions of one reach_server (see the module docstring)."""

    def __init__(self, settings: Any) -> None:
        self.settings = settings
        self.measured: Measurement | None = None
        self.last_joint_stamp: int | None = None
        self.active: Active | None = None
        self.queue: deque[Queued] = deque()       # in queue mode
        self.goal_count = 0
        self.stop_count = 0
        self.deaf_until: float | None = None      # wall end of our last long callback (a plan)
        self.last_tick: float | None = None       # wall time of the timer's latest tick
        # what times a plan (s): the wall time it takes counts against its lead
        self.clock: Callable[[], float] = time.perf_counter
        self.streams = Streams(self)

    # -- settings -----------------------------------------------------------

    def configure(self, settings: Any) -> None:
        """Take new validated settings (after an accepted parameter change)."""
        self.settings = settings

    @property
    def convention(self) -> str:
        return str(self.settings.joint2_angle)

    @property
    def planning_arm(self) -> Arm:
        """Return the arm the planner uses: the torque limits reduced by ``torque_margin``."""
        arm: Arm = self.settings.arm
        margin = getattr(self.settings, 'torque_margin', 0.0)
        if not margin:
            return arm
        return arm.replace(max_torque1=arm.max_torque1 * (1.0 - margin),
                           max_torque2=arm.max_torque2 * (1.0 - margin))

    # -- time ---------------------------------------------------------------

    def arm_now(self, wall: float) -> int:
        """Return the arm's clock now (ns): the latest stamp plus the wall time since."""
        m = self._measurement()
        return m.stamp_ns + int(round((wall - m.wall) * NS))

    def busy_until(self, wall: float) -> None:
        """
        Note that a long callback (a goal's plan, a stop) ended at ``wall``.

        Joint states that came while we were planning wait in our queue: for
        ``LISTEN_GRACE`` after it the timer does not take their absence for a
        silent arm (a new goal still needs a fresh state).
        """
        self.deaf_until = wall

    def listening(self, wall: float) -> bool:
        """
        Tell whether a stale joint state now means a silent arm.

        Not for ``LISTEN_GRACE`` after our own long callback or after the
        timer found this node held up, nor while the timer is more than
        ``HELD_UP`` late (held up now: a callback that runs before it after a
        hold-up): the joint states sent meanwhile wait in our queue.
        """
        if self.last_tick is not None and wall - self.last_tick > HELD_UP:
            return False
        return self.deaf_until is None or wall - self.deaf_until >= LISTEN_GRACE

    def state_problem(self, wall: float) -> str:
        """Return why the arm's state is unknown now, or '' when it is fresh."""
        if self.measured is None:
            return 'no joint state received yet'
        age = wall - self.measured.wall
        if age > self.settings.joint_state_timeout:
            return f'the latest joint state is stale ({age:.2f} s old)'
        return ''

    def _measurement(self) -> Measurement:
        """Return the latest joint state, which the caller knows there is."""
        if self.measured is None:
            raise RuntimeError('no joint state received yet')
        return self.measured

    # -- inputs -------------------------------------------------------------

    def on_joint_state(self, names: Sequence[str], positions: Sequence[float],
                       velocities: Sequence[float], stamp_ns: int,
                       wall: float) -> list[Action]:
        """Take a joint state (message convention); return the actions."""
        actions, latest = self.take_joint_state(names, positions, velocities, stamp_ns, wall)
        return actions + (self.check_active(wall) if latest else [])

    def take_joint_state(self, names: Sequence[str], positions: Sequence[float],
                         velocities: Sequence[float], stamp_ns: int,
                         wall: float) -> tuple[list[Action], bool]:
        """
        Take a joint state as :attr:`measured`, without checking the active motion.

        Returns the actions and whether it is the latest state now; then
        :meth:`check_active` decides whether the motion has ended (the node
        hands over a waiting target in between, see reach_server).
        """
        actions: list[Action] = []
        if self.last_joint_stamp is not None and stamp_ns < self.last_joint_stamp:
            actions += self._abandon('the joint states restarted (their stamps went back)')
            self.measured = None
        self.last_joint_stamp = stamp_ns
        try:
            joint_names = self.settings.joint_names
            position = goal_target(names, positions, joint_names)
            velocity = (goal_target(names, velocities, joint_names)
                        if len(velocities) else (0.0, 0.0))
        except GoalError as error:
            return actions + [Log('warning', f'ignoring joint state: {error}')], False
        if self.measured is not None and stamp_ns < self.measured.stamp_ns:
            return actions, False   # older than the simulator's "done" state: already known
        self.measured = Measurement(to_paper(position, self.convention),
                                    to_paper(velocity, self.convention), stamp_ns, wall,
                                    position, velocity)
        return actions, True

    def on_status(self, status: StatusRecord, wall: float) -> list[Action]:
        """Take a status hint of the simulator; return the actions."""
        active = self.active
        if active is None or status.goal_id != active.goal_id or status.stamp_ns is None:
            return []
        if status.state == 'moving' and not active.start_known:
            if active.first_start_ns == active.start_ns:    # the goal's first motion
                active.first_start_ns = int(status.stamp_ns)
            active.start_ns = int(status.stamp_ns)
            active.start_known = True
            return []
        if status.state == 'aborted':
            return self._finish('aborted', f'the arm refused the trajectory: {status.reason}',
                                wall)
        if status.state == 'done' and status.position and status.velocity:
            m = self.measured
            if m is None or status.stamp_ns >= m.stamp_ns:
                convention = status.joint2_angle or self.convention
                position = to_paper(status.position, convention)
                velocity = to_paper(status.velocity, convention)
                # its instant on our clock as the latest joint state has the arm's clock (a
                # status taken late, after this node was held up, is not the arm's now)
                at = wall if m is None else min(wall, m.wall + (status.stamp_ns - m.stamp_ns) / NS)
                self.measured = Measurement(position, velocity, int(status.stamp_ns), at,
                                            from_paper(position, self.convention),
                                            from_paper(velocity, self.convention))
            return self.check_active(wall)
        return []

    @property
    def follows_the_arm(self) -> bool:
        """
        Tell whether every joint state counts now: a motion is under way or waits.

        Then each one can end the motion (it reached its target) or show it
        went wrong, at once. Otherwise only the latest matters, when a goal,
        a target, a stop or the timer comes: the node may read it then.
        """
        return self.active is not None or bool(self.queue)

    def on_timer(self, wall: float) -> list[Action]:
        """
        Check stale joint states and motions past their time; return the actions.

        A tick more than ``HELD_UP`` after the one before finds this node
        held up (a SIGSTOP, a starved process): the latest joint state it has
        taken is as old as the hold-up, while newer ones wait in its queue,
        so for ``LISTEN_GRACE`` it does not take that for a silent arm, as
        after a long callback of its own (:meth:`busy_until`).
        """
        if self.last_tick is not None and wall - self.last_tick > HELD_UP:
            self.busy_until(wall)
        self.last_tick = wall
        if self.active is None and not self.queue:
            return []
        problem = self.state_problem(wall) if self.listening(wall) else ''
        if problem:
            return self._abandon(problem)
        return self.streams.flush(wall) + self.check_active(wall)

    def on_goal(self, frame_id: str, names: Sequence[str], positions: Sequence[float],
                wall: float) -> list[Action]:
        """Take a goal message; return the actions (one verdict among them, always)."""
        self.goal_count += 1
        goal_id = frame_id or f'goal-{self.goal_count}'
        try:
            target_q = goal_target(names, positions, self.settings.joint_names)
        except GoalError as error:
            return self._reject(goal_id, str(error))
        target = to_paper(target_q, self.convention)
        joint_target = {'target': list(target_q)}     # as given, not converted twice
        problem = self.state_problem(wall)
        if problem:
            return self._reject(goal_id, problem, target=target)
        active = self.active
        if active is None and not self.queue:
            record, motion, stamp = self._plan_from_measured(goal_id, target, wall,
                                                             **joint_target)
            actions = verdict_actions(record)
            if motion is None:
                return actions + [self._result(goal_id, 'rejected', why_not(record))]
            start = stamp or self.arm_now(wall)
            self.active = Active(goal_id, target, motion, start, bool(stamp), start,
                                 motion.T, joint_target=list(target_q), sent_ns=start)
            return actions + [PublishTrajectory(goal_id, motion, stamp)]
        mode = self.settings.on_busy
        if mode == 'reject':
            return self._reject(goal_id, 'the arm is moving (on_busy: reject)', target=target)
        if mode == 'queue':
            previous: tuple[str, Pair, list[float] | None]
            if self.queue:
                previous = self.queue[-1]
            elif active is not None:
                previous = (active.goal_id, active.target, active.joint_target)
            record, motion = self.plan(goal_id, previous[1], (0.0, 0.0), target,
                                       **joint_target)
            if record.accepted and previous[2] is not None:
                record = record.replace(start=list(previous[2]))
            actions = verdict_actions(record)
            if motion is None:
                return actions + [self._result(goal_id, 'rejected', why_not(record))]
            self.queue.append((goal_id, target, list(target_q)))
            return actions
        return self._preempt(goal_id, target, wall, joint_target)

    def on_stop(self, wall: float) -> tuple[bool, str, list[Action]]:
        """
        Stop the arm in minimum time from its state at now + preempt_lead.

        Returns (success, message, actions). The running goal ends preempted,
        the queue is dropped (each goal aborted, with a log line).
        """
        problem = self.state_problem(wall)
        if problem:
            return False, f'cannot stop: {problem}', []
        actions = self._drop_queue('a stop was requested')
        switch, position, velocity = self.switch_state(wall)
        if self.active is None and max(abs(v) for v in velocity) <= \
                self.settings.stopped_velocity_tolerance:
            q = from_paper(position, self.convention)
            return True, f'the arm is at rest at [{q[0]:.6g}, {q[1]:.6g}] rad', actions
        try:
            stop = plan_stop_answer(self.planning_arm, position, velocity)
        except TargetError as error:
            return False, f'cannot stop: {error}', actions
        problem = self._unsendable(stop.motion)
        if problem:
            return False, f'cannot stop: {problem}', actions
        self.stop_count += 1
        stop_id = f'stop-{self.stop_count}'
        preempted = self.active.goal_id if self.active is not None else None
        # a stop is a motion of its own: its verdict says what it plans (the recorder
        # keeps it as a run of its own, like a goal's)
        actions.append(PublishVerdict(stop.record(
            self.convention, goal_id=stop_id, trajectory=True, preempts=preempted,
            start_stamp_ns=switch)))
        if self.active is not None:
            actions += self._end_preempted(self.active, switch, position, velocity, stop_id)
        motion = stop.motion
        self.active = Active(stop_id, motion.end, motion, switch, True, switch, motion.T,
                             kind='stop')
        actions.append(PublishTrajectory(stop_id, motion, switch))
        q = from_paper(motion.end, self.convention)
        end = (switch + int(round(motion.T * NS))) / NS
        message = (f'{stop_id}: stopping at [{q[0]:.6g}, {q[1]:.6g}] rad at t = {end:.6f} s '
                   f"(the arm's clock), {motion.T:.6g} s after the switch at "
                   f'{switch / NS:.6f} s')
        actions.append(Log('info', f'stop: {message}'))
        return True, message, actions

    # -- streamed targets: stream.py ------------------------------------------

    @property
    def live_stream(self) -> Active | None:
        """Return the active motion when it is a stream's, else None."""
        return self.streams.live

    @property
    def stream_pending(self) -> bool:
        """Tell whether a target of the live stream waits for target_period."""
        return self.streams.pending

    def on_target(self, frame_id: str, names: Sequence[str], positions: Sequence[float],
                  wall: float) -> list[Action]:
        """Take a streamed target (twolink/target); return the actions (stream.py)."""
        return self.streams.on_target(frame_id, names, positions, wall)

    def refuse_target(self, frame_id: str, reason: str) -> list[Action]:
        """Refuse a target that could not be taken (an internal error); return the actions."""
        return self.streams.refuse(frame_id, reason)

    def on_stream_timer(self, wall: float) -> list[Action]:
        """Plan the live stream's waiting target once target_period has passed."""
        return self.streams.flush(wall)

    def give_way(self, stream_id: str, switch: int, position: Pair,
                 velocity: Pair) -> list[Action]:
        """End what runs and waits for a stream that starts at ``switch``; return the actions."""
        actions = self._drop_queue(f'stream {short_id(stream_id)} preempts it')
        if self.active is not None:
            actions += self._end_preempted(self.active, switch, position, velocity, stream_id,
                                           by_stream=True)
        return actions

    # -- planning -------------------------------------------------------------

    def plan(self, goal_id: str, start: Pair, velocity: Pair, goal: Pair,
             **fields: Any) -> tuple[VerdictRecord, PlannedMotion | None]:
        """Plan one goal to ``goal`` (phi); return (verdict record, Motion or None)."""
        answer, motion, error = self.plan_answer(start, velocity, goal)
        if answer is None:
            return self._error(goal_id, error or '', start, goal), None
        record = answer.record(self.convention, goal_id=goal_id,
                               trajectory=answer.executed is not None, **fields)
        if error is not None:
            record = record.replace(accepted=False, trajectory=False, error=error)
        return record, motion

    def plan_answer(self, start: Pair, velocity: Pair, goal: Pair,
                    running: tuple[PlannedMotion, float] | None = None
                    ) -> tuple[Answer | None, PlannedMotion | None, str | None]:
        """
        Plan to ``goal`` (phi) from a state; return (GoalPlan, Motion, error).

        ``running``: the motion that runs and the start's instant on it (s),
        where the state is its own (a streamed target: planner.plan_goal).

        The Motion is the one to execute, or None: then ``error`` says why
        (a planning error, when the GoalPlan is None too, or too many
        points), or is None when the plan is a verdict only (outside_domain).
        """
        s = self.settings
        try:
            answer = plan_goal(self.planning_arm, start, goal,
                               outside_domain=s.outside_domain, start_velocity=velocity,
                               running=running)
        except TargetError as error:
            return None, None, str(error)
        motion = answer.executed
        if motion is None:
            return answer, None, None
        problem = self._unsendable(motion)
        if problem:
            return answer, None, problem
        return answer, motion, None

    def _unsendable(self, motion: PlannedMotion) -> str:
        """Return why ``motion`` cannot be sent as a trajectory, or ''."""
        s = self.settings
        period = point_spacing(motion, s.sample_period)
        points = (motion.T / period if period > 0.0 else 0.0) + len(motion.times)
        if points > s.max_trajectory_points:
            spacing = (f'sample_period {period:g} s' if period == s.sample_period else
                       f"{period:g} s apart (the full model's spacing)")
            return (f'the motion takes {motion.T:.6g} s: {points:.3g} trajectory points at '
                    f'{spacing} exceed max_trajectory_points {s.max_trajectory_points}')
        return duration_problem(motion.T)

    def _plan_from_measured(self, goal_id: str, goal: Pair, wall: float,
                            **fields: Any) -> tuple[VerdictRecord, PlannedMotion | None, int]:
        """
        Plan from the measured state; return (record, Motion or None, start stamp).

        At rest (every joint slower than rest_velocity) the plan starts on
        receipt (stamp 0) from the measured position. A moving arm with no
        plan of ours (a drifting or abandoned motion) is extrapolated at
        constant velocity to t_s = now + preempt_lead, and the plan is
        stamped t_s, so that it starts where the arm will be.
        """
        m = self._measurement()
        if max(abs(v) for v in m.velocity) <= self.settings.rest_velocity:
            record, motion = self.plan(goal_id, m.position, (0.0, 0.0), goal, **fields)
            if record.accepted:
                record = record.replace(start=list(m.joint_position), start_velocity=[0.0, 0.0])
            return record, motion, 0
        switch, position, velocity = self.switch_state(wall)
        record, motion = self.plan(goal_id, position, velocity, goal, start_stamp_ns=switch,
                                   **fields)
        return record, motion, switch

    def switch_state(self, wall: float, later_ns: int = 0) -> tuple[int, Pair, Pair]:
        """
        Return the switch instant t_s (ns) and the arm's state then (paper's phi).

        t_s = now + preempt_lead (+ ``later_ns``), on the running plan.
        """
        now = self.arm_now(wall)
        lead = int(round(self.settings.preempt_lead * NS)) + later_ns
        active = self.active
        if active is None:
            # no plan of ours: the measured state, at constant velocity to t_s
            m = self._measurement()
            switch = now + lead
            dt = (switch - m.stamp_ns) / NS
            position = (m.position[0] + m.velocity[0] * dt, m.position[1] + m.velocity[1] * dt)
            return switch, position, m.velocity
        switch = max(now + lead, active.start_ns)
        position, velocity, _ = active.motion.state((switch - active.start_ns) / NS)
        return switch, position, velocity

    def _preempt(self, goal_id: str, target: Pair, wall: float,
                 fields: dict[str, list[float]]) -> list[Action]:
        actions = self._drop_queue(f'goal {short_id(goal_id)} preempts it')
        active = self.active
        if active is None:              # only a queue was left
            return actions + self.on_goal(goal_id, self.settings.joint_names,
                                          from_paper(target, self.convention), wall)
        switch, position, velocity, record, motion, logs = self.plan_switch(
            goal_id, target, wall, preempts=active.goal_id, **fields)
        if motion is None:
            return actions + logs + verdict_actions(record) + [
                self._result(goal_id, 'rejected', why_not(record))]
        # the trajectory first: it has to arrive before t_s, the verdict does not
        actions = [PublishTrajectory(goal_id, motion, switch)] + logs + \
            verdict_actions(record) + actions
        actions += self._end_preempted(active, switch, position, velocity, goal_id)
        self.active = Active(goal_id, target, motion, switch, True, switch, motion.T,
                             joint_target=fields.get('target'))
        return actions

    def plan_switch(self, goal_id: str, goal: Pair, wall: float, **fields: Any
                    ) -> tuple[int, Pair, Pair, VerdictRecord, PlannedMotion | None, list[Action]]:
        """
        Plan to ``goal`` (phi) from the running plan at t_s, in time for the arm.

        Returns t_s (ns), the state then, the verdict record, the motion (or
        None) and the warnings. The plan starts from the running plan's state
        at t_s = now + preempt_lead, and its trajectory must reach the arm
        before t_s: one sent with less than ``TRANSPORT_SHARE`` of the lead
        left (a long search of the full model, a starved server) would be
        executed from inside by JTC (the arm jumps), refused by the simulator
        or, after its own end, dropped. So a plan done that late is planned
        again from a later instant of the running plan, as much later as it
        took (at most ``LATE_REPLANS`` times, then sent as it is, with a
        warning); one from rest, where the running plan has ended by t_s, is
        valid at any later start, and is stamped a whole lead after it was done.
        """
        lead = int(round(self.settings.preempt_lead * NS))
        began = self.clock()
        later, attempt, elapsed = 0, 0, 0.0     # (s since the callback's wall)
        logs: list[Action] = []
        while True:
            switch, position, velocity = self.switch_state(wall + elapsed, later)
            started = self.clock()
            record, motion = self.plan(goal_id, position, velocity, goal,
                                       start_stamp_ns=switch, **fields)
            took = self.clock() - started
            elapsed = self.clock() - began
            done = self.arm_now(wall + elapsed)
            if motion is None or sent_in_time(done, switch, lead):
                return switch, position, velocity, record, motion, logs
            active = self.active
            if active is not None and \
                    switch >= active.start_ns + int(round(active.motion.T * NS)):
                switch = done + lead        # from rest: the same motion starts at any instant
                return (switch, position, velocity, record.replace(start_stamp_ns=switch),
                        motion, logs)
            if attempt == LATE_REPLANS:
                logs.append(Log('warning', f'goal {short_id(goal_id)}: every plan took too '
                                           'long for preempt_lead '
                                           f'{self.settings.preempt_lead:g} s: its trajectory '
                                           'may reach the arm after its switch instant'))
                return switch, position, velocity, record, motion, logs
            attempt += 1
            later = int(round(took * NS))
            logs.append(Log('warning', f'goal {short_id(goal_id)}: a plan took '
                                       f'{took * 1e3:.0f} ms, too close to its switch instant '
                                       'for its trajectory to reach the arm in time '
                                       f'(preempt_lead {self.settings.preempt_lead:g} s): '
                                       f'planned again from {took * 1e3:.0f} ms later'))

    def _end_preempted(self, active: Active, switch: int, position: Pair, velocity: Pair,
                       by: str, by_stream: bool = False) -> list[Action]:
        """End ``active`` (the active motion) preempted by ``by`` at ``switch``."""
        self.active = None
        self.streams.note_end(active, None if by_stream else by)
        error = self._errors(position, velocity, active.target)
        return [Log('info', f'goal {short_id(active.goal_id)} preempted by {short_id(by)} at '
                            f'{switch / NS:.6f} s'),
                PublishResult(ResultRecord(
                    goal_id=active.goal_id, outcome='preempted', reason=f'preempted by {by}',
                    joint2_angle=self.convention, final_position_error=error[0],
                    final_velocity_error=error[1],
                    duration=(switch - active.first_start_ns) / NS,
                    planned_T=active.planned_T, corrections=active.corrections,
                    start_stamp_ns=active.first_start_ns, end_stamp_ns=switch,
                    position=list(from_paper(position, self.convention)),
                    velocity=list(from_paper(velocity, self.convention))))]

    # -- completion -------------------------------------------------------------

    def _errors(self, position: Pair, velocity: Pair,
                target: Pair) -> tuple[list[float], list[float]]:
        """Per-joint |position - target| and |velocity| in the message convention."""
        q = from_paper(position, self.convention)
        qt = from_paper(target, self.convention)
        w = from_paper(velocity, self.convention)
        return [abs(a - b) for a, b in zip(q, qt)], [abs(v) for v in w]

    def check_active(self, wall: float) -> list[Action]:
        """Decide by the latest state whether the active motion has ended; return the actions."""
        active, m, s = self.active, self.measured, self.settings
        if active is None or m is None:
            return []
        if active.stream is not None and active.stream.pending is not None:
            return []               # a newer target is about to be planned
        duration_ns = int(round(active.motion.T * NS))
        tolerance_ns = int(round(s.goal_time_tolerance * NS))
        end = active.start_ns + duration_ns
        if not active.start_known and (active.not_started or m.stamp_ns >= end) and \
                self._rests_at(m, active.motion.start) and not self._rests_at(m, active.target):
            # at rest where its plan starts, by the end of its motion: the trajectory (stamped
            # zero) had not started (still on its way, or the arm's clock ahead of the one its
            # start was counted from: a starved simulator catching up), and it starts after
            # this joint state; one not started by then plus goal_time_tolerance is taken
            # for lost (corrected: sent again)
            if m.stamp_ns <= active.sent_ns + duration_ns + tolerance_ns:
                active.start_ns, active.not_started = m.stamp_ns, True
            else:
                active.start_ns, active.not_started = active.sent_ns, False
            end = active.start_ns + duration_ns
        deadline = end + tolerance_ns
        if m.stamp_ns < end:
            if self.arm_now(wall) > deadline:
                return self._finish('aborted', 'no joint state after the end of the motion',
                                    wall)
            return []
        position_error, velocity_error = self._errors(m.position, m.velocity, active.target)
        at_rest = max(velocity_error) <= s.stopped_velocity_tolerance
        # a stop's final position is free: at rest anywhere is success
        within = active.kind == 'stop' or all(
            e <= t for e, t in zip(position_error, s.goal_tolerance))
        if at_rest and within:
            return self._finish('succeeded', None, wall)
        if active.corrections < s.max_corrections:
            # the plan is over and the arm is not there (at rest or still moving: an
            # imperfect arm keeps some velocity): plan again from the measured state;
            # a stop that is still moving (it started late, say) brakes again
            if active.kind == 'stop':
                return self._stop_again(active, wall)
            return self._correct(active, m, wall)
        if m.stamp_ns > deadline:
            if at_rest:
                reason = (f'at rest {max(position_error):.3g} rad from the target, beyond '
                          'goal_tolerance')
            else:
                reason = ('not at rest by the end of the motion plus goal_time_tolerance '
                          f'({s.goal_time_tolerance:g} s)')
            return self._finish('aborted', reason, wall)
        return []

    def _rests_at(self, m: Measurement, position: Pair) -> bool:
        """Tell whether the arm measured ``m`` is at rest within goal_tolerance of ``position``."""
        s = self.settings
        position_error, velocity_error = self._errors(m.position, m.velocity, position)
        return max(velocity_error) <= s.stopped_velocity_tolerance and all(
            e <= t for e, t in zip(position_error, s.goal_tolerance))

    def _correct(self, active: Active, m: Measurement, wall: float) -> list[Action]:
        """Plan ``active`` (the active motion) again from the measured state ``m``."""
        self.active = None              # planned like an idle arm: from the measured state
        record, motion, stamp = self._plan_from_measured(active.goal_id, active.target, wall)
        self.active = active
        if motion is None:
            return self._finish('aborted', 'the correction cannot be planned: '
                                f'{why_not(record)}', wall)
        active.corrections += 1
        active.motion = motion
        active.start_ns = active.sent_ns = stamp or self.arm_now(wall)
        active.start_known, active.not_started = bool(stamp), False
        error = self._errors(m.position, m.velocity, active.target)[0]
        return [Log('info', f'goal {short_id(active.goal_id)}: correction {active.corrections} '
                            f'from {max(error):.3g} rad off the target'),
                PublishTrajectory(active.goal_id, motion, stamp)]

    def _stop_again(self, active: Active, wall: float) -> list[Action]:
        """Brake ``active`` (the active stop) once more in minimum time from the measured state."""
        self.active = None              # the measured state, extrapolated to t_s
        switch, position, velocity = self.switch_state(wall)
        self.active = active
        try:
            motion = plan_stop_answer(self.planning_arm, position, velocity).motion
        except TargetError as error:
            return self._finish('aborted', f'the stop cannot be planned again: {error}', wall)
        problem = self._unsendable(motion)
        if problem:
            return self._finish('aborted', f'the stop cannot be sent again: {problem}', wall)
        active.corrections += 1
        active.motion, active.target = motion, motion.end
        active.start_ns, active.start_known = switch, True
        return [Log('info', f'{active.goal_id}: braking again ({active.corrections}) from '
                            f'{max(abs(v) for v in velocity):.3g} rad/s'),
                PublishTrajectory(active.goal_id, motion, switch)]

    def _finish(self, outcome: str, reason: str | None, wall: float) -> list[Action]:
        """End the active motion with ``outcome``; start the next queued goal."""
        active, m = self.active, self.measured
        if active is None:
            return self._start_next(wall)
        self.active = None
        self.streams.note_end(active, aborted=outcome == 'aborted')
        end = m.stamp_ns if m is not None else None
        position_error = velocity_error = position = velocity = None
        if m is not None:
            position_error, velocity_error = self._errors(m.position, m.velocity,
                                                          active.target)
            position = list(from_paper(m.position, self.convention))
            velocity = list(from_paper(m.velocity, self.convention))
        level = 'info' if outcome == 'succeeded' else 'error'
        text = f'goal {short_id(active.goal_id)} {outcome}' + (f': {reason}' if reason else '')
        actions: list[Action] = [Log(level, text), PublishResult(ResultRecord(
            goal_id=active.goal_id, outcome=outcome, reason=reason,
            joint2_angle=self.convention, final_position_error=position_error,
            final_velocity_error=velocity_error,
            duration=(end - active.first_start_ns) / NS if end is not None else None,
            planned_T=active.planned_T, corrections=active.corrections,
            start_stamp_ns=active.first_start_ns, end_stamp_ns=end,
            position=position, velocity=velocity))]
        return actions + self._start_next(wall)

    def _start_next(self, wall: float) -> list[Action]:
        actions: list[Action] = []
        while self.queue and self.active is None:
            goal_id, target, joint_target = self.queue.popleft()
            problem = self.state_problem(wall)
            if problem:
                actions += [Log('error', f'queued goal {short_id(goal_id)} dropped: {problem}'),
                            self._result(goal_id, 'aborted', f'dropped: {problem}')]
                continue
            # planned again from the measured state, within the arm's accuracy of
            # the previous target that the verdict was computed from
            record, motion, stamp = self._plan_from_measured(goal_id, target, wall)
            if motion is None:
                reason = why_not(record)
                actions += [Log('error', f'queued goal {short_id(goal_id)} cannot be executed: '
                                         f'{reason}'),
                            self._result(goal_id, 'aborted', reason)]
                continue
            start = stamp or self.arm_now(wall)
            self.active = Active(goal_id, target, motion, start, bool(stamp), start, motion.T,
                                 joint_target=joint_target, sent_ns=start)
            actions.append(PublishTrajectory(goal_id, motion, stamp))
        return actions

    def _drop_queue(self, reason: str) -> list[Action]:
        actions: list[Action] = []
        while self.queue:
            goal_id = self.queue.popleft()[0]
            actions += [Log('warning', f'queued goal {short_id(goal_id)} dropped: {reason}'),
                        self._result(goal_id, 'aborted', f'dropped: {reason}')]
        return actions

    def _abandon(self, reason: str) -> list[Action]:
        """Give up the motion in progress and the queue (their verdicts are out)."""
        actions = self._drop_queue(reason)
        if self.active is not None:
            active = self.active
            self.active = None
            self.streams.note_end(active, aborted=True)
            actions += [Log('error', f'goal {short_id(active.goal_id)} abandoned: {reason}'),
                        PublishResult(ResultRecord(
                            goal_id=active.goal_id, outcome='aborted', reason=reason,
                            joint2_angle=self.convention, planned_T=active.planned_T,
                            corrections=active.corrections,
                            start_stamp_ns=active.first_start_ns))]
        return actions

    # -- records ----------------------------------------------------------------

    def _error(self, goal_id: str, error: str, start: Pair | None = None,
               target: Pair | None = None) -> VerdictRecord:
        return error_verdict(goal_id, error, self.convention, start=start, target=target)

    def _reject(self, goal_id: str, error: str, target: Pair | None = None) -> list[Action]:
        return verdict_actions(self._error(goal_id, error, target=target)) + [
            self._result(goal_id, 'rejected', error)]

    def _result(self, goal_id: str, outcome: str, reason: str | None) -> PublishResult:
        return result_action(goal_id, outcome, reason, self.convention)

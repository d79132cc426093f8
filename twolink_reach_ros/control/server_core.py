"""
The reach_server's decisions, without ROS: goals in, verdicts, trajectories and results out.

:class:`ServerCore` keeps what the server knows of the arm (the latest
measured state and the arm's clock) and of its motions (the one being
executed, the queue), and turns every event into a list of actions that the
node carries out: publish a verdict, publish a trajectory, publish a result,
log a line. The node only translates messages and parameters.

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
  end plus ``goal_time_tolerance`` it is aborted. The simulator's status is
  only a hint (its "moving" stamp is the exact start, its "done" state a
  fresh measurement); a foreign arm needs none of it.
- Stale or restarted joint states abandon the motion and the queue.
- A streamed target (``twolink/target``; the frame id names the stream,
  ``target-N`` when empty) replaces the stream's last one: it is planned
  from the exact state of the running plan at t_s = now + ``preempt_lead``
  (from the measured state when the arm is idle) to the target at rest, and
  sent stamped t_s, at most once per ``target_period`` (targets that come
  faster wait, and only the latest is planned; one equal to the last planned
  is ignored). Its first target starts the stream: one verdict, and the
  running motion is preempted (on_busy ``reject`` refuses a stream while the
  arm moves). A refused target gets a verdict with the reason (not again for
  the same reason in a row) and the stream goes on; a stream whose first
  target is refused does not start (verdict and ``rejected`` result). The
  stream gets one result: ``succeeded`` when the arm rests within
  ``goal_tolerance`` of its last target after the last plan's end, as a goal
  does, ``preempted`` when a goal, a stop or another stream replaces it,
  ``aborted`` as a goal would be. A stream replaced by a goal or a stop
  stays closed while that motion runs, an aborted one until its last
  trajectory has ended and the arm is at rest: its targets are ignored (one
  verdict says so). After its result, a
  target of the same stream within
  ``goal_tolerance`` of the last one (a held target) is ignored; another one
  starts the stream again, with a new verdict and result.
"""

from collections import deque
from dataclasses import dataclass, field
import time

from twolink_reach_ros.control.goals import error_record, goal_target, GoalError, short_id
from twolink_reach_ros.core.conventions import from_paper, to_paper
from twolink_reach_ros.core.planner import plan_goal, plan_stop_answer
from twolink_reach_ros.core.records import ResultRecord, VerdictRecord
from twolink_reach_ros.core.relay import TargetError
from twolink_reach_ros.core.sampling import duration_problem
from twolink_reach_ros.core.units import NS

#: Wall seconds after our own long callback in which the timer lets the joint states
#: queued meanwhile be taken before it calls the arm silent.
LISTEN_GRACE = 0.25


@dataclass(frozen=True)
class PublishVerdict:
    record: VerdictRecord


@dataclass(frozen=True)
class PublishTrajectory:
    """A trajectory to send: ``motion`` (paper's phi, from its start) stamped ``stamp_ns``."""

    goal_id: str
    motion: object
    stamp_ns: int           # 0: starts on receipt


@dataclass(frozen=True)
class PublishResult:
    record: ResultRecord


@dataclass(frozen=True)
class Log:
    level: str              # 'info', 'warning' or 'error'
    text: str


@dataclass
class _Measurement:
    position: tuple         # paper's phi (rad)
    velocity: tuple         # rad/s
    stamp_ns: int           # the arm's clock
    wall: float             # when it arrived (s, monotonic)
    joint_position: tuple   # as measured, in the message convention
    joint_velocity: tuple


@dataclass
class _Active:
    goal_id: str
    target: tuple           # paper's phi
    motion: object
    start_ns: int           # the arm's clock; estimated until ``start_known``
    start_known: bool
    first_start_ns: int
    planned_T: float
    corrections: int = 0
    kind: str = 'goal'      # or 'stop' or 'stream'
    joint_target: object = None     # the target as given, in the message convention
    stream: object = None           # a _Stream when kind is 'stream'


@dataclass
class _Stream:
    """What the server knows of a live stream of targets, besides its motion."""

    anonymous: bool                 # its id was made up (target-N)
    sent_wall: float                # when its latest trajectory was planned (s, monotonic)
    pending: object = None          # (target phi, joint target) waiting for target_period
    refusal: object = None          # the reason of the latest refused target, in a row
    plan_seconds: list = field(default_factory=list)   # wall time of each plan (s)


@dataclass
class _Ended:
    """The last stream that got its result: what its later targets are compared with."""

    stream_id: str
    anonymous: bool
    joint_target: list              # its last planned target, message convention
    replaced_by: object = None      # the goal or stop that replaced it, or None
    aborted: bool = False           # it ended aborted (the arm may still move)
    end_ns: int = 0                 # when its last trajectory ends (arm's clock)
    told: bool = False              # a verdict said that its targets are ignored


def _why_not(record):
    """Return why a planned goal gets no trajectory."""
    return record.error or 'outside R(M*) and outside_domain is reject: verdict only'


def _verdict(record):
    """Return the actions that publish a verdict: a refused goal is logged once, here."""
    if record.error:
        return [Log('warning', f'goal {short_id(record.goal_id)}: {record.error}'),
                PublishVerdict(record)]
    return [PublishVerdict(record)]


class ServerCore:
    """The state and the decisions of one reach_server (see the module docstring)."""

    def __init__(self, settings):
        self.settings = settings
        self.measured = None
        self.last_joint_stamp = None
        self.active = None
        self.queue = deque()        # (goal_id, target phi) in queue mode
        self.goal_count = 0
        self.stop_count = 0
        self.deaf_until = None      # wall end of our last long callback (a plan)
        self.stream_count = 0       # anonymous streams started (target-N)
        self.ended = None           # the last stream that got its result (_Ended)
        self.refused_start = None   # (stream id, reason) of the last refused first target

    # -- settings -----------------------------------------------------------

    def configure(self, settings):
        """Take new validated settings (after an accepted parameter change)."""
        self.settings = settings

    @property
    def convention(self):
        return self.settings.joint2_angle

    @property
    def planning_arm(self):
        """Return the arm the planner uses: the torque limits reduced by ``torque_margin``."""
        arm = self.settings.arm
        margin = getattr(self.settings, 'torque_margin', 0.0)
        if not margin:
            return arm
        return arm.replace(max_torque1=arm.max_torque1 * (1.0 - margin),
                           max_torque2=arm.max_torque2 * (1.0 - margin))

    # -- time ---------------------------------------------------------------

    def arm_now(self, wall):
        """Return the arm's clock now (ns): the latest stamp plus the wall time since."""
        m = self.measured
        return m.stamp_ns + int(round((wall - m.wall) * NS))

    def busy_until(self, wall):
        """
        Note that a long callback (a goal's plan, a stop) ended at ``wall``.

        Joint states that came while we were planning wait in our queue: for
        ``LISTEN_GRACE`` after it the timer does not take their absence for a
        silent arm (a new goal still needs a fresh state).
        """
        self.deaf_until = wall

    def state_problem(self, wall):
        """Return why the arm's state is unknown now, or '' when it is fresh."""
        if self.measured is None:
            return 'no joint state received yet'
        age = wall - self.measured.wall
        if age > self.settings.joint_state_timeout:
            return f'the latest joint state is stale ({age:.2f} s old)'
        return ''

    # -- inputs -------------------------------------------------------------

    def on_joint_state(self, names, positions, velocities, stamp_ns, wall):
        """Take a joint state (message convention); return the actions."""
        actions = []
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
            return actions + [Log('warning', f'ignoring joint state: {error}')]
        if self.measured is not None and stamp_ns < self.measured.stamp_ns:
            return actions      # older than the simulator's "done" state: already known
        self.measured = _Measurement(to_paper(position, self.convention),
                                     to_paper(velocity, self.convention), stamp_ns, wall,
                                     position, velocity)
        return actions + self._check_active(wall)

    def on_status(self, status, wall):
        """Take a status hint of the simulator (a StatusRecord); return the actions."""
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
            if self.measured is None or status.stamp_ns >= self.measured.stamp_ns:
                convention = status.joint2_angle or self.convention
                position = to_paper(status.position, convention)
                velocity = to_paper(status.velocity, convention)
                self.measured = _Measurement(position, velocity, int(status.stamp_ns), wall,
                                             from_paper(position, self.convention),
                                             from_paper(velocity, self.convention))
            return self._check_active(wall)
        return []

    def on_timer(self, wall):
        """Check stale joint states and motions past their time; return the actions."""
        if self.active is None and not self.queue:
            return []
        listening = self.deaf_until is None or wall - self.deaf_until >= LISTEN_GRACE
        problem = self.state_problem(wall) if listening else ''
        if problem:
            return self._abandon(problem)
        return self._flush_stream(wall) + self._check_active(wall)

    def on_goal(self, frame_id, names, positions, wall):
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
        busy = self.active is not None or self.queue
        if not busy:
            record, motion, stamp = self._plan_from_measured(goal_id, target, wall,
                                                             **joint_target)
            actions = _verdict(record)
            if motion is None:
                return actions + [self._result(goal_id, 'rejected', _why_not(record))]
            start = stamp or self.arm_now(wall)
            self.active = _Active(goal_id, target, motion, start, bool(stamp), start,
                                  motion.T, joint_target=list(target_q))
            return actions + [PublishTrajectory(goal_id, motion, stamp)]
        mode = self.settings.on_busy
        if mode == 'reject':
            return self._reject(goal_id, 'the arm is moving (on_busy: reject)', target=target)
        if mode == 'queue':
            previous = self.queue[-1] if self.queue else (
                self.active.goal_id, self.active.target, self.active.joint_target)
            record, motion = self._plan(goal_id, previous[1], (0.0, 0.0), target,
                                        **joint_target)
            if record.accepted and previous[2] is not None:
                record = record.replace(start=list(previous[2]))
            actions = _verdict(record)
            if motion is None:
                return actions + [self._result(goal_id, 'rejected', _why_not(record))]
            self.queue.append((goal_id, target, list(target_q)))
            return actions
        return self._preempt(goal_id, target, wall, joint_target)

    def on_stop(self, wall):
        """
        Stop the arm in minimum time from its state at now + preempt_lead.

        Returns (success, message, actions). The running goal ends preempted,
        the queue is dropped (each goal aborted, with a log line).
        """
        problem = self.state_problem(wall)
        if problem:
            return False, f'cannot stop: {problem}', []
        actions = self._drop_queue('a stop was requested')
        switch, position, velocity = self._switch_state(wall)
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
            actions += self._end_preempted(switch, position, velocity, stop_id)
        motion = stop.motion
        self.active = _Active(stop_id, motion.end, motion, switch, True, switch, motion.T,
                              kind='stop')
        actions.append(PublishTrajectory(stop_id, motion, switch))
        q = from_paper(motion.end, self.convention)
        end = (switch + int(round(motion.T * NS))) / NS
        message = (f'{stop_id}: stopping at [{q[0]:.6g}, {q[1]:.6g}] rad at t = {end:.6f} s '
                   f"(the arm's clock), {motion.T:.6g} s after the switch at "
                   f'{switch / NS:.6f} s')
        actions.append(Log('info', f'stop: {message}'))
        return True, message, actions

    # -- streamed targets ------------------------------------------------------

    @property
    def live_stream(self):
        """Return the active motion when it is a stream's, else None."""
        active = self.active
        return active if active is not None and active.kind == 'stream' else None

    @property
    def stream_pending(self):
        """Tell whether a target of the live stream waits for target_period."""
        live = self.live_stream
        return live is not None and live.stream.pending is not None

    def on_target(self, frame_id, names, positions, wall):
        """Take a streamed target (twolink/target); return the actions (see the docstring)."""
        live = self.live_stream
        anonymous = not frame_id
        if anonymous:
            if live is not None and live.stream.anonymous:
                stream_id = live.goal_id
            elif self.ended is not None and self.ended.anonymous:
                stream_id = self.ended.stream_id
            else:
                stream_id = f'target-{self.stream_count + 1}'
        else:
            stream_id = frame_id
        ongoing = live is not None and live.goal_id == stream_id
        try:
            target_q = goal_target(names, positions, self.settings.joint_names)
        except GoalError as error:
            return self._refuse_target(stream_id, str(error), ongoing)
        target = to_paper(target_q, self.convention)
        if ongoing:
            stream = live.stream
            latest = stream.pending[0] if stream.pending is not None else live.target
            if target == latest:
                return []
            stream.pending = (target, list(target_q))
            return self._flush_stream(wall)
        ended = self.ended
        if ended is not None and ended.stream_id == stream_id:
            why = None
            if ended.replaced_by is not None and (
                    (self.active is not None and self.active.kind != 'stream') or self.queue):
                why = (f'stream {stream_id} was replaced by {ended.replaced_by}: its targets '
                       'are ignored while goals or stops run')
            elif ended.aborted and self.active is None and self.measured is not None and (
                    max(abs(v) for v in self.measured.velocity) > self.settings.rest_velocity
                    or self.arm_now(wall) < ended.end_ns):
                # the arm may still run trajectories of the stream sent before the abort
                why = (f'stream {stream_id} was aborted: its targets are ignored until its '
                       'last trajectory has ended and the arm is at rest')
            if why is not None:
                if ended.told:
                    return []
                ended.told = True
                return self._refuse_target(stream_id, why, None, target)
            tolerance = self.settings.goal_tolerance
            if all(abs(a - b) <= t for a, b, t in zip(target_q, ended.joint_target, tolerance)):
                return []           # held where it ended: nothing to do
            if anonymous:
                stream_id = f'target-{self.stream_count + 1}'
        return self._start_stream(stream_id, anonymous, target, list(target_q), wall)

    def refuse_target(self, frame_id, reason):
        """Refuse a target that could not be taken (an internal error); return the actions."""
        live = self.live_stream
        stream_id = frame_id or (live.goal_id if live is not None and live.stream.anonymous
                                 else f'target-{self.stream_count + 1}')
        ongoing = live is not None and live.goal_id == stream_id
        return self._refuse_target(stream_id, reason, ongoing)

    def on_stream_timer(self, wall):
        """Plan the live stream's waiting target once target_period has passed."""
        return self._flush_stream(wall)

    def _start_stream(self, stream_id, anonymous, target, target_q, wall):
        problem = self.state_problem(wall)
        if problem:
            return self._refuse_target(stream_id, problem, False, target)
        active = self.active
        if active is not None and self.settings.on_busy == 'reject':
            return self._refuse_target(stream_id, 'the arm is moving (on_busy: reject)', False,
                                       target)
        switch, position, velocity = self._switch_state(wall)
        fields = {'stream': True, 'target': target_q, 'start_stamp_ns': switch,
                  'preempts': active.goal_id if active is not None else None}
        m = self.measured
        at_rest = active is None and max(abs(v) for v in m.velocity) <= \
            self.settings.rest_velocity
        if at_rest:             # from rest, where it is, stamped t_s like every target
            position, velocity = m.position, (0.0, 0.0)
        started = time.perf_counter()
        record, motion = self._plan(stream_id, position, velocity, target, **fields)
        seconds = time.perf_counter() - started
        if at_rest and record.accepted:
            record = record.replace(start=list(m.joint_position), start_velocity=[0.0, 0.0])
        if motion is None:
            reason = _why_not(record)
            if self.refused_start == (stream_id, reason):
                return []
            self.refused_start = (stream_id, reason)
            return _verdict(record) + [self._result(stream_id, 'rejected', reason)]
        actions = [PublishTrajectory(stream_id, motion, switch), PublishVerdict(record)]
        actions += self._drop_queue(f'stream {short_id(stream_id)} preempts it')
        if active is not None:
            actions += self._end_preempted(switch, position, velocity, stream_id,
                                           by_stream=True)
        if anonymous:
            self.stream_count += 1
        self.refused_start = None
        self.active = _Active(stream_id, target, motion, switch, True, switch, motion.T,
                              kind='stream', joint_target=target_q,
                              stream=_Stream(anonymous, wall, plan_seconds=[seconds]))
        actions.append(Log('info', f'stream {short_id(stream_id)} started at '
                                   f'{switch / NS:.6f} s'))
        return actions

    def _flush_stream(self, wall):
        """Plan the live stream's waiting target if target_period has passed since the last."""
        live = self.live_stream
        if live is None:
            return []
        stream = live.stream
        if stream.pending is None or wall < stream.sent_wall + self.settings.target_period:
            return []
        target, target_q = stream.pending
        stream.pending = None
        problem = self.state_problem(wall)
        if problem:
            return self._refuse_target(live.goal_id, problem, True, target)
        switch, position, velocity = self._switch_state(wall)
        started = time.perf_counter()
        answer, motion, error = self._plan_answer(position, velocity, target)
        seconds = time.perf_counter() - started
        if motion is None:
            if error is None:
                error = _why_not(answer.record(self.convention))
            return self._refuse_target(live.goal_id, error, True, target, start=position)
        stream.plan_seconds.append(seconds)
        stream.sent_wall = wall
        live.motion, live.start_ns, live.start_known = motion, switch, True
        live.target, live.joint_target = target, target_q
        live.planned_T = (switch - live.first_start_ns) / NS + motion.T
        actions = [PublishTrajectory(live.goal_id, motion, switch)]
        if stream.refusal is not None:      # accepted again after refusals: say so
            stream.refusal = None
            actions.append(PublishVerdict(answer.record(
                self.convention, goal_id=live.goal_id, trajectory=True, stream=True,
                target=target_q, start_stamp_ns=switch)))
        return actions

    def _refuse_target(self, stream_id, reason, ongoing, target=None, start=None):
        """
        Refuse one target: a verdict with the reason (not twice in a row).

        A target of the live stream (``ongoing`` true) leaves the stream
        going on; a first target (``ongoing`` false) gets a ``rejected``
        result too (the stream does not start); ``ongoing`` None: a verdict
        only, the caller decides when.
        """
        actions = []
        if ongoing:
            live = self.live_stream
            if live.stream.refusal == reason:
                return []
            live.stream.refusal = reason
        elif ongoing is not None:
            if self.refused_start == (stream_id, reason):
                return []
            self.refused_start = (stream_id, reason)
            actions = [self._result(stream_id, 'rejected', reason)]
        record = self._error(stream_id, reason, start=start, target=target).replace(stream=True)
        return [Log('warning', f'target of stream {short_id(stream_id)}: {reason}'),
                PublishVerdict(record)] + actions

    def _stream_ended(self, active, replaced_by=None, aborted=False):
        """Note the end (the result) of a stream: its later targets are compared with it."""
        if active.kind == 'stream':
            end = active.start_ns + int(round(active.motion.T * NS))
            self.ended = _Ended(active.goal_id, active.stream.anonymous,
                                list(active.joint_target), replaced_by, aborted, end)

    # -- planning -------------------------------------------------------------

    def _plan(self, goal_id, start, velocity, goal, **fields):
        """Plan one goal to ``goal`` (phi); return (verdict record, Motion or None)."""
        answer, motion, error = self._plan_answer(start, velocity, goal)
        if answer is None:
            return self._error(goal_id, error, start, goal), None
        record = answer.record(self.convention, goal_id=goal_id,
                               trajectory=answer.executed is not None, **fields)
        if error is not None:
            record = record.replace(accepted=False, trajectory=False, error=error)
        return record, motion

    def _plan_answer(self, start, velocity, goal):
        """
        Plan to ``goal`` (phi) from a state; return (GoalPlan, Motion, error).

        The Motion is the one to execute, or None: then ``error`` says why
        (a planning error, when the GoalPlan is None too, or too many
        points), or is None when the plan is a verdict only (outside_domain).
        """
        s = self.settings
        try:
            answer = plan_goal(self.planning_arm, start, goal,
                               outside_domain=s.outside_domain, start_velocity=velocity)
        except TargetError as error:
            return None, None, str(error)
        motion = answer.executed
        if motion is None:
            return answer, None, None
        problem = self._unsendable(motion)
        if problem:
            return answer, None, problem
        return answer, motion, None

    def _unsendable(self, motion):
        """Return why ``motion`` cannot be sent as a trajectory, or ''."""
        s = self.settings
        points = (motion.T / s.sample_period if s.sample_period > 0.0 else 0.0) + \
            len(motion.times)
        if points > s.max_trajectory_points:
            return (f'the motion takes {motion.T:.6g} s: {points:.3g} trajectory points at '
                    f'sample_period {s.sample_period:g} s exceed max_trajectory_points '
                    f'{s.max_trajectory_points}')
        return duration_problem(motion.T)

    def _plan_from_measured(self, goal_id, goal, wall, **fields):
        """
        Plan from the measured state; return (record, Motion or None, start stamp).

        At rest (every joint slower than rest_velocity) the plan starts on
        receipt (stamp 0) from the measured position. A moving arm with no
        plan of ours (a drifting or abandoned motion) is extrapolated at
        constant velocity to t_s = now + preempt_lead, and the plan is
        stamped t_s, so that it starts where the arm will be.
        """
        m = self.measured
        if max(abs(v) for v in m.velocity) <= self.settings.rest_velocity:
            record, motion = self._plan(goal_id, m.position, (0.0, 0.0), goal, **fields)
            if record.accepted:
                record = record.replace(start=list(m.joint_position), start_velocity=[0.0, 0.0])
            return record, motion, 0
        switch, position, velocity = self._switch_state(wall)
        record, motion = self._plan(goal_id, position, velocity, goal, start_stamp_ns=switch,
                                    **fields)
        return record, motion, switch

    def _switch_state(self, wall):
        """Return the switch instant t_s (ns) and the arm's state then (paper's phi)."""
        now = self.arm_now(wall)
        lead = int(round(self.settings.preempt_lead * NS))
        active = self.active
        if active is None:
            # no plan of ours: the measured state, at constant velocity to t_s
            m = self.measured
            switch = now + lead
            dt = (switch - m.stamp_ns) / NS
            position = tuple(p + v * dt for p, v in zip(m.position, m.velocity))
            return switch, position, m.velocity
        switch = max(now + lead, active.start_ns)
        position, velocity, _ = active.motion.state((switch - active.start_ns) / NS)
        return switch, position, velocity

    def _preempt(self, goal_id, target, wall, fields):
        actions = self._drop_queue(f'goal {short_id(goal_id)} preempts it')
        if self.active is None:         # only a queue was left
            return actions + self.on_goal(goal_id, self.settings.joint_names,
                                          from_paper(target, self.convention), wall)
        switch, position, velocity = self._switch_state(wall)
        record, motion = self._plan(goal_id, position, velocity, target,
                                    preempts=self.active.goal_id, start_stamp_ns=switch,
                                    **fields)
        if motion is None:
            return actions + _verdict(record) + [
                self._result(goal_id, 'rejected', _why_not(record))]
        # the trajectory first: it has to arrive before t_s, the verdict does not
        actions = [PublishTrajectory(goal_id, motion, switch)] + _verdict(record) + actions
        actions += self._end_preempted(switch, position, velocity, goal_id)
        self.active = _Active(goal_id, target, motion, switch, True, switch, motion.T,
                              joint_target=fields.get('target'))
        return actions

    def _end_preempted(self, switch, position, velocity, by, by_stream=False):
        active = self.active
        self.active = None
        self._stream_ended(active, None if by_stream else by)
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

    def _errors(self, position, velocity, target):
        """Per-joint |position - target| and |velocity| in the message convention."""
        q = from_paper(position, self.convention)
        qt = from_paper(target, self.convention)
        w = from_paper(velocity, self.convention)
        return [abs(a - b) for a, b in zip(q, qt)], [abs(v) for v in w]

    def _check_active(self, wall):
        active, m, s = self.active, self.measured, self.settings
        if active is None or m is None:
            return []
        if active.stream is not None and active.stream.pending is not None:
            return []               # a newer target is about to be planned
        end = active.start_ns + int(round(active.motion.T * NS))
        deadline = end + int(round(s.goal_time_tolerance * NS))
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
            return self._stop_again(wall) if active.kind == 'stop' else self._correct(wall)
        if m.stamp_ns > deadline:
            if at_rest:
                reason = (f'at rest {max(position_error):.3g} rad from the target, beyond '
                          'goal_tolerance')
            else:
                reason = ('not at rest by the end of the motion plus goal_time_tolerance '
                          f'({s.goal_time_tolerance:g} s)')
            return self._finish('aborted', reason, wall)
        return []

    def _correct(self, wall):
        active, m = self.active, self.measured
        self.active = None              # planned like an idle arm: from the measured state
        record, motion, stamp = self._plan_from_measured(active.goal_id, active.target, wall)
        self.active = active
        if motion is None:
            return self._finish('aborted', f'the correction cannot be planned: {record.error}',
                                wall)
        active.corrections += 1
        active.motion = motion
        active.start_ns = stamp or self.arm_now(wall)
        active.start_known = bool(stamp)
        error = self._errors(m.position, m.velocity, active.target)[0]
        return [Log('info', f'goal {short_id(active.goal_id)}: correction {active.corrections} '
                            f'from {max(error):.3g} rad off the target'),
                PublishTrajectory(active.goal_id, motion, stamp)]

    def _stop_again(self, wall):
        """Brake once more in minimum time from the measured state (a stop's correction)."""
        active = self.active
        self.active = None              # the measured state, extrapolated to t_s
        switch, position, velocity = self._switch_state(wall)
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

    def _finish(self, outcome, reason, wall):
        """End the active motion with ``outcome``; start the next queued goal."""
        active, m = self.active, self.measured
        self.active = None
        self._stream_ended(active, aborted=outcome == 'aborted')
        end = m.stamp_ns if m is not None else None
        position_error = velocity_error = position = velocity = None
        if m is not None:
            position_error, velocity_error = self._errors(m.position, m.velocity,
                                                          active.target)
            position = list(from_paper(m.position, self.convention))
            velocity = list(from_paper(m.velocity, self.convention))
        level = 'info' if outcome == 'succeeded' else 'error'
        text = f'goal {short_id(active.goal_id)} {outcome}' + (f': {reason}' if reason else '')
        actions = [Log(level, text), PublishResult(ResultRecord(
            goal_id=active.goal_id, outcome=outcome, reason=reason,
            joint2_angle=self.convention, final_position_error=position_error,
            final_velocity_error=velocity_error,
            duration=(end - active.first_start_ns) / NS if end is not None else None,
            planned_T=active.planned_T, corrections=active.corrections,
            start_stamp_ns=active.first_start_ns, end_stamp_ns=end,
            position=position, velocity=velocity))]
        return actions + self._start_next(wall)

    def _start_next(self, wall):
        actions = []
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
                actions += [Log('error', f'queued goal {short_id(goal_id)} cannot be executed: '
                                         f'{record.error}'),
                            self._result(goal_id, 'aborted', record.error)]
                continue
            start = stamp or self.arm_now(wall)
            self.active = _Active(goal_id, target, motion, start, bool(stamp), start, motion.T,
                                  joint_target=joint_target)
            actions.append(PublishTrajectory(goal_id, motion, stamp))
        return actions

    def _drop_queue(self, reason):
        actions = []
        while self.queue:
            goal_id = self.queue.popleft()[0]
            actions += [Log('warning', f'queued goal {short_id(goal_id)} dropped: {reason}'),
                        self._result(goal_id, 'aborted', f'dropped: {reason}')]
        return actions

    def _abandon(self, reason):
        """Give up the motion in progress and the queue (their verdicts are out)."""
        actions = self._drop_queue(reason)
        if self.active is not None:
            active = self.active
            self.active = None
            self._stream_ended(active, aborted=True)
            actions += [Log('error', f'goal {short_id(active.goal_id)} abandoned: {reason}'),
                        PublishResult(ResultRecord(
                            goal_id=active.goal_id, outcome='aborted', reason=reason,
                            joint2_angle=self.convention, planned_T=active.planned_T,
                            corrections=active.corrections,
                            start_stamp_ns=active.first_start_ns))]
        return actions

    # -- records ----------------------------------------------------------------

    def _error(self, goal_id, error, start=None, target=None):
        def convert(values):
            return None if values is None else list(from_paper(values, self.convention))
        return error_record(goal_id, error, start=convert(start), target=convert(target),
                            convention=self.convention)

    def _reject(self, goal_id, error, target=None):
        return _verdict(self._error(goal_id, error, target=target)) + [
            self._result(goal_id, 'rejected', error)]

    def _result(self, goal_id, outcome, reason):
        return PublishResult(ResultRecord(goal_id=goal_id, outcome=outcome, reason=reason,
                                          joint2_angle=self.convention))

"""
simulator: the arm, driven by trajectories as joint_trajectory_controller drives a real one.

Subscribes ``twolink/trajectory`` (trajectory_msgs/JointTrajectory);
publishes ``joint_states`` at ``publish_rate`` (in simulated time), ``clock``
(simulated time), ``twolink/status`` (JSON StatusRecord: moving, done,
preempted, aborted; an optional hint for the server) and ``robot_description``
(the URDF, std_msgs/String, transient local). All names are relative.
Every decision (validation, replacement, integration, control) is in the pure
:class:`sim_core.SimulatorCore`; this node keeps the clock. ``real_time_factor``
scales simulated against wall time while a trajectory runs; 0 runs it as fast
as possible. Otherwise the simulated time follows wall time and the state is
published from a timer (no busy loop).
"""

import time
from typing import Any, Sequence

from rclpy.qos import DurabilityPolicy, QoSProfile, ReliabilityPolicy
from rclpy.timer import Timer
from rosgraph_msgs.msg import Clock
from sensor_msgs.msg import JointState
from std_msgs.msg import String
from trajectory_msgs.msg import JointTrajectory

from twolink_reach_ros.control import node_parameters
from twolink_reach_ros.control.sim_core import ReceivedTrajectory, SimulatorCore, TrajectoryError
from twolink_reach_ros.core.conventions import from_paper
from twolink_reach_ros.core.records import StatusRecord
from twolink_reach_ros.core.units import NS
from twolink_reach_ros.ros import ros_common
from twolink_reach_ros.viz.urdf import urdf_text

#: In real time, the most steps one late timer tick may catch up with.
MAX_CATCH_UP_STEPS = 100
#: In fast mode (real_time_factor 0), wall seconds of stepping per 1 ms timer tick:
#: the rest of the time is left to the executor and to the other processes.
FAST_TICK_BUDGET = 0.002
#: The URDF topic: transient local, so that late subscribers get it.
DESCRIPTION_QOS = QoSProfile(depth=1, reliability=ReliabilityPolicy.RELIABLE,
                             durability=DurabilityPolicy.TRANSIENT_LOCAL)


class Simulator(ros_common.TableNode):
    """Integrate the arm under the trajectories it receives; publish its state and clock."""

    TABLE = node_parameters.SIMULATOR

    def __init__(self) -> None:
        super().__init__()
        self.timer: Timer | None = None
        settings = self.settings
        self.core = SimulatorCore(settings)
        self.published_in_motion = 0    # joint states stamped within the motion
        # [start, end or None] of the motion (ns)
        self.window: list[int | None] | None = None
        self.last_published_ns: int | None = None
        self.motion_wall_start = time.monotonic()
        self.owed = 0.0                 # simulated ns not yet stepped (real-time mode)
        self.last_wall = time.monotonic()
        self.joint_pub = self.create_publisher(JointState, ros_common.JOINT_STATES_TOPIC,
                                               ros_common.STREAM_QOS)
        self.clock_pub = self.create_publisher(Clock, ros_common.CLOCK_TOPIC,
                                               ros_common.STREAM_QOS)
        self.status_pub = self.create_publisher(String, ros_common.STATUS_TOPIC,
                                                ros_common.EVENT_QOS)
        self.create_publisher(String, 'robot_description', DESCRIPTION_QOS).publish(
            String(data=urdf_text(settings.arm, self.core.plant.model,
                                  tuple(settings.joint_names))))
        self.trajectory_sub = self.create_subscription(
            JointTrajectory, ros_common.TRAJECTORY_TOPIC, self._on_trajectory,
            ros_common.EVENT_QOS)
        self._arm_timer()
        plant = 'exact model (2.1)' if self.core.plant.exact else 'imperfect plant'
        self.get_logger().info(
            f'simulating joints {list(settings.joint_names)} (joint2_angle '
            f'{settings.joint2_angle}) from {list(settings.initial_positions)} at '
            f'{settings.publish_rate:g} Hz, real_time_factor {settings.real_time_factor:g}, '
            f'{plant}, controller {settings.controller}; trajectories from '
            f'{ros_common.resolved(self, ros_common.TRAJECTORY_TOPIC)}, joint states on '
            f'{ros_common.resolved(self, ros_common.JOINT_STATES_TOPIC)}')

    def apply(self, settings: Any, names: Sequence[str]) -> None:
        """Take an accepted parameter change (a new rate: a new timer)."""
        self.core.configure(settings)
        if {'publish_rate', 'real_time_factor'} & set(names):
            self._arm_timer()

    @property
    def period_ns(self) -> int:
        """Return the step of the integration, 1 / publish_rate (ns)."""
        return self.core.sample_period_ns

    def _arm_timer(self) -> None:
        moving_fast = self.core.moving and self.settings.real_time_factor == 0.0
        period = 0.001 if moving_fast else 1.0 / self.settings.publish_rate
        if self.timer is not None:
            if abs(self.timer.timer_period_ns - period * NS) < 1.0:
                return
            self.destroy_timer(self.timer)
        self.timer = self.create_timer(period, self._tick)

    # -- trajectories -----------------------------------------------------------
    def _on_trajectory(self, msg: JointTrajectory) -> None:
        points = [(p.positions, p.velocities, p.accelerations, p.effort,
                   p.time_from_start.sec * NS + p.time_from_start.nanosec)
                  for p in msg.points]
        stamp = msg.header.stamp.sec * NS + msg.header.stamp.nanosec
        goal_id = msg.header.frame_id
        try:
            trajectory = ReceivedTrajectory.from_message(
                goal_id, stamp, msg.joint_names, points, self.settings.joint_names,
                self.settings.joint2_angle)
        except TrajectoryError as error:
            self.get_logger().warning(
                f'trajectory {ros_common.short_id(goal_id)!r} refused: {error}')
            self._publish_statuses([self.core._status(goal_id, 'aborted', reason=str(error))])
            return
        late = self.core.late_count
        statuses = self.core.receive(trajectory, self._arrival_ns())
        if self.core.late_count > late:
            self.get_logger().warning(
                f'trajectory {ros_common.short_id(goal_id)!r} arrived after its stamp '
                f'({self.core.late_count} late so far): JTC would sample it inside the '
                'segment that holds now')
        self._count(statuses)
        self._publish_statuses(statuses)
        self._arm_timer()

    def _arrival_ns(self) -> int:
        """
        Return the simulated time now, between two steps of the integration (ns).

        The integration advances in steps of 1 / publish_rate: now is its
        clock plus the simulated time owed since (at rest it follows wall
        time), at most one step on (SimulatorCore.arrival_ns: a node behind
        wall time has not published those states yet), so that a trajectory
        arriving after its stamp is seen late even before the integration
        gets there, and one stamped zero starts at the first step after it
        came, never at one whose state went out before it (or its goal) was
        sent. While a motion runs fast (real_time_factor 0): the
        integration's clock.
        """
        self._accrue(time.monotonic())
        return self.core.arrival_ns(self.owed)

    def _accrue(self, now: float) -> None:
        """Add the simulated time owed for the wall time since the last call."""
        wall = now - self.last_wall
        self.last_wall = now
        rtf = self.settings.real_time_factor
        if not (self.core.moving and rtf == 0.0):
            self.owed += wall * (rtf if self.core.moving else 1.0) * NS

    def _count(self, statuses: Sequence[StatusRecord]) -> None:
        """Open and close the window of joint states that belong to the motion."""
        for status in statuses:
            if status.state == 'moving':
                # the state of its start instant, published already, is the motion's
                # first unless it ended the motion before (back to back): a recording
                # gives a shared boundary state to the run that ends there
                previous_end = self.window[1] if self.window is not None else None
                self.window = [status.stamp_ns, None]
                self.published_in_motion = int(self.last_published_ns == status.stamp_ns
                                               and previous_end != status.stamp_ns)
                self.motion_wall_start = time.monotonic()
            elif status.state in ('done', 'preempted') and self.window is not None:
                self.window[1] = status.stamp_ns

    def _publish_statuses(self, statuses: Sequence[StatusRecord]) -> None:
        for status in statuses:
            if status.state == 'done':
                status = status.replace(
                    joint_states_published=self.published_in_motion,
                    wall_duration=time.monotonic() - self.motion_wall_start)
                # a "done" carries its errors (SimulatorCore)
                assert status.final_position_error is not None
                assert status.final_velocity_error is not None
                self.get_logger().info(
                    f'goal {ros_common.short_id(status.goal_id)} done: position error '
                    f'{max(status.final_position_error):.2e} rad, velocity error '
                    f'{max(status.final_velocity_error):.2e} rad/s')
            elif status.state == 'aborted':
                self.get_logger().warning(
                    f'trajectory {ros_common.short_id(status.goal_id)} refused: '
                    f'{status.reason}')
            else:
                self.get_logger().info(f'goal {ros_common.short_id(status.goal_id)} '
                                       f'{status.state}'
                                       + (f': {status.reason}' if status.reason else ''))
            ros_common.publish_held(self.status_pub, String(data=status.to_json()),
                                    self.get_logger())

    # -- the clock ---------------------------------------------------------------
    def _step(self) -> None:
        target = self.core.time_ns + self.period_ns
        end = self.core.end_ns
        if end is not None and self.core.time_ns < end < target:
            # the state at the instant of "done" too: the motion's last state is exact
            self._advance(end)
        self._advance(target)

    def _advance(self, to_ns: int) -> None:
        statuses = self.core.advance(to_ns)
        self._count(statuses)
        self._publish_state()
        self._publish_statuses(statuses)

    def _take_trajectories(self) -> None:
        """
        Take the trajectories DDS has delivered before the integration moves on.

        The executor runs a ready timer before a ready subscription: after the
        process was starved for a while (a busy machine), the tick would step
        past the stamp of a trajectory that had arrived in time. JTC's
        subscriber hands a trajectory to its control loop as it arrives.
        """
        sub = self.trajectory_sub
        while True:
            with sub.handle:
                taken = sub.handle.take_message(sub.msg_type, sub.raw)
            if taken is None:
                return
            self._on_trajectory(taken[0])

    def _tick(self) -> None:
        self._take_trajectories()
        now = time.monotonic()
        self._accrue(now)
        rtf = self.settings.real_time_factor
        if self.core.moving and rtf == 0.0:
            deadline = now + FAST_TICK_BUDGET
            while self.core.moving and time.monotonic() < deadline:
                self._step()
            self.owed = 0.0
        else:
            # catch up with wall time in steps of 1 / publish_rate simulated
            # seconds, so that states come at publish_rate even if ticks are late
            for _ in range(MAX_CATCH_UP_STEPS):
                if self.owed < self.period_ns:
                    break
                # (a step of a late tick is a control update of its own, as JTC's: it
                # takes what came meanwhile, before the integration passes its stamp)
                self._take_trajectories()
                self._step()
                self.owed -= self.period_ns
            self.owed = min(self.owed, float(self.period_ns))
        self._arm_timer()

    def _publish_state(self) -> None:
        seconds, nanoseconds = divmod(self.core.time_ns, NS)
        msg = JointState()
        msg.header.stamp.sec = seconds
        msg.header.stamp.nanosec = nanoseconds
        msg.name = list(self.settings.joint_names)
        convention = self.settings.joint2_angle
        msg.position = list(from_paper(self.core.measured_position(), convention))
        msg.velocity = list(from_paper(self.core.state.velocity, convention))
        msg.effort = [float(m) for m in self.core.state.effort]
        self.joint_pub.publish(msg)
        self.last_published_ns = self.core.time_ns
        start, end = self.window if self.window is not None else (None, None)
        if start is not None and start <= self.core.time_ns and (
                end is None or self.core.time_ns <= end):
            self.published_in_motion += 1
        clock = Clock()
        clock.clock = msg.header.stamp
        self.clock_pub.publish(clock)


main = ros_common.main_for(Simulator)

if __name__ == '__main__':
    main()

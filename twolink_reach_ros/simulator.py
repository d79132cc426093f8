"""
simulator: integrates the arm (2.1) under the torques of received trajectories.

Subscribes ``/twolink/trajectory``; publishes ``/joint_states`` at
``publish_rate``, ``/clock`` (simulated time, for ``use_sim_time`` nodes) and
``/twolink/status`` (JSON: goal_id, state "moving"/"done", final errors).
The effort of each trajectory point is held until the next point and clipped
to the torque limits. ``real_time_factor`` scales simulated against wall
time while moving; 0 runs each motion as fast as possible. At rest the
simulated time follows wall time and the state is published at
``publish_rate`` from a timer (no busy loop).
"""

from collections import deque
import time

from rclpy.node import Node
from rosgraph_msgs.msg import Clock
from sensor_msgs.msg import JointState
from std_msgs.msg import String
from trajectory_msgs.msg import JointTrajectory

from twolink_reach_ros import node_parameters, ros_common
from twolink_reach_ros.conventions import from_paper, to_paper
from twolink_reach_ros.dynamics import ArmState, Motion
from twolink_reach_ros.goals import GoalError
from twolink_reach_ros.plant import nominal_inverse_dynamics
from twolink_reach_ros.records import StatusRecord

#: In real time, the most steps one late timer tick may catch up with.
MAX_CATCH_UP_STEPS = 100
#: In fast mode (real_time_factor 0), wall seconds of stepping per 1 ms timer tick:
#: the rest of the time is left to the executor and to the other processes.
FAST_TICK_BUDGET = 0.002


class Simulator(Node):
    NODE_NAME = 'simulator'
    TABLE = node_parameters.SIMULATOR

    def __init__(self):
        super().__init__(self.NODE_NAME)
        self.timer = None
        self.motion = None
        settings = ros_common.bind_parameters(self, self.TABLE, self._apply)
        self._apply(settings, ())
        initial = to_paper(settings.initial_positions, settings.joint2_angle)

        self.state = ArmState(initial)
        self.sim_time = 0.0
        self.published_in_motion = 0    # joint states published since the motion began
        self.owed = 0.0                 # simulated time not yet stepped (real-time mode)
        self.pending = deque()
        self.last_wall = time.monotonic()

        self.joint_pub = self.create_publisher(JointState, ros_common.JOINT_STATES_TOPIC,
                                               ros_common.STREAM_QOS)
        self.clock_pub = self.create_publisher(Clock, ros_common.CLOCK_TOPIC,
                                               ros_common.STREAM_QOS)
        self.status_pub = self.create_publisher(String, ros_common.STATUS_TOPIC,
                                                ros_common.EVENT_QOS)
        self.create_subscription(JointTrajectory, ros_common.TRAJECTORY_TOPIC,
                                 self._on_trajectory, ros_common.EVENT_QOS)
        self._arm_timer()
        self.get_logger().info(
            f'simulating joints {self.joint_names} from {list(initial)} at '
            f'{self.publish_rate:g} Hz, real_time_factor {self.real_time_factor:g}')

    # -- parameters -----------------------------------------------------------
    def _apply(self, settings, names):
        """Take validated settings (at start-up and after an accepted change)."""
        self.settings = settings
        self.parameters = settings.arm
        self.joint_names = list(settings.joint_names)
        self.publish_rate = settings.publish_rate
        self.real_time_factor = settings.real_time_factor
        if self.timer is not None and {'publish_rate', 'real_time_factor'} & set(names):
            self._arm_timer()

    def _arm_timer(self):
        if self.timer is not None:
            self.destroy_timer(self.timer)
        moving_fast = self.motion is not None and self.real_time_factor == 0.0
        period = 0.001 if moving_fast else 1.0 / self.publish_rate
        self.timer = self.create_timer(period, self._tick)

    # -- trajectories -----------------------------------------------------------
    def _on_trajectory(self, msg):
        try:
            motion = self._motion_from(msg)
        except (GoalError, ValueError) as error:
            self.get_logger().error(
                f'trajectory {ros_common.short_id(msg.header.frame_id)!r} refused: {error}')
            return
        self.pending.append(motion)
        if self.motion is None:
            self._start_next()

    def _motion_from(self, msg):
        if not msg.points:
            raise ValueError('no points')
        order = [list(msg.joint_names).index(n) if n in msg.joint_names else None
                 for n in self.joint_names]
        if None in order or len(msg.joint_names) != 2:
            raise GoalError(f'joint_names {list(msg.joint_names)} are not {self.joint_names}')
        convention = self.settings.joint2_angle
        times, efforts = [], []
        for point in msg.points:
            times.append(point.time_from_start.sec + point.time_from_start.nanosec * 1e-9)
            if len(point.effort) == 2:
                efforts.append([point.effort[order[0]], point.effort[order[1]]])
            elif len(point.accelerations) == 2:
                # no efforts: the feed-forward torques of the model's inverse dynamics,
                # exact for the piecewise-constant relay
                acc = to_paper((point.accelerations[order[0]], point.accelerations[order[1]]),
                               convention)
                efforts.append(list(nominal_inverse_dynamics(self.parameters, acc)))
            else:
                efforts.append([0.0, 0.0])
        if any(b <= a for a, b in zip(times, times[1:])):
            raise ValueError('time_from_start is not strictly increasing')
        first, last = msg.points[0].positions, msg.points[-1].positions
        if len(last) != 2 or len(first) != 2:
            raise ValueError('the first and last points need positions of both joints')
        motion = Motion(msg.header.frame_id, times, efforts,
                        to_paper((last[order[0]], last[order[1]]), convention))
        motion.first = to_paper((first[order[0]], first[order[1]]), convention)
        return motion

    def _start_next(self):
        while self.pending:
            motion = self.pending.popleft()
            distance = max(abs(a - b) for a, b in zip(motion.first, self.state.position))
            if distance <= self.settings.trajectory_start_tolerance:
                break
            # a trajectory planned for another state (a replayed recording, say)
            # would be executed open loop from here and end elsewhere
            tolerance = self.settings.trajectory_start_tolerance
            reason = (f'its first point is {distance:.3g} rad from the simulated state '
                      f'(trajectory_start_tolerance {tolerance:g} rad)')
            self.get_logger().warning(
                f'trajectory {ros_common.short_id(motion.goal_id)} refused: {reason}')
            self._publish_status(StatusRecord(goal_id=motion.goal_id, state='aborted',
                                              stamp_ns=self._stamp_ns(), reason=reason))
        else:
            return
        self.motion = motion
        self.published_in_motion = 0
        self.owed = 0.0
        self.motion_wall_start = time.monotonic()
        self._publish_status(StatusRecord(goal_id=self.motion.goal_id, state='moving',
                                          stamp_ns=self._stamp_ns()))
        self.last_wall = time.monotonic()
        self._arm_timer()

    def _finish(self):
        motion = self.motion
        self.motion = None
        convention = self.settings.joint2_angle
        position_error = [abs(x - t) for x, t in zip(from_paper(self.state.position, convention),
                                                     from_paper(motion.target, convention))]
        velocity_error = [abs(v) for v in from_paper(self.state.velocity, convention)]
        self._publish_status(StatusRecord(
            goal_id=motion.goal_id, state='done', stamp_ns=self._stamp_ns(),
            final_position_error=position_error, final_velocity_error=velocity_error,
            joint2_angle=self.settings.joint2_angle,
            position=list(from_paper(self.state.position, self.settings.joint2_angle)),
            velocity=list(from_paper(self.state.velocity, self.settings.joint2_angle)),
            joint_states_published=self.published_in_motion,
            wall_duration=time.monotonic() - self.motion_wall_start))
        self.get_logger().info(
            f'goal {ros_common.short_id(motion.goal_id)} done: position error '
            f'{max(position_error):.2e} rad, velocity error {max(velocity_error):.2e} rad/s')
        self._arm_timer()
        self._start_next()

    # -- the clock ---------------------------------------------------------------
    def _tick(self):
        now = time.monotonic()
        wall = now - self.last_wall
        self.last_wall = now
        if self.motion is None:
            self.sim_time += wall
            self._publish_state()
            return
        if self.real_time_factor == 0.0:
            h = 1.0 / self.publish_rate
            deadline = now + FAST_TICK_BUDGET
            while time.monotonic() < deadline:
                self.sim_time += self.motion.step(self.parameters, self.state, h)
                self._publish_state()
                if self.motion.done:
                    self._finish()
                    return
        else:
            # catch up with wall time in steps of 1 / publish_rate simulated
            # seconds, so that states come at publish_rate even if ticks are late
            self.owed += wall * self.real_time_factor
            h = 1.0 / self.publish_rate
            for _ in range(MAX_CATCH_UP_STEPS):
                if self.owed < h:
                    break
                used = self.motion.step(self.parameters, self.state, h)
                self.owed -= used
                self.sim_time += used
                self._publish_state()
                if self.motion.done:
                    self._finish()
                    return

    def _publish_state(self):
        seconds, stamp_ns = divmod(self._stamp_ns(), 1_000_000_000)
        msg = JointState()
        msg.header.stamp.sec = seconds
        msg.header.stamp.nanosec = stamp_ns
        msg.name = list(self.joint_names)
        convention = self.settings.joint2_angle
        msg.position = list(from_paper(self.state.position, convention))
        msg.velocity = list(from_paper(self.state.velocity, convention))
        msg.effort = list(self.state.effort)
        self.joint_pub.publish(msg)
        self.published_in_motion += 1
        clock = Clock()
        clock.clock = msg.header.stamp
        self.clock_pub.publish(clock)

    def _stamp_ns(self):
        return int(round(self.sim_time * 1e9))

    def _publish_status(self, status):
        self.status_pub.publish(String(data=status.to_json()))


main = ros_common.main_for(Simulator)

if __name__ == '__main__':
    main()

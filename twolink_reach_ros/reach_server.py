"""
reach_server: answers goal configurations with a verdict and a trajectory.

Subscribes ``/twolink/goal`` (sensor_msgs/JointState), ``/joint_states`` and
``/twolink/status``; publishes ``/twolink/verdict`` (std_msgs/String, JSON)
and ``/twolink/trajectory`` (trajectory_msgs/JointTrajectory). Every goal
gets exactly one verdict. Plans start from the arm at rest; a goal that
arrives while the arm moves is queued and planned from the previous target
(``on_busy: queue``) or refused (``on_busy: reject``). A target in R(M*) gets
the paper's relay trajectory; one outside it the velocity-limited
time-optimal trajectory (``outside_domain: velocity_limited``) or only its
verdict (``outside_domain: reject``). All the planning is in the pure core
(:mod:`goals`, :mod:`planner`, :mod:`sampling`); this node keeps the state of
the arm and of the motions and translates messages.
"""

from collections import deque
import time

from builtin_interfaces.msg import Duration
from rclpy.node import Node
from sensor_msgs.msg import JointState
from std_msgs.msg import String
from trajectory_msgs.msg import JointTrajectory, JointTrajectoryPoint

from twolink_reach_ros import node_parameters, ros_common
from twolink_reach_ros.goals import (error_record, goal_target, GoalError, limit_points,
                                     plan_record)
from twolink_reach_ros.records import StatusRecord
from twolink_reach_ros.sampling import trajectory_points


class ReachServer(Node):
    NODE_NAME = 'reach_server'
    TABLE = node_parameters.SERVER

    def __init__(self):
        super().__init__(self.NODE_NAME)
        self._apply(ros_common.bind_parameters(self, self.TABLE, self._apply), ())

        self.joint_position = None      # latest measured state, joint_names order
        self.joint_velocity = None
        self.joint_state_time = None    # time.monotonic() of its arrival
        self.done_stamp = None          # simulated time of the last "done" status [ns]
        self.done_time = 0.0            # time.monotonic() of its arrival
        self.last_stamp = -1            # stamp of the latest joint state [ns]
        self.motion = None              # (goal_id, target, deadline) being executed
        self.queue = deque()            # (goal_id, target) waiting for the arm
        self.goal_count = 0

        self.verdict_pub = self.create_publisher(String, ros_common.VERDICT_TOPIC,
                                                 ros_common.EVENT_QOS)
        self.trajectory_pub = self.create_publisher(
            JointTrajectory, ros_common.TRAJECTORY_TOPIC, ros_common.EVENT_QOS)
        self.create_subscription(JointState, ros_common.GOAL_TOPIC, self._on_goal,
                                 ros_common.EVENT_QOS)
        self.create_subscription(JointState, ros_common.JOINT_STATES_TOPIC,
                                 self._on_joint_state, ros_common.STREAM_QOS)
        self.create_subscription(String, ros_common.STATUS_TOPIC, self._on_status,
                                 ros_common.EVENT_QOS)
        self.create_timer(0.1, self._watchdog)
        self.get_logger().info(
            f'serving goals on {ros_common.resolved(self, ros_common.GOAL_TOPIC)} for joints '
            f'{self.joint_names} (on_busy={self.on_busy}); verdicts on '
            f'{ros_common.resolved(self, ros_common.VERDICT_TOPIC)}, trajectories on '
            f'{ros_common.resolved(self, ros_common.TRAJECTORY_TOPIC)}, joint states from '
            f'{ros_common.resolved(self, ros_common.JOINT_STATES_TOPIC)}')

    # -- parameters -----------------------------------------------------------
    def _apply(self, settings, names):
        """Take validated settings (at start-up and after an accepted change)."""
        self.settings = settings
        self.parameters = settings.arm
        self.joint_names = list(settings.joint_names)
        self.sample_period = settings.sample_period
        self.on_busy = settings.on_busy
        self.outside_domain = settings.outside_domain
        self.rest_velocity = settings.rest_velocity
        self.state_timeout = settings.joint_state_timeout
        self.max_points = settings.max_trajectory_points
        self.motion_timeout = settings.motion_timeout

    # -- inputs ---------------------------------------------------------------
    def _on_joint_state(self, msg):
        stamp = msg.header.stamp.sec * 1_000_000_000 + msg.header.stamp.nanosec
        now = time.monotonic()
        if (self.done_stamp is not None and stamp < self.done_stamp
                and now - self.done_time < 1.0 and stamp > self.last_stamp):
            # published before the motion ended but delivered after its "done"
            # (a fast simulator publishes in bursts): older than the done state
            self.last_stamp = stamp
            return
        if stamp < self.last_stamp:
            # simulated time went backwards: a new simulator (or a restart)
            self._abandon('the joint states restarted (simulator restarted?)')
        self.last_stamp = stamp
        try:
            position = goal_target(msg.name, msg.position, self.joint_names)
            velocity = (goal_target(msg.name, msg.velocity, self.joint_names)
                        if len(msg.velocity) else (0.0, 0.0))
        except GoalError as error:
            self.get_logger().warning(f'ignoring joint state: {error}',
                                      throttle_duration_sec=5.0)
            return
        self.joint_position, self.joint_velocity = position, velocity
        self.joint_state_time = now

    def _on_status(self, msg):
        status = StatusRecord.from_json(msg.data)
        if status is None:
            return
        if (self.motion is not None and status.state == 'done'
                and status.goal_id == self.motion[0]):
            self.get_logger().info(f'goal {ros_common.short_id(self.motion[0])} done')
            try:
                # the state at the end of the motion, fresher than queued joint states
                position = tuple(float(x) for x in status.position)
                velocity = tuple(float(v) for v in status.velocity)
                stamp = int(status.stamp_ns)
            except (TypeError, ValueError):
                pass
            else:
                if len(position) == 2 and len(velocity) == 2:
                    self.joint_position, self.joint_velocity = position, velocity
                    self.joint_state_time = self.done_time = time.monotonic()
                    self.done_stamp = stamp
            self.motion = None
            self._start_next()

    def _on_goal(self, msg):
        self.goal_count += 1
        goal_id = msg.header.frame_id or f'goal-{self.goal_count}'
        try:
            self._serve(goal_id, msg)
        except Exception as error:  # noqa: B902 - one verdict per goal, whatever happens
            self.get_logger().error(f'goal {goal_id}: internal error: {error!r}')
            self._publish_verdict(error_record(goal_id, f'internal error: {error!r}'))

    def _serve(self, goal_id, msg):
        try:
            target = goal_target(msg.name, msg.position, self.joint_names)
        except GoalError as error:
            self._publish_verdict(error_record(goal_id, str(error)))
            return
        problem = self._state_problem()
        if problem:
            self._publish_verdict(error_record(goal_id, problem, target=target))
            return
        busy = self.motion is not None or self.queue
        if busy:
            if self.on_busy == 'reject':
                self._publish_verdict(error_record(
                    goal_id, 'the arm is moving (on_busy: reject)', target=target))
                return
            start = self.queue[-1][1] if self.queue else self.motion[1]
            record, plan = plan_record(self.parameters, goal_id, start, target,
                                       self.outside_domain)
            record, plan = limit_points(record, plan, self.sample_period, self.max_points)
            self._publish_verdict(record)
            if plan is not None:
                self.queue.append((goal_id, target))
            return
        problem = self._rest_problem()
        if problem:
            self._publish_verdict(error_record(goal_id, problem, target=target))
            return
        record, plan = plan_record(self.parameters, goal_id, self.joint_position, target,
                                   self.outside_domain)
        record, plan = limit_points(record, plan, self.sample_period, self.max_points)
        self._publish_verdict(record)
        if plan is not None:
            self._execute(goal_id, plan)

    # -- motions ----------------------------------------------------------------
    def _state_problem(self):
        """Why the arm's state is unknown now, or '' when it is fresh."""
        if self.joint_state_time is None:
            return ('no joint state received yet on '
                    f'{ros_common.resolved(self, ros_common.JOINT_STATES_TOPIC)}')
        age = time.monotonic() - self.joint_state_time
        if age > self.state_timeout:
            return f'the latest joint state is stale ({age:.2f} s old)'
        return ''

    def _rest_problem(self):
        """Why the arm's state cannot be planned from now, or '' when it can."""
        problem = self._state_problem()
        if problem:
            return problem
        if max(abs(v) for v in self.joint_velocity) > self.rest_velocity:
            return 'the arm is not at rest'
        return ''

    def _execute(self, goal_id, plan):
        self.trajectory_pub.publish(self._trajectory_message(goal_id, plan))
        self.motion = (goal_id, plan.end, time.monotonic() + plan.T + self.motion_timeout)

    def _start_next(self):
        while self.queue and self.motion is None:
            goal_id, target = self.queue.popleft()
            problem = self._rest_problem()
            if problem:
                self.get_logger().error(f'queued goal {goal_id} dropped: {problem}')
                continue
            # re-plan from the measured rest state, within simulator accuracy of the
            # previous target the verdict was computed from
            record, plan = plan_record(self.parameters, goal_id, self.joint_position, target,
                                       self.outside_domain)
            if plan is None:
                self.get_logger().error(f'queued goal {goal_id} cannot be executed from '
                                        f'{self.joint_position}: {record.error}')
                continue
            self._execute(goal_id, plan)

    def _abandon(self, reason):
        """Give up the motion in progress and the queue (their verdicts are out)."""
        if self.motion is not None:
            self.get_logger().error(f'goal {self.motion[0]} abandoned: {reason}')
        for goal_id, _ in self.queue:
            self.get_logger().error(f'queued goal {goal_id} dropped: {reason}')
        self.motion = None
        self.queue.clear()
        self.done_stamp = None

    def _watchdog(self):
        if self.motion is None:
            return
        problem = self._state_problem()
        if problem:
            self._abandon(problem)
        elif time.monotonic() > self.motion[2]:
            self.get_logger().error(f'goal {self.motion[0]} not done in time; giving up')
            self.motion = None
            self._start_next()

    # -- outputs ----------------------------------------------------------------
    def _publish_verdict(self, record):
        if record.error:
            self.get_logger().warning(f'goal {record.goal_id}: {record.error}')
        self.verdict_pub.publish(String(data=record.to_json()))

    def _trajectory_message(self, goal_id, plan):
        points = trajectory_points(plan, self.sample_period)
        msg = JointTrajectory()
        msg.header.stamp = self.get_clock().now().to_msg()
        msg.header.frame_id = goal_id
        msg.joint_names = list(self.joint_names)
        for i in range(len(points)):
            ns = int(points.time_ns[i])
            point = JointTrajectoryPoint()
            point.positions = points.positions[i].tolist()
            point.velocities = points.velocities[i].tolist()
            point.accelerations = points.accelerations[i].tolist()
            point.effort = points.efforts[i].tolist()
            point.time_from_start = Duration(sec=ns // 1_000_000_000,
                                             nanosec=ns % 1_000_000_000)
            msg.points.append(point)
        return msg


main = ros_common.main_for(ReachServer)

if __name__ == '__main__':
    main()

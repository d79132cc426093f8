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
import json
import time

from builtin_interfaces.msg import Duration
from rcl_interfaces.msg import SetParametersResult
from rclpy.node import Node
from sensor_msgs.msg import JointState
from std_msgs.msg import String
from trajectory_msgs.msg import JointTrajectory, JointTrajectoryPoint

from twolink_reach_ros import ros_common
from twolink_reach_ros.goals import (error_record, goal_target, GoalError, limit_points,
                                     plan_record)
from twolink_reach_ros.params import check_positive, ParameterError
from twolink_reach_ros.planner import OUTSIDE_DOMAIN_MODES
from twolink_reach_ros.sampling import trajectory_points


class ReachServer(Node):
    NODE_NAME = 'reach_server'

    def __init__(self):
        super().__init__(self.NODE_NAME)
        self.parameters, self.joint_names = ros_common.declare_arm_parameters(
            self, on_change=self._on_parameters)
        self.sample_period = ros_common.declare_positive(
            self, 'sample_period', 0.01, 'Spacing of trajectory samples between the '
            'switching instants [s].')
        self.declare_parameter('on_busy', 'queue', ros_common.describe(
            'What to do with a goal while the arm moves: "queue" (plan it from the '
            'previous target and execute it next) or "reject" (error verdict).'))
        self.on_busy = self._check_on_busy(self.get_parameter('on_busy').value)
        self.declare_parameter('outside_domain', 'velocity_limited', ros_common.describe(
            'A target outside R(M*): "velocity_limited" (publish the time-optimal '
            'trajectory within the velocity limits) or "reject" (the paper: verdict only).'))
        self.outside_domain = self._check_outside_domain(
            self.get_parameter('outside_domain').value)
        self.rest_velocity = ros_common.declare_positive(
            self, 'rest_velocity', 1e-3, 'Largest |joint velocity| that counts as rest '
            '[rad/s].')
        self.state_timeout = ros_common.declare_positive(
            self, 'joint_state_timeout', 1.0, 'Joint states older than this are stale '
            'and goals are refused [s].')
        self.max_points = ros_common.declare_positive(
            self, 'max_trajectory_points', 200000.0, 'Largest number of points of a '
            'trajectory; a longer motion gets an error verdict.')
        self.motion_timeout = ros_common.declare_positive(
            self, 'motion_timeout', 30.0, 'Extra time after T before an unfinished '
            'motion is given up [s].')
        self.add_on_set_parameters_callback(self._on_set_server_parameters)
        self.add_post_set_parameters_callback(self._after_set_server_parameters)

        self.joint_position = None      # latest measured state, joint_names order
        self.joint_velocity = None
        self.joint_state_time = None    # time.monotonic() of its arrival
        self.done_stamp = None          # simulated time of the last "done" status
        self.done_time = 0.0            # time.monotonic() of its arrival
        self.last_stamp = -1.0          # stamp of the latest joint state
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
            f'serving goals on {ros_common.GOAL_TOPIC} for joints {self.joint_names} '
            f'(on_busy={self.on_busy})')

    # -- parameters -----------------------------------------------------------
    def _check_on_busy(self, value):
        if value not in ('queue', 'reject'):
            raise ParameterError(f'on_busy must be "queue" or "reject", got {value!r}')
        return value

    @staticmethod
    def _check_outside_domain(value):
        if value not in OUTSIDE_DOMAIN_MODES:
            raise ParameterError(f'outside_domain must be one of {list(OUTSIDE_DOMAIN_MODES)}, '
                                 f'got {value!r}')
        return value

    def _on_parameters(self, parameters, joint_names):
        self.parameters, self.joint_names = parameters, joint_names
        self.get_logger().info(f'parameters changed: {parameters}')

    def _validators(self):
        """Return server parameter -> (attribute, validator)."""
        return {
            'on_busy': ('on_busy', self._check_on_busy),
            'outside_domain': ('outside_domain', self._check_outside_domain),
            'sample_period': ('sample_period', lambda v: check_positive('sample_period', v)),
            'rest_velocity': ('rest_velocity', lambda v: check_positive('rest_velocity', v)),
            'joint_state_timeout': ('state_timeout',
                                    lambda v: check_positive('joint_state_timeout', v)),
            'motion_timeout': ('motion_timeout',
                               lambda v: check_positive('motion_timeout', v)),
            'max_trajectory_points': ('max_points',
                                      lambda v: check_positive('max_trajectory_points', v)),
        }

    def _on_set_server_parameters(self, changes):
        """Refuse an invalid change with its reason (the old value stays)."""
        validators = self._validators()
        for change in changes:
            if change.name in validators:
                try:
                    validators[change.name][1](change.value)
                except ParameterError as error:
                    return SetParametersResult(successful=False, reason=str(error))
        return SetParametersResult(successful=True)

    def _after_set_server_parameters(self, changes):
        """Apply accepted changes."""
        validators = self._validators()
        for change in changes:
            if change.name in validators:
                attribute, check = validators[change.name]
                setattr(self, attribute, check(change.value))

    # -- inputs ---------------------------------------------------------------
    def _on_joint_state(self, msg):
        stamp = msg.header.stamp.sec + msg.header.stamp.nanosec * 1e-9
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
        try:
            status = json.loads(msg.data)
        except ValueError:
            return
        if (self.motion is not None and status.get('state') == 'done'
                and status.get('goal_id') == self.motion[0]):
            self.get_logger().info(f'goal {self.motion[0]} done')
            try:
                # the state at the end of the motion, fresher than queued joint states
                position = tuple(float(x) for x in status['position'])
                velocity = tuple(float(v) for v in status['velocity'])
                stamp = float(status['stamp'])
            except (KeyError, TypeError, ValueError):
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
            return f'no joint state received yet on {ros_common.JOINT_STATES_TOPIC}'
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

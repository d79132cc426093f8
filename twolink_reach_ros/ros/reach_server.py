"""
reach_server: answers goal configurations with a verdict, a trajectory and a result.

Subscribes ``twolink/goal`` (sensor_msgs/JointState), ``twolink/target``
(sensor_msgs/JointState, a streamed target), ``joint_states`` and,
as an optional hint, ``twolink/status``; publishes ``twolink/verdict`` and
``twolink/result`` (std_msgs/String, JSON of records.py) and
``twolink/trajectory`` (trajectory_msgs/JointTrajectory, as
joint_trajectory_controller accepts it); serves ``twolink/stop``
(std_srvs/Trigger). All names are relative. Every decision is in the pure
:class:`server_core.ServerCore`; this node translates messages, parameters
and the clock, and carries out the core's actions.
"""

import time
from typing import Any, Mapping, Sequence

from rclpy.timer import Timer
from sensor_msgs.msg import JointState
from std_msgs.msg import String
from std_srvs.srv import Trigger
from trajectory_msgs.msg import JointTrajectory

from twolink_reach_ros.control import node_parameters
from twolink_reach_ros.control.sent_clock import SentClock
from twolink_reach_ros.control.server_core import ServerCore
from twolink_reach_ros.control.server_state import (Action, Log, PublishResult,
                                                    PublishTrajectory, PublishVerdict)
from twolink_reach_ros.control.topics import TARGET_TOPIC
from twolink_reach_ros.core.records import StatusRecord
from twolink_reach_ros.core.sampling import joint_trajectory
from twolink_reach_ros.core.units import NS
from twolink_reach_ros.ros import ros_common


class ReachServer(ros_common.TableNode):
    """Answer goals and streamed targets: the messages in and out of a ServerCore."""

    TABLE = node_parameters.SERVER

    def __init__(self) -> None:
        super().__init__()
        self.core = ServerCore(self.settings)
        qos = ros_common.EVENT_QOS
        self.verdict_pub = self.create_publisher(String, ros_common.VERDICT_TOPIC, qos)
        self.result_pub = self.create_publisher(String, ros_common.RESULT_TOPIC, qos)
        self.trajectory_pub = self.create_publisher(JointTrajectory,
                                                    ros_common.TRAJECTORY_TOPIC, qos)
        self.create_subscription(JointState, ros_common.GOAL_TOPIC, self._on_goal, qos)
        # QoS: the server needs the freshest joint state, not every one (its completion
        # checks and joint_state_timeout look at the latest): best effort, keep last 1,
        # so that a sample lost on the network never holds the later ones back behind
        # a retransmission, as a reliable reader would (ros_common.LATEST_QOS)
        # (the callback takes the message info too, which rclpy supports and its
        # annotation does not know)
        # At rest the joint states do not wake the executor (ros_common.PolledByTheNode):
        # at 100 Hz each wake-up, a wait set built again, was most of the server's CPU,
        # and only the latest state counts then; the node reads it before it takes a
        # goal, a target, a stop or a status, and at each timer tick. While the core
        # follows the arm (a motion under way or queued) each one is handed over.
        self.joint_states = ros_common.PolledByTheNode()
        # the arm's clock runs from when each joint state was sent (sent_clock)
        self.sent_clock = SentClock()
        self.joint_state_sub = self.create_subscription(
            JointState, ros_common.JOINT_STATES_TOPIC,
            self._on_joint_state,  # type: ignore[arg-type]
            ros_common.LATEST_QOS, callback_group=self.joint_states)
        self.create_subscription(String, ros_common.STATUS_TOPIC, self._on_status, qos)
        # QoS: a target replaces the last, so only the latest counts (best effort, keep
        # last 1, as the joint states): it matches reliable and best-effort publishers,
        # and a target lost on the network is replaced by the next one of the stream
        self.target_sub = self.create_subscription(JointState, TARGET_TOPIC, self._on_target,
                                                   ros_common.LATEST_QOS)
        self.create_service(Trigger, ros_common.STOP_SERVICE, self._on_stop)
        self.create_timer(0.1, self._on_timer)
        self.stream_timer = self._stream_timer()
        names = {name: ros_common.resolved(self, name) for name in (
            ros_common.GOAL_TOPIC, ros_common.VERDICT_TOPIC, ros_common.RESULT_TOPIC,
            ros_common.TRAJECTORY_TOPIC, ros_common.JOINT_STATES_TOPIC, TARGET_TOPIC)}
        settings = self.core.settings
        self.get_logger().info(
            f'serving goals on {names[ros_common.GOAL_TOPIC]} for joints '
            f'{list(settings.joint_names)} (joint2_angle {settings.joint2_angle}, on_busy '
            f'{settings.on_busy}), streamed targets on {names[TARGET_TOPIC]}; verdicts on '
            f'{names[ros_common.VERDICT_TOPIC]}, results on '
            f'{names[ros_common.RESULT_TOPIC]}, trajectories on '
            f'{names[ros_common.TRAJECTORY_TOPIC]}, joint states from '
            f'{names[ros_common.JOINT_STATES_TOPIC]}, stop service '
            f'{ros_common.resolved(self, ros_common.STOP_SERVICE, service=True)}')

    def _stream_timer(self) -> Timer:
        """
        Return a new timer of the streamed targets, period target_period.

        It is reset whenever a stream's trajectory is sent, so it fires
        exactly when the next target may be planned, and cancelled while no
        stream is live.
        """
        timer = self.create_timer(self.core.settings.target_period, self._on_stream_timer)
        if self.core.live_stream is None:
            timer.cancel()
        return timer

    def apply(self, settings: Any, names: Sequence[str]) -> None:
        """Take an accepted parameter change (a new target_period: a new stream timer)."""
        self.core.configure(settings)
        if 'target_period' in names:
            self.destroy_timer(self.stream_timer)
            self.stream_timer = self._stream_timer()

    def _on_timer(self) -> None:
        self._catch_up()
        self.joint_states.run_ready_events(self)    # incompatible QoS: logged
        self._carry_out(self.core.on_timer(time.monotonic()))

    def _read_joint_states(self, always: bool = False) -> None:
        """Take the joint state DDS holds for us, unless the executor hands each one over."""
        if self.joint_states.wakes and not always:
            return
        taken = self._take(self.joint_state_sub)
        if taken is not None:
            self._on_joint_state(*taken)

    def _catch_up(self) -> None:
        """
        Take the latest joint state and the live stream's latest target now, if they wait.

        Before the timer's checks and a status: the executor runs what is
        ready in its own order (timers, then the subscriptions in the order
        of their creation), so after this node was held up (a starved
        process, a long plan) a stream could be found at rest at its last
        planned target, and end, while newer targets wait behind.
        """
        self._read_joint_states(always=True)
        self._carry_out(self._waiting_target())

    def _waiting_target(self) -> list[Action]:
        """Return the actions of the live stream's target that waits in DDS, if one does."""
        if self.core.live_stream is None:
            return []
        taken = self._take(self.target_sub)
        return [] if taken is None else self._target_actions(taken[0])

    @staticmethod
    def _take(sub: Any) -> Any:
        """Take the message (with its info) a keep-last-1 subscription holds, or None."""
        with sub.handle:
            return sub.handle.take_message(sub.msg_type, sub.raw)

    def _on_stream_timer(self) -> None:
        self._read_joint_states()
        if self.core.stream_pending:
            self._carry_out(self.core.on_stream_timer(time.monotonic()))
        elif self.core.live_stream is None:
            self.stream_timer.cancel()

    # -- inputs ---------------------------------------------------------------
    def _on_goal(self, msg: JointState) -> None:
        self._read_joint_states()
        try:
            actions = self.core.on_goal(msg.header.frame_id, msg.name, msg.position,
                                        time.monotonic())
        except Exception as error:  # noqa: B902 - one verdict per goal, whatever happens
            goal_id = msg.header.frame_id or f'goal-{self.core.goal_count}'
            actions = self.core._reject(goal_id, f'internal error: {error!r}')   # logs it
        self._carry_out(actions)
        self.core.busy_until(time.monotonic())

    def _on_target(self, msg: JointState) -> None:
        self._read_joint_states()
        self._carry_out(self._target_actions(msg))

    def _target_actions(self, msg: JointState) -> list[Action]:
        try:
            actions = self.core.on_target(msg.header.frame_id, msg.name, msg.position,
                                          time.monotonic())
        except Exception as error:  # noqa: B902 - a refused target says why, whatever happens
            self.get_logger().error(f'target {ros_common.short_id(msg.header.frame_id)!r}: '
                                    f'internal error: {error!r}')
            actions = self.core.refuse_target(msg.header.frame_id,
                                              f'internal error: {error!r}')
        return actions

    def _on_joint_state(self, msg: JointState, info: Mapping[str, int]) -> None:
        stamp = msg.header.stamp.sec * NS + msg.header.stamp.nanosec
        wall = self.sent_clock.wall(info.get('source_timestamp', 0),
                                    info.get('received_timestamp', 0), time.time_ns(),
                                    time.monotonic())
        actions, latest = self.core.take_joint_state(msg.name, msg.position, msg.velocity,
                                                     stamp, wall)
        # a stream's newer target, if one waits, before the check that could end the stream
        # at rest at its last planned one (see _catch_up)
        actions += self._waiting_target()
        if latest:
            actions += self.core.check_active(wall)
        self._carry_out(actions)

    def _on_status(self, msg: String) -> None:
        self._catch_up()
        status = StatusRecord.from_json(msg.data)
        if status is not None:
            self._carry_out(self.core.on_status(status, time.monotonic()))

    def _on_stop(self, request: Trigger.Request,
                 response: Trigger.Response) -> Trigger.Response:
        self._read_joint_states()
        response.success, response.message, actions = self.core.on_stop(time.monotonic())
        self._carry_out(actions)
        self.core.busy_until(time.monotonic())
        return response

    # -- outputs ----------------------------------------------------------------
    def _carry_out(self, actions: Sequence[Action]) -> None:
        logger = self.get_logger()
        live = self.core.live_stream
        for action in actions:
            if isinstance(action, PublishVerdict):
                # a refused goal's log line comes with it, as a Log of the core
                ros_common.publish_held(self.verdict_pub, String(data=action.record.to_json()),
                                        logger)
            elif isinstance(action, PublishTrajectory):
                ros_common.publish_held(self.trajectory_pub, self._trajectory_message(action),
                                        logger)
                if live is not None and action.goal_id == live.goal_id:
                    self.stream_timer.reset()   # the next target may come target_period on
            elif isinstance(action, PublishResult):
                ros_common.publish_held(self.result_pub, String(data=action.record.to_json()),
                                        logger)
            elif isinstance(action, Log):
                # one call site per severity: rclpy refuses to change it at a call site
                if action.level == 'info':
                    logger.info(action.text)
                elif action.level == 'warning':
                    logger.warning(action.text)
                else:
                    logger.error(action.text)
        if live is None and not self.stream_timer.is_canceled():
            self.stream_timer.cancel()
        self.joint_states.wakes = self.core.follows_the_arm

    def _trajectory_message(self, action: PublishTrajectory) -> JointTrajectory:
        """
        Return the JointTrajectory of a planned motion, by JTC's rules.

        The joint names are the controller's, there is at least one point,
        time_from_start increases strictly, the last point's velocities are
        exactly zero, header.stamp is zero (start on receipt) or the future
        switch instant, and ``effort`` is set only with trajectory_effort.
        """
        settings = self.core.settings
        return joint_trajectory(action.motion, settings.joint_names, settings.sample_period,
                                settings.joint2_angle, action.goal_id, action.stamp_ns,
                                settings.trajectory_effort)


main = ros_common.main_for(ReachServer)

if __name__ == '__main__':
    main()

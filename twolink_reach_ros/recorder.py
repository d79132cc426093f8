"""
Node ``recorder``: one rosbag2-compatible MCAP file per goal run.

A run starts with a goal on /twolink/goal and ends with the simulator's
"done" status of that goal on /twolink/status, or at its verdict when the
verdict says no trajectory follows. Its file in ``output_dir`` is named by the
local date and time of the goal and the sanitised goal id, for example
``20261213-101502.123_goal-3.mcap``.

The goal id may be known only from the verdict (the server makes one when
the goal's header.frame_id is empty), so a run is buffered in memory from its
goal until its verdict: verdicts come in goal order, and each is bound to the
goal awaiting one whose frame_id is the verdict's goal id, else to the oldest
goal awaiting one. When no verdict comes within ``verdict_timeout`` seconds
the buffer is written under the goal's own frame_id and the run goes on
(waiting for a late verdict or its "done"); a goal without a frame_id then
gets a made-up id and its run ends there. Runs may overlap (a goal queued
while another moves): a goal, verdict, trajectory or status goes to the run
of its goal id, joint states and clock to the run that moves the arm (while
the arm rests, to the oldest run waiting for its motion). An ended run waits
``close_delay`` seconds for the joint states and clock messages stamped up
to its "done" state that may still be on their way, then its file is
closed. A run still open after ``max_run_duration`` seconds is closed. On
shutdown (Ctrl-C) every run is written and closed with its summary and
footer.
"""

import json
import os
from pathlib import Path
import struct
import time

from rclpy.node import Node
from rclpy.serialization import deserialize_message
from rosgraph_msgs.msg import Clock
from sensor_msgs.msg import JointState
from std_msgs.msg import String
from trajectory_msgs.msg import JointTrajectory

from twolink_reach_ros import mcap_io, node_parameters, ros_common

#: topic -> (message class, QoS profile of the subscription)
SUBSCRIPTIONS = {
    ros_common.GOAL_TOPIC: (JointState, ros_common.EVENT_QOS),
    ros_common.VERDICT_TOPIC: (String, ros_common.EVENT_QOS),
    ros_common.TRAJECTORY_TOPIC: (JointTrajectory, ros_common.EVENT_QOS),
    ros_common.JOINT_STATES_TOPIC: (JointState, ros_common.STREAM_QOS),
    ros_common.STATUS_TOPIC: (String, ros_common.EVENT_QOS),
    ros_common.RESULT_TOPIC: (String, ros_common.EVENT_QOS),
    ros_common.CLOCK_TOPIC: (Clock, ros_common.STREAM_QOS),
}


#: Topics whose messages start with a builtin_interfaces/Time stamp.
STAMPED_TOPICS = (ros_common.JOINT_STATES_TOPIC, ros_common.CLOCK_TOPIC)


def cdr_stamp(data):
    """Return the leading Time (s) of a CDR message (JointState, Clock), or None."""
    if len(data) < 12:
        return None
    order = '<' if data[1] & 1 else '>'        # encapsulation: CDR_LE or CDR_BE
    sec, nanosec = struct.unpack_from(order + 'iI', data, 4)
    return sec + nanosec * 1e-9


def type_name_of(message_class):
    """Return ``pkg/msg/Type`` of a generated message class."""
    module = message_class.__module__.split('.')
    return f'{module[0]}/{module[1]}/{message_class.__name__}'


def _duration_dict(duration):
    nanoseconds = int(duration.nanoseconds)
    return {'sec': nanoseconds // 1_000_000_000, 'nsec': nanoseconds % 1_000_000_000}


def qos_to_dict(profile):
    """Convert an rclpy QoSProfile to the dict mcap_io.qos_yaml writes."""
    return mcap_io.qos_profile(
        history=profile.history.name.lower(), depth=profile.depth,
        reliability=profile.reliability.name.lower(),
        durability=profile.durability.name.lower(),
        deadline=_duration_dict(profile.deadline), lifespan=_duration_dict(profile.lifespan),
        liveliness=profile.liveliness.name.lower(),
        liveliness_lease_duration=_duration_dict(profile.liveliness_lease_duration),
        avoid_ros_namespace_conventions=profile.avoid_ros_namespace_conventions)


class Run:
    """One goal's recording: buffered until its verdict, then written to a file."""

    def __init__(self, frame_id, goal_ns, number):
        self.frame_id = frame_id
        self.goal_ns = goal_ns
        self.number = number
        self.goal_id = None
        self.buffer = []
        self.writer = None
        self.has_verdict = False
        self.opened_ns = None
        self.close_at_ns = None
        self.end = None
        self.end_stamp = None       # simulated time of the "done" state, s
        self.moving = False         # its "moving" status came, its "done" not yet

    @property
    def label(self):
        return self.goal_id if self.goal_id is not None else (self.frame_id or f'#{self.number}')


class Recorder(Node):
    """Record every goal run to its own MCAP file."""

    NODE_NAME = 'recorder'
    TABLE = node_parameters.RECORDER

    def __init__(self):
        super().__init__(self.NODE_NAME)
        self._apply(ros_common.bind_parameters(self, self.TABLE, self._apply), ())
        self.pending = []       # runs awaiting their verdict, in goal order
        self.open_runs = []     # runs with a file
        self.goal_count = 0
        self.timed_out_ids = []     # goals whose verdict timed out (not bound again)
        self._qos_cache = {}
        self._check_output_dir(self.output_dir())
        for topic, (message_class, qos) in SUBSCRIPTIONS.items():
            self.create_subscription(message_class, topic, self._callback(topic), qos,
                                     raw=True)
        self.create_timer(0.1, self._check_timeouts)
        self.get_logger().info(
            f'recording runs to {self.output_dir()} (verdict timeout {self.verdict_timeout} s)')

    # -- parameters and output directory

    def _apply(self, settings, names):
        """Take validated settings (at start-up and after an accepted change)."""
        self.settings = settings
        self.parameters = settings.arm
        self.joint_names = list(settings.joint_names)
        self.verdict_timeout = settings.verdict_timeout
        self.max_run_duration = settings.max_run_duration
        self.close_delay = settings.close_delay
        self.chunk_size = settings.chunk_size

    def output_dir(self):
        """Return the output directory, from the parameter (read at each new file)."""
        text = str(self.settings.output_dir or '.')
        return Path(os.path.expanduser(text))

    def _check_output_dir(self, directory):
        try:
            directory.mkdir(parents=True, exist_ok=True)
        except OSError as error:
            self.get_logger().error(
                f'output_dir {directory} is not usable: {error.strerror or error}; runs are '
                'not recorded until it is')
            return False
        if not os.access(directory, os.W_OK | os.X_OK):
            self.get_logger().error(
                f'output_dir {directory} is not writable; runs are not recorded until it is')
            return False
        return True

    # -- receiving

    def _callback(self, topic):
        def callback(data):
            self.on_message(topic, data, time.time_ns())
        return callback

    def on_message(self, topic, data, now_ns):
        """
        Route one raw message to the runs it belongs to; act on goals, verdicts, statuses.

        A goal, verdict, trajectory or status belongs to the run of its goal
        id. Joint states and clock belong to the run that moves the arm, or,
        while the arm rests, to the oldest run still waiting for its motion
        (and, after a run's "done", to it while they are stamped up to it).
        """
        message = (topic, now_ns, data)
        if topic == ros_common.GOAL_TOPIC:
            run = self._on_goal(data, now_ns)
            if run is not None:
                run.buffer.append(message)
        elif topic in STAMPED_TOPICS:
            for run in self._stream_runs(topic, data):
                self._add(run, message)
        elif topic == ros_common.VERDICT_TOPIC:
            self._on_verdict(data, now_ns, message)
        elif topic == ros_common.TRAJECTORY_TOPIC:
            try:
                goal_id = deserialize_message(data, JointTrajectory).header.frame_id
            except Exception as error:  # noqa: B902 - whatever the deserialiser raises
                self.get_logger().warning(f'undecodable trajectory ignored: {error}')
                return
            run = self._run_of(goal_id)
            if run is not None:
                self._add(run, message)
        elif topic == ros_common.STATUS_TOPIC:
            self._on_status(data, message)

    def _add(self, run, message):
        """Write a message into the run's file, or its buffer while it has none."""
        if run.writer is None:
            run.buffer.append(message)
        else:
            self._write(run, *message)

    def _run_of(self, goal_id):
        """Return the run of ``goal_id``: open and not ended first, else awaiting its verdict."""
        goal_id = str(goal_id)
        for run in reversed(self.open_runs):
            if run.goal_id == goal_id and run.close_at_ns is None:
                return run
        for run in self.pending:
            if run.frame_id == goal_id:
                return run
        return None

    def _stream_runs(self, topic, data):
        """Return the runs a joint state or clock message belongs to."""
        live = [r for r in self.open_runs if r.close_at_ns is None]
        moving = [r for r in live if r.moving]
        if not moving:
            waiting = sorted(self.pending + live, key=lambda r: r.number)
            moving = waiting[:1]
        ended = [r for r in self.open_runs
                 if r.close_at_ns is not None and self._before_end(r, topic, data)]
        return moving + ended

    @staticmethod
    def _before_end(run, topic, data):
        """
        Tell whether a message that arrives after its run ended belongs to it.

        Only joint states and clock messages stamped up to the "done" state
        (all of them when the status has no stamp) are late arrivals of the
        run; anything else (the next goal, its verdict and trajectory, later
        states) belongs to other runs.
        """
        if topic not in STAMPED_TOPICS or run.end == 'verdict':
            return False
        if run.end_stamp is None:           # a "done" without its stamp: keep them all
            return True
        stamp = cdr_stamp(data)
        return stamp is not None and stamp <= run.end_stamp + 1e-9

    def _on_goal(self, data, now_ns):
        try:
            frame_id = deserialize_message(data, JointState).header.frame_id
        except Exception as error:  # noqa: B902 - whatever the deserialiser raises
            self.get_logger().warning(f'undecodable goal ignored: {error}')
            return
        self.goal_count += 1
        run = Run(frame_id, now_ns, self.goal_count)
        self.pending.append(run)
        return run

    def _decode_json(self, data, what):
        try:
            value = json.loads(deserialize_message(data, String).data)
        except Exception as error:  # noqa: B902 - JSON or deserialiser errors
            self.get_logger().warning(f'undecodable {what}: {error}')
            return None
        if not isinstance(value, dict):
            self.get_logger().warning(f'{what} is not a JSON object: {value!r}')
            return None
        return value

    def _on_verdict(self, data, now_ns, message):
        verdict = self._decode_json(data, 'verdict') or {}
        goal_id = verdict.get('goal_id')
        goal_id = None if goal_id is None else str(goal_id)
        trajectory = bool(verdict.get('trajectory'))
        late = next((r for r in self.open_runs
                     if goal_id is not None and r.goal_id == goal_id
                     and not r.has_verdict and r.close_at_ns is None), None)
        if late is not None:
            late.has_verdict = True
            self._add(late, message)
            if not trajectory:
                self._close(late, 'verdict')
            return
        if goal_id is not None and goal_id in self.timed_out_ids:
            return
        run = next((r for r in self.pending if goal_id is not None and r.frame_id == goal_id),
                   self.pending[0] if self.pending else None)
        if run is None:
            self.get_logger().warning(
                f'verdict for goal {goal_id} without a goal seen by the recorder: not recorded')
            return
        self.pending.remove(run)
        run.goal_id = goal_id if goal_id else (run.frame_id or f'unnamed-{run.number}')
        run.has_verdict = True
        run.buffer.append(message)
        if self._open(run, now_ns) and not trajectory:
            self._close(run, 'verdict')

    def _on_status(self, data, message):
        status = self._decode_json(data, 'status')
        if not status:
            return
        run = self._run_of(status.get('goal_id'))
        if run is None:
            return
        self._add(run, message)
        if status.get('state') == 'moving':
            run.moving = True
        elif status.get('state') == 'done':
            run.moving = False
            try:
                run.end_stamp = int(status['stamp_ns']) * 1e-9
            except (KeyError, TypeError, ValueError):
                run.end_stamp = None
            self._close(run, 'done')

    def _check_timeouts(self):
        now_ns = time.time_ns()
        for run in [r for r in self.pending
                    if now_ns - r.goal_ns > self.verdict_timeout * 1e9]:
            self.pending.remove(run)
            self.get_logger().warning(
                f'no verdict for goal {run.frame_id or "#" + str(run.number)} within '
                f'{self.verdict_timeout} s')
            run.goal_id = run.frame_id or f'unnamed-{run.number}'
            if self._open(run, now_ns) and not run.frame_id:
                self._close(run, 'no-verdict')
            if run.frame_id:
                self.timed_out_ids = (self.timed_out_ids + [run.frame_id])[-100:]
        for run in [r for r in self.open_runs
                    if r.close_at_ns is not None and now_ns >= r.close_at_ns]:
            self._close_now(run, run.end)
        for run in [r for r in self.open_runs
                    if now_ns - r.goal_ns > self.max_run_duration * 1e9]:
            self.get_logger().warning(
                f'run of goal {run.goal_id} still open after {self.max_run_duration} s: closed')
            self._close_now(run, 'max-duration')

    # -- files

    def _offered_qos(self, topic):
        try:
            infos = self.get_publishers_info_by_topic(self.resolve_topic_name(topic))
        except Exception:  # noqa: B902 - a graph query failing must not stop recording
            infos = []
        profiles = [qos_to_dict(info.qos_profile) for info in infos]
        return profiles or [qos_to_dict(SUBSCRIPTIONS[topic][1])]

    def _open(self, run, now_ns):
        """Open the run's file and write its buffer; False when it cannot be written."""
        directory = self.output_dir()
        buffer, run.buffer = run.buffer, []
        if not self._check_output_dir(directory):
            self.get_logger().error(f'run of goal {run.goal_id} not recorded')
            return False
        name = mcap_io.run_file_name(run.goal_id, run.goal_ns)
        for attempt in range(1, 100):
            path = directory / name
            if attempt > 1:
                path = directory / name.replace('.mcap', f'~{attempt}.mcap')
            try:
                run.writer = mcap_io.BagWriter(path, chunk_size=self.chunk_size)
                break
            except FileExistsError:
                continue
            except OSError as error:
                self.get_logger().error(
                    f'cannot create {path}: {error.strerror or error}; run of goal '
                    f'{run.goal_id} not recorded')
                return False
        else:
            self.get_logger().error(f'too many files named like {name}: run not recorded')
            return False
        run.opened_ns = now_ns
        self._qos_cache = {topic: self._offered_qos(topic) for topic in SUBSCRIPTIONS}
        try:
            run.writer.add_metadata(mcap_io.PARAMETERS_RECORD, mcap_io.parameters_record(
                self.parameters, self.joint_names))
        except Exception as error:  # noqa: B902 - disk errors and the like
            self._fail(run, error)
            return False
        self.open_runs.append(run)
        self.get_logger().info(f'recording goal {run.goal_id} to {run.writer.path}')
        for topic, stamp, data in buffer:
            if not self._write(run, topic, stamp, data):
                return False
        return True

    def _write(self, run, topic, stamp, data):
        try:
            run.writer.write(self.resolve_topic_name(topic), type_name_of(SUBSCRIPTIONS[topic][0]),
                             stamp, data, self._qos_cache.get(topic, ()))
        except Exception as error:  # noqa: B902 - disk full and the like
            self._fail(run, error)
            return False
        return True

    def _fail(self, run, error):
        self.get_logger().error(f'writing {run.writer.path} failed: {error}; run dropped')
        if run in self.open_runs:
            self.open_runs.remove(run)
        try:
            run.writer.close()
        except Exception:  # noqa: B902 - the file is broken anyway
            pass

    def _close(self, run, reason):
        """End a run: it goes on recording for ``close_delay`` s, then its file is closed."""
        if run in self.open_runs and run.close_at_ns is None:
            run.end = reason
            run.close_at_ns = time.time_ns() + int(self.close_delay * 1e9)

    def _close_now(self, run, reason):
        if run not in self.open_runs:
            return
        self.open_runs.remove(run)
        try:
            run.writer.add_metadata(mcap_io.RUN_RECORD, {
                'goal_id': run.goal_id, 'frame_id': run.frame_id,
                'goal_time_ns': run.goal_ns, 'end': reason,
                'verdict': 'true' if run.has_verdict else 'false',
            })
            run.writer.close()
        except Exception as error:  # noqa: B902 - disk errors and the like
            self.get_logger().error(f'closing {run.writer.path} failed: {error}')
            return
        self.get_logger().info(
            f'closed {run.writer.path} ({run.writer.message_count} messages, end: {reason})')

    def close(self):
        """Write every pending run and close every file (called on shutdown)."""
        now_ns = time.time_ns()
        for run in list(self.pending):
            self.pending.remove(run)
            run.goal_id = run.frame_id or f'unnamed-{run.number}'
            self._open(run, now_ns)
        for run in list(self.open_runs):
            self._close_now(run, run.end or 'shutdown')


main = ros_common.main_for(Recorder)

"""
Node ``recorder``: one rosbag2-compatible MCAP file per goal run.

Every goal message on twolink/goal starts a run. Which run each message
belongs to is decided by the pure :mod:`router` (its docstring has the
rules): a verdict, trajectory, status or result goes to the oldest open run
of its goal id that lacks it; joint states and clock (the stream topics of
:mod:`topics`) go to the run whose motion window in the arm's clock holds
their header stamp, however late or early they arrive. A run ends at its
end status or result (or at its verdict when no trajectory follows) and is
closed ``close_delay`` seconds later, so it never waits past its motion's
end plus ``close_delay``.

The node subscribes to the relative topic names (``-r __ns:=/left`` moves
it with its arm) and records the resolved names as the MCAP channel
topics; it logs them at start-up. A run's file in ``output_dir`` is named by
the local date and time of its goal and the sanitised goal id, for example
``20261213-101502.123_goal-3.mcap``; a goal without id is named by its
verdict (the server's ``goal-N``), or ``unnamed-N`` without one.

A killed recorder loses little: the open MCAP chunk of a run is closed at
each goal, verdict, status and result of the run, and when its oldest
message is a third of ``flush_period`` old, so a SIGKILL loses at most the
last ``flush_period`` of one run; ``replay FILE --recover OUT`` restores
the rest. An unwritable ``output_dir`` or a full disk is logged, the run is
dropped and the recorder goes on. On Ctrl-C it goes on for
``STOP_GRACE`` seconds (messages sent before it may still be in DDS) and
until the motions under way are recorded (their joint states can be seconds behind
their "done" at real_time_factor 0), ``STOP_LIMIT`` seconds at most (a
second Ctrl-C stops at once); then every run is written and closed with
its summary and footer.
"""

from collections import Counter, namedtuple
import os
from pathlib import Path
import signal
import threading
import time

from rclpy.clock import ClockType
from rclpy.duration import Duration
from rclpy.node import Node
from rclpy.qos import HistoryPolicy, QoSProfile, ReliabilityPolicy
from rclpy.serialization import deserialize_message
from rclpy.time import Time

from twolink_reach_ros.control import node_parameters, router
from twolink_reach_ros.control.topics import STREAM_TOPICS, TOPIC_TYPES
from twolink_reach_ros.recording import mcap_io
from twolink_reach_ros.recording.rosbag2_format import cdr_stamp, message_class, qos_to_dict
from twolink_reach_ros.ros import ros_common


#: The recorder's own history of a stream topic: deep, so that a burst (a simulator at
#: real_time_factor 0 sends about 10 000 messages a second, a Python recorder takes
#: about 3000) waits in DDS instead of being dropped beyond the publishers' depth of
#: 1000. 5000 is what rmw_fastrtps keeps at most (its default resource limits): a
#: burst of 5000 joint states and 5000 clock messages is recorded whole, one of 8000
#: is not.
RECORDER_STREAM_QOS = QoSProfile(depth=5000, reliability=ReliabilityPolicy.RELIABLE,
                                 history=HistoryPolicy.KEEP_LAST)


def _subscriptions():
    """Return role -> (message class, QoS) of every topic whose type is installed."""
    found = {}
    for role, type_name in TOPIC_TYPES.items():
        try:
            message_type = message_class(type_name)
        except ImportError:
            continue            # logged at start-up
        found[role] = (message_type, RECORDER_STREAM_QOS if role in STREAM_TOPICS
                       else ros_common.EVENT_QOS)
    return found


#: topic role -> (message class, QoS profile of the subscription)
SUBSCRIPTIONS = _subscriptions()

#: One received message: its topic role, raw CDR bytes and receive time [ns, system clock].
Received = namedtuple('Received', 'role data now_ns')

#: Wall seconds between the recorder's checks of timeouts and chunks (at most).
TICK_PERIOD = 0.1
#: Logged once, when every recorded topic has a publisher matched (the demo waits for it).
ALL_MATCHED = 'every recorded topic has a matched publisher'
#: After Ctrl-C, wall seconds at most to take the stream messages of runs that ended.
STOP_LIMIT = 3.0
#: After Ctrl-C, wall seconds in which goals still count as sent before it (in DDS).
STOP_GRACE = 0.5


def _nanoseconds(stamp):
    """Return a builtin_interfaces/Time as integer ns of the arm's clock; None if invalid."""
    try:
        return Time.from_msg(stamp, clock_type=ClockType.ROS_TIME).nanoseconds
    except (TypeError, ValueError):
        return None


def _stamp_ns(stamp):
    """Return (sec, nanosec) as integer ns of the arm's clock; None if missing or invalid."""
    if stamp is None:
        return None
    try:
        return Time(seconds=stamp[0], nanoseconds=stamp[1],
                    clock_type=ClockType.ROS_TIME).nanoseconds
    except (TypeError, ValueError, OverflowError):
        return None


class Recorder(Node):
    """Record every goal run to its own MCAP file."""

    NODE_NAME = 'recorder'
    TABLE = node_parameters.RECORDER

    def __init__(self):
        super().__init__(self.NODE_NAME)
        self.now_ns = time.time_ns()
        self.router = router.Router()
        self.files = {}             # run number -> BagWriter, or None when not written
        self.undecodable = Counter()
        self._qos_cache = {}
        self.timer = None
        self._apply(ros_common.bind_parameters(self, self.TABLE, self._apply), ())
        self.names = {role: ros_common.resolved(self, role) for role in SUBSCRIPTIONS}
        self._check_output_dir(self.output_dir())
        self.subscriptions_of = {
            role: self.create_subscription(message_type, role, self._callback(role), qos,
                                           raw=True)
            for role, (message_type, qos) in SUBSCRIPTIONS.items()}
        self.all_matched = False
        for role in sorted(set(TOPIC_TYPES) - set(SUBSCRIPTIONS)):
            self.get_logger().warning(f'{ros_common.resolved(self, role)} not recorded: its '
                                      f'type {TOPIC_TYPES[role]} is not installed')
        self.stopping_since = None
        if threading.current_thread() is threading.main_thread():
            # rclpy would shut down at once and drop what DDS still holds for us
            signal.signal(signal.SIGINT, self._on_sigint)
        self.get_logger().info(
            f'recording runs to {self.output_dir()} from '
            + ', '.join(self.names[role] for role in SUBSCRIPTIONS)
            + f' (verdict_timeout {self.settings.verdict_timeout:g} s, close_delay '
            f'{self.settings.close_delay:g} s, flush_period {self.settings.flush_period:g} s)')

    # -- parameters and output directory

    def _apply(self, settings, names):
        """Take validated settings (at start-up and after an accepted change)."""
        self.settings = settings
        self.parameters = settings.arm
        self.joint_names = list(settings.joint_names)
        # a message waits hold (for the end of its window) plus flush_age plus a tick at
        # most before its chunk is on disk: half of flush_period, the rest is slack for
        # a busy machine
        self.flush_age_ns = Duration(seconds=settings.flush_period / 3).nanoseconds
        close_delay = Duration(seconds=settings.close_delay).nanoseconds
        self.router.configure(router.Settings(
            verdict_timeout_ns=Duration(seconds=settings.verdict_timeout).nanoseconds,
            close_delay_ns=close_delay,
            max_run_ns=Duration(seconds=settings.max_run_duration).nanoseconds,
            # a stream message waits for the end of its open window at most this long,
            # so that it is still in the file within flush_period
            hold_ns=min(close_delay, self.flush_age_ns)))
        if self.timer is None or 'flush_period' in names:
            if self.timer is not None:
                self.destroy_timer(self.timer)
            self.timer = self.create_timer(min(TICK_PERIOD, settings.flush_period / 6),
                                           self._tick)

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

    def _now_ns(self):
        """Return the receive time: the system clock, whatever clock the node uses."""
        self.now_ns = time.time_ns()
        return self.now_ns

    def _callback(self, role):
        def callback(data):
            self.on_message(role, data, self._now_ns())
        return callback

    def on_message(self, role, data, now_ns):
        """Route one raw message (received at ``now_ns``) and act on what the router says."""
        self.now_ns = now_ns
        event = self._event(role, data, now_ns)
        if event is not None:
            self._perform(self.router.handle(event))

    def _event(self, role, data, now_ns):
        item = Received(role, data, now_ns)
        if role in STREAM_TOPICS:
            # only the stamp is needed: read it from the CDR bytes (a fast simulator
            # sends thousands a second, and a slow recorder loses them in DDS)
            return router.Stream(now_ns, role, _stamp_ns(cdr_stamp(TOPIC_TYPES[role], data)),
                                 item)
        message_type = SUBSCRIPTIONS[role][0]
        try:
            message = deserialize_message(data, message_type)
        except Exception as error:  # noqa: B902 - whatever the deserialiser raises
            self.undecodable[role] += 1
            self.get_logger().warning(f'undecodable message on {self.names[role]} not '
                                      f'recorded: {error}', throttle_duration_sec=5.0)
            return None
        return router.event_of(role, message, now_ns, item, nanoseconds=_nanoseconds)

    def _on_sigint(self, signum, frame):
        """
        Stop once the motions under way are recorded, STOP_LIMIT s at most (twice: at once).

        Only the runs whose goal came before Ctrl-C are waited for.

        At real_time_factor 0 the joint states of a motion come seconds after
        its "done": they are still in DDS when the user presses Ctrl-C.
        """
        if self.stopping_since is not None:
            raise KeyboardInterrupt
        self.stopping_since = time.monotonic()
        self.last_run_to_finish = self.router.count     # goals after the grace: not waited for
        self.get_logger().info(
            f'stopping once the motions under way are recorded (at most {STOP_LIMIT:g} s; '
            'Ctrl-C again to stop at once)')

    def _tick(self):
        now_ns = self._now_ns()
        if not self.all_matched and all(
                sub.get_publisher_count() for sub in self.subscriptions_of.values()):
            # DDS has matched a publisher to every subscription (the graph shows them
            # earlier): from now on no first message of a publisher is lost to us
            self.all_matched = True
            self.get_logger().info(ALL_MATCHED)
        self._perform(self.router.tick(now_ns))
        for number, writer in list(self.files.items()):
            if (writer is not None and writer.pending_since_ns is not None
                    and now_ns - writer.pending_since_ns >= self.flush_age_ns):
                self._flush(number, writer)
        if self.stopping_since is not None and time.monotonic() - self.stopping_since < STOP_GRACE:
            # messages sent before Ctrl-C can still be on their way to us
            self.last_run_to_finish = self.router.count
        elif self.stopping_since is not None and (
                time.monotonic() - self.stopping_since >= STOP_LIMIT
                or not any(self._in_motion(run, now_ns) for run in self.router.runs
                           if run.number <= self.last_run_to_finish)):
            raise KeyboardInterrupt         # ros_common.run closes every file

    def _in_motion(self, run, now_ns):
        """Tell whether a run has a motion whose messages may still be on their way."""
        if run.motion is False or not (run.verdict or run.trajectories or run.moving):
            return False
        return run.ended_ns is None or not self.router.stream_passed(run.end_ns, now_ns)

    # -- acting

    def _perform(self, actions):
        for action in actions:
            if isinstance(action, router.Write):
                self._write(action)
            elif isinstance(action, router.Open):
                self._open(action.run)
            elif isinstance(action, router.Close):
                self._close(action.run, action.reason)
            elif action.kind != 'stream':
                self.get_logger().warning(
                    f'{action.kind} of goal {ros_common.short_id(action.goal_id)} not '
                    f'recorded: {action.reason}')

    def _offered_qos(self, role):
        try:
            infos = self.get_publishers_info_by_topic(self.names[role])
        except Exception:  # noqa: B902 - a graph query failing must not stop recording
            infos = []
        profiles = [qos_to_dict(info.qos_profile) for info in infos]
        return profiles or [qos_to_dict(SUBSCRIPTIONS[role][1])]

    def _open(self, run):
        """Create the run's file; the run is dropped (logged) when it cannot be written."""
        self.files[run.number] = None
        label = ros_common.short_id(run.label)
        directory = self.output_dir()
        if not self._check_output_dir(directory):
            self.get_logger().error(f'run of goal {label} not recorded')
            return
        name = mcap_io.run_file_name(run.label, run.opened_ns)
        for attempt in range(1, 100):
            path = directory / name
            if attempt > 1:
                path = directory / name.replace('.mcap', f'~{attempt}.mcap')
            try:
                writer = mcap_io.BagWriter(path, chunk_size=self.settings.chunk_size)
                break
            except FileExistsError:
                continue
            except OSError as error:
                self.get_logger().error(
                    f'cannot create {path}: {error.strerror or error}; run of goal '
                    f'{label} not recorded')
                return
        else:
            self.get_logger().error(f'too many files named like {name}: run of goal {label} '
                                    'not recorded')
            return
        self._qos_cache = {role: self._offered_qos(role) for role in SUBSCRIPTIONS}
        self.files[run.number] = writer
        try:
            writer.add_metadata(mcap_io.PARAMETERS_RECORD, mcap_io.parameters_record(
                self.parameters, self.joint_names, self.settings.joint2_angle))
        except Exception as error:  # noqa: B902 - disk errors and the like
            self._fail(run.number, writer, error)
            return
        self.get_logger().info(f'recording goal {label} to {writer.path}')

    def _write(self, action):
        writer = self.files.get(action.run.number)
        if writer is None:
            return
        role, data, now_ns = action.item
        try:
            writer.write(self.names[role], TOPIC_TYPES[role], now_ns, data,
                         self._qos_cache.get(role, ()))
        except Exception as error:  # noqa: B902 - disk full and the like
            self._fail(action.run.number, writer, error)
            return
        pending = writer.pending_since_ns
        if action.flush or (pending is not None and self.now_ns - pending >= self.flush_age_ns):
            self._flush(action.run.number, writer)

    def _flush(self, number, writer):
        try:
            writer.flush()
        except Exception as error:  # noqa: B902 - disk full and the like
            self._fail(number, writer, error)

    def _fail(self, number, writer, error):
        self.get_logger().error(f'writing {writer.path} failed: {error}; run dropped')
        self.files[number] = None
        try:
            writer.close()
        except Exception:  # noqa: B902 - the file is broken anyway
            pass

    def _close(self, run, reason):
        writer = self.files.pop(run.number, None)
        if writer is None:
            return
        try:
            writer.add_metadata(mcap_io.RUN_RECORD, {
                'goal_id': run.label, 'frame_id': run.frame_id,
                'goal_time_ns': run.opened_ns, 'end': reason,
                'verdict': 'true' if run.verdict else 'false',
                'outcome': run.outcome or '',
                'start_stamp_ns': '' if run.start_ns is None else run.start_ns,
                'end_stamp_ns': '' if run.end_ns is None else run.end_ns,
            })
            writer.close()
        except Exception as error:  # noqa: B902 - disk errors and the like
            self.get_logger().error(f'closing {writer.path} failed: {error}')
            return
        self.get_logger().info(
            f'closed {writer.path} ({writer.message_count} messages, end: {reason})')

    def close(self):
        """Write every run and close every file (called on shutdown)."""
        self._perform(self.router.finish(self._now_ns()))
        outside = Counter({f'undecodable {role}': n for role, n in self.undecodable.items()})
        for (kind, _), count in self.router.outside.items():
            outside[kind] += count
        if outside:
            self.get_logger().info('messages outside any run: ' + ', '.join(
                f'{kind} {count}' for kind, count in sorted(outside.items())))


main = ros_common.main_for(Recorder)

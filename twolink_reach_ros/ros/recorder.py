"""
Node ``recorder``: one rosbag2-compatible MCAP file per goal run, and nothing dropped.

The node subscribes to every topic of a run with ``raw=True`` (the
serialized CDR bytes, as rosbag2 records them) and hands each message and
the passing of time to the pure :class:`recorder_core.RecorderCore`, which
decides everything: which run a message belongs to (the :mod:`router`'s
rules: whichever message of a goal comes first opens its run, joint states
go by their stamp), the files, the chunks, the outside file for what
belongs to no run. Its docstring has the file names, what a killed
recorder loses and what a full disk does.

An ``output_dir`` that cannot be used at start-up (a file, a path under a
file, a read-only file system, no permission) stops the node before it
subscribes: one line and exit code 2, as for an invalid parameter, since it
would record nothing. Once running, the recorder never stops for its disk:
a directory that stops working (or a change of ``output_dir`` to one that
does not work, logged at once) loses the runs that come until it works again,
each one logged, and a full disk loses only the file being written.

The node subscribes to the relative topic names (``-r __ns:=/left`` moves
it with its arm) and records the resolved names as the MCAP channel
topics; it logs them at start-up. Each file it closes (a run's, a stop's,
a stream's, an outside file) it announces on ``twolink/recorded``
(std_msgs/String, the JSON of records.RecordedRecord, QoS
ros_common.RECORDED_QOS: a reader that comes late still gets the last
ones), once the file is complete: ``twolink_reach send --wait recorded``
waits for it. On Ctrl-C it goes on for ``STOP_GRACE``
seconds (messages sent before it may still be in DDS) and until the
motions under way are recorded (their joint states can be seconds behind
their "done" at real_time_factor 0), ``STOP_LIMIT`` seconds at most (a
second Ctrl-C stops at the next tick); then every file is closed with its
summary and footer, announced, and the announcements are kept until every
reader has them (``ANNOUNCE_LIMIT`` seconds at most) before the node leaves.
"""

import signal
import threading
import time
from types import FrameType
from typing import Any, Callable, Mapping, Sequence, TYPE_CHECKING

from rclpy.duration import Duration
from rclpy.event_handler import (QoSMessageLostInfo, QoSSubscriptionMatchedInfo,
                                 SubscriptionEventCallbacks)
from rclpy.qos import HistoryPolicy, QoSProfile, ReliabilityPolicy
from rclpy.subscription import Subscription
from rclpy.timer import Timer
from std_msgs.msg import String

from twolink_reach_ros.control import node_parameters
from twolink_reach_ros.control.topics import (RECORDED_TOPIC, STREAM_TOPICS, TARGET_TOPIC,
                                              TOPIC_TYPES)
from twolink_reach_ros.core.params import ParameterError
from twolink_reach_ros.core.records import RecordedRecord
from twolink_reach_ros.core.units import NS
from twolink_reach_ros.recording.recorder_core import RecorderCore
from twolink_reach_ros.recording.rosbag2_format import message_class, qos_to_dict
from twolink_reach_ros.ros import ros_common

if TYPE_CHECKING:                       # for the annotations only
    from twolink_reach_ros.recording.rosbag2_format import QosProfile


#: The recorder's own history of a stream topic: keep-all, so that a burst (a simulator
#: at real_time_factor 0 sends about 10 000 messages a second) or a stalled recorder
#: (SIGSTOP, a slow disk) waits in DDS. A keep-last reader would drop its oldest
#: samples unreported once its depth is full; a keep-all reader stops acknowledging
#: instead (at Fast DDS's default resource limits, 5000 samples per topic: the memory
#: bound), so a sample can be lost only in the publisher's keep-last history (depth
#: 1000, ros_common.STREAM_QOS), never held back for us, and DDS reports each such loss
#: (the message-lost event, counted in the files: RecorderCore.on_lost). The event
#: topics are keep-all (ros_common.EVENT_QOS): their writers are held back, nothing
#: is lost.
RECORDER_STREAM_QOS = QoSProfile(depth=1, reliability=ReliabilityPolicy.RELIABLE,
                                 history=HistoryPolicy.KEEP_ALL)
#: Streamed targets: best effort (the server reads them so), so that a best-effort
#: publisher (a joystick node's sensor-data QoS) matches too; deep for 100 Hz.
RECORDER_TARGET_QOS = QoSProfile(depth=1000, reliability=ReliabilityPolicy.BEST_EFFORT,
                                 history=HistoryPolicy.KEEP_LAST)


def _subscriptions() -> dict[str, tuple[Any, QoSProfile]]:
    """Return role -> (message class, QoS) of every topic whose type is installed."""
    found: dict[str, tuple[Any, QoSProfile]] = {}
    for role, type_name in TOPIC_TYPES.items():
        try:
            message_type = message_class(type_name)
        except ImportError:
            continue            # logged at start-up
        found[role] = (message_type, RECORDER_STREAM_QOS if role in STREAM_TOPICS
                       else RECORDER_TARGET_QOS if role == TARGET_TOPIC
                       else ros_common.EVENT_QOS)
    return found


#: topic role -> (message class, QoS profile of the subscription)
SUBSCRIPTIONS = _subscriptions()

#: Logged once, when every recorded topic has a publisher matched (the demo waits for it);
#: the streamed target is left out: it has a publisher only while someone streams one.
ALL_MATCHED = 'every recorded topic has a matched publisher'
#: After Ctrl-C, wall seconds at most to take the stream messages of runs that ended.
STOP_LIMIT = 3.0
#: After Ctrl-C, wall seconds in which goals still count as sent before it (in DDS).
STOP_GRACE = 0.5
#: At the end, wall seconds at most to wait until every reader has the last announcements.
ANNOUNCE_LIMIT = 1.0


class Recorder(ros_common.TableNode):
    """Record every goal run to its own MCAP file, the rest to the outside file."""

    TABLE = node_parameters.RECORDER

    def __init__(self, **options: Any) -> None:
        """``options``: rclpy Node's keywords (``cli_args``, ``parameter_overrides``)."""
        super().__init__(**options)
        self.timer: Timer | None = None
        self.due_timer: Timer | None = None     # a one-shot wake-up for a run file's chunk
        settings = self.settings
        self.names = {role: ros_common.resolved(self, role) for role in SUBSCRIPTIONS}
        self.recorded_pub = self.create_publisher(String, RECORDED_TOPIC,
                                                  ros_common.RECORDED_QOS)
        self.core = RecorderCore(settings, self.names, self._offered_qos, self._log,
                                 self._announce)
        # (received_ns, role, data, publication sequence number) taken, not yet routed
        self.pending: list[tuple[int, str, bytes, int | None]] = []
        self.clock = (0, 0)         # (latest receive time routed, wall time it was routed)
        self.apply(settings, ())
        problem = self.core.output_dir_problem()
        if problem is not None:         # nothing could be recorded: do not start
            raise ParameterError(f'output_dir {self.core.output_dir()} is not usable: {problem}')
        # (the callbacks take the message info too, which rclpy supports and its
        # annotation does not know)
        # (and DDS's message-lost and matched events: what a publisher dropped before we
        # took it, and how many publishers there are, which tells a gap from interleaving)
        self.subscriptions_of: dict[str, Subscription] = {
            role: self.create_subscription(message_type, role,
                                           self._callback(role),  # type: ignore[arg-type]
                                           qos, raw=True,
                                           event_callbacks=SubscriptionEventCallbacks(
                                               message_lost=self._on_lost(role),
                                               matched=self._on_matched(role)))
            for role, (message_type, qos) in SUBSCRIPTIONS.items()}
        self.all_matched = False
        for role in sorted(set(TOPIC_TYPES) - set(SUBSCRIPTIONS)):
            self.get_logger().warning(f'{ros_common.resolved(self, role)} not recorded: its '
                                      f'type {TOPIC_TYPES[role]} is not installed')
        self.stopping_since: float | None = None
        self.stop_now = False       # a second Ctrl-C: stop at the next tick
        self.last_run_to_finish = 0
        if threading.current_thread() is threading.main_thread():
            # rclpy would shut down at once and drop what DDS still holds for us
            signal.signal(signal.SIGINT, self._on_sigint)
        self.get_logger().info(
            f'recording runs to {self.core.output_dir()} from '
            + ', '.join(self.names[role] for role in SUBSCRIPTIONS)
            + f' (verdict_timeout {settings.verdict_timeout:g} s, close_delay '
            f'{settings.close_delay:g} s, flush_period {settings.flush_period:g} s)')

    def apply(self, settings: Any, names: Sequence[str]) -> None:
        """Take validated settings (at start-up and after an accepted change)."""
        self.core.configure(settings)
        if 'output_dir' in names and self.core.check_output_dir():   # else logged: not usable
            self.get_logger().info(f'recording runs to {self.core.output_dir()} from now on')
        if self.timer is None or 'flush_period' in names:
            if self.timer is not None:
                self.destroy_timer(self.timer)
            self.timer = self.create_timer(self.core.timing.tick, self._tick)

    def _log(self, level: str, text: str) -> None:
        # one call site per severity: rclpy refuses to change it at a call site
        logger = self.get_logger()
        if level == 'info':
            logger.info(text)
        elif level == 'warning':
            logger.warning(text)
        else:
            logger.error(text)

    def _announce(self, record: RecordedRecord) -> None:
        """Publish the RecordedRecord of a file closed (the core's ``announce``)."""
        record = record.replace(recorder=self.get_fully_qualified_name())
        try:
            self.recorded_pub.publish(String(data=record.to_json()))
        except Exception as error:  # noqa: B902 - rclpy shut down (SIGTERM): the file is whole
            self.get_logger().warning(f'{record.path} not announced: '
                                      f'{str(error).splitlines()[0] if str(error) else error}')

    def _offered_qos(self, role: str) -> 'list[QosProfile]':
        """Return the QoS profiles the publishers of ``role`` offer (for the file)."""
        try:
            infos = self.get_publishers_info_by_topic(self.names[role])
        except Exception:  # noqa: B902 - a graph query failing must not stop recording
            infos = []
        profiles = [qos_to_dict(info.qos_profile) for info in infos]
        return profiles or [qos_to_dict(SUBSCRIPTIONS[role][1])]

    def _callback(self, role: str) -> Callable[[bytes, Mapping[str, int]], None]:
        """
        Return the callback of a role's subscription: it takes every message waiting.

        rclpy's executor hands each ready subscription one message per turn, so
        under a backlog the topics drift apart by hundreds of messages (a run's
        trajectory was routed seconds before its goal and verdict). So each
        callback empties its subscription's queue into :attr:`pending`, with
        the time DDS received each message, and :meth:`_tick` routes them in
        that order: across topics the order of arrival, whatever the backlog.
        """
        pending = self.pending

        def callback(data: bytes, info: Mapping[str, int]) -> None:
            pending.append((info['received_timestamp'], role, data,
                            info.get('publication_sequence_number')))
            self._take(role)
        return callback

    def _on_lost(self, role: str) -> Callable[[QoSMessageLostInfo], None]:
        """Return the message-lost callback of a role's subscription (counted by the core)."""
        def lost(info: QoSMessageLostInfo) -> None:
            self.core.on_lost(role, int(info.total_count_change))
        return lost

    def _on_matched(self, role: str) -> Callable[[QoSSubscriptionMatchedInfo], None]:
        """Return the matched callback of a role's subscription (publishers matched now)."""
        def matched(info: QoSSubscriptionMatchedInfo) -> None:
            self.core.on_writers(role, int(info.current_count))
        return matched

    def _take(self, role: str) -> None:
        """Take every message waiting in the subscription of ``role`` into :attr:`pending`."""
        subscription = self.subscriptions_of[role]
        pending = self.pending
        with subscription.handle:
            while True:
                taken = subscription.handle.take_message(subscription.msg_type, True)
                if taken is None:
                    return
                info = taken[1]
                pending.append((info['received_timestamp'], role, taken[0],
                                info.get('publication_sequence_number')))

    def _route_pending(self) -> int | None:
        """
        Route what the callbacks took, in the order DDS received it.

        Returns the latest receive time routed, None when nothing was waiting.
        """
        for role in self.subscriptions_of:  # what DDS holds now, of every topic
            self._take(role)
        if not self.pending:
            return None
        batch, self.pending[:] = sorted(self.pending, key=lambda m: m[0]), []
        self.core.on_batch(batch)
        return batch[-1][0]

    def _on_sigint(self, signum: int, frame: FrameType | None) -> None:
        """
        Stop once the motions under way are recorded, STOP_LIMIT s at most (twice: at once).

        Only the runs whose goal came before Ctrl-C are waited for. The second
        Ctrl-C only marks the stop: :meth:`_tick` raises at its start, where no
        action of the router is half performed (raised here, in the middle of
        a tick, it lost the Close of runs the router had just ended: files
        without their summary).

        At real_time_factor 0 the joint states of a motion come seconds after
        its "done": they are still in DDS when the user presses Ctrl-C.
        """
        if self.stopping_since is not None:
            self.stop_now = True
            return
        self.stopping_since = time.monotonic()
        self.last_run_to_finish = self.core.router.count    # later goals: not waited for
        self.get_logger().info(
            f'stopping once the motions under way are recorded (at most {STOP_LIMIT:g} s; '
            'Ctrl-C again to stop at once)')

    def _tick(self) -> None:
        if self.stop_now:
            raise KeyboardInterrupt         # ros_common.run closes every file
        # the recorder's clock is the time its latest message was received, plus the
        # wall time since it was routed: a backlog does not make a run look older than
        # it is (its last messages are still queued), and time goes on when none come
        received, routed = self.clock
        wall_ns = time.time_ns()
        self.core.wake(wall_ns, received + (wall_ns - routed) if received else wall_ns)
        latest = self._route_pending()
        wall_ns = time.time_ns()
        if latest is not None:
            self.clock = (latest, wall_ns)
        received, routed = self.clock
        now_ns = received + (wall_ns - routed) if received else wall_ns
        if not self.all_matched and all(
                sub.get_publisher_count() for role, sub in self.subscriptions_of.items()
                if role != TARGET_TOPIC):
            # DDS has matched a publisher to every subscription (the graph shows them
            # earlier): from now on no first message of a publisher is lost to us
            self.all_matched = True
            self.get_logger().info(ALL_MATCHED)
        self.core.tick(now_ns)
        self._wake_for_chunks(now_ns)
        if self.stopping_since is None:
            return
        if time.monotonic() - self.stopping_since < STOP_GRACE:
            # messages sent before Ctrl-C can still be on their way to us
            self.last_run_to_finish = self.core.router.count
        elif (time.monotonic() - self.stopping_since >= STOP_LIMIT
              or not any(self.core.in_motion(run, now_ns) for run in self.core.router.runs
                         if run.number <= self.last_run_to_finish)):
            raise KeyboardInterrupt         # ros_common.run closes every file

    def _wake_for_chunks(self, now_ns: int) -> None:
        """Tick again when a run file's chunk is due, if that comes before the next tick."""
        due = self.core.next_due_ns()
        if due is None or self.due_timer is not None:
            return
        delay = (due - now_ns) / NS
        if delay < self.core.timing.tick:
            self.due_timer = self.create_timer(max(delay, 0.0), self._due_tick)

    def _due_tick(self) -> None:
        timer, self.due_timer = self.due_timer, None
        if timer is not None:
            timer.cancel()                  # one shot
            self.destroy_timer(timer)
        self._tick()

    def close(self) -> None:
        """Write every run, close and announce every file (called on shutdown)."""
        self._route_pending()
        self.core.finish(time.time_ns())
        # the last announcements (runs closed by the shutdown, the outside file): to the
        # readers matched now, before the writer goes with the node
        try:
            self.recorded_pub.wait_for_all_acked(Duration(seconds=ANNOUNCE_LIMIT))
        except Exception:  # noqa: B902 - rclpy shut down already (SIGTERM): nobody to wait for
            pass


main = ros_common.main_for(Recorder)

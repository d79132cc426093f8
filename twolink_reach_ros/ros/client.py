"""
The package's goal client: send goals that are heard, follow their verdicts and results.

:class:`ReachClient` works on any rclpy node (yours, spun by your executor) or
on a node of its own (:meth:`ReachClient.create`, spun in a thread). It
publishes goals on ``twolink/goal`` and reads ``twolink/verdict``,
``twolink/result`` and the recorders' ``twolink/recorded`` (relative names:
the node's namespace and remaps apply)::

    with ReachClient.create() as client:
        verdict = client.send((0.8, 0.2))            # VerdictRecord
        result = client.result(verdict.goal_id)      # ResultRecord
        files = client.recorded(verdict.goal_id)     # RecordedRecords, one per recorder

Why a goal sent once, from a process just started, is heard (a goal topic
is fire-and-forget, and DDS discovery is not symmetric: a writer can count
a reader before that reader knows the writer, and a sample sent in between
is lost to it unless it is sent again):

1. Before the first publish the client waits until every goal subscription
   that the graph shows (the server's, every recorder's) has matched its
   writer, and its own verdict and result readers have matched a writer each.
2. The goal writer is reliable and keep-all (:data:`ros_common.EVENT_QOS`):
   a burst is held back while a reader's history is full, never dropped.
3. After publishing, :meth:`send` keeps the goal until every matched reader
   has acknowledged it (``Publisher.wait_for_all_acked``): a reader that
   matched the writer late asks for it and gets it then.
4. Each goal is published once: a goal id is never sent twice by a client,
   and a verdict that does not come within the timeout is an error
   (:class:`NoVerdict`), not a reason to send again.

When is a run on disk: each recorder announces every file it has closed on
``twolink/recorded`` (:data:`ros_common.RECORDED_QOS`: transient local, so
the client gets the last announcements even when it matched the recorder
after they were published). :meth:`recorded` waits until every recorder
that was in the graph when the goal went out has announced the goal's run.
An id can have runs before this client existed (an id used again, against
a recorder that has run all along): for a goal this client sent, only an
announcement published (its DDS source timestamp) after the client was
created counts, so the clocks of the recorder's machine and the client's
must agree to within the client's discovery time (a second).
"""

import atexit
import itertools
import os
import threading
import time
from typing import Any, Callable, Iterable, Mapping, TYPE_CHECKING, TypeVar
import uuid

from rcl_interfaces.msg import Parameter, ParameterType, ParameterValue, SetParametersResult
from rcl_interfaces.srv import SetParameters
from rclpy.duration import Duration
from sensor_msgs.msg import JointState
from std_msgs.msg import String
from std_srvs.srv import Trigger

from twolink_reach_ros.core.records import RecordedRecord, ResultRecord, VerdictRecord
from twolink_reach_ros.core.relay import check_configuration
from twolink_reach_ros.ros import ros_common

if TYPE_CHECKING:                       # for the annotations only
    from rclpy.client import Client
    from rclpy.executors import Executor
    from rclpy.node import Node
    from rclpy.signals import SignalHandlerOptions
    from rclpy.topic_endpoint_info import TopicEndpointInfo

#: A record the client keeps by goal id: a verdict or a result.
R = TypeVar('R', VerdictRecord, ResultRecord)
#: A function called with each verdict and result received: (kind, record).
Hook = Callable[[str, 'VerdictRecord | ResultRecord'], None]

#: How often the client looks at the graph while it waits for the server [s].
POLL_PERIOD = 0.02
#: The graph must not have changed for this long before the first goal goes out [s]:
#: twice the nodes' participant announcement period (0.25 s, config/fastdds.xml), so
#: that a node that announces late (a busy machine) is still found.
GRAPH_QUIET = 0.5
#: ... and the client must have been in the graph this long [s]: a new participant is
#: found by every running node within an announcement period or two of its own start.
DISCOVERY_TIME = 1.0
#: The shortest wait in which a new client can be sure that it is heard [s]: a timeout
#: that ends its discovery earlier says so.
MIN_DISCOVERY = DISCOVERY_TIME + GRAPH_QUIET


class ClientError(RuntimeError):
    """Something the client could not do; the text is one line for the user."""


class NoServer(ClientError):
    """No goal subscription (no reach_server) matched the client within the timeout."""


class NoVerdict(ClientError):
    """A goal was sent but its verdict did not come within the timeout."""


class NoResult(ClientError):
    """The result of a goal did not come within the timeout."""


class NoArm(ClientError):
    """An arm was asked for, and nothing published joint states within the timeout."""


class NoRecorder(ClientError):
    """A recorder was asked for, and none was in the graph within the timeout."""


class NoRecording(ClientError):
    """A recorder did not announce a goal's run within the timeout."""


class NoService(ClientError):
    """A service was not offered within the timeout."""


class NoAnswer(ClientError):
    """A service did not answer a call within the timeout."""


def _qualified(namespace: str, name: str) -> str:
    """Return a node's fully qualified name (``/ns/name``) from the graph's two parts."""
    return (namespace if namespace.endswith('/') else namespace + '/') + name


class ReachClient:
    """Goals out, verdicts and results in, and the stop service (see the module docstring)."""

    def __init__(self, node: 'Node', joint_names: Iterable[str] = ('joint1', 'joint2')) -> None:
        self.node = node
        self.joint_names = [str(name) for name in joint_names]
        self.lock = threading.Condition()
        # goal id -> the first VerdictRecord (ResultRecord) of that id
        self.verdicts: dict[str, VerdictRecord] = {}
        self.results: dict[str, ResultRecord] = {}
        # (source timestamp [ns], RecordedRecord), as they came
        self.recordings: list[tuple[int, RecordedRecord]] = []
        self.hooks: list[Hook] = []     # f(kind, record) for every verdict and result received
        self.sent: set[str] = set()
        # goal id -> the recorders in the graph when it was sent
        self.recorders_of: dict[str, tuple[str, ...]] = {}
        self._ids = itertools.count(1)
        self._prefix = f'goal-{uuid.uuid4().hex[:6]}'
        self._ready = False
        self._recorders: tuple[str, ...] = ()     # the recorders in the graph at the last look
        self._gap = 0
        self._created = time.monotonic()
        self._created_ns = time.time_ns()       # the recorders' clock, near enough
        self._waiting_told = False
        self.goal_pub = node.create_publisher(JointState, ros_common.GOAL_TOPIC,
                                              ros_common.EVENT_QOS)
        self.readers = [
            node.create_subscription(String, ros_common.VERDICT_TOPIC,
                                     self._on('verdict', VerdictRecord, self.verdicts),
                                     ros_common.EVENT_QOS),
            node.create_subscription(String, ros_common.RESULT_TOPIC,
                                     self._on('result', ResultRecord, self.results),
                                     ros_common.EVENT_QOS)]
        # (the callback takes the message info too, which rclpy supports and its
        # annotation does not know)
        self.recorded_reader = node.create_subscription(
            String, ros_common.RECORDED_TOPIC, self._on_recorded,  # type: ignore[arg-type]
            ros_common.RECORDED_QOS)
        self.stop_client = node.create_client(Trigger, ros_common.STOP_SERVICE)
        self._joint_states = ros_common.resolved(node, ros_common.JOINT_STATES_TOPIC)
        # (executor, thread, rclpy initialised here, stop) when the client spins its own node
        self._owned: 'tuple[Executor, threading.Thread, bool, threading.Event] | None' = None
        self._closed = False

    @classmethod
    def create(cls, name: str | None = None, namespace: str | None = None,
               args: list[str] | None = None,
               joint_names: Iterable[str] = ('joint1', 'joint2'),
               signal_handlers: 'SignalHandlerOptions | None' = None) -> 'ReachClient':
        """
        Return a client on a node of its own, spun in a background thread.

        rclpy is initialised here when it is not yet (``args``: the command
        line, for ``--ros-args``; ``signal_handlers``: rclpy's
        ``SignalHandlerOptions`` for it, None for rclpy's default, which
        shuts rclpy down on SIGINT and SIGTERM). :meth:`close` (or the
        ``with`` block) ends the node and, if it was initialised here, rclpy;
        at the latest the interpreter's exit does (atexit), so that no
        exception, Ctrl-C included, leaves a node to Fast DDS's destructors
        (``terminate called without an active exception``). Interrupted while
        it creates them, it destroys what it made and raises.
        """
        import rclpy
        from rclpy.executors import ExternalShutdownException, SingleThreadedExecutor
        initialised = not rclpy.ok()
        node = client = None
        try:
            if initialised:
                ros_common.use_fastdds_profile()
                rclpy.init(args=args, signal_handler_options=signal_handlers)
            node = rclpy.create_node(name or f'twolink_client_{os.getpid()}',
                                     namespace=namespace or '', start_parameter_services=False)
            client = cls(node, joint_names)
            executor = SingleThreadedExecutor()
            executor.add_node(node)
            stop = threading.Event()

            def spin() -> None:
                # spin_once until close() asks, so that the executor is shut down only
                # once this thread has left it (Executor.shutdown from another thread
                # destroys its guard condition under a spin in progress)
                try:
                    while not stop.is_set() and rclpy.ok():
                        executor.spin_once(timeout_sec=0.05)
                except ExternalShutdownException:       # Ctrl-C: rclpy shut down under us
                    pass

            thread = threading.Thread(target=spin, daemon=True, name='reach-client-spin')
            client._owned = (executor, thread, initialised, stop)
            atexit.register(client.close)
            thread.start()
            return client
        except BaseException:
            if client is not None and client._owned is not None:
                client.close()
            else:
                if node is not None:
                    ros_common.destroy_within(node)
                if initialised:
                    rclpy.try_shutdown()
            raise

    def __enter__(self) -> 'ReachClient':
        return self

    def __exit__(self, *exc_info: object) -> None:
        self.close()

    def close(self) -> bool:
        """
        Destroy what the client made (its node too when it made it).

        Returns False when destroying the node hung in Fast DDS
        (:func:`ros_common.destroy_within`); rclpy is then left as it is, and
        a command-line program should end with ``os._exit``.
        """
        if self._closed:
            return True
        self._closed = True
        if self._owned is None:
            self.goal_pub.destroy()
            for reader in (*self.readers, self.recorded_reader):
                reader.destroy()
            self.stop_client.destroy()
            return True
        import rclpy
        executor, thread, initialised, stop = self._owned
        self._owned = None
        atexit.unregister(self.close)
        stop.set()
        if thread.ident is not None:    # (not when interrupted before it started)
            thread.join(timeout=5.0)
        executor.shutdown()
        if not ros_common.destroy_within(self.node):
            return False
        if initialised:
            rclpy.try_shutdown()
        return True

    # -- receiving ---------------------------------------------------------------

    def _on(self, kind: str, record_class: type[R],
            store: dict[str, R]) -> Callable[[String], None]:
        def callback(msg: String) -> None:
            record = record_class.from_json(msg.data)
            if record is None:
                return
            with self.lock:
                store.setdefault(str(record.goal_id), record)
                for hook in self.hooks:
                    hook(kind, record)
                self.lock.notify_all()
        return callback

    def _on_recorded(self, msg: String, info: Mapping[str, int]) -> None:
        record = RecordedRecord.from_json(msg.data)
        if record is None:
            return
        with self.lock:
            self.recordings.append((int(info['source_timestamp']), record))
            self.lock.notify_all()

    def _wait(self, store: Mapping[str, R], goal_id: str, timeout: float) -> R | None:
        deadline = time.monotonic() + timeout
        with self.lock:
            while goal_id not in store:
                left = deadline - time.monotonic()
                if left <= 0:
                    return None
                self.lock.wait(min(left, 0.1))
            return store[goal_id]

    # -- the graph ---------------------------------------------------------------

    def matched(self) -> tuple[int, int]:
        """
        Return (goal subscriptions in the graph, those matched with our writer).

        The graph is what this process's DDS participant has discovered; the
        match is its writer's own view. They differ while discovery is under
        way, and they can differ for good when a reader's QoS is incompatible.
        """
        return (self.node.count_subscribers(self.goal_pub.topic_name),
                self.goal_pub.get_subscription_count())

    def servers(self) -> set[tuple[str, str]]:
        """Return the nodes (namespace, name) that subscribe to our goals and publish verdicts."""
        def nodes(infos: 'list[TopicEndpointInfo]') -> set[tuple[str, str]]:
            return {(info.node_namespace, info.node_name) for info in infos}
        goals = nodes(self.node.get_subscriptions_info_by_topic(self.goal_pub.topic_name))
        verdicts = nodes(self.node.get_publishers_info_by_topic(self.readers[0].topic_name))
        return goals & verdicts

    def recorders(self) -> list[str]:
        """
        Return the fully qualified names of the recorders in the graph, sorted.

        A recorder is a node that subscribes to our goals and announces files
        on ``twolink/recorded``.
        """
        def nodes(infos: 'list[TopicEndpointInfo]') -> set[tuple[str, str]]:
            return {(info.node_namespace, info.node_name) for info in infos}
        goals = nodes(self.node.get_subscriptions_info_by_topic(self.goal_pub.topic_name))
        announcing = nodes(self.node.get_publishers_info_by_topic(
            self.recorded_reader.topic_name))
        return sorted(_qualified(*node) for node in goals & announcing)

    def _graph(self) -> tuple[Any, ...]:
        """
        Return what readiness depends on.

        (goal subscriptions shown, matched, our readers matched, nodes, a
        server, recorders, recorder writers our reader matched, arms)
        """
        shown, matched = self.matched()
        readers = all(reader.get_publisher_count() >= 1 for reader in self.readers)
        return (shown, matched, readers, len(self.node.get_node_names()), bool(self.servers()),
                len(self.recorders()), self.recorded_reader.get_publisher_count(),
                self.node.count_publishers(self._joint_states))

    def wait_for_server(self, timeout: float = 10.0, recorder: bool = False,
                        arm: bool = False) -> None:
        """
        Wait until the server (and every other goal subscription) can hear us.

        Ready when a node that subscribes to the goals and publishes verdicts
        (the server) is in the graph, every goal subscription the graph shows
        has matched our writer, our verdict and result readers have matched a
        writer each, the graph has not changed for :data:`GRAPH_QUIET`
        seconds and the client is :data:`DISCOVERY_TIME` old: a process just
        started discovers the others one by one (each announces itself
        periodically, every 0.25 s with the package's Fast DDS profile), and a
        recorder found after the goal was sent would miss it (a volatile
        writer does not send a reader what it published before it matched).
        Raises :class:`NoServer` when no server matched in time; a timeout
        that ended before a new client can have settled (:data:`MIN_DISCOVERY`
        since its creation) says so. A subscription that the graph shows but
        that never matches (an incompatible QoS) does not stop the client:
        after ``timeout`` it goes on with the ones that did, with a warning.
        With ``recorder``, a recorder (:meth:`recorders`) must be in the graph
        too, its announcements matched: :class:`NoRecorder` when none came
        within ``timeout`` (the client logs that it waits for one once the
        server is ready). With ``arm``, a publisher of the joint states the
        server reads too (the arm, or the simulator: before its first joint
        state the server refuses every goal): :class:`NoArm`.
        """
        deadline = time.monotonic() + timeout
        state: tuple[Any, ...] = ()
        since = time.monotonic()
        while True:
            now = time.monotonic()
            current = self._graph()
            if current != state:
                state, since = current, now
            shown, matched, readers, _, server, recorders, announcing, arms = state
            settled = (server and readers and matched >= shown and now - since >= GRAPH_QUIET
                       and now - self._created >= DISCOVERY_TIME)
            missing = self._missing(state, recorder, arm)
            if settled and not missing:
                break
            if settled and not self._waiting_told:
                self._waiting_told = True
                self.node.get_logger().info(f'the server is ready; waiting for {missing}, '
                                            f'{timeout:g} s at most')
            if now >= deadline:
                self._give_up(timeout, state, missing, now)
                break
            time.sleep(POLL_PERIOD)
        shown, matched = self.matched()
        self._gap = max(0, shown - matched)     # subscriptions that never match
        self._recorders = tuple(self.recorders())
        self._ready = True

    def _missing(self, state: tuple[Any, ...], recorder: bool, arm: bool) -> str:
        """Say what ``recorder`` and ``arm`` ask for that the graph lacks ('' when none)."""
        *_, recorders, announcing, arms = state
        if arm and not arms:
            return (f'the arm (nothing publishes {self._joint_states}, which the server '
                    'needs before it can plan)')
        if recorder and not (recorders and announcing >= recorders):
            return (f'a recorder (no node subscribes to {self.goal_pub.topic_name} and '
                    f'announces on {self.recorded_reader.topic_name})')
        return ''

    def _give_up(self, timeout: float, state: tuple[Any, ...], missing: str,
                 now: float) -> None:
        """At the deadline of wait_for_server: raise why, or warn and go on (see there)."""
        shown, matched, readers, _, server, *_ = state
        too_short = ''
        if now - self._created < MIN_DISCOVERY:
            too_short = (f'; {timeout:g} s is too short for discovery: a new client needs '
                         f'{MIN_DISCOVERY:g} s or more')
        heard = server and readers and matched >= 1
        if heard and missing:
            error = NoArm if missing.startswith('the arm') else NoRecorder
            raise error(f'no {missing.partition(" ")[2]} within {timeout:g} s{too_short}; the '
                        'goal was not sent')
        if heard and not too_short:
            if matched < shown:
                self.node.get_logger().warning(
                    f'{shown - matched} of the {shown} subscriptions of '
                    f'{self.goal_pub.topic_name} did not match this client '
                    '(incompatible QoS?): sending to the others')
            return
        if heard:
            raise NoServer(f'a reach_server on {self.goal_pub.topic_name} was found, but '
                           f'discovery had not settled within {timeout:g} s{too_short}')
        raise NoServer(
            f'no reach_server on {self.goal_pub.topic_name} within {timeout:g} s '
            f'({matched} of {shown} goal subscription(s) matched; verdicts and results '
            f'{"found" if readers else "not found"}){too_short}')

    def _still_heard(self, timeout: float) -> None:
        """After the first wait: wait for goal subscriptions that came since (a new recorder)."""
        deadline = time.monotonic() + timeout
        changed = False
        while True:
            shown, matched = self.matched()
            if matched + self._gap >= shown or time.monotonic() >= deadline:
                break
            changed = True
            time.sleep(POLL_PERIOD)
        if changed:                 # a new goal subscription: a new recorder, maybe
            self._recorders = tuple(self.recorders())

    # -- goals -------------------------------------------------------------------

    def new_goal_id(self) -> str:
        """Return a goal id that this client has not used (``goal-<hex>-<n>``)."""
        while True:
            goal_id = f'{self._prefix}-{next(self._ids)}'
            if goal_id not in self.sent:
                return goal_id

    def publish(self, target: Iterable[float], goal_id: object = None, timeout: float = 10.0,
                recorder: bool = False, arm: bool = False) -> str:
        """
        Publish one goal (``target`` in the server's joint2_angle convention); return its id.

        The target is checked first, as ``twolink_reach plan`` checks it
        (``relay.check_configuration``: finite, within the planner's range):
        a TargetError (a ValueError) at once. Then it waits for the server
        (:meth:`wait_for_server`, with ``recorder`` and ``arm``) and,
        while a reader's full history holds the writer back, until the goal
        is out; it does not wait for acknowledgements or the verdict
        (:meth:`send` does).
        """
        goal_id = self.new_goal_id() if goal_id is None else str(goal_id)
        position = [float(value) for value in target]
        if len(position) != len(self.joint_names):
            raise ValueError(f'a target has {len(self.joint_names)} positions '
                             f'({", ".join(self.joint_names)}), not {len(position)}')
        check_configuration('target', position)
        msg = JointState()
        msg.header.frame_id = goal_id
        msg.name = list(self.joint_names)
        msg.position = position
        return self.publish_message(msg, timeout, recorder, arm)

    def publish_message(self, msg: JointState, timeout: float = 10.0, recorder: bool = False,
                        arm: bool = False) -> str:
        """
        Publish a goal JointState as it is (any names and positions); return its id.

        For tools and tests that send goals of their own making, malformed ones
        included: the same waits as :meth:`publish`, and its id (the
        header.frame_id, which must be set) is never sent twice.
        """
        goal_id = str(msg.header.frame_id)
        if not goal_id:
            raise ValueError('a goal id must not be empty: the verdict is found by it')
        if goal_id in self.sent:
            raise ValueError(f'goal id {goal_id!r} was sent before: a goal is sent once')
        if not self._ready or (recorder and not self._recorders):
            self.wait_for_server(timeout, recorder, arm)
        else:
            self._still_heard(timeout)
        self.sent.add(goal_id)
        self.recorders_of[goal_id] = self._recorders
        if not ros_common.publish_held(self.goal_pub, msg, self.node.get_logger(),
                                       limit=timeout):
            raise ClientError(f'goal {goal_id} not sent: a reader of '
                              f'{self.goal_pub.topic_name} held it back for {timeout:g} s')
        return goal_id

    def unheard_recorders(self, goal_id: object) -> list[str]:
        """
        Return the recorders in the graph now that were not when ``goal_id`` was sent.

        A recorder this client found only after it sent a goal did not hear
        that goal (a volatile writer sends a reader nothing from before they
        matched): a recorder started since, or one that a busy machine kept
        from announcing itself within the discovery wait. [] for an id this
        client did not send.
        """
        sent = self.recorders_of.get(str(goal_id))
        if sent is None:
            return []
        return sorted(set(self.recorders()) - set(sent))

    def wait_acked(self, timeout: float = 10.0) -> bool:
        """Wait until every matched reader acknowledged every goal; False on timeout."""
        deadline = time.monotonic() + timeout
        while True:             # in slices: a Ctrl-C is not held up by a reader that is slow
            left = deadline - time.monotonic()
            if self.goal_pub.wait_for_all_acked(Duration(seconds=min(max(left, 0.0), 0.1))):
                return True
            if left <= 0.1:
                return False

    def verdict(self, goal_id: object, timeout: float = 10.0) -> VerdictRecord:
        """Return the verdict of ``goal_id`` (a VerdictRecord); NoVerdict after ``timeout``."""
        record = self._wait(self.verdicts, str(goal_id), timeout)
        if record is None:
            raise NoVerdict(f'no verdict for goal {goal_id} within {timeout:g} s')
        return record

    def result(self, goal_id: object, timeout: float = 60.0) -> ResultRecord:
        """Return the result of ``goal_id`` (a ResultRecord); NoResult after ``timeout``."""
        record = self._wait(self.results, str(goal_id), timeout)
        if record is None:
            raise NoResult(f'no result for goal {goal_id} within {timeout:g} s')
        return record

    def recorded(self, goal_id: object, timeout: float = 10.0,
                 recorders: 'Iterable[str] | None' = None) -> tuple[RecordedRecord, ...]:
        """
        Wait until every recorder has announced the run of ``goal_id``; return their records.

        The recorders are ``recorders`` (fully qualified node names), by
        default those in the graph when this client sent the goal (for an id
        it did not send, a stop's ``stop-N`` for instance, those in the graph
        now). For an id it did not send it answers once its reader has matched
        them and it is :data:`MIN_DISCOVERY` old (the recorders' last
        announcements have come by then), with the latest run of that id.
        Returns their RecordedRecords sorted by recorder name
        (``path`` is the file, ``error`` says when it is not complete).
        :class:`NoRecorder` when there is no recorder to wait for,
        :class:`NoRecording` after ``timeout`` (naming the recorders that did
        not announce it). Which announcement counts: the module docstring.
        """
        goal_id = str(goal_id)
        names = self.recorders_of.get(goal_id) if recorders is None else sorted(recorders)
        if names is None:
            names = tuple(self.recorders())
        if not names:
            raise NoRecorder(f'no recorder in the graph for goal {goal_id} (no node subscribes '
                             f'to {self.goal_pub.topic_name} and announces on '
                             f'{self.recorded_reader.topic_name})')
        since = self._created_ns if goal_id in self.sent else None
        deadline = time.monotonic() + timeout
        with self.lock:
            while True:
                found: dict[str, RecordedRecord] = {}
                for stamp_ns, record in reversed(self.recordings):      # the latest first
                    if (record.goal_id == goal_id and record.kind != 'outside'
                            and isinstance(record.recorder, str) and record.recorder in names
                            and (since is None or stamp_ns >= since)):
                        found.setdefault(record.recorder, record)
                if len(found) == len(names) and (since is not None or (
                        time.monotonic() - self._created >= MIN_DISCOVERY
                        and self.recorded_reader.get_publisher_count() >= len(names))):
                    return tuple(found[name] for name in names)
                left = deadline - time.monotonic()
                if left <= 0:
                    silent = ', '.join(name for name in names if name not in found)
                    raise NoRecording(f'{silent} did not announce the run of goal {goal_id} '
                                      f'within {timeout:g} s')
                self.lock.wait(min(left, 0.1))

    def send(self, target: Iterable[float], goal_id: object = None, timeout: float = 10.0,
             recorder: bool = False, arm: bool = False) -> VerdictRecord:
        """
        Send one goal and return its verdict (a VerdictRecord).

        The target is checked at once (:meth:`publish`). The goal is kept
        until every reader acknowledged it, then the verdict is awaited;
        ``timeout`` counts all of it, the wait for the server (with
        ``recorder`` and ``arm``: :meth:`wait_for_server`) included:
        :class:`NoServer` (:class:`NoRecorder`, :class:`NoArm`) or
        :class:`NoVerdict` after it.
        """
        deadline = time.monotonic() + timeout
        goal_id = self.publish(target, goal_id, timeout, recorder, arm)
        self.wait_acked(max(0.0, deadline - time.monotonic()))
        record = self._wait(self.verdicts, goal_id, max(0.0, deadline - time.monotonic()))
        if record is None:
            raise NoVerdict(f'no verdict for goal {goal_id} within {timeout:g} s')
        return record

    def stop(self, timeout: float = 10.0) -> tuple[bool, str]:
        """
        Call the server's stop service; return (success, message).

        The message names the stop's id (``stop-N``: its result comes on
        ``twolink/result`` like any goal's) when the arm is braking.
        """
        try:
            response = call(self.stop_client, Trigger.Request(), timeout)
        except NoService as error:
            raise NoServer(str(error)) from None
        return bool(response.success), str(response.message)


# -- the services of other nodes, from a node spun in another thread ------------------

def call(client: 'Client', request: Any, timeout: float) -> Any:
    """
    Call a service through ``client`` and return its response.

    The client's node must be spun by another thread (as
    :meth:`ReachClient.create`'s is): this only waits. Raises
    :class:`NoService` when the service is not offered within ``timeout``
    seconds, :class:`NoAnswer` when the call is not answered within
    ``timeout`` more.
    """
    if not client.wait_for_service(timeout_sec=timeout):
        raise NoService(f'no service {client.srv_name} within {timeout:g} s')
    future = client.call_async(request)
    deadline = time.monotonic() + timeout
    while not future.done():
        if time.monotonic() >= deadline:
            raise NoAnswer(f'no answer from {client.srv_name} within {timeout:g} s')
        time.sleep(0.005)
    return future.result()


def call_service(node: 'Node', service_type: Any, name: str, request: Any,
                 timeout: float = 10.0) -> Any:
    """Call the service ``name`` once, through a client of its own on ``node`` (:func:`call`)."""
    client = node.create_client(service_type, name)
    try:
        return call(client, request, timeout)
    finally:
        node.destroy_client(client)


def parameter_value(value: Any) -> ParameterValue:
    """Return the ParameterValue message of a Python value (str, bool, int, float, lists)."""
    if isinstance(value, bool):
        return ParameterValue(type=ParameterType.PARAMETER_BOOL, bool_value=value)
    if isinstance(value, str):
        return ParameterValue(type=ParameterType.PARAMETER_STRING, string_value=value)
    if isinstance(value, int):
        return ParameterValue(type=ParameterType.PARAMETER_INTEGER, integer_value=value)
    if isinstance(value, (list, tuple)):
        if all(isinstance(v, str) for v in value):
            return ParameterValue(type=ParameterType.PARAMETER_STRING_ARRAY,
                                  string_array_value=list(value))
        return ParameterValue(type=ParameterType.PARAMETER_DOUBLE_ARRAY,
                              double_array_value=[float(v) for v in value])
    return ParameterValue(type=ParameterType.PARAMETER_DOUBLE, double_value=float(value))


def set_parameters(node: 'Node', target_node: str, values: Mapping[str, Any],
                   timeout: float = 10.0) -> list[SetParametersResult]:
    """
    Set parameters of the node ``target_node`` (its full name) as ``ros2 param set`` does.

    Returns one SetParametersResult per value, in order: whether the node
    took it, and why not.
    """
    request = SetParameters.Request(parameters=[
        Parameter(name=name, value=parameter_value(value)) for name, value in values.items()])
    return list(call_service(node, SetParameters, f'/{target_node}/set_parameters', request,
                             timeout).results)

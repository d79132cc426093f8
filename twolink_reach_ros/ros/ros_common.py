"""
What every node of the package shares: QoS, the parameter binding, the main loop.

Each node is a :class:`TableNode`: its parameters are one declarative table,
bound by :func:`bind_parameters`; :func:`run` starts it and spins it.

This is the only module besides the nodes that imports rclpy. Topic names
are in :mod:`topics` (pure, relative); the parameter tables in
:mod:`node_parameters` (pure).
"""

from contextlib import ExitStack
import faulthandler
import os
from pathlib import Path
import signal
from subprocess import Popen
import sys
import threading
import time
from typing import (Any, Callable, ClassVar, Coroutine, MutableMapping, Protocol,
                    Sequence)

from rcl_interfaces.msg import ParameterDescriptor, SetParametersResult
import rclpy
from rclpy._rclpy_pybind11 import RCLError
from rclpy.callback_groups import CallbackGroup
from rclpy.executors import ExternalShutdownException
from rclpy.impl.implementation_singleton import rclpy_implementation as _rclpy
from rclpy.impl.rcutils_logger import RcutilsLogger
from rclpy.node import Node
from rclpy.parameter import Parameter
from rclpy.publisher import Publisher
from rclpy.qos import DurabilityPolicy, HistoryPolicy, QoSProfile, ReliabilityPolicy
from rclpy.waitable import NumberOfEntities

from twolink_reach_ros.control.goals import short_id  # noqa: F401 - the nodes' log helper
from twolink_reach_ros.control.parameter_table import (missing_advice, MissingParameters,
                                                       REQUIRED, Table)
from twolink_reach_ros.control.topics import (CLOCK_TOPIC, GOAL_TOPIC,  # noqa: F401
                                              JOINT_STATES_TOPIC, RECORDED_TOPIC,
                                              RESULT_TOPIC, STATUS_TOPIC, STOP_SERVICE,
                                              TRAJECTORY_TOPIC, VERDICT_TOPIC)
from twolink_reach_ros.core.params import ParameterError
from twolink_reach_ros.ros.start import check_command_line, fail

#: Goals, verdicts, trajectories, results and status: events, each of which counts once
#: (one verdict per goal, one trajectory per motion): reliable and keep-all, on the writer
#: and on the reader. A keep-last writer drops its oldest sample when a burst outruns the
#: acknowledgements, whatever the reader does (a burst of 20 000 at depth 1000 kept 5711,
#: measured here); keep-all holds it until every reader has it. A reader's history full
#: (Fast DDS's resource limits: some thousands of samples) is not acknowledged either, so
#: the writer retransmits it later and, once its own history is full too, holds back
#: the next publish() (up to Fast DDS's max_blocking_time, 0.1 s, then an error that
#: :func:`publish_held` retries): a burst is slowed down, never dropped.
EVENT_QOS = QoSProfile(depth=1, reliability=ReliabilityPolicy.RELIABLE,
                       history=HistoryPolicy.KEEP_ALL)
#: Joint states and clock, the writers and the readers that need every sample (the
#: recorder): reliable, with room for 1 s at 1 kHz of a slow reader. A reliable reader
#: gets the samples in order, so one lost on the network holds back every later one
#: until the writer's heartbeat brings it again (3 s by Fast DDS's default, 0.05 s with
#: the package's profile, FASTDDS_PROFILE below): fine for a file,
#: fatal for a controller.
STREAM_QOS = QoSProfile(depth=1000, reliability=ReliabilityPolicy.RELIABLE,
                        history=HistoryPolicy.KEEP_LAST)
#: A reader of a stream that acts on the freshest sample only (the server's joint
#: states): best effort, keep last 1. It matches the reliable writer of STREAM_QOS, which
#: then sends it each sample once and never waits for it: a sample lost on the network
#: is just replaced by the next one (10 ms later at 100 Hz), nothing is held back behind
#: a retransmission, and a reader busy planning takes only the latest state.
LATEST_QOS = QoSProfile(depth=1, reliability=ReliabilityPolicy.BEST_EFFORT,
                        history=HistoryPolicy.KEEP_LAST)
#: The recorder's announcements of closed files (twolink/recorded), on the writer and the
#: reader: reliable and transient local, so that a reader that matches the recorder late
#: (a client whose discovery finished after the run closed, or one started afterwards to
#: ask) still gets them: the writer keeps the last RECORDED_DEPTH for every reader that
#: comes. Keep-last, not keep-all: a transient-local keep-all writer keeps every sample for
#: later readers, and once Fast DDS's resource limits are full its publish() blocks, which
#: would stop the recorder after some thousands of runs. A reader that falls
#: RECORDED_DEPTH announcements behind loses the oldest (a burst of that many runs closing
#: at once, about 250 bytes each).
RECORDED_DEPTH = 1000
RECORDED_QOS = QoSProfile(depth=RECORDED_DEPTH, reliability=ReliabilityPolicy.RELIABLE,
                          durability=DurabilityPolicy.TRANSIENT_LOCAL,
                          history=HistoryPolicy.KEEP_LAST)


#: The Fast DDS profile of the package (config/fastdds.xml): a reliable writer's periodic
#: heartbeat every 0.05 s instead of 3 s, so that an event lost on the network comes
#: again within tens of milliseconds, not seconds (the file says why).
FASTDDS_PROFILE = 'fastdds.xml'
#: The variables by which Fast DDS finds a profile file (either one: the user's wins).
PROFILE_VARIABLES = ('FASTRTPS_DEFAULT_PROFILES_FILE', 'FASTDDS_DEFAULT_PROFILES_FILE')


def fastdds_profile_path() -> Path | None:
    """Return the package's Fast DDS profile: in the source tree, else the installed share."""
    source = Path(__file__).resolve().parents[2] / 'config' / FASTDDS_PROFILE
    if source.is_file():
        return source
    try:
        from ament_index_python.packages import get_package_share_directory
        installed = Path(get_package_share_directory('twolink_reach_ros')) / 'config'
    except Exception:  # noqa: B902 - not installed with its share: no profile
        return None
    installed = installed / FASTDDS_PROFILE
    return installed if installed.is_file() else None


def use_fastdds_profile(environ: MutableMapping[str, str] | None = None) -> Path | None:
    """
    Let Fast DDS load the package's profile; return its path, or None when it does not.

    Call before the first node of the process is created. Nothing changes when
    another RMW than Fast DDS is chosen, or when a profile of the user's is set
    (FASTRTPS_DEFAULT_PROFILES_FILE or FASTDDS_DEFAULT_PROFILES_FILE, even
    empty) or lies in the working directory (DEFAULT_FASTRTPS_PROFILES.xml,
    which Fast DDS loads by itself).
    """
    environ = os.environ if environ is None else environ
    if not environ.get('RMW_IMPLEMENTATION', 'rmw_fastrtps_cpp').startswith('rmw_fastrtps'):
        return None
    if any(name in environ for name in PROFILE_VARIABLES):
        return None
    if Path('DEFAULT_FASTRTPS_PROFILES.xml').is_file():
        return None
    path = fastdds_profile_path()
    if path is not None:
        environ['FASTRTPS_DEFAULT_PROFILES_FILE'] = str(path)
    return path


#: How long a node keeps trying to publish an event that a lagging reader holds back
#: (each attempt blocks for Fast DDS's max_blocking_time, 0.1 s) [s].
EVENT_PUBLISH_LIMIT = 5.0


def publish_held(publisher: Publisher, message: Any, logger: RcutilsLogger | None = None,
                 limit: float = EVENT_PUBLISH_LIMIT) -> bool:
    """
    Publish on a keep-all writer, waiting while a reader's full history holds it back.

    Fast DDS blocks a keep-all publish() while the writer's history is full of
    samples not yet acknowledged, for max_blocking_time, and then fails without
    having stored the sample, so trying again never sends it twice. Returns True
    once published; False (logged) when it is still held back after ``limit`` s:
    a reader that far behind is stuck, and the node must go on serving.
    """
    deadline = time.monotonic() + limit
    while True:
        try:
            publisher.publish(message)
            return True
        except RCLError as error:
            if not rclpy.ok():
                raise               # shutting down: nothing to wait for
            if time.monotonic() >= deadline:
                if logger is not None:
                    logger.error(f'{publisher.topic_name}: a message was not sent: a reader '
                                 f'is {limit:g} s behind ({str(error).splitlines()[0]})')
                return False


class PolledByTheNode(CallbackGroup):
    """
    A callback group the executor does not wait for: the node polls it when it chooses.

    rclpy's executor builds its wait set again, in Python, each time anything
    wakes it, at a cost that grows with every entity of the node (each
    subscription and publisher brings two to four event handlers). With Fast
    DDS a subscription wakes a wait set for each message it receives even
    when only its event handlers are in it, so a subscription of a 100 Hz
    stream that the node reads at its own pace (it takes every message
    waiting from a timer) still costs a wake-up per message, more than the
    message. Its subscription and event handlers (matched, message lost,
    incompatible QoS) go in this group: the executor leaves them all out, the
    node takes the messages itself and runs the handlers that are ready with
    :meth:`run_ready_events`. Set :attr:`wakes` and the executor takes the
    group back, as any other. For a single-threaded node: nothing here is
    exclusive.
    """

    def __init__(self) -> None:
        super().__init__()
        #: While True the executor waits for the group and runs it as any other: a node
        #: whose need changes (every message now, the latest later) switches it.
        self.wakes = False

    def can_execute(self, entity: Any) -> bool:
        """Tell whether the executor may wait for and run ``entity``: while :attr:`wakes`."""
        return self.wakes

    def beginning_execution(self, entity: Any) -> bool:
        """Let the executor run what it has taken (nothing here is exclusive)."""
        return True

    def ending_execution(self, entity: Any) -> None:
        """Nothing to release."""

    def run_ready_events(self, node: Node) -> None:
        """
        Run the callbacks of the group's event handlers that are ready now, without waiting.

        As the executor does (rclpy's Waitable protocol: add to a wait set,
        wait, is it ready, take its data, execute), on a wait set of their own
        with a zero timeout; the callbacks run in this thread before it returns.
        While :attr:`wakes` the executor runs them: nothing to do.
        """
        handlers = [w for w in node.waitables if w.callback_group is self]
        context = node.context.handle
        if self.wakes or not handlers or context is None:   # (no context: shut down)
            return
        count = sum((w.get_num_entities() for w in handlers), NumberOfEntities())
        with ExitStack() as held:
            for handler in handlers:
                held.enter_context(handler)
            held.enter_context(context)
            wait_set = _rclpy.WaitSet(count.num_subscriptions, count.num_guard_conditions,
                                      count.num_timers, count.num_clients, count.num_services,
                                      count.num_events, context)
            for handler in handlers:
                handler.add_to_wait_set(wait_set)
            wait_set.wait(0)
            taken = [(w, w.take_data()) for w in handlers if w.is_ready(wait_set)]
        for handler, data in taken:
            _run_now(handler.execute(data))


def _run_now(coroutine: Coroutine[Any, Any, Any]) -> None:
    """Run a Waitable's ``execute`` to its end (its callback is a plain function)."""
    try:
        coroutine.send(None)
    except StopIteration:
        return
    coroutine.close()
    raise RuntimeError('an event callback waited for something: it must not')


def _current_values(node: Node, table: Table) -> dict[str, Any]:
    return {e.name: node.get_parameter(e.name).value for e in table.entries}


def bind_parameters(node: Node, table: Table,
                    apply: Callable[[Any, list[str]], None] | None = None) -> Any:
    """
    Declare the parameters of ``table`` on ``node``; return the validated settings.

    Raises ParameterError (one line, naming the parameter) for an invalid
    start-up value. Afterwards a change through the parameter service goes
    through one generic pair of callbacks: the on-set callback validates the
    candidate settings as a whole (all parameters, the arm included) and
    refuses an invalid change with its reason, logged; only the post-set
    callback applies it, calling ``apply(settings, names)`` with the new
    settings and the names that changed. A pre-set callback turns integers
    into doubles for double parameters and logs refused changes of read-only
    parameters (rclpy refuses those itself).
    """
    for item in table.entries:
        default = None if item.default is REQUIRED else item.default
        node.declare_parameter(item.name, default, ParameterDescriptor(
            description=item.text(), read_only=item.read_only, dynamic_typing=True,
            additional_constraints=(f'type {item.type}' + (
                f', one of {list(item.choices)}' if item.choices else ''))))
    settings = table.validate(_current_values(node, table))
    logger = node.get_logger()
    kinds = {e.name: e.type for e in table.entries}
    read_only = {e.name for e in table.entries if e.read_only}

    def pre_set(parameters: list[Parameter]) -> list[Parameter]:
        result = []
        for parameter in parameters:
            if parameter.name in read_only:
                logger.warning(f'parameter change refused: {parameter.name} is read-only '
                               '(set it at start-up)')
            if (kinds.get(parameter.name) == 'double' and
                    parameter.type_ == Parameter.Type.INTEGER):
                parameter = Parameter(parameter.name, Parameter.Type.DOUBLE,
                                      float(parameter.value))
            result.append(parameter)
        return result

    def on_set(parameters: list[Parameter]) -> SetParametersResult:
        candidate = _current_values(node, table)
        for parameter in parameters:
            if parameter.name in candidate:
                candidate[parameter.name] = parameter.value
        try:
            table.validate(candidate)
        except ParameterError as error:
            names = ', '.join(p.name for p in parameters)
            logger.warning(f'parameter change refused ({names}): {error}')
            return SetParametersResult(successful=False, reason=str(error))
        return SetParametersResult(successful=True)

    def post_set(parameters: list[Parameter]) -> None:
        names = [p.name for p in parameters if p.name in kinds]
        if not names:
            return
        new = table.validate(_current_values(node, table))
        logger.info('parameters set: ' + ', '.join(
            f'{p.name}={p.value!r}' for p in parameters if p.name in kinds))
        if apply is not None:
            apply(new, names)

    node.add_pre_set_parameters_callback(pre_set)
    node.add_on_set_parameters_callback(on_set)
    node.add_post_set_parameters_callback(post_set)
    return settings


#: How often a node runs its publishers' event handlers that are ready [s].
PUBLISHER_EVENTS_PERIOD = 1.0


class TableNode(Node):
    """
    A node whose parameters are one declarative table, :attr:`TABLE` (its name: the node's).

    Created, it declares the table's parameters (:func:`bind_parameters`:
    validated at start-up, a change validated as a whole in the on-set
    callback, applied in the post-set one, read-only entries refused) and
    keeps the validated settings in :attr:`settings`. An accepted change
    replaces them, then :meth:`apply` takes it. ``options``: rclpy Node's
    keywords (``cli_args``, ``parameter_overrides``).

    The event handlers of its publishers (an incompatible QoS or type: a
    warning in the log) do not wake the executor: each publisher has two,
    and rclpy's executor builds its wait set again, twice for every callback
    it runs, at a cost that grows with each; they run every
    :data:`PUBLISHER_EVENTS_PERIOD` s instead (:class:`PolledByTheNode`).
    """

    #: The node's parameter table (node_parameters): the node's name and its parameters.
    TABLE: ClassVar[Table]

    def __init__(self, **options: Any) -> None:
        # (before rclpy's Node, which creates its parameter_events publisher)
        self.publisher_events = PolledByTheNode()
        super().__init__(self.TABLE.node, **options)
        self.create_timer(PUBLISHER_EVENTS_PERIOD,
                          lambda: self.publisher_events.run_ready_events(self))
        #: The validated settings (a frozen record of the table's values: ``Any`` to
        #: mypy, since the table makes its class at run time).
        self.settings: Any = bind_parameters(self, self.TABLE, self._changed)

    def create_publisher(self, *args: Any, **options: Any) -> Publisher:
        """Create a publisher as rclpy does; its event handlers are polled (see the class)."""
        options.setdefault('callback_group', self.publisher_events)
        return super().create_publisher(*args, **options)

    def _changed(self, settings: Any, names: list[str]) -> None:
        self.settings = settings
        self.apply(settings, names)

    def apply(self, settings: Any, names: Sequence[str]) -> None:
        """Take the settings of an accepted change of the parameters ``names`` (no-op)."""

    def close(self) -> None:
        """Release what the node holds, before it is destroyed at shutdown (no-op)."""


def resolved(node: Node, name: str, service: bool = False) -> str:
    """Return the fully qualified name of a relative topic (or service) of ``node``."""
    return node.resolve_service_name(name) if service else node.resolve_topic_name(name)


#: The signal on which a node prints the stacks of its threads (kill -USR1 PID).
STACKS_SIGNAL = signal.SIGUSR1


def left_the_graph_hung(log_text: str) -> bool:
    """
    Tell whether a node's log shows it ended in Fast DDS 2.14's participant destruction.

    That deadlock can hold the GIL, so :func:`destroy_within` cannot end the
    process after LEAVE_LIMIT: faulthandler does (exit code 1), or
    :func:`kill_hung`. The stacks printed then show the node destroyed in its
    thread while the main thread waits for it: every file closed, its work
    done, a clean stop but for the graph it could not leave.
    """
    return 'in destroy_node' in log_text and 'in destroy_within' in log_text


def kill_hung(process: Popen[Any], grace: float = 1.0) -> int:
    """
    Kill a node process that has not stopped; return its exit code.

    First it is asked for the stacks of its threads (:data:`STACKS_SIGNAL`),
    which it prints to its stderr, the node's log, so that the log says
    where it hung.
    """
    if process.poll() is None:
        process.send_signal(STACKS_SIGNAL)
        time.sleep(grace)
        process.kill()
    return process.wait()


def run(node_class: type[TableNode], args: Sequence[str] | None = None) -> int:
    """
    Create ``node_class`` and spin it until Ctrl-C or shutdown; return the exit code.

    Before rclpy starts, the command line's parameter values are checked
    against the node's table (``node_class.TABLE``): a value of the wrong
    type, a name that no node declares (a misspelling), a missing or
    malformed parameter file is one line and exit code 2, as is an invalid
    or missing value at start-up. From the shutdown on, SIGINT is
    ignored (also after the return: the process is about to exit). SIGUSR1
    prints the stacks of all threads to stderr.
    """
    argv = list(sys.argv if args is None else args)
    # SIGUSR1 prints every thread's stack to stderr (also with the GIL held in C):
    # what the demo and the tests ask for before they kill a node that hangs
    faulthandler.register(STACKS_SIGNAL, all_threads=True)
    name, problem = check_command_line(node_class.TABLE, argv)
    if problem is not None:
        return fail(name, problem)
    profile = use_fastdds_profile()
    try:
        rclpy.init(args=argv)
    except Exception as error:  # noqa: B902 - rcl's RCLError and the like: one line
        text = str(error).splitlines()[0] if str(error) else type(error).__name__
        return fail(name, f'cannot start: {text}')
    node: TableNode | None = None
    code = 0
    try:
        node = node_class()
        if profile is not None:
            node.get_logger().debug(f'Fast DDS profile {profile} (writer heartbeat 0.05 s)')
        rclpy.spin(node)
    except ParameterError as error:
        advice = f': {missing_advice(argv)}' if isinstance(error, MissingParameters) else ''
        rclpy.logging.get_logger(name).fatal(f'invalid parameters: {error}{advice}')
        code = 2
    except (KeyboardInterrupt, ExternalShutdownException):
        pass
    except RuntimeError:
        # Ctrl-C shuts the context down under the executor, and rclpy can then
        # fail to take a message that was ready: that is a clean shutdown too (the
        # signal handler may not have marked the context shut down yet: a moment)
        deadline = time.monotonic() + 0.2
        while rclpy.ok() and time.monotonic() < deadline:
            time.sleep(0.01)
        if rclpy.ok():
            raise
    finally:
        # The first Ctrl-C is being honoured; a second one while the node closes its
        # files and leaves the graph would cut that short (a recording without its
        # summary, exit -2), so it is ignored from here on: SIGKILL ends a node that hangs.
        _ignore_interrupts()
        if node is not None:
            node.close()
            if not destroy_within(node, end_if_stuck=True):
                print(f'[WARN] [{name}]: leaving the DDS graph hung for {LEAVE_LIMIT:g} s '
                      "(Fast DDS's participant destruction): exiting without it",
                      file=sys.stderr, flush=True)
                sys.stdout.flush()
                os._exit(code)
        rclpy.try_shutdown()
        _ignore_interrupts()                # rclpy gives back the handler it replaced
    return code


#: Longest a process waits for rclpy to destroy its node and leave the DDS graph [s]
#: (it takes well under a second when it does not hang).
LEAVE_LIMIT = 3.0


def destroy_within(node: Node, limit: float = LEAVE_LIMIT, end_if_stuck: bool = False) -> bool:
    """
    Destroy ``node`` in a thread; return False when that is not done within ``limit`` s.

    Fast DDS 2.14 can deadlock while it destroys a participant: the thread
    that destroys it spins in ``DomainParticipant::set_listener``, waiting for
    the participant's listener to be free, while a receive thread sits in
    that listener (``onReaderDiscovery``, a remote reader that went away)
    waiting for a mutex the first one holds. Seen here with gdb in a
    simulator stopped together with the other nodes (the hang that took
    15 s of Ctrl-C and then SIGKILL): ``rcl_node_fini`` ->
    ``rmw_fastrtps_shared_cpp::destroy_participant`` ->
    ``DomainParticipant::set_listener``, against
    ``PDP::removeReaderProxyData`` -> ``onReaderDiscovery``. A caller whose
    node did not go ends the process (``os._exit``) once its own work is
    done: the others see the participant go when its lease ends. When the
    deadlock holds the GIL the wait never ends; with ``end_if_stuck`` (a
    node's own process) faulthandler then ends the process 1 s later (exit
    code 1, the threads' stacks on stderr).
    """
    done = threading.Event()

    def destroy() -> None:
        try:
            node.destroy_node()
        finally:
            done.set()
    # the deadlock can hold the GIL: then the wait below never ends, and only
    # faulthandler's own thread (C, no GIL) can end the process, with its stacks
    if end_if_stuck:
        faulthandler.dump_traceback_later(limit + 1.0, exit=True)
    try:
        threading.Thread(target=destroy, daemon=True, name='destroy-node').start()
        return done.wait(limit)
    finally:
        if end_if_stuck:
            faulthandler.cancel_dump_traceback_later()


def _ignore_interrupts() -> None:
    signal.signal(signal.SIGINT, signal.SIG_IGN)


class Main(Protocol):
    """A console script's ``main(args=None)``: runs a node, exits with its code."""

    def __call__(self, args: Sequence[str] | None = None) -> None:
        """Run the node on ``args`` (default: sys.argv) and exit."""


def main_for(node_class: type[TableNode]) -> Main:
    """Return a console-script ``main()`` for ``node_class``."""
    def main(args: Sequence[str] | None = None) -> None:
        sys.exit(run(node_class, args))
    return main

"""
What the recorder decides and writes, without ROS: run files, the outside file, chunks.

:class:`RecorderCore` takes every received message as its raw CDR bytes
(``on_message(role, data, now_ns)``) and the passing of time (``tick``),
routes them with the pure :mod:`router` (the fields it needs are read from
the bytes, :mod:`cdr`) and writes the bytes as they came, as rosbag2 does:

- one run file per run, ``<YYYYmmdd-HHMMSS.mmm>_goal-<goal id>.mcap`` (the
  local time of the run's first message), opened by whichever message of a
  goal comes first (:mod:`router`), closed with the ``twolink_run``
  metadata (``goal_received`` says whether its goal message came);
- everything that belongs to no run (joint states at rest between motions,
  unreadable messages) in the session's outside file,
  ``<YYYYmmdd-HHMMSS.mmm>_outside.mcap``, rolled over at ``outside_file_size``
  bytes or ``outside_file_duration`` seconds, closed with the
  ``twolink_outside`` metadata (what it holds, counted by kind and reason):
  nothing received is dropped.

Chunks: a run file's open MCAP chunk is written out at each goal, verdict,
status and result of a run, and when its oldest message was received
``flush_period - FLUSH_MARGIN`` ago (:func:`timing`) and ``flush_period``
after it was last written out so. The node wakes up then
(:meth:`RecorderCore.next_due_ns`), and the chunk takes the stream messages
the router still holds for the run (:meth:`router.Router.release`). So a recorder killed with
SIGKILL loses at most the messages received in the last ``flush_period``,
and a continuous stream gets one chunk per ``flush_period`` at any
real_time_factor. The outside file's messages are decided only after
``outside_hold`` (a quarter of flush_period, at most close_delay: a run
whose goal the recorder missed opens with its verdict, which can come after
the state at its "moving" stamp), and the node looks every ``tick`` (50 ms):
its chunks come every ``flush_period - outside_hold - tick`` (0.7 s with
the defaults).

An unwritable output directory or a full disk is logged, the file is
dropped (a run) or given up until the next rollover (the outside file), and
the recorder goes on.

Messages lost before the recorder took them (a keep-last publisher's
history overflowed while the recorder was stopped or behind): DDS reports
some (:meth:`RecorderCore.on_lost`, from the subscriptions' message-lost
events), and a stream topic's lone publisher's sequence numbers show every
one (:meth:`RecorderCore.on_writers` says how many publishers are matched).
They are logged at most once per ``LOST_LOG_PERIOD`` and totalled at the
end. A stream message's loss is located by the gap in its publisher's
sequence numbers: between the stamps of the messages before and after the
gap, and a run whose motion window meets that span counts it; another
topic's loss counts in every file open when it was reported
(``messages_lost`` in the file's metadata and its announcement). So what
is recorded is never silently less than what was published.

Every file closed (a run's, a stop's, a stream's, an outside file) is
announced: ``announce(record)`` gets its :class:`RecordedRecord` (kind, goal
id, absolute path, message count, what ended it, outcome) once the file has
its summary and footer, so that a reader may open it; a run that could not
be written is announced too, with its ``error`` (and no path when nothing
was written).
"""

from collections import Counter, deque
import json
import os
from pathlib import Path
from typing import Any, Callable, Iterable, Mapping, NamedTuple, Optional, Sequence

from twolink_reach_ros.control.goals import short_id
from twolink_reach_ros.control.topics import STREAM_TOPICS, TOPIC_TYPES
from twolink_reach_ros.core.records import RecordedRecord
from twolink_reach_ros.core.units import NS
from twolink_reach_ros.recording import cdr, mcap_io, router
from twolink_reach_ros.recording.rosbag2_format import QosProfile

#: The longest wall time between two looks at the chunks and timeouts [s].
TICK_PERIOD = 0.05
#: A run file's chunk is closed this much before its oldest message is flush_period
#: old [s]: the node wakes up for it (next_due_ns), and its timer can be late.
FLUSH_MARGIN = 0.01
#: Within a batch of messages received together, time passes for the router at least
#: this often in receive time [ns] (on_batch): 10 ms, a fiftieth of close_delay.
ADVANCE_NS = 10_000_000
#: ... and no more often than this per open run [ns]: a pass of the router costs about
#: 3 us per open run, so behind a burst of 10 000 goals time passes every 0.1 s.
ADVANCE_PER_RUN_NS = 10_000
#: The shortest receive time between two log lines on messages DDS lost [ns].
LOST_LOG_PERIOD = 1_000_000_000
#: How many located losses of stream messages are kept for the runs still open.
LOSS_SPANS = 10_000
#: How many gaps in a stream topic's sequence numbers wait for DDS's report of their loss.
GAPS = 100
#: Wall time between two of the node's ticks (every ``tick``, 50 ms) beyond which the
#: recorder stalled (it was stopped or starved): see Router.stalled [ns].
STALL_NS = 1_000_000_000


class LossSpan(NamedTuple):
    """``lost`` stream messages of ``role``, stamped between ``after`` and ``before``."""

    role: str
    lost: int
    after: int
    before: int


class Received(NamedTuple):
    """One received message: its topic role, raw CDR bytes and receive time [ns, wall clock]."""

    role: str
    data: bytes
    now_ns: int


class Timing(NamedTuple):
    """
    The recorder's timing [ns]: how long messages wait, and when chunks close.

    ``hold`` and ``outside_hold``: how long a stream message may wait to be
    routed (to a run, to the outside file); ``tick``: how often the node
    ticks [s]; ``flush_age`` and ``outside_flush_age``: the age at which a
    run file's (the outside file's) open chunk is written out; ``period``:
    flush_period.
    """

    hold: int
    outside_hold: int
    tick: float
    flush_age: int
    outside_flush_age: int
    period: int


def timing(settings: Any) -> Timing:
    """
    Return the :class:`Timing` of the recorder's settings (see the module docstring).

    ``settings``: the recorder's (node_parameters.RECORDER's settings, a class
    made from the table at run time: Any).
    """
    flush = settings.flush_period
    hold = min(settings.close_delay, flush / 10)
    outside_hold = min(settings.close_delay, flush / 4)
    tick = min(TICK_PERIOD, flush / 20)
    return Timing(int(hold * NS), int(outside_hold * NS), tick,
                  int((flush - min(FLUSH_MARGIN, tick)) * NS),
                  int((flush - outside_hold - tick) * NS), int(flush * NS))


class RecorderCore:
    """
    The recorder without ROS (see the module docstring).

    ``names``: topic role -> the resolved topic name, the channel of the
    files; ``offered_qos(role)``: the QoS profiles (dicts) the publishers of
    a role offer, for the channel metadata; ``log(level, text)``: the node's
    logger ('info', 'warning' or 'error'); ``announce(record)``: takes the
    RecordedRecord of each file closed (see the module docstring).
    """

    def __init__(self, settings: Any, names: Mapping[str, str],
                 offered_qos: Callable[[str], list[QosProfile]],
                 log: Callable[[str, str], None],
                 announce: Optional[Callable[[RecordedRecord], None]] = None) -> None:
        self.names = dict(names)
        self.offered_qos = offered_qos
        self.log = log
        self.announce = announce or (lambda record: None)
        self.router: router.Router[Received] = router.Router()
        # run number -> BagWriter, or None when not written
        self.files: dict[int, Optional[mcap_io.BagWriter]] = {}
        # run number -> (path or None, why it is not written)
        self.lost: dict[int, tuple[Optional[Path], Optional[str]]] = {}
        self.run_of: dict[int, router.Run] = {}     # run number -> the router's Run of each file
        # run number -> BagWriter with an open chunk
        self.unflushed: dict[int, mcap_io.BagWriter] = {}
        # run numbers whose chunk closes after these actions (-> periodic)
        self.closing: dict[int, bool] = {}
        # run number -> when its chunk last closed for its age
        self.period_closed: dict[int, int] = {}
        self.outside_file: Optional[mcap_io.BagWriter] = None
        self.outside_opened_ns = 0      # when it opened, or was given up (read only then)
        self.outside_given_up = False
        # (kind, reason) -> written to outside files
        self.outside_counts: Counter[tuple[str, str]] = Counter()
        # (kind, reason) -> not written (disk errors)
        self.outside_lost: Counter[tuple[str, str]] = Counter()
        self.outside_paths: list[Path] = []
        # what the open outside file holds
        self._outside_here: Counter[tuple[str, str]] = Counter()
        self._qos: dict[str, list[QosProfile]] = {}
        # role -> messages DDS reported lost: in all, not yet logged, while the outside
        # file open now was open; run number -> the same while its file was open
        self.dds_lost: Counter[str] = Counter()
        self._lost_unlocated: Counter[str] = Counter()  # stream losses not yet located
        self._last_sequence: dict[str, tuple[int, Optional[int]]] = {}  # (number, stamp)
        self._gaps: dict[str, deque[LossSpan]] = {}     # gaps seen before their report
        self.writers: dict[str, int] = {}       # role -> publishers matched (DDS's count)
        # role -> lost messages counted from a lone publisher's gap, not (yet) reported
        self._unreported: Counter[str] = Counter()
        self.loss_spans: deque[LossSpan] = deque(maxlen=LOSS_SPANS)
        self._lost_unlogged: Counter[str] = Counter()
        self._lost_logged_ns: Optional[int] = None
        self._outside_dds_lost: Counter[str] = Counter()
        self.run_lost: dict[int, Counter[str]] = {}
        self.now_ns = 0
        self.advanced_ns = 0            # the receive time at which time last passed
        self._woken_ns: Optional[int] = None    # wall time of the node's last tick
        self.configure(settings)

    # -- settings ----------------------------------------------------------------

    def configure(self, settings: Any) -> None:
        """Take validated settings (at start-up and after an accepted change)."""
        self.settings = settings
        self.timing = timing(settings)
        self.router.configure(router.Settings(
            verdict_timeout_ns=int(settings.verdict_timeout * NS),
            close_delay_ns=int(settings.close_delay * NS),
            max_run_ns=int(settings.max_run_duration * NS),
            hold_ns=self.timing.hold, outside_hold_ns=self.timing.outside_hold))

    def output_dir(self) -> Path:
        """Return the output directory (read at each new file: a change applies next)."""
        return Path(os.path.expanduser(str(self.settings.output_dir or '.')))

    def output_dir_problem(self, directory: Optional[mcap_io.PathLike] = None) -> Optional[str]:
        """Create the output directory if need be; return why it is unusable, or None."""
        return output_dir_problem(self.output_dir() if directory is None else directory)

    def check_output_dir(self, directory: Optional[mcap_io.PathLike] = None) -> bool:
        """Create the output directory if need be; log and return False when it is unusable."""
        directory = self.output_dir() if directory is None else directory
        problem = self.output_dir_problem(directory)
        if problem is not None:
            self.log('error', f'output_dir {directory} is not usable: {problem}; runs are not '
                              'recorded until it is')
            return False
        return True

    # -- time and messages -------------------------------------------------------

    def on_message(self, role: str, data: bytes, now_ns: int, advance: bool = True,
                   sequence: Optional[int] = None) -> None:
        """
        Route and write one received message (raw CDR bytes).

        ``advance=False``: one of a batch received together, with a later
        message or a :meth:`tick` to let time pass (Router.handle).
        ``sequence``: its publication sequence number, when DDS gives it
        (a gap in them locates the stream messages DDS reports lost).
        """
        self.now_ns = now_ns
        item = Received(role, data, now_ns)
        event = cdr.event_of(role, data, now_ns, item)
        if event is None:           # a goal or trajectory whose bytes cannot be read
            self._write_outside(item, role, 'unreadable')
            return
        if isinstance(event, router.Stream) and sequence is not None:
            self._locate_loss(role, sequence, event.stamp_ns)
        self._perform(self.router.handle(event, advance))

    def _locate_loss(self, role: str, sequence: int, stamp_ns: Optional[int]) -> None:
        """
        Place the stream messages DDS lost in the gap of sequence numbers before this.

        A reliable reader gets a publisher's messages in order, so a lost
        message lies between the last one before the gap and this one. With
        one publisher matched, every number it skipped is lost, whether DDS
        reports it or not: Fast DDS reports a message the publisher dropped
        before the reader asked for it again as irrelevant (a GAP), not as
        lost; only one it drops before announcing its history (a heartbeat)
        as lost. With several publishers their numbers interleave, so a jump
        is a gap only where a reported loss takes it: a gap seen before its
        report waits for it (GAPS of them).
        """
        last = self._last_sequence.get(role)
        self._last_sequence[role] = (sequence, stamp_ns)
        if last is None or sequence <= last[0] + 1 or last[1] is None or stamp_ns is None:
            return
        gap = LossSpan(role, sequence - last[0] - 1, last[1], stamp_ns)
        count = min(self._lost_unlocated[role], gap.lost)
        if count:
            self._lost_unlocated[role] -= count
            self.loss_spans.append(gap._replace(lost=count))
        rest = gap.lost - count
        if rest and self.writers.get(role) == 1:
            self.loss_spans.append(gap._replace(lost=rest))
            self._unreported[role] += rest      # a later report of them is not new
            self._count_lost(role, rest)
        elif rest:
            self._gaps.setdefault(role, deque(maxlen=GAPS)).append(gap._replace(lost=rest))

    def wake(self, wall_ns: int, now_ns: int) -> None:
        """
        Note a tick of the node at ``wall_ns`` (recorder time ``now_ns``), before it routes.

        More than STALL_NS after the last one, the recorder stalled: what DDS
        lost for it meanwhile may still come (:meth:`Router.stalled`).
        """
        last, self._woken_ns = self._woken_ns, wall_ns
        if last is not None and wall_ns - last > STALL_NS:
            self.log('warning', f'the recorder took nothing for {(wall_ns - last) / NS:.1f} s '
                                '(stopped or starved): its runs wait for what DDS delivers '
                                'again')
            self.router.stalled(now_ns)

    def on_writers(self, role: str, count: int) -> None:
        """Note how many publishers ``role``'s subscription matches now (DDS's matched event)."""
        self.writers[role] = count

    def on_batch(self, batch: Sequence[tuple[int, str, bytes, Optional[int]]]) -> None:
        """
        Route and write messages received together, in order.

        ``batch``: (receive time, role, data, publication sequence number or None).

        Time passes (Router.handle's advance) when :meth:`_advance_due` says
        so: behind a burst the router does not look at every open run after
        every message.
        """
        last = len(batch) - 1
        for i, (received_ns, role, data, sequence) in enumerate(batch):
            advance = self._advance_due(received_ns, i == last)
            if advance:
                self.advanced_ns = received_ns
            self.on_message(role, data, received_ns, advance, sequence)

    def _advance_due(self, now_ns: int, last: bool) -> bool:
        """
        Tell whether time passes for the router now (``last``: of a batch, or a tick).

        With up to a thousand runs open: at the last message of each batch,
        at each tick, and ADVANCE_NS of receive time apart within a batch.
        With more (a burst of goals) only ADVANCE_PER_RUN_NS per open run
        apart: each pass looks at every open run, and may cost a third of
        the time at most.
        """
        spacing = ADVANCE_PER_RUN_NS * len(self.router.runs)
        return ((last and spacing <= ADVANCE_NS)
                or now_ns - self.advanced_ns >= max(ADVANCE_NS, spacing))

    def on_lost(self, role: str, count: int) -> None:
        """
        Count ``count`` messages of ``role`` that DDS reports lost (a message-lost event).

        They never reached the recorder (a keep-last publisher dropped them
        from its history before the recorder acknowledged them). A stream
        message's loss is located by the gap it leaves (:meth:`_locate_loss`)
        and counted by the runs whose window meets it; another's counts in
        each file open now. The open outside file counts every loss.
        """
        known = min(count, self._unreported[role])   # a lone publisher's gap counted them
        self._unreported[role] -= known
        count -= known
        if count <= 0:
            return
        if role in STREAM_TOPICS:
            gaps = self._gaps.get(role)
            unlocated = count
            while unlocated and gaps:      # the gaps already seen, the latest first
                gap = gaps.pop()
                taken = min(unlocated, gap.lost)
                self.loss_spans.append(gap._replace(lost=taken))
                unlocated -= taken
            self._lost_unlocated[role] += unlocated
        else:
            for number, writer in self.files.items():
                if writer is not None:
                    self.run_lost.setdefault(number, Counter())[role] += count
        self._count_lost(role, count)

    def _count_lost(self, role: str, count: int) -> None:
        """Add ``count`` lost messages of ``role`` to the totals, the outside file's, the log."""
        self.dds_lost[role] += count
        self._lost_unlogged[role] += count
        if self.outside_file is not None:
            self._outside_dds_lost[role] += count
        self._log_lost(self.now_ns)

    def _run_losses(self, run: router.Run) -> Counter[str]:
        """
        Return the losses a closing run counts, by role.

        A stream's located losses whose span (the stamps before and after
        the gap) meets its motion window, each whole (a gap across two
        motions counts in both), and the other topics' reported while its
        file was open.
        """
        lost = self.run_lost.pop(run.number, Counter())
        start, end = run.start_ns, run.end_ns
        if start is not None:
            for span in self.loss_spans:
                if span.before > start and (end is None or span.after < end):
                    lost[span.role] += span.lost
        return lost

    def _log_lost(self, now_ns: int, final: bool = False) -> None:
        """Log the messages DDS lost since the last such line, LOST_LOG_PERIOD apart."""
        if not self._lost_unlogged or (not final and self._lost_logged_ns is not None
                                       and now_ns - self._lost_logged_ns < LOST_LOG_PERIOD):
            return
        self._lost_logged_ns = now_ns
        self.log('warning', f'DDS lost {self._lost_text(self._lost_unlogged)} before the '
                            "recorder took them (their publisher's history overflowed while "
                            f'the recorder was behind; {sum(self.dds_lost.values())} in all): '
                            'the runs they belong to count them')
        self._lost_unlogged = Counter()

    def _lost_text(self, lost: Mapping[str, int]) -> str:
        return ', '.join(f'{count} messages of {self.names.get(role, role)}'
                         for role, count in sorted(lost.items()))

    def _lost_metadata(self, lost: Mapping[str, int]) -> dict[str, str]:
        """Return the ``messages_lost`` metadata field (topic -> count), or none."""
        if not lost:
            return {}
        return {'messages_lost': json.dumps({self.names.get(role, role): count
                                             for role, count in sorted(lost.items())})}

    def tick(self, now_ns: int) -> None:
        """Let time pass: timeouts, held messages, chunks old enough, the outside rollover."""
        self.now_ns = now_ns
        self._log_lost(now_ns)
        if self._advance_due(now_ns, last=True):
            self.advanced_ns = now_ns
            self._perform(self.router.tick(now_ns))
        for number, writer in list(self.unflushed.items()):
            if self._run_due(number, writer, now_ns):
                self._flush_run(number, writer, periodic=True)
        outside = self.outside_file
        if outside is not None:
            if now_ns - self.outside_opened_ns >= self.settings.outside_file_duration * NS:
                self._close_outside('rolled over: outside_file_duration')
            elif self._outside_due(outside, now_ns):
                self._flush_outside(outside)

    def finish(self, now_ns: int) -> None:
        """Write every run and close every file (on shutdown); log what was outside."""
        self.now_ns = now_ns
        self._perform(self.router.finish(now_ns))
        self._close_outside('shutdown')
        self._log_lost(now_ns, final=True)
        if self.dds_lost:
            self.log('warning', f'messages DDS lost before the recorder took them, in all: '
                                f'{self._lost_text(self.dds_lost)}')
        if self.outside_counts or self.outside_lost:
            written = ', '.join(f'{kind} {count}' for kind, count in sorted(
                _by_kind(self.outside_counts).items()))
            text = f'messages outside any run: {written or "none"}'
            if self.outside_paths:
                text += ' written to ' + ', '.join(str(p) for p in self.outside_paths)
            if self.outside_lost:
                text += '; not written (disk errors): ' + ', '.join(
                    f'{kind} {count}' for kind, count in sorted(
                        _by_kind(self.outside_lost).items()))
            self.log('info', text)

    def next_due_ns(self) -> Optional[int]:
        """Return when the next run file's chunk is due (receive time, ns), or None."""
        due = [self._run_due_ns(number, w.pending_since_ns) for number, w in self.unflushed.items()
               if w.pending_since_ns is not None]
        return min(due) if due else None

    def _run_due_ns(self, number: int, pending_since_ns: int) -> int:
        """
        Return when a run file's chunk closes for its age (receive time, ns).

        Its oldest message is almost flush_period old, and flush_period has
        passed since the last such close: one per flush_period, whatever the
        goal, verdict, status and result close. ``pending_since_ns``: its
        writer's (the log time of its oldest message not yet in the file).
        """
        due = pending_since_ns + self.timing.flush_age
        last = self.period_closed.get(number)
        return due if last is None else max(due, last + self.timing.period)

    def _run_due(self, number: int, writer: mcap_io.BagWriter, now_ns: int) -> bool:
        pending = writer.pending_since_ns
        return pending is not None and now_ns >= self._run_due_ns(number, pending)

    def in_motion(self, run: router.Run, now_ns: int) -> bool:
        """Tell whether a run has a motion whose messages may still be on their way."""
        if run.motion is False or not (run.verdict or run.trajectories or run.moving):
            return False
        return run.ended_ns is None or not self.router.stream_passed(run.end_ns, now_ns)

    def _outside_due(self, writer: mcap_io.BagWriter, now_ns: int) -> bool:
        pending = writer.pending_since_ns
        return pending is not None and now_ns - pending >= self.timing.outside_flush_age

    # -- acting ------------------------------------------------------------------

    def _perform(self, actions: Iterable[router.Action[Received]]) -> None:
        for action in actions:
            if isinstance(action, router.Write):
                self._write(action)
            elif isinstance(action, router.Open):
                self._open(action.run)
            elif isinstance(action, router.Close):
                self._close(action.run, action.reason)
            else:
                self._write_outside(action.item, action.kind, action.reason)
        # the chunks to close: after every write of these actions, so that a chunk holds
        # all that came before (and what the router holds for the run), nothing later
        while self.closing:
            number = next(iter(self.closing))
            periodic = self.closing.pop(number)
            writer = self.files.get(number)
            if writer is not None:
                self._flush_run(number, writer, periodic)

    def _channel(self, writer: mcap_io.BagWriter, item: Received) -> None:
        role, data, now_ns = item
        if role not in self._qos:
            self._qos[role] = self.offered_qos(role)
        writer.write(self.names[role], TOPIC_TYPES[role], now_ns, data, self._qos[role])

    def _new_writer(self, name: str,
                    what: str) -> tuple[Optional[mcap_io.BagWriter], Optional[str]]:
        """
        Create a file in the output directory (never overwriting).

        Returns (the BagWriter, None), or (None, why not: logged) when it cannot.
        """
        directory = self.output_dir()
        if not self.check_output_dir(directory):
            self.log('error', f'{what} not recorded')
            return None, f'output_dir {directory} is not usable'
        for attempt in range(1, 100):
            path = directory / (name if attempt == 1 else
                                name.replace('.mcap', f'~{attempt}.mcap'))
            try:
                writer = mcap_io.BagWriter(path, chunk_size=self.settings.chunk_size)
            except FileExistsError:
                continue
            except OSError as error:
                why = f'cannot create {path}: {error.strerror or error}'
                self.log('error', f'{why}; {what} not recorded')
                return None, why
            try:
                writer.add_metadata(mcap_io.PARAMETERS_RECORD, mcap_io.parameters_record(
                    self.settings.arm, self.settings.joint_names, self.settings.joint2_angle))
            except Exception as error:  # noqa: B902 - disk errors and the like
                why = f'writing {path} failed: {error}'
                self.log('error', f'{why}; {what} not recorded')
                _close_quietly(writer)
                return None, why
            return writer, None
        why = f'too many files named like {name}'
        self.log('error', f'{why}: {what} not recorded')
        return None, why

    # runs

    def _open(self, run: router.Run) -> None:
        self._qos = {}          # the publishers may have changed: ask again for each file
        label = short_id(run.label)
        writer, why = self._new_writer(mcap_io.run_file_name(run.label, run.opened_ns),
                                       f'run of goal {label}')
        self.files[run.number] = writer
        self.run_of[run.number] = run
        if writer is not None:
            self.log('info', f'recording goal {label} to {writer.path}')
        else:
            self.lost[run.number] = (None, why)

    def _write(self, action: router.Write[Received]) -> None:
        writer = self.files.get(action.run.number)
        if writer is None:
            return
        try:
            self._channel(writer, action.item)
        except Exception as error:  # noqa: B902 - disk full and the like
            self._fail(action.run.number, writer, error)
            return
        if action.flush:
            self.closing.setdefault(action.run.number, False)
        elif self._run_due(action.run.number, writer, self.now_ns):
            self.closing[action.run.number] = True
        elif writer.pending_since_ns is not None:
            self.unflushed[action.run.number] = writer

    def _flush_run(self, number: int, writer: mcap_io.BagWriter, periodic: bool = False) -> None:
        """Close the file's chunk, with the stream messages the router holds for its run."""
        self.unflushed.pop(number, None)
        if periodic:
            self.period_closed[number] = self.now_ns
        try:
            for action in self.router.release(self.run_of[number], self.now_ns):
                if isinstance(action, router.Write):    # (it writes only)
                    self._channel(writer, action.item)  # the run's own stream messages
            writer.flush()
        except Exception as error:  # noqa: B902 - disk full and the like
            self._fail(number, writer, error)

    def _fail(self, number: int, writer: mcap_io.BagWriter, error: Exception) -> None:
        self.log('error', f'writing {writer.path} failed: {error}; run dropped')
        self.lost[number] = (writer.path, f'writing {writer.path} failed: {error}')
        self.files[number] = None
        self.unflushed.pop(number, None)
        self.closing.pop(number, None)
        _close_quietly(writer)

    def _close(self, run: router.Run, reason: str) -> None:
        self.unflushed.pop(run.number, None)
        self.closing.pop(run.number, None)
        self.period_closed.pop(run.number, None)
        self.run_of.pop(run.number, None)
        if run.number not in self.files:
            return                          # never opened
        writer = self.files.pop(run.number)
        dds_lost = self._run_losses(run)
        if writer is None:
            path, why = self.lost.pop(run.number, (None, 'not recorded'))
            self._announce_run(run, reason, path, 0, why, dds_lost)
            return
        try:
            writer.add_metadata(mcap_io.RUN_RECORD, {
                'goal_id': run.label, 'frame_id': run.frame_id,
                'goal_time_ns': run.opened_ns, 'end': reason,
                'goal_received': 'true' if run.goal_received else 'false',
                'verdict': 'true' if run.verdict else 'false',
                'outcome': run.outcome or '',
                'start_stamp_ns': '' if run.start_ns is None else run.start_ns,
                'end_stamp_ns': '' if run.end_ns is None else run.end_ns,
                **self._lost_metadata(dds_lost)})
            writer.close()
        except Exception as error:  # noqa: B902 - disk errors and the like
            self.log('error', f'closing {writer.path} failed: {error}')
            self._announce_run(run, reason, writer.path, writer.message_count,
                               f'closing {writer.path} failed: {error}', dds_lost)
            return
        self.log('warning' if dds_lost else 'info',
                 f'closed {writer.path} ({writer.message_count} messages, end: {reason}'
                 + ('' if run.goal_received else '; its goal message never came')
                 + (f'; DDS lost {self._lost_text(dds_lost)} of it or next to it'
                    if dds_lost else '') + ')')
        self._announce_run(run, reason, writer.path, writer.message_count, None, dds_lost)

    def _announce_run(self, run: router.Run, reason: str, path: 'Path | None', messages: int,
                      error: 'str | None', dds_lost: Counter[str]) -> None:
        self.announce(RecordedRecord(
            kind='stream' if run.stream else 'stop' if run.stop else 'goal',
            goal_id=run.label, path=_absolute(path), messages=messages,
            messages_lost=sum(dds_lost.values()), end=reason,
            outcome=run.outcome, goal_received=bool(run.goal_received), error=error))

    # the outside file

    def _write_outside(self, item: Received, kind: str, reason: str) -> None:
        key = (kind, reason)
        if kind != 'stream':
            goal = getattr(item, 'role', kind)
            self.log('warning', f'{goal} outside any run ({reason}): written to the outside '
                                'file')
        writer = self.outside_file
        if writer is None and not self.outside_given_up:
            writer, _ = self._new_writer(
                mcap_io.outside_file_name(item.now_ns if item is not None else self.now_ns),
                'messages outside any run')
            if writer is None:
                self.outside_given_up = True    # until the next rollover instant
                self.outside_opened_ns = self.now_ns
            else:
                self.outside_file = writer
                self.outside_opened_ns = self.now_ns
                self.outside_paths.append(writer.path)
                self._outside_here = Counter()
                self._outside_dds_lost = Counter()
        if writer is None:
            self.outside_lost[key] += 1
            if self.outside_given_up and (self.now_ns - self.outside_opened_ns
                                          >= self.settings.outside_file_duration * NS):
                self.outside_given_up = False
            return
        try:
            self._channel(writer, item)
        except Exception as error:  # noqa: B902 - disk full and the like
            self.log('error', f'writing {writer.path} failed: {error}; messages outside any '
                              'run are not recorded until the next outside file')
            self.outside_lost[key] += 1
            self._give_up_outside(writer, f'writing {writer.path} failed: {error}')
            return
        self.outside_counts[key] += 1
        self._outside_here[key] += 1
        if writer.size >= self.settings.outside_file_size:
            self._close_outside('rolled over: outside_file_size')
        elif self._outside_due(writer, self.now_ns):
            self._flush_outside(writer)

    def _flush_outside(self, writer: mcap_io.BagWriter) -> None:
        """Close the chunk of the outside file ``writer`` (give the file up on an error)."""
        try:
            writer.flush()
        except Exception as error:  # noqa: B902 - disk full and the like
            self.log('error', f'writing {writer.path} failed: {error}')
            self._give_up_outside(writer, f'writing {writer.path} failed: {error}')

    def _give_up_outside(self, writer: mcap_io.BagWriter, why: str) -> None:
        """Close a broken outside file as it is (no summary) and say so."""
        _close_quietly(writer)
        self.outside_file = None
        self.outside_given_up = True
        self._announce_outside(writer, 'given up', why)

    def _announce_outside(self, writer: mcap_io.BagWriter, reason: str,
                          error: 'str | None') -> None:
        self.announce(RecordedRecord(kind='outside', path=_absolute(writer.path),
                                     messages=writer.message_count,
                                     messages_lost=sum(self._outside_dds_lost.values()),
                                     end=reason, error=error))

    def _close_outside(self, reason: str) -> None:
        writer, self.outside_file = self.outside_file, None
        self.outside_given_up = False
        if writer is None:
            return
        counts = self._outside_here
        try:
            writer.add_metadata(mcap_io.OUTSIDE_RECORD, {
                'end': reason, 'messages': writer.message_count,
                'kinds': json.dumps(dict(sorted(_by_kind(counts).items()))),
                'reasons': json.dumps({f'{kind}: {why}': n
                                       for (kind, why), n in sorted(counts.items())}),
                **self._lost_metadata(self._outside_dds_lost)})
            writer.close()
        except Exception as error:  # noqa: B902 - disk errors and the like
            self.log('error', f'closing {writer.path} failed: {error}')
            self._announce_outside(writer, reason, f'closing {writer.path} failed: {error}')
            return
        self.log('info', f'closed {writer.path} ({writer.message_count} messages outside any '
                         f'run, {reason})')
        self._announce_outside(writer, reason, None)


def output_dir_problem(directory: 'str | os.PathLike[str]') -> 'str | None':
    """
    Create ``directory`` if need be; return why files cannot be written there, or None.

    Unusable: it cannot be created (a path under a regular file, a
    read-only file system, no permission), or it is not a directory in
    which this process can create files.
    """
    directory = Path(directory)
    try:
        directory.mkdir(parents=True, exist_ok=True)
    except FileExistsError:
        return 'it is a file, not a directory'
    except OSError as error:
        return error.strerror or str(error)
    if not os.access(directory, os.W_OK | os.X_OK):
        try:
            read_only = bool(os.statvfs(directory).f_flag & os.ST_RDONLY)
        except OSError:
            read_only = False
        return 'Read-only file system' if read_only else 'Permission denied'
    return None


def _by_kind(counts: Counter[tuple[str, str]]) -> Counter[str]:
    total: Counter[str] = Counter()
    for (kind, _), count in counts.items():
        total[kind] += count
    return total


def _absolute(path: 'Path | None') -> 'str | None':
    """Return a file's absolute path as text (the output_dir may be relative), or None."""
    return None if path is None else os.path.abspath(path)


def _close_quietly(writer: mcap_io.BagWriter) -> None:
    try:
        writer.close()
    except Exception:  # noqa: B902 - the file is broken anyway
        pass

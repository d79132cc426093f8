"""
Console script ``replay``: republish a recorded run, summarise it, or recover it.

``replay FILE.mcap [--rate R] [--wait S] [--delay S] [--topic T ...]
[--ros-args ...]`` republishes the recorded topics with their original
timing (``--rate`` scales the speed: 2 is twice as fast) and exits when
done. The messages go out as the raw CDR bytes that were recorded, on
publishers of the recorded types with the reliability and durability the
recorded publishers offered. Before the first message it waits up to
``--wait`` s for a subscriber on every topic, then ``--delay`` s more (DDS
discovery is not symmetric: a publisher sees a subscription before the
subscription knows the publisher). At the end it waits (5 s at most) until
the subscribers acknowledged every message. ``--topic`` names a topic of the
file; a name without its leading slash is resolved as ROS resolves it, in
the namespace of ``--ros-args -r __ns:=...`` (the root by default); a topic
the file does not hold is an error that names the file's topics (exit code
2), before ROS starts.

``replay --summary FILE.mcap [--json]`` needs no ROS. It prints the goal
id (and whether its goal message reached the recorder), target and
verdict; the times of the glossary (T* or T_unconstrained, T_v, planned,
measured); the outcome and what ended the run; the final error from the
status; and the peak velocities measured from the joint states of the
motion, against the limits. The file is read by the one reader
(:mod:`twolink_reach_ros.recording.run_file`), which routes it as the
recorder did: a joint state counts when its stamp lies in the motion window
(the "moving" stamp, else the trajectory's, else the result's start, to the
end status or the result's end), whenever it was logged. An outside file
(what belonged to no run) is summarised by what it holds. :func:`summarize`
returns the same as a typed record (:class:`RunSummary`).

``replay --plot FILE.mcap OUT.png`` draws the run (:mod:`run_plot`: the
measured joint states against the plan, the torques, the limits); it needs
no ROS.

``replay FILE.mcap --recover OUT.mcap`` rewrites the readable part of a
file whose recorder was killed (no summary, no footer; every complete chunk
is intact) into the valid file OUT.mcap, with ``pymcap-cli recover``; it
needs no ROS either.

A missing, empty, truncated or non-MCAP file is reported on one line and
the exit code is 1: a file without its footer is "still being written"
while its recorder holds it open (:func:`mcap_io.being_written`), else
truncated, its writer stopped before closing it.
"""

import argparse
import contextlib
import io
import json
import logging
import math
from pathlib import Path
import sys
import time
from typing import Any, Callable, Sequence, TYPE_CHECKING, Union

from mcap.records import Header, Message
from mcap.stream_reader import StreamReader

from twolink_reach_ros.apps.errors import CommandError
from twolink_reach_ros.recording import mcap_io
from twolink_reach_ros.recording.rosbag2_format import message_class, parse_qos_yaml
from twolink_reach_ros.recording.run_file import read_run
from twolink_reach_ros.recording.run_summary import RunSummary, VELOCITY_TOLERANCE

if TYPE_CHECKING:
    from rclpy.qos import QoSProfile

__all__ = ['main', 'message_class', 'recover', 'replay', 'summarize', 'format_summary']


def _positive_rate(text: str) -> float:
    try:
        value = float(text)
    except ValueError:
        raise argparse.ArgumentTypeError(f'not a number: {text!r}') from None
    if not math.isfinite(value) or value <= 0.0:
        raise argparse.ArgumentTypeError(f'must be finite and positive, got {text!r}')
    return value


def _non_negative(text: str) -> float:
    try:
        value = float(text)
    except ValueError:
        raise argparse.ArgumentTypeError(f'not a number: {text!r}') from None
    if not math.isfinite(value) or value < 0.0:
        raise argparse.ArgumentTypeError(f'must be finite and >= 0, got {text!r}')
    return value


def build_parser() -> argparse.ArgumentParser:
    """Build the argument parser of ``replay`` (ROS arguments go after ``--ros-args``)."""
    parser = argparse.ArgumentParser(
        prog='replay', description='Republish a recorded twolink run (MCAP), or summarise it.')
    parser.add_argument('file', metavar='FILE.mcap', help='a run file of the recorder')
    parser.add_argument('--summary', action='store_true',
                        help='print a summary of the run instead of republishing it (no ROS)')
    parser.add_argument('--recover', metavar='OUT.mcap',
                        help='rewrite the readable part of a damaged FILE (a recorder that '
                        'was killed) into the valid file OUT.mcap (no ROS)')
    parser.add_argument('out', metavar='OUT.png', nargs='?',
                        help='with --plot: the picture to write')
    parser.add_argument('--plot', action='store_true',
                        help='draw the run (joint states against the plan, torques, the '
                        'limits) into the PNG OUT.png: replay --plot FILE.mcap OUT.png '
                        '(no ROS)')
    parser.add_argument('--json', action='store_true',
                        help='with --summary: print the summary as JSON')
    parser.add_argument('--rate', type=_positive_rate, default=1.0,
                        help='speed factor of the replay (default 1: original timing)')
    parser.add_argument('--wait', type=_non_negative, default=5.0,
                        help='seconds to wait at most for a subscriber on every replayed '
                        'topic (default 5)')
    parser.add_argument('--delay', type=_non_negative, default=1.0,
                        help='seconds to wait then, for the subscribers to discover the '
                        'publishers too (default 1)')
    parser.add_argument('--topic', action='append', dest='topics', metavar='TOPIC',
                        help='replay only this topic of the file (repeatable; default: all; '
                        'without its leading slash it is resolved as ROS does)')
    return parser


def _qos_for(offered_yaml: str) -> 'QoSProfile':
    """Return a publisher QoS like the recorded offers (reliability, durability)."""
    from rclpy.qos import DurabilityPolicy, HistoryPolicy, QoSProfile, ReliabilityPolicy
    profiles = parse_qos_yaml(offered_yaml)
    reliability = ReliabilityPolicy.RELIABLE
    durability = DurabilityPolicy.VOLATILE
    if profiles:
        if all(p.get('reliability') == 'best_effort' for p in profiles):
            reliability = ReliabilityPolicy.BEST_EFFORT
        if all(p.get('durability') == 'transient_local' for p in profiles):
            durability = DurabilityPolicy.TRANSIENT_LOCAL
    # rclpy's QoSProfile(**kwargs) is not annotated
    return QoSProfile(  # type: ignore[no-untyped-call, unused-ignore]
        depth=1000, history=HistoryPolicy.KEEP_LAST, reliability=reliability,
        durability=durability)


def _namespace(ros_args: Sequence[str]) -> str:
    """Return the namespace that ``-r __ns:=NS`` (or ``replay:__ns:=NS``) gives, else '/'."""
    namespace = '/'
    for previous, arg in zip(['', *ros_args], ros_args or []):
        if previous in ('-r', '--remap'):
            key, _, value = arg.partition(':=')
            if key in ('__ns', 'replay:__ns') and value:
                namespace = value
    return namespace


def resolve_topics(path: 'str | Path', topics: 'Sequence[str] | None',
                   ros_args: 'Sequence[str] | None' = (),
                   known: 'dict[str, Any] | None' = None) -> 'list[str] | None':
    """
    Return the file's topics that ``topics`` name (all of them for None).

    A name without its leading slash is expanded as ROS expands it, in the
    namespace of ``ros_args``. Raises CommandError naming the file's topics
    for a topic the file does not hold.
    """
    known = mcap_io.read_topics(path) if known is None else known
    if topics is None:
        return None
    from rclpy.expand_topic_name import expand_topic_name
    resolved = []
    for topic in topics:
        try:
            name = expand_topic_name(topic, 'replay', _namespace(list(ros_args or ())))
        except Exception:  # noqa: B902 - rclpy's errors of an invalid name
            name = topic
        if name not in known:
            raise CommandError(f'{path} has no topic {topic!r}' + (
                f' ({name})' if name != topic else '') + '; its topics: ' + ', '.join(
                    sorted(known)))
        resolved.append(name)
    return resolved


def replay(path: Union[str, Path], rate: float = 1.0, delay: float = 1.0,
           topics: Sequence[str] | None = None, ros_args: Sequence[str] | None = None,
           log: Callable[[str], object] = print, wait: float = 5.0) -> int:
    """
    Republish the messages of ``path`` with their original timing; return the count.

    Raises McapFileError for an unusable file, CommandError for a topic it
    does not hold (:func:`resolve_topics`), both before ROS is started.
    """
    topic_info = mcap_io.read_topics(path)
    topics = resolve_topics(path, topics, ros_args, topic_info)
    messages = mcap_io.read_messages(path, topics=topics, decode=False)
    classes = {}
    for topic in {m.topic for m in messages}:
        type_name = topic_info[topic].type_name
        try:
            classes[topic] = message_class(type_name)
        except (ImportError, AttributeError, ValueError):
            raise mcap_io.McapFileError(
                f'{path}: message type {type_name} of {topic} is not installed') from None

    import rclpy
    from rclpy.executors import ExternalShutdownException
    from rclpy.node import Node
    from rclpy.utilities import ok, try_shutdown
    rclpy.init(args=['replay', *(ros_args or [])])   # rcl takes only the ROS arguments
    node = Node('replay')
    count = 0
    try:
        publishers = {topic: node.create_publisher(
            cls, topic, _qos_for(topic_info[topic].offered_qos_profiles))
            for topic, cls in classes.items()}
        deadline = time.monotonic() + wait
        while (time.monotonic() < deadline and
               any(p.get_subscription_count() == 0 for p in publishers.values())):
            time.sleep(0.02)
        time.sleep(delay)
        start = time.monotonic()
        first = messages[0].log_time if messages else 0
        for message in messages:
            due = start + (message.log_time - first) * 1e-9 / rate
            wait = due - time.monotonic()
            if wait > 0:
                time.sleep(wait)
            if not ok():
                break
            publishers[message.topic].publish(message.data)
            count += 1
        elapsed = time.monotonic() - start
        deadline = time.monotonic() + 5.0
        for publisher in publishers.values():
            left = max(0.0, deadline - time.monotonic())
            publisher.wait_for_all_acked(rclpy.duration.Duration(seconds=left))
        log(f'replayed {count} messages of {path} in {elapsed:.3f} s')
    except (KeyboardInterrupt, ExternalShutdownException):
        log(f'replay interrupted after {count} messages')
    finally:
        node.destroy_node()  # type: ignore[no-untyped-call, unused-ignore]  # rclpy's: untyped
        try_shutdown()
    return count


# ---------------------------------------------------------------------------
# The summary of a run


def summarize(path: Union[str, Path], tolerance: float = VELOCITY_TOLERANCE) -> RunSummary:
    """
    Summarise one run file (or outside file); no ROS needed.

    Returns the :class:`RunSummary` (its docstring says every field; its
    ``to_dict()`` is what ``--json`` prints): a peak velocity within
    limit * (1 + ``tolerance``) is within the limit. Raises McapFileError
    for an unusable file.
    """
    return RunSummary.of(read_run(path), str(path), tolerance)


def _fmt(values: object, unit: str = '') -> str:
    if values is None:
        return 'n/a'
    if isinstance(values, (list, tuple)):
        return '[' + ', '.join(_fmt(v) for v in values) + ']' + (f' {unit}' if unit else '')
    if isinstance(values, float):
        return f'{values:.6g}' + (f' {unit}' if unit else '')
    return str(values) + (f' {unit}' if unit else '')


def _seconds(stamp_ns: int | None) -> str:
    return 'n/a' if stamp_ns is None else f'{stamp_ns * 1e-9:.3f} s'


#: What ended a run, as replay --summary says it.
ENDED_BY = {
    'result': "the server's result (the outcome is the server's word)",
    'status': "the simulator's end status (no result recorded: the outcome is the status's)",
    'verdict': 'its verdict: no trajectory follows',
    'no-verdict': 'the verdict timeout: nothing came after the goal',
    'superseded': 'a younger motion that started before this one did',
    'max-duration': 'max_run_duration',
    'shutdown': 'the recorder stopping',
}


def _times(summary: RunSummary) -> str:
    """Return the times of the glossary that the verdict and the result give."""
    rest = summary.verdict is not None and summary.verdict.reachable is not None
    parts = [f'{"T*" if rest else "T_unconstrained"} {_fmt(summary.T, "s")} (torque limits '
             'alone' + ('' if rest else ', from the moving start') + ')',
             f'T_v {_fmt(summary.T_v, "s")} (with the velocity limits)',
             f'planned {_fmt(summary.planned_T, "s")}',
             f'measured {_fmt(summary.measured_duration, "s")}']
    return ', '.join(parts)


def _lost(summary: RunSummary) -> str:
    return ', '.join(f'{count} messages of {topic}'
                     for topic, count in sorted(summary.messages_lost.items()))


def format_summary(summary: RunSummary) -> str:
    """Return the text ``replay --summary`` prints for a summary."""
    if summary.kind == 'outside':
        lines = [f'file:            {summary.file}',
                 'kind:            messages that belonged to no run (the outside file)']
        for cause, count in sorted(summary.outside_reasons.items()):
            lines.append(f'  {cause}: {count}')
        lines.append('topics:          ' + ', '.join(
            f'{t} {n}' for t, n in sorted(summary.topics.items())))
        lines.append(f'duration:        {summary.duration:.3f} s of log time'
                     + (f', ended by {summary.run["end"]}' if summary.run.get('end') else ''))
        if summary.messages_lost:
            lines.append(f'lost:            {_lost(summary)} lost by DDS while this file was '
                         'open')
        return '\n'.join(lines)
    verdict = summary.verdict
    note = ''
    if verdict is not None and verdict.plan == 'stop':
        note = ' (a stop of the stop service: no goal message)'
    elif summary.goal_received is False:
        note = (' (its goal message never reached the recorder while the run was open: the '
                'run was opened by its verdict or another message; a late one is in the '
                'outside file)')
    lines = [f'file:            {summary.file}',
             f'goal id:         {summary.goal_id}{note}',
             f'target:          {_fmt(summary.target, "rad")}']
    if verdict is None:
        lines.append('verdict:         none recorded')
    else:
        lines.append(f'verdict:         accepted={verdict.accepted} '
                     f'reachable={verdict.reachable} region={verdict.region} '
                     f'plan={verdict.plan}' + (f' error={verdict.error}' if verdict.error else ''))
        lines.append(f'times:           {_times(summary)}')
    reason = ((summary.result.reason if summary.result is not None else None)
              or (summary.status.reason if summary.status is not None else None))
    lines.append(f'outcome:         {summary.outcome or "n/a (no end recorded)"}'
                 + (f' ({reason})' if reason and summary.outcome != 'succeeded' else ''))
    ended = summary.ended_by
    if ended:
        lines.append(f'ended by:        {ENDED_BY.get(ended, ended)}')
    lines.append(f'motion:          {_seconds(summary.motion.start_stamp_ns)} to '
                 f"{_seconds(summary.motion.end_stamp_ns)} of the arm's clock, "
                 f'{summary.joint_states} joint states')
    if summary.messages_lost:
        lines.append(f'lost:            {_lost(summary)} lost by DDS before the recorder took '
                     "them (their publisher's history overflowed while the recorder was "
                     'behind), in or next to this motion')
    if summary.done:
        lines.append(f'final error:     position {_fmt(summary.final_position_error, "rad")},'
                     f' velocity {_fmt(summary.final_velocity_error, "rad/s")}')
    else:
        lines.append('final error:     n/a (no "done" status recorded)')
    lines.append(f'peak velocity:   {_fmt(summary.peak_velocity, "rad/s")} (measured)')
    lines.append(f'limits:          {_fmt(summary.limits, "rad/s")}')
    if summary.within_limits is not None:
        lines.append(f'within limits:   {"yes" if summary.within_limits else "NO"} '
                     f'(ratio {_fmt(summary.velocity_ratio)})')
    lines.append('topics:          ' + ', '.join(
        f'{t} {n}' for t, n in sorted(summary.topics.items())))
    lines.append(f'duration:        {summary.duration:.3f} s of log time in the file')
    return '\n'.join(lines)


# ---------------------------------------------------------------------------
# Recovery


def _unrecoverable(path: Path) -> str | None:
    """Say in a few words why ``path`` holds no message to recover, or return None."""
    size = path.stat().st_size
    if size == 0:
        return 'the file is empty'
    counts = {'header': 0, 'messages': 0, 'records': 0}
    try:
        with open(path, 'rb') as stream:
            for record in StreamReader(stream, skip_magic=False).records:
                counts['records'] += 1
                if isinstance(record, Header):
                    counts['header'] += 1
                elif isinstance(record, Message):
                    counts['messages'] += 1
                    return None
    except Exception:  # noqa: B902 - the damage ends the readable part, whatever it raises
        pass
    if not counts['records']:
        return 'not an MCAP file (no MCAP header)'
    if counts['records'] == counts['header']:
        return (f'only the MCAP header ({size} bytes) reached the disk: the writer was '
                'stopped before its first chunk of messages')
    return 'no complete chunk of messages (schemas, channels or metadata only)'


def _pymcap_recover(path: Path, out_path: Path) -> int:
    """
    Run ``pymcap-cli recover`` on ``path`` (in this process, quietly); return its exit code.

    It does all that our own --recover did (read the records in order up to
    the damage, keep the schemas, channels with their metadata, messages and
    metadata records, write a summary) and more (it also skips a damaged
    chunk in the middle and keeps reading). We add only the one-line reason
    when nothing can be recovered and the refusal to overwrite.
    """
    from pymcap_cli.cmd.recover_cmd import recover as pymcap_recover
    logger = logging.getLogger('pymcap_cli')
    level = logger.level
    logger.setLevel(logging.CRITICAL)
    quiet = io.StringIO()
    try:
        with contextlib.redirect_stdout(quiet), contextlib.redirect_stderr(quiet):
            return pymcap_recover(str(path), Path(out_path), no_clobber=True)
    finally:
        logger.setLevel(level)


def recover(path: Union[str, Path], out_path: Union[str, Path]) -> int:
    """
    Rewrite what is readable of a damaged run file into a valid MCAP file.

    A recorder killed in the middle of a run (SIGKILL, power loss) leaves a
    file without summary and footer; every chunk written before is intact.
    Returns the number of messages recovered. Raises McapFileError (one
    line, with the reason) when there is nothing to recover, FileExistsError
    when ``out_path`` exists (it is never overwritten).
    """
    path, out_path = Path(path), Path(out_path)
    if not path.is_file():
        raise mcap_io.McapFileError(f'{path}: no such file')
    if out_path.exists():
        raise FileExistsError(17, 'exists', str(out_path))
    reason = _unrecoverable(path)
    if reason is None:
        code = _pymcap_recover(path, out_path)
        if code in (0, 3) and out_path.is_file():
            return sum(t.count for t in mcap_io.read_topics(out_path).values())
        out_path.unlink(missing_ok=True)
        reason = f'pymcap-cli recover found no readable message (exit code {code})'
    raise mcap_io.McapFileError(f'{path}: nothing to recover: {reason}')


# ---------------------------------------------------------------------------


def main(argv: Sequence[str] | None = None) -> int:
    """Entry point of the ``replay`` console script."""
    from rclpy.utilities import remove_ros_args
    argv = list(sys.argv[1:] if argv is None else argv)
    try:
        own = remove_ros_args(['replay', *argv])[1:]
    except Exception as error:  # noqa: B902 - rcl's RCLError on malformed ROS arguments
        print(f'replay: error: invalid ROS arguments: {str(error).splitlines()[0]}',
              file=sys.stderr)
        return 2
    parser = build_parser()
    options = parser.parse_args(own)
    if options.plot != (options.out is not None):
        parser.error('OUT.png goes with --plot, and --plot needs OUT.png')
    try:
        if options.recover:
            count = recover(options.file, options.recover)
            print(f'recovered {count} messages into {options.recover}')
        elif options.plot:
            from twolink_reach_ros.apps.cli import check_picture_path
            check_picture_path(options.out)      # before reading and drawing: CommandError
            from twolink_reach_ros.viz.run_plot import plot_run
            plot_run(options.file, options.out)
            print(f'drew {options.file} into {options.out}')
        elif options.summary:
            result = summarize(options.file)
            print(json.dumps(result.to_dict(), indent=2, default=str) if options.json
                  else format_summary(result))
        else:
            replay(options.file, rate=options.rate, delay=options.delay,
                   topics=options.topics, ros_args=argv, wait=options.wait)
    except mcap_io.McapFileError as error:
        print(f'replay: error: {error}', file=sys.stderr)
        return 1
    except CommandError as error:
        print(f'replay: error: {error}', file=sys.stderr)
        return 2
    except FileExistsError as error:
        print(f'replay: error: {error.filename} exists; not overwritten', file=sys.stderr)
        return 1
    except BrokenPipeError:          # e.g. ``replay --summary FILE | head``
        from twolink_reach_ros.apps.cli import closed_pipe_status
        return closed_pipe_status()
    except OSError as error:            # an output that cannot be written
        print(f'replay: error: {error}', file=sys.stderr)
        return 2
    except KeyboardInterrupt:
        return 130
    return 0


if __name__ == '__main__':
    sys.exit(main())

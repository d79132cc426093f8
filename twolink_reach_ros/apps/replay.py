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
the subscribers acknowledged every message.

``replay --summary FILE.mcap [--json]`` prints the goal id, target, verdict,
T, the outcome, the final error from the status and the peak velocities
measured from the joint states of the motion against the limits; it needs
no ROS. The joint states of the motion are found as the recorder found
them: the file's messages go through the same :mod:`router`, so a joint
state counts when its stamp lies in the motion window (the "moving" stamp,
else the trajectory's, else the result's start, to the end status or the
result's end), whenever it was logged. :func:`summarize` returns the same
as a dict.

``replay --plot FILE.mcap OUT.png`` draws the run (:mod:`run_plot`: the
measured joint states against the plan, the torques, the limits); it needs
no ROS.

``replay FILE.mcap --recover OUT.mcap`` rewrites the readable part of a
file whose recorder was killed (no summary, no footer; every complete chunk
is intact) into the valid file OUT.mcap, with ``pymcap-cli recover``; it
needs no ROS either.

A missing, empty, truncated or non-MCAP file is reported on one line and
the exit code is 1.
"""

import argparse
from collections import defaultdict
import contextlib
import io
import json
import logging
import math
from pathlib import Path
import sys
import time

from mcap.records import Header, Message
from mcap.stream_reader import StreamReader

from twolink_reach_ros.control import router
from twolink_reach_ros.control.topics import (GOAL_TOPIC, JOINT_STATES_TOPIC, RESULT_TOPIC,
                                              role_of, STATUS_TOPIC, STREAM_TOPICS, VERDICT_TOPIC)
from twolink_reach_ros.core.conventions import to_paper
from twolink_reach_ros.core.records import ResultRecord, StatusRecord, VerdictRecord
from twolink_reach_ros.recording import mcap_io
from twolink_reach_ros.recording.rosbag2_format import message_class, parse_qos_yaml, STREAM_STAMPS

__all__ = ['main', 'message_class', 'recover', 'replay', 'summarize', 'format_summary']


def _positive_rate(text):
    try:
        value = float(text)
    except ValueError:
        raise argparse.ArgumentTypeError(f'not a number: {text!r}') from None
    if not math.isfinite(value) or value <= 0.0:
        raise argparse.ArgumentTypeError(f'must be finite and positive, got {text!r}')
    return value


def _non_negative(text):
    try:
        value = float(text)
    except ValueError:
        raise argparse.ArgumentTypeError(f'not a number: {text!r}') from None
    if not math.isfinite(value) or value < 0.0:
        raise argparse.ArgumentTypeError(f'must be finite and >= 0, got {text!r}')
    return value


def build_parser():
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
                        help='replay only this topic (repeatable; default: all)')
    return parser


def _qos_for(offered_yaml):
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
    return QoSProfile(depth=1000, history=HistoryPolicy.KEEP_LAST,
                      reliability=reliability, durability=durability)


def replay(path, rate=1.0, delay=1.0, topics=None, ros_args=None, log=print, wait=5.0):
    """
    Republish the messages of ``path`` with their original timing; return the count.

    Raises McapFileError for an unusable file (before ROS is started).
    """
    topic_info = mcap_io.read_topics(path)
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
            if not rclpy.ok():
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
        node.destroy_node()
        rclpy.try_shutdown()
    return count


# ---------------------------------------------------------------------------
# The summary of a run


def run_events(messages):
    """Yield the router event of each recorded message (rosbags-decoded), in log order."""
    for message in messages:
        role = role_of(message.topic)
        if role is None or message.message is None:
            continue
        event = router.event_of(role, message.message, message.log_time, item=message,
                                stream_topics=STREAM_TOPICS,
                                stamp_of=STREAM_STAMPS.get(message.type_name))
        if event is not None:
            yield event


def route_file(messages, goal_id=None, frame_id=''):
    """
    Route a file's messages through the router; return (run, its RecordedMessages).

    The router reads with patience (nothing times out before the end of the
    file). A file without a goal message (a recovered or partial one) gets a
    goal of ``frame_id`` before its first message. The run is the one of
    ``goal_id`` (the file's run record), else the first; (None, []) when none.
    """
    events = list(run_events(messages))
    if not any(e.kind == 'goal' for e in events):
        first = events[0].now_ns if events else 0
        events.insert(0, router.Goal(first, frame_id or goal_id or '', None))
    routing = router.Router(router.PATIENT)
    runs, written = [], defaultdict(list)

    def take(actions):
        for action in actions:
            if isinstance(action, router.Open):
                runs.append(action.run)
            elif isinstance(action, router.Write) and action.item is not None:
                written[action.run.number].append(action.item)
    for event in events:
        take(routing.handle(event))
    take(routing.finish(events[-1].now_ns if events else 0))
    if not runs:
        return None, []
    run = next((r for r in runs if goal_id is not None and r.label == goal_id), runs[0])
    return run, sorted(written[run.number], key=lambda m: m.log_time)


def _record(records, record_class, messages):
    for message in messages:
        record = record_class.from_json(message.message.data)
        if record is not None:
            records.append(record)
    return records


def _peak_velocities(states, names, convention):
    """
    Peak |absolute angular velocity| per link of joint states (finite differences if none).

    The velocity limits bound the links' absolute velocities (the paper's
    phi1', phi2'), so a relative joint 2 is turned into phi2' first.
    """
    peaks = [0.0, 0.0]
    previous = None
    measured = False
    for message in states:
        order = list(message.name)
        try:
            index = [order.index(n) for n in names]
        except ValueError:
            index = [0, 1]
        if len(message.velocity) >= 2:
            values = [abs(v) for v in to_paper([float(message.velocity[i]) for i in index],
                                               convention)]
        elif len(message.position) >= 2:
            stamp = message.header.stamp.sec + message.header.stamp.nanosec * 1e-9
            position = to_paper([float(message.position[i]) for i in index], convention)
            values = None
            if previous is not None and stamp > previous[0]:
                values = [abs(p - q) / (stamp - previous[0])
                          for p, q in zip(position, previous[1])]
            previous = (stamp, position)
            if values is None:
                continue
        else:
            continue
        measured = True
        peaks = [max(p, v) for p, v in zip(peaks, values)]
    return peaks if measured else None


def _stamp_of(message):
    return message.header.stamp.sec * 1_000_000_000 + message.header.stamp.nanosec


def summarize(path, tolerance=1e-3):
    """
    Summarise one run file; return a dict (no ROS needed).

    Keys: ``file``, ``goal_id``, ``target`` (rad, joint order), ``verdict``
    (the verdict JSON of the goal, or None), ``accepted``, ``reachable``,
    ``region``, ``T`` (s), ``status`` (the last status of the goal, or
    None), ``done``, ``outcome`` (the result's, else succeeded / preempted /
    aborted from the status, else None), ``preempted``, ``result`` (the
    result JSON, or None), ``motion`` ({start_stamp_ns, end_stamp_ns}: the
    window in the arm's clock, either None when unknown), ``joint_states``
    (how many lie in the window), ``final_position_error``,
    ``final_velocity_error``, ``peak_velocity`` (the links' absolute
    velocities measured from those joint states, rad/s), ``limits``
    (max_velocity1/2 from the metadata, or None),
    ``velocity_ratio``, ``within_limits`` (peak <= limit * (1 + tolerance);
    None when unknown), ``topics`` (topic -> count, from the file's
    statistics), ``duration`` (s of log time), ``parameters`` and ``run``
    (the ``twolink_run`` record). Raises McapFileError for an unusable file.
    """
    metadata = mcap_io.read_metadata(path)
    run_record = metadata.get(mcap_io.RUN_RECORD, {})
    parameters = mcap_io.read_parameters(path)
    topics = mcap_io.read_topics(path)
    messages = mcap_io.read_messages(path)
    names = parameters.get('joint_names') or ['joint1', 'joint2']

    run, mine = route_file(messages, run_record.get('goal_id'), run_record.get('frame_id', ''))
    by_role = defaultdict(list)
    for message in mine:
        by_role[role_of(message.topic)].append(message)
    verdicts = _record([], VerdictRecord, by_role[VERDICT_TOPIC])
    statuses = _record([], StatusRecord, by_role[STATUS_TOPIC])
    results = _record([], ResultRecord, by_role[RESULT_TOPIC])
    goals = by_role[GOAL_TOPIC]
    goal_id = run_record.get('goal_id') or (run.label if run is not None else None)

    verdict = verdicts[0].to_dict() if verdicts else None
    done = next((s for s in statuses if s.state == 'done'), None)
    final = next((s for s in statuses if s.state in router.TERMINAL_STATES), None)
    status = final or (statuses[-1] if statuses else None)
    result = results[0] if results else None

    target = None
    if verdict and isinstance(verdict.get('target'), list):
        target = [float(x) for x in verdict['target']]
    elif goals:
        goal = goals[0].message
        by_name = dict(zip(list(goal.name), [float(x) for x in goal.position]))
        target = ([by_name[n] for n in names] if all(n in by_name for n in names)
                  else [float(x) for x in goal.position])

    states = sorted((m.message for m in by_role[JOINT_STATES_TOPIC]), key=_stamp_of)
    # the recorder's joint2_angle, else the verdict's; a file with neither predates
    # the parameter: joint 2 was the paper's absolute phi2
    convention = parameters.get('joint2_angle') or (verdict or {}).get('joint2_angle')
    peaks = _peak_velocities(states, names, convention or 'absolute')
    limits = None
    if 'max_velocity1' in parameters and 'max_velocity2' in parameters:
        limits = [parameters['max_velocity1'], parameters['max_velocity2']]
    ratio = within = None
    if peaks is not None and limits is not None:
        ratio = [p / a for p, a in zip(peaks, limits)]
        within = all(p <= a * (1.0 + tolerance) for p, a in zip(peaks, limits))
    outcome = run.outcome if run is not None else None
    return {
        'file': str(path),
        'goal_id': goal_id,
        'target': target,
        'verdict': verdict,
        'accepted': verdict.get('accepted') if verdict else None,
        'reachable': verdict.get('reachable') if verdict else None,
        'region': verdict.get('region') if verdict else None,
        'T': verdict.get('T') if verdict else None,
        'status': status.to_dict() if status else None,
        'done': done is not None,
        'outcome': outcome,
        'preempted': outcome == 'preempted',
        'result': result.to_dict() if result else None,
        'motion': {'start_stamp_ns': run.start_ns if run else None,
                   'end_stamp_ns': run.end_ns if run else None},
        'joint_states': len(states),
        'final_position_error': done.final_position_error if done else None,
        'final_velocity_error': done.final_velocity_error if done else None,
        'peak_velocity': peaks,
        'limits': limits,
        'velocity_ratio': ratio,
        'within_limits': within,
        'topics': {topic: info.count for topic, info in topics.items()},
        'duration': ((messages[-1].log_time - messages[0].log_time) * 1e-9
                     if messages else 0.0),
        'parameters': parameters,
        'run': run_record,
    }


#: The summary as a dict (the name the README used).
summary = summarize


def _fmt(values, unit=''):
    if values is None:
        return 'n/a'
    if isinstance(values, (list, tuple)):
        return '[' + ', '.join(_fmt(v) for v in values) + ']' + (f' {unit}' if unit else '')
    if isinstance(values, float):
        return f'{values:.6g}' + (f' {unit}' if unit else '')
    return str(values) + (f' {unit}' if unit else '')


def _seconds(stamp_ns):
    return 'n/a' if stamp_ns is None else f'{stamp_ns * 1e-9:.3f} s'


def format_summary(summary):
    """Return the text ``replay --summary`` prints for a summary dict."""
    lines = [f'file:            {summary["file"]}',
             f'goal id:         {summary["goal_id"]}',
             f'target:          {_fmt(summary["target"], "rad")}']
    verdict = summary['verdict']
    if verdict is None:
        lines.append('verdict:         none recorded')
    else:
        lines.append(f'verdict:         accepted={verdict.get("accepted")} '
                     f'reachable={verdict.get("reachable")} region={verdict.get("region")}'
                     + (f' error={verdict.get("error")}' if verdict.get('error') else ''))
        lines.append(f'T:               {_fmt(summary["T"], "s")}')
    status = summary['status'] or {}
    reason = (summary['result'] or {}).get('reason') or status.get('reason')
    lines.append(f'outcome:         {summary["outcome"] or "n/a (no end recorded)"}'
                 + (f' ({reason})' if reason and summary['outcome'] != 'succeeded' else ''))
    motion = summary['motion']
    lines.append(f'motion:          {_seconds(motion["start_stamp_ns"])} to '
                 f'{_seconds(motion["end_stamp_ns"])} of the arm\'s clock, '
                 f'{summary["joint_states"]} joint states')
    if summary['done']:
        lines.append(f'final error:     position {_fmt(summary["final_position_error"], "rad")},'
                     f' velocity {_fmt(summary["final_velocity_error"], "rad/s")}')
    else:
        lines.append('final error:     n/a (no "done" status recorded)')
    lines.append(f'peak velocity:   {_fmt(summary["peak_velocity"], "rad/s")} (measured)')
    lines.append(f'limits:          {_fmt(summary["limits"], "rad/s")}')
    if summary['within_limits'] is not None:
        lines.append(f'within limits:   {"yes" if summary["within_limits"] else "NO"} '
                     f'(ratio {_fmt(summary["velocity_ratio"])})')
    lines.append('topics:          ' + ', '.join(
        f'{t} {n}' for t, n in sorted(summary['topics'].items())))
    lines.append(f'duration:        {summary["duration"]:.3f} s'
                 + (f', ended by {summary["run"]["end"]}' if summary['run'].get('end') else ''))
    return '\n'.join(lines)


# ---------------------------------------------------------------------------
# Recovery


def _unrecoverable(path):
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


def _pymcap_recover(path, out_path):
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


def recover(path, out_path):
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


def main(argv=None):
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
            from twolink_reach_ros.apps.cli import check_picture_path, CommandError
            try:
                check_picture_path(options.out)      # before reading and drawing
            except CommandError as error:
                print(f'replay: error: {error}', file=sys.stderr)
                return 2
            from twolink_reach_ros.viz.run_plot import plot_run
            plot_run(options.file, options.out)
            print(f'drew {options.file} into {options.out}')
        elif options.summary:
            result = summarize(options.file)
            print(json.dumps(result, indent=2, default=str) if options.json
                  else format_summary(result))
        else:
            replay(options.file, rate=options.rate, delay=options.delay,
                   topics=options.topics, ros_args=argv, wait=options.wait)
    except mcap_io.McapFileError as error:
        print(f'replay: error: {error}', file=sys.stderr)
        return 1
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

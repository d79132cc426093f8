"""
Console script ``replay``: republish a recorded run, or summarise it.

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
T, the final error from the status and the peak velocities measured from
/joint_states against the limits; it needs no ROS. :func:`summary` returns
the same as a dict.

``replay --recover OUT.mcap FILE.mcap`` rewrites the readable part of a file
whose recorder was killed (no summary, no footer; every complete chunk is
intact) into the valid file OUT.mcap; it needs no ROS either.

A missing, empty, truncated or non-MCAP file is reported on one line and
the exit code is 1.
"""

import argparse
import importlib
import json
import math
import sys
import time

from twolink_reach_ros import mcap_io

#: Same as mcap_io.summarize: a dict describing one run file.
summary = mcap_io.summarize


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


def message_class(type_name):
    """Return the generated Python class of ``pkg/msg/Type``."""
    package, namespace, name = type_name.split('/')
    return getattr(importlib.import_module(f'{package}.{namespace}'), name)


def _qos_for(offered_yaml):
    """Return a publisher QoS like the recorded offers (reliability, durability)."""
    from rclpy.qos import DurabilityPolicy, HistoryPolicy, QoSProfile, ReliabilityPolicy
    profiles = mcap_io.parse_qos_yaml(offered_yaml)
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
    rclpy.init(args=['replay', *(ros_args or [])])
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


def main(argv=None):
    """Entry point of the ``replay`` console script."""
    argv = list(sys.argv[1:] if argv is None else argv)
    ros_args = []
    if '--ros-args' in argv:
        index = argv.index('--ros-args')
        argv, ros_args = argv[:index], argv[index:]
    options = build_parser().parse_args(argv)
    try:
        if options.recover:
            count = mcap_io.recover(options.file, options.recover)
            print(f'recovered {count} messages into {options.recover}')
        elif options.summary:
            result = summary(options.file)
            print(json.dumps(result, indent=2, default=str) if options.json
                  else mcap_io.format_summary(result))
        else:
            replay(options.file, rate=options.rate, delay=options.delay,
                   topics=options.topics, ros_args=ros_args, wait=options.wait)
    except mcap_io.McapFileError as error:
        print(f'replay: error: {error}', file=sys.stderr)
        return 1
    except FileExistsError as error:
        print(f'replay: error: {error.filename} exists; not overwritten', file=sys.stderr)
        return 1
    except KeyboardInterrupt:
        return 130
    except BrokenPipeError:          # e.g. ``replay --summary FILE | head``
        sys.stdout = None
    return 0


if __name__ == '__main__':
    sys.exit(main())

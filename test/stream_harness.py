"""
A streamed target over DDS: a listener that publishes targets, the circle, and the checks.

Used by test/test_stream.py and bench/bench_tracking.py. The listener is
ros_harness's, with a publisher on ``twolink/target``; every joint state it
receives is noted with the time it arrived, and every target with the
time it was sent, so that the distance between the arm and the target it
chases can be read afterwards at the instant each joint state was
published (:func:`published_lag`), not when this process got round to it.
The checks do not trust the planner: velocities against the limits (2.5),
the torques of the trajectories' accelerations by the model (2.1) against
the torque limits.
"""

import bisect
import math
import time

import numpy as np
from ros_harness import Listener
from sensor_msgs.msg import JointState

from twolink_reach_ros.control.topics import TARGET_TOPIC
from twolink_reach_ros.core.conventions import array_to_paper
from twolink_reach_ros.ros import ros_common


class TargetListener(Listener):
    """A Listener that streams targets and notes the latest one at each joint state."""

    def __init__(self, name='twolink_stream_listener', **kwargs):
        self.latest_target = None
        # (joint state stamp ns, position, velocity, latest target, monotonic s it came)
        self.tracking = []
        self.sends = []             # (monotonic s, stream id, target) of each target published
        super().__init__(name, **kwargs)
        self.target_pub = self.create_publisher(JointState, TARGET_TOPIC,
                                                ros_common.EVENT_QOS)

    def _on(self, store, json_payload=False):
        callback = super()._on(store, json_payload)
        if store is not self.joint_states:
            return callback

        def on_joint_state(msg):
            callback(msg)
            if self.latest_target is not None:
                stamp = msg.header.stamp.sec * 1_000_000_000 + msg.header.stamp.nanosec
                with self.lock:
                    self.tracking.append((stamp, tuple(msg.position), tuple(msg.velocity),
                                          self.latest_target, time.monotonic()))
        return on_joint_state

    def send_target(self, positions, stream_id, names=('joint1', 'joint2')):
        """Publish one target of the stream ``stream_id``."""
        msg = JointState()
        msg.header.frame_id = stream_id
        msg.name = list(names)
        msg.position = [float(p) for p in positions]
        self.latest_target = tuple(msg.position)
        self.target_pub.publish(msg)
        self.sends.append((time.monotonic(), stream_id, self.latest_target))

    def longest_pause(self, stream_id):
        """Return the longest time between two targets published of ``stream_id`` (s)."""
        walls = [wall for wall, stream, _ in self.sends if stream == stream_id]
        return max((b - a for a, b in zip(walls, walls[1:])), default=0.0)


def circle(t, center, radius=0.3, frequency=0.2):
    """Return the point of the circle at ``t`` s (rad): it starts at center + (radius, 0)."""
    angle = 2.0 * math.pi * frequency * t
    return (center[0] + radius * math.cos(angle), center[1] + radius * math.sin(angle))


def stream_circle(listener, stream_id, seconds=10.0, rate=100.0, hold=None, radius=0.3,
                  frequency=0.2):
    """
    Stream the circle from where the arm rests for ``seconds`` at ``rate``, then hold.

    The held last target is published at ``rate`` until ``hold()`` is true
    (at most 20 s). Returns (the targets sent, the wall time the streaming
    ended, the wall time the hold ended, the stamp of the latest joint state
    when the streaming ended).
    """
    start = listener.rest_position()
    center = (start[0] - radius, start[1])
    listener.wait_for_subscribers(listener.target_pub)
    sent = []
    t0 = time.monotonic()
    k = 0
    while True:
        t = k / rate
        if t > seconds:
            break
        delay = t0 + t - time.monotonic()
        if delay > 0.0:
            time.sleep(delay)
        sent.append(circle(t, center, radius, frequency))
        listener.send_target(sent[-1], stream_id)
        k += 1
    streamed = time.monotonic()
    with listener.lock:
        stamp = listener.tracking[-1][0] if listener.tracking else None
    deadline = streamed + 20.0
    while time.monotonic() < deadline:
        with listener.lock:
            if hold is not None and hold():
                break
        listener.send_target(sent[-1], stream_id)
        time.sleep(1.0 / rate)
    return sent, streamed, time.monotonic(), stamp


def velocity_ratio(arm, velocities, convention='absolute'):
    """Return the largest |phi'| / limit (2.5) of joint velocities (n x 2, ``convention``)."""
    w = array_to_paper(np.asarray(velocities, dtype=float).reshape(-1, 2), convention)
    return float(max(np.abs(w[:, 0]).max() / arm.max_velocity1,
                     np.abs(w[:, 1]).max() / arm.max_velocity2))


def torque_ratio(arm, trajectory, convention='absolute'):
    """
    Return the largest |M| / limit of a JointTrajectory's accelerations by the model (2.1).

    I2 phi2'' = M2 and (I1 + m2 L^2) phi1'' = M1 - M2, on every point.
    """
    accelerations = [list(p.accelerations) for p in trajectory.points]
    a = array_to_paper(np.asarray(accelerations, dtype=float).reshape(-1, 2), convention)
    m2 = arm.inertia2 * a[:, 1]
    m1 = (arm.inertia1 + arm.link2_mass * arm.link_length ** 2) * a[:, 0] + m2
    return float(max(np.abs(m1).max() / arm.max_torque1, np.abs(m2).max() / arm.max_torque2))


def lag(tracking, since_ns=None, until_ns=None):
    """Return the distances (rad) between the arm and the latest target, per joint state."""
    return [math.dist(position, target) for stamp, position, _, target, _ in tracking
            if (since_ns is None or stamp >= since_ns) and (until_ns is None or stamp <= until_ns)]


def clock_offsets(tracking, window_ns=500_000_000):
    """
    Return per joint state the monotonic time minus its stamp (s): when it was published.

    The simulator's clock follows wall time (it catches up after a late
    tick), so arrival - stamp is that offset plus the delivery's delay; the
    least of it among the states within ``window_ns`` of each one's stamp
    is its offset (the quickest delivery nearby; a starved simulator that
    drops time moves the offset, hence the window).
    """
    stamps = [entry[0] for entry in tracking]
    delays = [entry[4] - entry[0] * 1e-9 for entry in tracking]
    offsets = []
    for stamp in stamps:
        lo = bisect.bisect_left(stamps, stamp - window_ns)
        hi = bisect.bisect_right(stamps, stamp + window_ns)
        offsets.append(min(delays[lo:hi]))
    return offsets


def published_lag(tracking, sends, trajectories, speed, lead_free=0.0, stream_id=None):
    """
    Return per joint state, at the instant it was published: (stamp ns, distance, allowed).

    distance: between the arm and the latest target sent by then (rad);
    allowed: ``speed`` (the target's, rad/s) times the time from the sending
    of the target that the latest trajectory started by then aims at (its
    last point) to that instant, plus ``lead_free`` (rad). The target moved
    at most that far since the arm's plan was made for it, so a distance
    beyond it is the arm's own lag behind that plan's target. Joint states
    before the first trajectory's start are left out; ``stream_id``: only
    that stream's targets.
    """
    sends = [send for send in sends if stream_id is None or send[1] == stream_id]
    walls = [wall for wall, _, _ in sends]
    targets = np.array([target for _, _, target in sends], dtype=float)
    starts = []
    for t in trajectories:
        end = np.array(t.points[-1].positions, dtype=float)
        gap = np.abs(targets - end).max(axis=1)
        first = int(np.argmax(gap <= 1e-6)) if gap.min() <= 1e-6 else None
        if first is not None:       # (its target's first sending)
            starts.append((t.header.stamp.sec * 1_000_000_000 + t.header.stamp.nanosec,
                           walls[first]))
    starts.sort()
    start_stamps = [stamp for stamp, _ in starts]
    out = []
    for entry, offset in zip(tracking, clock_offsets(tracking)):
        stamp, position = entry[0], entry[1]
        k = bisect.bisect_right(start_stamps, stamp)
        j = bisect.bisect_right(walls, stamp * 1e-9 + offset)
        if k == 0 or j == 0:
            continue
        published = stamp * 1e-9 + offset
        allowed = speed * (published - starts[k - 1][1]) + lead_free
        out.append((stamp, math.dist(position, sends[j - 1][2]), allowed))
    return out


def tracking_around(tracking, followed, stamp_ns, span_ns=150_000_000):
    """Return lines on the joint states within ``span_ns`` of ``stamp_ns``, for a failure."""
    offsets = dict(zip((entry[0] for entry in tracking), clock_offsets(tracking)))
    came = {entry[0]: entry[4] for entry in tracking}
    return [f'{stamp * 1e-9:.3f} s: {distance:.4f} rad, allowed {allowed:.4f}, '
            f'delivered {1e3 * (came[stamp] - stamp * 1e-9 - offsets[stamp]):.1f} ms late'
            for stamp, distance, allowed in followed if abs(stamp - stamp_ns) <= span_ns]

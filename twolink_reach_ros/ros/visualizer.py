"""
visualizer: the arm and its goal as 3D markers, from joint states alone.

Subscribes ``joint_states`` and, for the goal, ``twolink/verdict``,
``twolink/result`` and (an optional hint) ``twolink/status``; publishes
``twolink/markers`` (visualization_msgs/MarkerArray, frame ``base``, SI
units). It is a node of its own rather than part of the simulator because a
real arm driven by joint_trajectory_controller publishes only joint_states:
the visualizer draws any arm with these joint names, simulated or real.

One array per joint state, at most ``max_rate`` per second of the arm's
clock: a joint state stamped closer than 1 / max_rate to the last drawn one
is skipped (stamps that go back, a restarted arm, are drawn at once). Every
marker of an array carries the stamp of the joint state it draws. The
geometry, the colours and the goal's bookkeeping are in :mod:`markers`
(pure): the text (goal id, planned T, time left) is always the first
marker, the links are cylinders of their real lengths (link 2 drawn
``link2_length`` long, 0 meaning ``link_length``), the joints spheres, the
counterweight behind joint 2; the goal is a translucent ghost at its target,
green in R(M*), amber velocity-limited, red refused, deleted when the goal's
result arrives (a refused one after ``refused_ghost_time``; one whose result
is lost ``ghost_timeout`` after its planned end).
"""

import math
from typing import Any, Sequence

from builtin_interfaces.msg import Time
from geometry_msgs.msg import Point, Pose, Quaternion, Vector3
from sensor_msgs.msg import JointState
from std_msgs.msg import ColorRGBA, String
from twolink_reach_ros.control import node_parameters
from twolink_reach_ros.control.topics import MARKERS_TOPIC
from twolink_reach_ros.core.conventions import to_paper
from twolink_reach_ros.core.records import ResultRecord, StatusRecord, VerdictRecord
from twolink_reach_ros.core.units import NS
from twolink_reach_ros.ros import ros_common
from twolink_reach_ros.viz.markers import Scene, Shape
from visualization_msgs.msg import Marker, MarkerArray

#: The frame of every marker.
FRAME = 'base'
_KINDS = {'cylinder': Marker.CYLINDER, 'sphere': Marker.SPHERE,
          'text': Marker.TEXT_VIEW_FACING}


def marker_of(shape: Shape, stamp: Time) -> Marker:
    """Return the visualization_msgs/Marker (ADD) of a markers.Shape."""
    marker = Marker()
    marker.header.frame_id = FRAME
    marker.header.stamp = stamp
    marker.ns = shape.ns
    marker.id = shape.id
    marker.type = _KINDS[shape.kind]
    marker.action = Marker.ADD
    x, y, z = shape.position
    qx, qy, qz, qw = shape.orientation
    marker.pose = Pose(position=Point(x=float(x), y=float(y), z=float(z)),
                       orientation=Quaternion(x=float(qx), y=float(qy), z=float(qz),
                                              w=float(qw)))
    sx, sy, sz = shape.scale
    marker.scale = Vector3(x=float(sx), y=float(sy), z=float(sz))
    r, g, b, a = shape.colour
    marker.color = ColorRGBA(r=float(r), g=float(g), b=float(b), a=float(a))
    marker.text = shape.text
    return marker


def delete_marker(ns: str, id_: int, stamp: Time) -> Marker:
    """Return the DELETE Marker of (ns, id)."""
    marker = Marker()
    marker.header.frame_id = FRAME
    marker.header.stamp = stamp
    marker.ns = ns
    marker.id = id_
    marker.action = Marker.DELETE
    return marker


class Visualizer(ros_common.TableNode):
    """Draw the arm of each joint state, and its goal, as a MarkerArray."""

    TABLE = node_parameters.VISUALIZER

    def __init__(self) -> None:
        super().__init__()
        settings = self.settings
        self.scene = Scene(settings.arm.link_length, settings.link2_length,
                           settings.refused_ghost_time, settings.ghost_timeout)
        self.apply(settings, ())
        self.last_drawn_ns: int | None = None
        self.clock_ns = 0               # the stamp of the latest joint state
        self.publisher = self.create_publisher(MarkerArray, MARKERS_TOPIC,
                                               ros_common.STREAM_QOS)
        self.create_subscription(JointState, ros_common.JOINT_STATES_TOPIC,
                                 self._on_joint_state, ros_common.STREAM_QOS)
        self.create_subscription(String, ros_common.VERDICT_TOPIC, self._on_verdict,
                                 ros_common.EVENT_QOS)
        self.create_subscription(String, ros_common.RESULT_TOPIC, self._on_result,
                                 ros_common.EVENT_QOS)
        self.create_subscription(String, ros_common.STATUS_TOPIC, self._on_status,
                                 ros_common.EVENT_QOS)
        self.get_logger().info(
            f'drawing {ros_common.resolved(self, ros_common.JOINT_STATES_TOPIC)} (joints '
            f'{self.joint_names}, joint2_angle {self.settings.joint2_angle}) on '
            f'{ros_common.resolved(self, MARKERS_TOPIC)} in frame {FRAME}, at most '
            f"{self.settings.max_rate:g} Hz of the arm's clock")

    def apply(self, settings: Any, names: Sequence[str]) -> None:
        """Take the settings (at start-up and after an accepted change)."""
        self.joint_names: list[str] = list(settings.joint_names)
        self.period_ns = int(round(NS / settings.max_rate))
        self.scene.link_length = settings.arm.link_length
        self.scene.link2_length = settings.link2_length or settings.arm.link_length
        self.scene.refused_hold = settings.refused_ghost_time
        self.scene.stale_after = settings.ghost_timeout

    # -- the goal ---------------------------------------------------------------
    def _on_verdict(self, msg: String) -> None:
        record = VerdictRecord.from_json(msg.data)
        if record is not None and record.goal_id is not None:
            self.scene.on_verdict(record, self.clock_ns)

    def _on_result(self, msg: String) -> None:
        record = ResultRecord.from_json(msg.data)
        if record is not None and record.goal_id is not None:
            self.scene.on_result(record, self.clock_ns)

    def _on_status(self, msg: String) -> None:
        record = StatusRecord.from_json(msg.data)
        if record is not None:
            self.scene.on_status(record)

    # -- the arm -----------------------------------------------------------------
    def _on_joint_state(self, msg: JointState) -> None:
        names = list(msg.name)
        try:
            index = [names.index(n) for n in self.joint_names]
            values = [msg.position[i] for i in index]
        except (ValueError, IndexError):
            return
        if not all(math.isfinite(v) for v in values):
            return
        stamp_ns = msg.header.stamp.sec * NS + msg.header.stamp.nanosec
        self.clock_ns = stamp_ns
        last = self.last_drawn_ns
        if last is not None and 0 <= stamp_ns - last < self.period_ns:
            return
        self.last_drawn_ns = stamp_ns
        phi = to_paper(values, self.settings.joint2_angle)
        shapes, deletes = self.scene.draw(phi, stamp_ns)
        stamp = Time(sec=msg.header.stamp.sec, nanosec=msg.header.stamp.nanosec)
        array = MarkerArray()
        array.markers = [marker_of(s, stamp) for s in shapes]
        array.markers += [delete_marker(ns, i, stamp) for ns, i in deletes]
        self.publisher.publish(array)


main = ros_common.main_for(Visualizer)

if __name__ == '__main__':
    main()

"""
A foreign arm: a position-controlled joint_trajectory_controller in a few dozen lines.

Written without any module of the package, from the rules of ros2_controllers'
joint_trajectory_controller (jazzy): it subscribes only its own JointTrajectory
topic, validates each message as ``validate_trajectory_msg`` does for a
controller with a position command interface (effort refused), replaces the
running trajectory (zero stamp: now; otherwise from the stamp), interpolates
it as JTC does (quintic with accelerations, cubic with velocities, linear
otherwise), and publishes joint_states at 100 Hz, nothing else.

    python foreign_arm.py TOPIC JOINT1 JOINT2
"""

import sys

import rclpy
from rclpy.node import Node
from sensor_msgs.msg import JointState
from trajectory_msgs.msg import JointTrajectory


def segment(a, b, h, t, kind):
    """Position and velocity of JTC's spline between points a and b at t in [0, h]."""
    p0, v0, c0, p1, v1, c1 = a + b
    if kind == 'linear':
        return p0 + (p1 - p0) * t / h, (p1 - p0) / h
    if kind == 'cubic':
        k = [p0, v0, (-3 * p0 + 3 * p1 - 2 * v0 * h - v1 * h) / h ** 2,
             (2 * p0 - 2 * p1 + v0 * h + v1 * h) / h ** 3]
    else:
        k = [p0, v0, c0 / 2,
             (-20 * p0 + 20 * p1 - 3 * c0 * h * h + c1 * h * h - 12 * v0 * h - 8 * v1 * h)
             / (2 * h ** 3),
             (30 * p0 - 30 * p1 + 3 * c0 * h * h - 2 * c1 * h * h + 16 * v0 * h + 14 * v1 * h)
             / (2 * h ** 4),
             (-12 * p0 + 12 * p1 - c0 * h * h + c1 * h * h - 6 * v0 * h - 6 * v1 * h)
             / (2 * h ** 5)]
    return (sum(c * t ** i for i, c in enumerate(k)),
            sum(i * c * t ** (i - 1) for i, c in enumerate(k) if i))


class ForeignArm(Node):

    def __init__(self, topic, joints):
        super().__init__('foreign_arm')
        self.joints = joints
        self.position, self.velocity = [0.0, 0.0], [0.0, 0.0]
        self.trajectory = None
        self.pub = self.create_publisher(JointState, '/joint_states', 10)
        self.create_subscription(JointTrajectory, topic, self.on_trajectory, 10)
        self.create_timer(0.01, self.tick)

    def on_trajectory(self, msg):
        n = len(self.joints)
        points = msg.points
        times = [p.time_from_start.sec + p.time_from_start.nanosec * 1e-9 for p in points]
        stamp = msg.header.stamp.sec + msg.header.stamp.nanosec * 1e-9
        now = self.get_clock().now().nanoseconds * 1e-9
        problems = [
            sorted(msg.joint_names) != sorted(self.joints) and 'joint names',
            not points and 'no points',
            any(b <= a for a, b in zip(times, times[1:])) and 'time not increasing',
            any(len(p.positions) != n for p in points) and 'positions size',
            any(len(p.velocities) not in (0, n) or len(p.accelerations) not in (0, n)
                for p in points) and 'sizes',
            any(len(p.effort) for p in points) and 'effort on a position interface',
            points and any(points[-1].velocities) and 'last velocities not zero',
            stamp > 0 and points and stamp + times[-1] < now and 'ends in the past']
        problems = [p for p in problems if p]
        if problems:
            self.get_logger().error(f'trajectory {msg.header.frame_id} refused: {problems}')
            return
        order = [list(msg.joint_names).index(j) for j in self.joints]
        self.trajectory = (stamp or now, times, [[
            [p.positions[i], p.velocities[i] if p.velocities else 0.0,
             p.accelerations[i] if p.accelerations else 0.0] for i in order] for p in points],
            'quintic' if points[0].accelerations else 'cubic' if points[0].velocities
            else 'linear')

    def tick(self):
        now = self.get_clock().now()
        if self.trajectory is not None:
            start, times, points, kind = self.trajectory
            t = now.nanoseconds * 1e-9 - start
            if t >= times[-1]:
                self.position = [points[-1][j][0] for j in range(2)]
                self.velocity = [0.0, 0.0]
            elif t >= times[0]:
                i = max(k for k in range(len(times) - 1) if times[k] <= t)
                h = times[i + 1] - times[i]
                for j in range(2):
                    self.position[j], self.velocity[j] = segment(
                        points[i][j], points[i + 1][j], h, t - times[i], kind)
        msg = JointState(name=list(self.joints), position=list(self.position),
                         velocity=list(self.velocity))
        msg.header.stamp = now.to_msg()
        self.pub.publish(msg)


if __name__ == '__main__':
    rclpy.init()
    node = ForeignArm(sys.argv[1], sys.argv[2:4])
    try:
        rclpy.spin(node)
    except KeyboardInterrupt:
        pass
    finally:
        node.destroy_node()
        rclpy.try_shutdown()

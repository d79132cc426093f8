"""
Plan targets with the Python API, print their verdicts and plot one motion.

    .venv/bin/python examples/plan_and_plot.py [OUT.png]

The arm is config/params.yaml, the file the nodes read: joint 2 is measured
relative to link 1 (joint2_angle: relative), so (0.8, 0.2) is the paper's
phi = (0.8, 1.0). The velocity limits bound the links' absolute velocities,
phi1' = q1' and phi2' = q1' + q2', which is what the picture compares. The
JointTrajectory of the last plan is the message a controller would get.
"""

from pathlib import Path
import sys

from matplotlib.figure import Figure
import numpy as np

import twolink_reach_ros as tr

ROOT = Path(__file__).resolve().parents[1]


def main(argv):
    out = argv[1] if len(argv) > 1 else 'plan.png'
    arm = tr.Arm.from_file(ROOT / 'config' / 'params.yaml')
    print('target        plan              in R(M*)  T* [s]   T_v [s]')
    for target in ((0.8, 0.2), (1.0, 4.0), (3.0, 0.0)):
        plan = tr.plan(arm, target)
        print(f'{str(target):12}  {plan.kind:16}  {str(plan.reachable):8}  '
              f'{plan.T:7.3f}  {plan.time_optimal_T:7.3f}')
    # what a joint_trajectory_controller gets for it (the reach_server's message)
    trajectory = plan.joint_trajectory(('joint1', 'joint2'), sample_period=0.01)
    last = trajectory.points[-1]
    end = last.time_from_start.sec + 1e-9 * last.time_from_start.nanosec
    print(f'JointTrajectory: {len(trajectory.points)} points, the last at {end:.9f} s, '
          f'velocities {list(last.velocities)}')
    # the last one is outside R(M*): the relay would break a1, this motion rides it
    t = np.linspace(0.0, plan.planned_T, 800)
    q, dq, _ = plan.motion.sample(t)
    absolute = np.column_stack([dq[:, 0], dq[:, 0] + dq[:, 1]])     # phi1', phi2'
    figure = Figure(figsize=(8, 5))
    position, velocity = figure.subplots(2, 1, sharex=True)
    for joint, colour in ((0, 'tab:blue'), (1, 'tab:red')):
        position.plot(t, q[:, joint], color=colour, label=f'q{joint + 1}')
        velocity.plot(t, absolute[:, joint], color=colour, label=f"phi{joint + 1}'")
        limit = (arm.max_velocity1, arm.max_velocity2)[joint]
        velocity.axhline(limit, color=colour, ls=':')
        velocity.axhline(-limit, color=colour, ls=':')
    position.set_ylabel('joint angle [rad]')
    velocity.set_ylabel('link velocity [rad/s]')
    velocity.set_xlabel('time [s]')
    position.set_title(f'{plan.kind} to {plan.target}: T_v = {plan.time_optimal_T:.3f} s')
    for ax in (position, velocity):
        ax.legend(loc='best')
        ax.grid(alpha=0.3)
    figure.savefig(out, dpi=100)
    print(f'motion to {plan.target} drawn in {out}')
    return 0


if __name__ == '__main__':
    sys.exit(main(sys.argv))

"""
Send goals to a running reach_server with the package's client; print verdicts and results.

    .venv/bin/reach_server --ros-args --params-file config/params.yaml &
    .venv/bin/simulator --ros-args --params-file config/params.yaml &
    .venv/bin/python examples/send_goals.py

(with ``ROS_AUTOMATIC_DISCOVERY_RANGE=LOCALHOST`` and one ``ROS_DOMAIN_ID`` for
all three). Targets are joint angles in the server's joint2_angle (relative
with config/params.yaml). Each goal gets one verdict at once and, when
accepted, one result once the arm is there; a recorder, if one runs, writes
each run to ``<output_dir>/<YYYYmmdd-HHMMSS.mmm>_goal-<id>.mcap``.
"""

import sys

from twolink_reach_ros.ros.client import ReachClient

GOALS = [('example-in', (0.8, 0.2)), ('example-outside', (2.0, -2.0)),
         ('example-back', (0.0, 0.0))]


def main():
    # a node of its own, spun in a thread (ReachClient(node) works on a node of yours
    # that your executor spins); the verdicts and results are typed records
    with ReachClient.create(name='send_goals_example') as client:
        failed = 0
        for goal_id, target in GOALS:
            verdict = client.send(target, goal_id=goal_id)
            print(f'{goal_id}: accepted {verdict.accepted}, plan {verdict.plan}, '
                  f'in R(M*) {verdict.reachable}, T_v {verdict.time_optimal_T} s')
            if not verdict.accepted:
                failed += 1
                continue
            result = client.result(goal_id, timeout=60.0)
            print(f'{goal_id}: {result.outcome} after {result.duration} s')
            failed += result.outcome != 'succeeded'
    return 1 if failed else 0


if __name__ == '__main__':
    sys.exit(main())

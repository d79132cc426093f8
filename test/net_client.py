"""
The operator of a networked run: a process on one of the test hosts (test/net_harness.py).

Started inside a network namespace, it waits for the server and the arm,
sends the goals of a JSON plan (all back to back, or each after the result
of the one before), follows every goal to its verdict, result and the
simulator's statuses, and writes what it saw as JSON: every message with the
wall time it arrived (time.monotonic, shared by the processes of one machine),
so that the harness counts verdicts, motions and latencies.

    python test/net_client.py PLAN.json REPORT.json
"""

import json
from pathlib import Path
import sys
import threading
import time

sys.path.insert(0, str(Path(__file__).resolve().parent))
from rclpy.qos import HistoryPolicy, QoSProfile, ReliabilityPolicy  # noqa: E402
from ros_harness import ensure_rclpy, Listener, recorded  # noqa: E402
from sensor_msgs.msg import JointState  # noqa: E402

from twolink_reach_ros.ros import ros_common  # noqa: E402

#: Only the latest joint state matters here (the probe's target): best effort, keep last 1.
LATEST_QOS = QoSProfile(depth=1, reliability=ReliabilityPolicy.BEST_EFFORT,
                        history=HistoryPolicy.KEEP_LAST)


class Operator(Listener):
    """A Listener that notes arrival times and keeps only the latest joint state."""

    def __init__(self):
        self.arrivals = []              # (kind, goal_id, monotonic time)
        self.latest = None
        self.latest_lock = threading.Lock()
        super().__init__('twolink_operator', joint_states=False)
        self.create_subscription(JointState, ros_common.JOINT_STATES_TOPIC, self._on_state,
                                 LATEST_QOS)

    def _on_state(self, msg):
        with self.latest_lock:
            self.latest = msg

    def _on(self, store, json_payload=False):
        base = super()._on(store, json_payload)

        def callback(msg):
            now = time.monotonic()
            base(msg)
            if json_payload:
                self.arrivals.append((self._kind(store), store[-1].get('goal_id'), now))
            else:
                self.arrivals.append(('trajectory', msg.header.frame_id, now))
        return callback

    def _kind(self, store):
        if store is self.verdicts:
            return 'verdict'
        if store is self.results:
            return 'result'
        return f'status-{store[-1].get("state")}'

    def here(self):
        with self.latest_lock:
            return None if self.latest is None else list(self.latest.position)

    def wait_ready(self, timeout, subscribers, recorder_dir=None):
        """
        Wait for the graph, then probe the server until a goal to where the arm is succeeds.

        A goal sent before the server's side of discovery is done is lost, and
        under loss discovery takes longer (a lost participant announcement
        comes again 3 s later): probe again (a new id each time) until one is
        answered and its result has come, and, with ``recorder_dir``, until
        the recorder has also written that probe's run with its verdict and
        status (it has discovered the server and the simulator too). Return the number of probes.
        """
        deadline = time.monotonic() + timeout
        for topic, subs, pubs in ((ros_common.GOAL_TOPIC, subscribers, 0),
                                  (ros_common.VERDICT_TOPIC, 1, 1),
                                  (ros_common.TRAJECTORY_TOPIC, 1, 1),
                                  (ros_common.STATUS_TOPIC, 1, 1),
                                  (ros_common.RESULT_TOPIC, 1, 1)):
            self.wait_for_graph(topic, subscribers=subs, publishers=pubs,
                                timeout=max(0.1, deadline - time.monotonic()))
        self.wait_for_subscribers(self.goal_pub, subscribers,
                                  timeout=max(0.1, deadline - time.monotonic()))
        attempt = 0
        while True:
            here = self.here()
            if here is not None:
                goal_id = f'probe-{attempt}'
                attempt += 1
                self.send_goal(here, goal_id=goal_id)
                try:
                    result = self.result_of(goal_id, timeout=2.0)
                    if result['outcome'] == 'succeeded' and (
                            recorder_dir is None or recorded(recorder_dir, goal_id)):
                        return attempt
                except AssertionError:
                    pass
            if time.monotonic() > deadline:
                raise AssertionError(f'the server never answered a probe in {timeout} s')
            time.sleep(0.2)


def intrude(operator, plan, report, report_path):
    """
    Send the plan's goals again and again for ``duration`` s, as someone who should not.

    No waiting for the server: the report lists what came back (nothing,
    where the network keeps the intruder out) and what the graph showed.
    """
    deadline = time.monotonic() + plan.get('duration', 8.0)
    rounds = 0
    # a plain writer, not the package's client: an intruder sends whether or not a
    # server can hear it, the same goals again and again
    writer = operator.create_publisher(JointState, ros_common.GOAL_TOPIC, ros_common.EVENT_QOS)
    while time.monotonic() < deadline:
        for goal_id, target in plan['goals']:
            msg = JointState()
            msg.header.frame_id = goal_id
            msg.name = ['joint1', 'joint2']
            msg.position = [float(x) for x in target]
            ros_common.publish_held(writer, msg, limit=0.5)
        rounds += 1
        time.sleep(0.2)
    time.sleep(plan.get('linger', 1.0))
    with operator.lock:
        report.update(rounds=rounds, verdicts=list(operator.verdicts),
                      results=list(operator.results), statuses=list(operator.statuses),
                      goal_subscribers=operator.goal_pub.get_subscription_count(),
                      nodes=sorted(operator.get_node_names()))
    operator.close()
    Path(report_path).write_text(json.dumps(report))
    return 0


def main(argv=None):
    plan_path, report_path = (argv or sys.argv[1:])[:2]
    plan = json.loads(Path(plan_path).read_text())
    # the operator's goal writer is as reliable as the nodes' writers: the same profile
    ros_common.use_fastdds_profile()
    ensure_rclpy()
    operator = Operator()
    report = {'goals': [], 'error': None}
    started = time.monotonic()
    if plan.get('mode') == 'intrude':
        return intrude(operator, plan, report, report_path)
    try:
        report['probes'] = operator.wait_ready(plan.get('ready_timeout', 60.0),
                                               plan.get('goal_subscribers', 2),
                                               plan.get('recorder_dir'))
        report['ready_after'] = time.monotonic() - started
        time.sleep(plan.get('settle', 0.5))
        deadline = time.monotonic() + plan.get('timeout', 120.0)
        for goal_id, target in plan['goals']:
            report['goals'].append([goal_id, target, time.monotonic()])
            operator.send_goal(target, goal_id=goal_id)
            if plan.get('mode') == 'paced':
                try:
                    operator.wait_for(lambda: any(r.get('goal_id') == goal_id
                                                  for r in operator.results),
                                      max(0.1, deadline - time.monotonic()),
                                      f'the result of {goal_id}')
                except AssertionError:
                    pass
                time.sleep(plan.get('pause', 0.0))
        ids = {goal_id for goal_id, _ in plan['goals']}

        def finished():
            results = {r.get('goal_id') for r in operator.results} & ids
            verdicts = {v.get('goal_id'): v for v in operator.verdicts if v.get('goal_id') in ids}
            done = {s.get('goal_id') for s in operator.statuses if s.get('state') == 'done'}
            moving = [v for v in verdicts.values() if v.get('trajectory')]
            return (len(results) == len(ids) and len(verdicts) == len(ids)
                    and all(v['goal_id'] in done for v in moving))
        try:
            operator.wait_for(finished, max(0.1, deadline - time.monotonic()), 'every goal')
        except AssertionError as error:
            report['error'] = str(error)
        time.sleep(plan.get('linger', 1.0))     # duplicates, if any, would come now
    except AssertionError as error:
        report['error'] = str(error)
    finally:
        with operator.lock:
            report.update(verdicts=list(operator.verdicts), results=list(operator.results),
                          statuses=list(operator.statuses),
                          trajectories=[{'goal_id': t.header.frame_id, 'points': len(t.points)}
                                        for t in operator.trajectories],
                          arrivals=list(operator.arrivals))
        operator.close()
        Path(report_path).write_text(json.dumps(report))
    return 0


if __name__ == '__main__':
    sys.exit(main())

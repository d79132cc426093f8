"""
Two complete arms in one graph, each in its own namespace: no cross-talk.

Every name of the package is relative, so ``-r __ns:=/left`` moves a whole
arm (server, simulator, recorder). Goals go to both arms at once; each arm
answers its own, moves to its own target and records only its own topics.
"""

import pytest
from ros_harness import ensure_rclpy, Listener, node_command, NodeProcess
from rosbags.highlevel import AnyReader

pytestmark = pytest.mark.ros

ARMS = {'/left': (0.3, 0.2), '/right': (-0.2, 0.4)}


def namespaced(executable, namespace, *parameters):
    return node_command(executable, *parameters, extra=()) + ['-r', f'__ns:={namespace}']


def test_two_arms_in_namespaces_do_not_talk_to_each_other(tmp_path):
    ensure_rclpy()
    nodes, listeners = [], {}
    try:
        for namespace in ARMS:
            out = tmp_path / namespace.strip('/')
            nodes += [NodeProcess(namespaced('reach_server', namespace)),
                      NodeProcess(namespaced('simulator', namespace, 'real_time_factor:=0.0')),
                      NodeProcess(namespaced('recorder', namespace, f'output_dir:={out}',
                                             'close_delay:=0.2'))]
            listeners[namespace] = Listener(f'listener_{namespace.strip("/")}',
                                            namespace=namespace)
        for namespace, listener in listeners.items():
            # the recorder subscribes to the goals too: a goal it has not yet
            # discovered the publisher of would be lost to it (see Known limits)
            listener.wait_for_system(recorder_dir=tmp_path / namespace.strip('/'))
        for namespace, listener in listeners.items():
            listener.send_goal(ARMS[namespace], goal_id=f'goal{namespace.replace("/", "-")}')
        for namespace, listener in listeners.items():
            goal_id = f'goal{namespace.replace("/", "-")}'
            verdict = listener.verdict_of(goal_id)
            assert verdict['accepted'], verdict
            listener.wait_for(lambda: any(s['goal_id'] == goal_id and s['state'] == 'done'
                                          for s in listener.statuses), what='done')
            assert listener.rest_position() == pytest.approx(ARMS[namespace], abs=1e-6)
            # nothing of the other arm arrived here
            assert {v['goal_id'] for v in listener.verdicts if not
                    v['goal_id'].startswith('probe')} == {goal_id}
            assert {s['goal_id'] for s in listener.statuses if not
                    s['goal_id'].startswith('probe')} == {goal_id}
    finally:
        for listener in listeners.values():
            listener.close()
        codes = NodeProcess.stop_all(nodes)
    assert codes == [0] * len(nodes), '\n'.join(node.output() for node in nodes)
    for namespace in ARMS:
        files = [f for f in (tmp_path / namespace.strip('/')).glob('*_goal-*.mcap')
                 if 'probe' not in f.name]
        assert len(files) == 1, files
        files += list((tmp_path / namespace.strip('/')).glob('*_outside.mcap'))
        with AnyReader(files) as reader:
            topics = {c.topic for c in reader.connections}
        assert topics and all(t.startswith(namespace + '/') for t in topics), topics
    logs = '\n'.join(node.output() for node in nodes)
    assert 'serving goals on /left/twolink/goal' in logs
    assert 'serving goals on /right/twolink/goal' in logs

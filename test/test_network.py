"""
Across two hosts and through a lossy network: the system in network namespaces of its own.

The default test is one quick check: reach_server on one host, simulator,
recorder and the operator on the other, 20 % of the UDP frames on the link
dropped at random; every goal exactly one verdict, every motion done at its
target, every run recorded whole. The rest (0, 5, 20 and 40 % on one host and
across two, who may reach the server) runs with ``make bench-network``
(``pytest -m network``). Root only (network namespaces, veth, nftables):
skipped with the reason otherwise.
"""

import json
import subprocess
import sys

from net_harness import (burst_plan, CLIENT, heavy_params, Network, run_case, TOOL,
                         unavailable)
import pytest

pytestmark = pytest.mark.ros

REASON = unavailable()
needs_netns = pytest.mark.skipif(bool(REASON), reason=REASON or 'network namespaces work')


@needs_netns
def test_two_hosts_at_20_percent_loss_keep_every_promise(tmp_path):
    # two motions of 0.55 s, one of 3.4 s (8 rad: 340 points, 25 kB, 18 DDS fragments) and
    # back: queued back to back, executed in real time
    goals = burst_plan(4, long_every=3, long_distance=8.0)
    figures, broken, logs = run_case('two', 20, tmp_path, goals, mode='burst', rtf=1.0,
                                     timeout=40.0)
    print(json.dumps(figures))
    assert not broken, '\n'.join(broken) + '\n' + logs
    assert figures['unique_verdicts'] == figures['goals'] == 4
    assert figures['motions_done'] == figures['accepted_motions'] == 4
    assert figures['files_complete'] == 4
    assert figures['joint_states_recorded'] == figures['joint_states_published'] > 400
    assert figures['udp_dropped'] > 0.1 * figures['udp_frames']      # the loss was real


def intruder_report(network, tmp_path, role_host, env, name='intruder'):
    """Run an intruding operator on ``role_host`` ('arm' or a host letter); return its report."""
    plan_path, report_path = tmp_path / f'{name}-plan.json', tmp_path / f'{name}.json'
    plan_path.write_text(json.dumps({'mode': 'intrude', 'duration': 8.0,
                                     'goals': [[f'{name}-1', [0.3, 0.3]]]}))
    command = [sys.executable, str(CLIENT), str(plan_path), str(report_path)]
    if role_host == 'arm':
        process = network.start('arm', command, **env)
    else:
        process = network.start_on(role_host, command, **env)
    process.process.wait(60)
    process.stop()
    return json.loads(report_path.read_text())


def legitimate_goal(network, tmp_path, env=None):
    """Serve one goal to the legitimate operator; return its verdict."""
    figures, broken = network.serve([['legit-1', [0.5, -0.4]]], tmp_path, env or {})
    assert not broken, '\n'.join(broken) + network.logs()
    return figures


@pytest.mark.network
@needs_netns
def test_a_node_in_another_domain_cannot_reach_the_server(tmp_path):
    with Network('two', 0, tmp_path) as network:
        network.start_system(heavy_params(tmp_path), recorder=False)
        intruder = intruder_report(network, tmp_path, 'arm',
                                   {'ROS_DOMAIN_ID': str(network.domain_id + 1)})
        assert intruder['verdicts'] == [] and intruder['goal_subscribers'] == 0, intruder
        assert 'reach_server' not in intruder['nodes']
        legitimate_goal(network, tmp_path)      # the network itself works
        assert 'intruder' not in network.server.output()


@pytest.mark.network
@needs_netns
def test_static_peers_keep_a_third_host_out_unless_it_names_the_server(tmp_path):
    """
    LOCALHOST plus ROS_STATIC_PEERS: no multicast, unicast discovery with the listed hosts.

    A third host on a link of its own to the server's host, in the same
    domain, discovering by multicast (SUBNET) finds nobody. One that lists the
    server's address among its own static peers is answered: Fast DDS takes
    a participant that announces itself to its unicast port, listed or not.
    Static peers limit whom a node looks for, not who may talk to it.
    """
    with Network('two', 0, tmp_path) as network:
        subprocess.run([str(TOOL), 'add-c', network.name], check=True, timeout=60)
        static = {'server': {'ROS_AUTOMATIC_DISCOVERY_RANGE': 'LOCALHOST',
                             'ROS_STATIC_PEERS': '10.213.0.2'},
                  'arm': {'ROS_AUTOMATIC_DISCOVERY_RANGE': 'LOCALHOST',
                          'ROS_STATIC_PEERS': '10.213.0.1'}}
        network.role_env = static
        network.start_system(heavy_params(tmp_path), recorder=False)
        legitimate_goal(network, tmp_path)
        multicast = intruder_report(network, tmp_path, 'c',
                                    {'ROS_AUTOMATIC_DISCOVERY_RANGE': 'SUBNET'},
                                    name='multicaster')
        assert multicast['verdicts'] == [] and multicast['goal_subscribers'] == 0, multicast
        assert 'multicaster' not in network.server.output()
        targeted = intruder_report(network, tmp_path, 'c',
                                   {'ROS_AUTOMATIC_DISCOVERY_RANGE': 'LOCALHOST',
                                    'ROS_STATIC_PEERS': '10.214.0.1'}, name='targeted')
        print(json.dumps({'targeted_verdicts': len(targeted['verdicts']),
                          'targeted_goal_subscribers': targeted['goal_subscribers']}))
        assert targeted['goal_subscribers'] >= 1 and targeted['verdicts'], targeted

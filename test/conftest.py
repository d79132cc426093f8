"""Test set-up shared by every test: DDS stays on loopback, one domain per run."""

import gc
import os

# Every rclpy process of the tests (this one and the nodes it starts, which
# inherit the environment) keeps discovery on this machine and uses a domain
# of its own, so that parallel runs never see each other.
os.environ['ROS_AUTOMATIC_DISCOVERY_RANGE'] = 'LOCALHOST'
os.environ.setdefault('ROS_DOMAIN_ID', str(1 + os.getpid() % 100))
# UDP only, no shared memory: the tests SIGKILL nodes, and with Fast DDS 2.14 a
# participant killed while it holds a shared-memory port's lock leaves every later
# writer to that port blocked for good (seen here: a test's publish() hung in
# SharedMemManager::Port::regenerate_port -> interprocess_mutex::lock for 15 min).
os.environ.setdefault('FASTDDS_BUILTIN_TRANSPORTS', 'UDPv4')
# pytest-xdist: each worker (gw0, gw1, ...) in a domain of its own next to the run's
_WORKER = os.environ.get('PYTEST_XDIST_WORKER', '')
if _WORKER.startswith('gw'):
    os.environ['ROS_DOMAIN_ID'] = str(
        (int(os.environ['ROS_DOMAIN_ID']) + 1 + int(_WORKER[2:])) % 101)

# Collect cyclic garbage less often: the tests make millions of short-lived objects
# (plans, router events, hypothesis examples) and few cycles; 3 % of make test-core.
gc.set_threshold(50_000, 20, 20)


def pytest_collection_modifyitems(config, items):
    """
    Run the files that start processes first, the quick pure files last.

    With ``make test``'s ``--dist loadfile --no-loadscope-reorder`` a worker
    takes whole files in this order: the long process tests (the demo alone
    takes most of a minute) start at once and the many short pure tests fill
    the end, so that both workers finish together. (xdist's own order, most
    tests first, would leave the one-test demo file for last.)
    """
    starts_processes = {item.path for item in items if item.get_closest_marker('ros')}
    items.sort(key=lambda item: item.path not in starts_processes)      # a stable sort

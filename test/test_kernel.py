"""
The compiled kernels are the modules' own source, and compute what the Python does, bit for bit.

twolink_reach_ros/core/kernel.py compiles minimum_time.py, relay.py,
domain.py, moving_start.py and full_model.py with Cython (make venv). Here:
each kernel in use was built from the source as it is now; an outdated one
is refused; and the planner, the relay, the verdict and the full model's
flow, planner and relay give the same numbers, to the last bit, compiled
and as Python (the Python in a process of its own, TWOLINK_PURE_PYTHON=1).
"""

import importlib.util
import json
import math
import os
import shutil
import subprocess
import sys

from parameter_sets import ALL
import pytest
from test_moving_start import states

from twolink_reach_ros.core import domain, full_model, kernel, minimum_time, moving_start, relay
from twolink_reach_ros.core.moving_start import _dimensionless, check_start_velocity

MODULES = {'minimum_time': minimum_time, 'moving_start': moving_start, 'relay': relay,
           'domain': domain, 'full_model': full_model}
COMPILED = importlib.util.find_spec('Cython') is not None


def test_each_kernel_is_built_from_its_source():
    """Check that every kernel built here is in use, and is this source's (else make venv)."""
    assert sorted(MODULES) == sorted(kernel.KERNELS)
    if os.environ.get('TWOLINK_PURE_PYTHON'):
        pytest.skip('TWOLINK_PURE_PYTHON is set')
    built = [name for name in MODULES
             if importlib.util.find_spec(f'twolink_reach_ros.core._{name}') is not None]
    if not built:
        pytest.skip('no kernel compiled here (Cython or a C compiler missing at install)')
    assert built == list(MODULES), 'some kernels did not compile: see make venv'
    for name, module in MODULES.items():
        assert module.KERNEL is not None, f'{name}: its kernel is outdated (make venv)'
        assert module.KERNEL.SOURCE_DIGEST == kernel.digest(module.__file__)


@pytest.mark.skipif(not COMPILED, reason='no Cython: the package runs as Python')
def test_an_outdated_kernel_is_refused(tmp_path):
    # a copy of the source, edited: the kernel built from the original is not used
    source = tmp_path / 'minimum_time.py'
    shutil.copy(minimum_time.__file__, source)
    shutil.copy(os.path.splitext(minimum_time.__file__)[0] + '.pxd', tmp_path)
    source.write_text(source.read_text() + '\n# edited\n')
    namespace = {'__name__': 'twolink_reach_ros.core.minimum_time', '__file__': str(source)}
    if os.environ.get('TWOLINK_PURE_PYTHON'):
        assert kernel.load(namespace, ('solve',)) is None
        return
    with pytest.warns(RuntimeWarning, match='make venv'):
        assert kernel.load(namespace, ('solve',)) is None
    assert 'solve' not in namespace


def _cases():
    """Return (parameter set name, start, start velocity, target) of every kind (states)."""
    found = []
    for name in sorted(ALL):
        for k, (start, velocity, target) in enumerate(states(ALL[name], 90, seed=1000)):
            found.append((name, start, velocity, target))
            found.append((name, start, (0.0, 0.0), target))         # the same from rest
    return found


def _results(cases):
    """Return the planner's, the relay's and the verdict's numbers of each case, as hex."""
    from twolink_reach_ros.core import domain, minimum_time, relay

    def exact(values):
        return [float(v).hex() for v in values]
    out = []
    for name, start, velocity, target in cases:
        p = ALL[name]
        b, c = p.I2 * p.a2, p.J * p.a1
        u0, z0, du, dz = _dimensionless(p, start, check_start_velocity(p, velocity), target)
        T, critical, path = minimum_time.solve(p.M, b, c, u0, z0, du, dz)
        row = [critical, exact([T])]
        if path is not None:
            bounds, rates = minimum_time.controls(path, p.M, 1.0 + abs(du) + abs(dz) + b + c)
            row += [exact(bounds), exact(v for pair in rates for v in pair)]
        plan = relay.plan_relay(p, start, target, len(out) % 2)
        answer = domain.verdict(p, start, target)
        row += [plan.region, exact([plan.T, *plan.peak_velocity()]),
                {k: exact(v) for k, v in plan.switching_times.items()},
                answer.reachable, list(answer.violated), exact(answer.peak_velocity)]
        out.append(row)
    return out


def _as_python(module, expression):
    """Return ``expression`` (this file's functions) computed as Python, in its own process."""
    here = os.path.dirname(os.path.abspath(__file__))
    script = ('import json, sys\n'
              f'sys.path.insert(0, {here!r})\n'
              'from test_kernel import _cases, _results, _full_results\n'
              f'from twolink_reach_ros.core import {module}\n'
              f'assert {module}.KERNEL is None\n'
              f'print(json.dumps({expression}))\n')
    done = subprocess.run([sys.executable, '-c', script], capture_output=True, text=True,
                          env={**os.environ, 'TWOLINK_PURE_PYTHON': '1'}, timeout=1200)
    assert done.returncode == 0, done.stderr
    return json.loads(done.stdout)


@pytest.mark.skipif(not COMPILED, reason='no Cython: the package runs as Python')
def test_compiled_and_python_agree_to_the_bit():
    if minimum_time.KERNEL is None:
        pytest.skip('the kernels are not in use')
    cases = _cases()
    python = _as_python('minimum_time', '_results(_cases())')
    compiled = json.loads(json.dumps(_results(cases)))
    assert len(compiled) == len(python) == len(cases)
    kinds = set()
    for case, ours, theirs in zip(cases, compiled, python):
        assert ours == theirs, case
        kinds.add(ours[0])
    # every kind of answer was compared
    assert {'psi', 'phi2', 'phi1', 'arc', 'rest'} <= kinds
    assert all(math.isfinite(float.fromhex(row[1][0])) for row in compiled)


def _full_results():
    """Return the full model's numbers, as hex: a flow, plans, a stop, relays."""
    from twolink_reach_ros.core.full_domain import relay_full
    from twolink_reach_ros.core.full_model import Flow
    from twolink_reach_ros.core.full_planner import plan_full, stop_full

    def exact(values):
        return [float(v).hex() for v in values]
    p = ALL['heavy']
    d = 0.4 * math.sqrt(p.inertia2 / p.link2_mass)
    flow = Flow(p.J, p.I2, p.M, p.a1, p.a2, d / p.link_length)
    flow.set_arcs(4, [1, 0, 2, -1], [1, -1, 0, 2], [-1, 4, -1, -1], [-1, -1, 5, -1], 6)
    flow.run([0.3, -0.2, 0.1 * p.a1, 0.2 * p.a2], [0.2, 0.1, 0.15, 0.05, 0.7, -0.4], 1e-12,
             True, True)
    out = [exact(flow.xs[:20]), exact(flow.jac[:24 * 5])]
    for name, start, velocity, target in (
            ('heavy', (0.1, 0.2), (0.0, 0.0), (0.5, 0.4)),
            ('case_b', (0.0, 0.0), (0.05, -0.1), (0.2, -0.1)),
            ('weak_drive1', (1.0, -0.5), (0.0, 0.0), (1.3, -0.2))):
        q = ALL[name]
        plan = plan_full(q, -0.3 * math.sqrt(q.inertia2 / q.link2_mass), target, start=start,
                         start_velocity=velocity)
        out.append([exact([plan.T]), exact(plan.motion.times),
                    exact(v for pair in plan.motion.positions for v in pair)])
    stop = stop_full(p, d, (0.2, 0.3), (0.5 * p.max_velocity1, -0.3 * p.max_velocity2))
    out.append(exact([stop.T, *stop.target]))
    for target in ((0.3, 0.5), (-0.4, 0.2)):
        relay = relay_full(ALL['case_a'], 0.1, target)
        out.append([relay.exists, exact([relay.T, *relay.peak_velocity])])
    return out


@pytest.mark.skipif(not COMPILED, reason='no Cython: the package runs as Python')
def test_the_full_model_compiled_and_python_agree_to_the_bit():
    if full_model.KERNEL is None:
        pytest.skip('the kernels are not in use')
    python = _as_python('full_model', '_full_results()')
    compiled = json.loads(json.dumps(_full_results()))
    assert compiled == python

"""
The compiled kernels are the modules' own source, and compute what the Python does, bit for bit.

twolink_reach_ros/core/kernel.py compiles the modules of kernel.KERNELS with
Cython (make venv). Here: each kernel in use was built from the source as
it is now, and a group of kernels that share C types runs compiled or as
Python as a whole; an outdated one is refused; each .pxd agrees with its
.py (kernel_declarations.py); and the planner's pieces (faces, arcs, paths,
the solve), the relay and the verdict give the same numbers, to the last
bit, compiled and as Python, as do the full model's flow, planner and
relay (the Python in a process of its own, TWOLINK_PURE_PYTHON=1).
"""

import importlib.util
import json
import math
import os
from pathlib import Path
import shutil
import subprocess
import sys

from kernel_declarations import check_kernel, disagreements, linked, read_pxd
from parameter_sets import ALL
import pytest
from test_moving_start import arc_states, states

from twolink_reach_ros.core import (arcs, domain, faces, full_constraints, full_linalg,
                                    full_model, full_qp, full_relay, full_sqp, full_structure,
                                    full_trajectory, kernel, minimum_time, moving_start, paths,
                                    relay)
from twolink_reach_ros.core.moving_start import _dimensionless, check_start_velocity

MODULES = {'paths': paths, 'faces': faces, 'arcs': arcs, 'minimum_time': minimum_time,
           'relay': relay, 'domain': domain, 'moving_start': moving_start,
           'full_model': full_model, 'full_trajectory': full_trajectory,
           'full_linalg': full_linalg, 'full_qp': full_qp, 'full_constraints': full_constraints,
           'full_sqp': full_sqp, 'full_structure': full_structure, 'full_relay': full_relay}
CORE = os.path.dirname(os.path.abspath(kernel.__file__))
COMPILED = importlib.util.find_spec('Cython') is not None
#: The kernels of the minimum-time planner: they share C types (their .pxd cimports).
PLANNER = ('paths', 'faces', 'arcs', 'minimum_time')
#: The kernels of the full model's planner: one group as well.
FULL = ('full_model', 'full_trajectory', 'full_linalg', 'full_qp',
        'full_constraints', 'full_sqp', 'full_structure', 'full_relay')


def test_each_kernel_is_built_from_its_source():
    """Check that every kernel built here is in use, and is this source's (else make venv)."""
    assert list(MODULES) == list(kernel.KERNELS)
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


def test_the_planners_kernels_are_one_group():
    """Each planner's kernels (balanced, full) link by their cimports; the others stand alone."""
    for name in kernel.KERNELS:
        # Cython's parser reads the cimports that kernel.py finds by its pattern
        pxd = read_pxd(Path(CORE, name + '.pxd').read_text(encoding='utf-8'))
        assert kernel.cimported(CORE, name) == tuple(
            other for other in kernel.KERNELS
            if any(imported == f'_{other}' for _, _, imported, _ in pxd.cimports))
        assert kernel.group(CORE, name) == (
            PLANNER if name in PLANNER else FULL if name in FULL else (name,))
    # each kernel of the group runs with the group's kernels, never the Python modules
    if minimum_time.KERNEL is None:
        pytest.skip('the kernels are not in use')
    assert minimum_time.KERNEL.faces is faces.KERNEL
    assert minimum_time.KERNEL.arcs is arcs.KERNEL and arcs.KERNEL.paths is paths.KERNEL
    assert faces.Face is faces.KERNEL.Face and paths.Path is minimum_time.KERNEL.paths.Path
    assert full_structure.KERNEL.full_sqp is full_sqp.KERNEL
    assert full_sqp.KERNEL.full_constraints is full_constraints.KERNEL
    assert full_structure.Planner is full_structure.KERNEL.Planner
    assert issubclass(full_structure.Planner, full_constraints.KERNEL.Constraints)


@pytest.mark.skipif(not COMPILED, reason='no Cython: the package runs as Python')
def test_an_outdated_kernel_is_refused_with_its_group(tmp_path):
    # a copy of the sources: as they are, the kernels built from them are used
    for name in kernel.KERNELS:
        for suffix in ('.py', '.pxd'):
            shutil.copy(Path(CORE, name + suffix), tmp_path)

    def loaded(name):
        namespace = {'__name__': f'twolink_reach_ros.core.{name}',
                     '__file__': str(tmp_path / f'{name}.py')}
        return kernel.load(namespace, ('KERNEL',)), namespace
    if os.environ.get('TWOLINK_PURE_PYTHON') or minimum_time.KERNEL is None:
        assert loaded('minimum_time')[0] is None
        return
    assert loaded('minimum_time')[0] is minimum_time.KERNEL
    # an edit of one of the group refuses every kernel of it, and only those
    edited = tmp_path / 'faces.py'
    edited.write_text(edited.read_text() + '\n# edited\n')
    for name in PLANNER:
        with pytest.warns(RuntimeWarning, match='make venv'):
            found, namespace = loaded(name)
        assert found is None and 'KERNEL' not in namespace
    assert loaded('relay')[0] is relay.KERNEL


def test_each_pxd_agrees_with_its_py():
    for name in kernel.KERNELS:
        assert check_kernel(CORE, name) == [], name


#: Edits of a .pxd or a .py (file, text, replacement) and what the check says of each.
DRIFTS = [
    ('faces.py', 'def _put(self, a: float, s: float,', 'def _put(self, a: float, slope: float,',
     "arguments ['self', 'a', 's', 'tau'] in the .pxd"),
    ('arcs.pxd', 'xs=cython.double[8], n=cython.int,', 'xs=cython.double[8], old=cython.int,',
     'local old is declared'),
    ('arcs.pxd', '    cdef public double rise_end, fall_start\n', '',
     'self.rise_end is not a field'),
    ('faces.py', '        path.n = 0\n', '        path.size = 0\n',
     'path.size is not a field of the cdef class Path'),
    ('faces.py', 'def bound(self, target: float, t_low: float,',
     'def bound(self, target: float, t_low: int,', 'argument t_low is double'),
    ('arcs.py', '\n\ndef arc_for(', '\n\ndef spare() -> None:\n    pass\n\n\ndef arc_for(',
     'spare: in the .py, neither declared'),
    ('minimum_time.py', '    t_stop = abs(u0) / m\n', '    t_stop = abs(u0) / m + faces._TIME\n',
     'faces._TIME is not visible'),
    ('minimum_time.py', 'import arcs, faces, kernel, paths, tolerances\n',
     'import arcs, faces, kernel, tolerances\nfrom twolink_reach_ros.core import paths as rates\n',
     'paths is cimported but the .py does not import it'),
    ('minimum_time.pxd', 'int arc_methods=*)', 'int arc_methods)', 'arc_methods has a default'),
    ('paths.py', '-> tuple[float, float, float, float]:', '-> list[float]:',
     'returns tuple in the .pxd'),
    ('faces.pxd', 'rest_profile, face_value', 'rest_profile, nothing, face_value',
     'nothing: listed in "# python:", not in the .py'),
    ('full_sqp.pxd', 'cdef class SQP(full_constraints.Constraints):', 'cdef class SQP:',
     'its base is none in the .pxd'),
    ('full_structure.py', '        self.end_error = err\n', '        self.end_errors = err\n',
     'self.end_errors is not a field of the cdef class Planner'),
]


@pytest.mark.parametrize('drift', DRIFTS, ids=[d[3] for d in DRIFTS])
def test_a_pxd_that_disagrees_with_its_py_fails(drift):
    """Each edit makes one disagreement that the check names; the sources as they are, none."""
    edited, text, replacement, message = drift
    name = edited.rsplit('.', 1)[0]

    def texts(module):
        pair = []
        for suffix in ('.pxd', '.py'):
            source = Path(CORE, module + suffix).read_text(encoding='utf-8')
            if module + suffix == edited:
                assert source.count(text) == 1, 'the edit no longer applies: update DRIFTS'
                source = source.replace(text, replacement)
            pair.append(source)
        return tuple(pair)
    others = {other: texts(other) for other in linked(CORE, name)}
    found = disagreements(name, *texts(name), others)
    assert any(message in line for line in found), found


def _cases():
    """Return (parameter set name, start, start velocity, target) of every kind (states)."""
    found = []
    for name in sorted(ALL):
        for start, velocity, target in states(ALL[name], 90, seed=1000):
            found.append((name, start, velocity, target))
            found.append((name, start, (0.0, 0.0), target))         # the same from rest
    return found


def _exact(values):
    return [float(v).hex() for v in values]


def _results(cases):
    """Return the planner's, the relay's and the verdict's numbers of each case, as hex."""
    out = []
    for name, start, velocity, target in cases:
        p = ALL[name]
        b, c = p.I2 * p.a2, p.J * p.a1
        u0, z0, du, dz = _dimensionless(p, start, check_start_velocity(p, velocity), target)
        T, critical, path = minimum_time.solve(p.M, b, c, u0, z0, du, dz)
        row = [critical, _exact([T])]
        if path is not None:
            bounds, rates = paths.controls(path, p.M, 1.0 + abs(du) + abs(dz) + b + c)
            row += [_exact(bounds), _exact(v for pair in rates for v in pair),
                    _exact(paths.end_state(u0, z0, bounds, rates))]
        row += [list(minimum_time.minimum_time(p.M, b, c, u0, z0, du, dz))]
        plan = relay.plan_relay(p, start, target, len(out) % 2)
        answer = domain.verdict(p, start, target)
        row += [plan.region, _exact([plan.T, *plan.peak_velocity()]),
                {k: _exact(v) for k, v in plan.switching_times.items()},
                answer.reachable, list(answer.violated), _exact(answer.peak_velocity)]
        out.append(row)
    return out


def _pieces():
    """Return the faces', the arcs' and the arc solve's numbers of some states, as hex."""
    out = []
    for name in sorted(ALL):
        p = ALL[name]
        b, c = p.I2 * p.a2, p.J * p.a1
        for start, velocity, target in states(p, 6, seed=1100) + arc_states(p, 2, seed=1200):
            u0, z0, du, dz = _dimensionless(p, start, check_start_velocity(p, velocity), target)
            horizon = max(abs(u0) / p.M, abs(z0)) + 1.5
            for f in range(6):
                face = faces.Face(f, p.M, b, c, u0, z0)
                target = 1.5 * abs(face.area(horizon)) + 1.0
                out.append(_exact([*face.value(horizon), face.bound(target, horizon, 1.0)]))
                out.append(_exact(faces.vertex_displacement(p.M, b, c, u0, z0, f, horizon)))
            for cone in (1, 2, 4, 5):
                arc, sign = arcs.arc_for(p.M, b, c, u0, z0, cone)
                for lam in (0.0, 0.3, 0.7, 1.0):
                    member = arc.member(lam, horizon)
                    out.append([member.case, _exact([sign, member.X, member.Y, member.t1,
                                                     member.t2, member.m1, member.m2])])
                    out.append([_exact(part) for part in arc.path(member).lists()])
            for methods in (minimum_time.ARC_METHODS, minimum_time.NEWTON, 0):
                T, critical, path = minimum_time.solve(p.M, b, c, u0, z0, du, dz, methods)
                out.append([critical, _exact([T]), path and [_exact(part) for part in path]])
        du = [0.1 * k - 1.2 for k in range(25)]
        times, names = minimum_time.rest_minimum_times(p.M, b, c, du, du[::-1])
        out.append([_exact(times), names])
    return out


def _as_python(expression):
    """Return ``expression`` (this file's functions) computed as Python, in its own process."""
    here = os.path.dirname(os.path.abspath(__file__))
    script = ('import json, sys\n'
              f'sys.path.insert(0, {here!r})\n'
              'from test_kernel import _cases, _full_results, _pieces, _results, MODULES\n'
              'assert all(module.KERNEL is None for module in MODULES.values())\n'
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
    python, python_pieces = _as_python('[_results(_cases()), _pieces()]')
    compiled = json.loads(json.dumps(_results(cases)))
    assert len(compiled) == len(python) == len(cases)
    kinds = set()
    for case, ours, theirs in zip(cases, compiled, python):
        assert ours == theirs, case
        kinds.add(ours[0])
    # every kind of answer was compared
    assert {'psi', 'phi2', 'phi1', 'arc', 'rest'} <= kinds
    assert all(math.isfinite(float.fromhex(row[1][0])) for row in compiled)
    pieces = json.loads(json.dumps(_pieces()))
    assert len(pieces) == len(python_pieces)
    for ours, theirs in zip(pieces, python_pieces):
        assert ours == theirs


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
    python = _as_python('_full_results()')
    compiled = json.loads(json.dumps(_full_results()))
    assert compiled == python

"""
The compiled kernels: the planner's hot modules, compiled from their own source (no ROS).

The modules of KERNELS are plain Python, and each has a ``.pxd`` file
beside it that declares C types for its numbers (Cython's "pure Python
mode"). At install (``make venv``: ``pip install -e .``, and colcon's
build) setup.py compiles a copy of each, with those types, into the
extension module ``_<name>`` next to it. Each copy is stamped with the
SHA-256 digest of its sources (:func:`prepare`, :func:`digest`).

Kernels that share C types form a group: a ``.pxd`` that cimports
``_<other>`` (the name of the other's copy) links the two, so that one
calls the other's C functions and reads its objects' C fields. A group's
kernels are used all together or not at all, and its digest covers the
sources of all of them: an edit of one refuses every kernel of its group.

When a module imports, :func:`load` replaces its functions and classes
with the compiled ones if the kernels of its group are there and were
built from this very source. Otherwise the module runs as Python: no C
compiler at install, ``TWOLINK_PURE_PYTHON=1`` at install or at run time,
or the source edited since (then with a warning to run ``make venv``). The
compiled code is the same code: C doubles are IEEE doubles, and the tests
compare the two to the last bit.

Imports nothing of the package: setup.py loads this file by its path.
"""

from __future__ import annotations

import hashlib
import importlib
import os
from pathlib import Path
import re
import shutil
from types import ModuleType
from typing import Any
import warnings

#: The modules of twolink_reach_ros/core that have a compiled kernel, each
#: after the kernels whose C types it uses.
KERNELS = ('paths', 'faces', 'arcs', 'minimum_time', 'relay', 'domain', 'moving_start',
           'full_model', 'full_trajectory', 'full_linalg', 'full_qp',
           'full_constraints', 'full_sqp', 'full_structure', 'full_relay')

#: The package of the kernels, as a .pxd cimports them and a .py imports them.
PACKAGE = 'twolink_reach_ros.core'


def cimported(core: str, name: str) -> tuple[str, ...]:
    """Return the kernels whose C types the .pxd of ``name`` in ``core`` cimports."""
    with open(os.path.join(core, name + '.pxd'), encoding='utf-8') as stream:
        text = stream.read()
    found = set()
    for line in re.findall(r'^[ \t]*(?:from[ \t]+\S+[ \t]+)?cimport\b.*$', text, re.MULTILINE):
        found.update(re.findall(r'\b_(\w+)', line))
    return tuple(other for other in KERNELS if other in found)


def group(core: str, name: str) -> tuple[str, ...]:
    """Return the kernels linked to ``name`` by cimports, either way and through others."""
    links = {kernel: set(cimported(core, kernel)) for kernel in KERNELS}
    for kernel, others in list(links.items()):
        for other in others:
            links[other].add(kernel)
    found = {name}
    todo = [name]
    while todo:
        for other in links[todo.pop()] - found:
            found.add(other)
            todo.append(other)
    return tuple(kernel for kernel in KERNELS if kernel in found)


def digest(source: str) -> str:
    """Return the hex SHA-256 of the .py and .pxd of the module ``source`` and of its group."""
    core, base = os.path.split(os.path.splitext(source)[0])
    return _digest(core, group(core, base))


def _digest(core: str, members: tuple[str, ...]) -> str:
    """Return the hex SHA-256 of the .py and .pxd files of ``members`` in ``core``."""
    h = hashlib.sha256()
    for name in members:
        for suffix in ('.py', '.pxd'):
            h.update(f'{name}{suffix}\0'.encode())
            with open(os.path.join(core, name + suffix), 'rb') as stream:
                h.update(stream.read())
    return h.hexdigest()


def _copy_source(core: str, name: str) -> str:
    """
    Return the text of the kernel ``_<name>``: the module's source, stamped.

    The modules that its .pxd cimports as ``_<other> as <other>`` it imports
    the same way, ``from twolink_reach_ros.core import _<other> as <other>``
    where the source has ``import <other>``. So a group's kernels run
    together, and a kernel never imports the Python modules of its group.
    """
    linked = cimported(core, name)
    text = Path(core, name + '.py').read_text(encoding='utf-8')
    done = set()

    def rename(match: re.Match[str]) -> str:
        names = []
        for imported in match.group(1).split(','):
            imported = imported.strip()
            if imported in linked:
                done.add(imported)
                imported = f'_{imported} as {imported}'
            names.append(imported)
        return f'from {PACKAGE} import {", ".join(names)}'
    text = re.sub(rf'^from {re.escape(PACKAGE)} import ([\w, ]+)$', rename, text,
                  flags=re.MULTILINE)
    if set(linked) != done:
        raise RuntimeError(f'{name}.py must import {", ".join(sorted(set(linked) - done))} '
                           f'as "from {PACKAGE} import ..." on one line: its .pxd cimports it')
    return (text.rstrip('\n')
            + '\n\n#: The digest of the source this kernel was built from (kernel.py).\n'
            f'SOURCE_DIGEST = {digest(os.path.join(core, name + ".py"))!r}\n')


def prepare(core: str, build: str) -> list[tuple[str, str]]:
    """
    Copy each kernel's .py and .pxd from ``core`` to ``build`` as ``_<name>``, stamped.

    Returns [(module name, path of the copied .py)] for setup.py to compile.
    The copy ends with ``SOURCE_DIGEST = '<digest>'`` (:func:`digest`) and
    imports its group's kernels (:func:`_copy_source`). It lies in the
    package's folders under ``build`` (with empty __init__.py files), where
    Cython finds the .pxd of the module of that name and those it cimports.
    """
    folder = os.path.join(build, *PACKAGE.split('.'))
    os.makedirs(folder, exist_ok=True)
    for init in (os.path.join(build, PACKAGE.split('.')[0], '__init__.py'),
                 os.path.join(folder, '__init__.py')):
        if not os.path.exists(init):
            open(init, 'w').close()
    found = []
    for name in KERNELS:
        target = os.path.join(folder, '_' + name + '.py')
        text = _copy_source(core, name)
        if (not os.path.exists(target)
                or Path(target).read_text(encoding='utf-8') != text):
            with open(target, 'w', encoding='utf-8') as stream:
                stream.write(text)
            shutil.copyfile(os.path.join(core, name + '.pxd'),
                            os.path.join(folder, '_' + name + '.pxd'))
        found.append((f'{PACKAGE}._{name}', target))
    return found


def load(module: dict[str, Any], names: tuple[str, ...]) -> ModuleType | None:
    """
    Replace ``names`` of ``module`` (its globals) with its compiled kernel's; return it or None.

    ``module`` is the namespace of a module of KERNELS, running as Python.
    The kernel is used only if every kernel of its group imports and has the
    digest of the group's source as it is now (so a group runs compiled or
    as Python as a whole), and not with TWOLINK_PURE_PYTHON set.
    """
    package, _, base = module['__name__'].rpartition('.')
    if os.environ.get('TWOLINK_PURE_PYTHON') or not package or base.startswith('_'):
        return None                             # (by its path alone, or a kernel itself)
    core = os.path.dirname(module['__file__'])
    try:
        members = group(core, base)
        current = _digest(core, members)
    except OSError:                             # an install without the .pxd: unverifiable
        warnings.warn(f'a .pxd file is missing beside {base}.py: running {base} as Python',
                      RuntimeWarning, stacklevel=2)
        return None
    kernels = {}
    for name in members:                        # (each after those whose types it uses)
        try:
            kernels[name] = importlib.import_module(f'{package}._{name}')
        except ImportError:
            return None                         # not compiled: the group runs as Python
        except ValueError as error:             # built against other C types of its group
            warnings.warn(f'{name}: {error}: running {base} as Python; make venv builds it '
                          'again', RuntimeWarning, stacklevel=2)
            return None
        if getattr(kernels[name], 'SOURCE_DIGEST', None) != current:
            warnings.warn(f'{kernels[name].__file__} was built from another version of '
                          f'{", ".join(f"{m}.py" for m in members)}: running {base} as '
                          'Python; make venv builds it again', RuntimeWarning, stacklevel=2)
            return None
    kernel = kernels[base]
    for name in names:
        module[name] = getattr(kernel, name)
    return kernel

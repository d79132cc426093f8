"""
The compiled kernels: the planner's hot modules, compiled from their own source (no ROS).

:mod:`minimum_time`, :mod:`moving_start`, :mod:`relay` and :mod:`domain`
are plain Python, and each has a ``.pxd`` file beside it that declares C
types for its numbers (Cython's "pure Python mode"). At install (``make
venv``: ``pip install -e .``, and colcon's build) setup.py compiles a copy
of each, with those types, into the extension module ``_<name>`` next to
it, and stamps the copy with the SHA-256 digest of the two source files
(:func:`prepare`). When the module imports, :func:`load` replaces its
functions and classes with the compiled ones if the extension is there and
was built from this very source; otherwise the module runs as Python (no
C compiler at install, ``TWOLINK_PURE_PYTHON=1`` at install or at run
time, or the source edited since: then with a warning to run ``make
venv``). The compiled code is the same code: C doubles are IEEE doubles,
and the tests compare the two to the last bit.

Imports nothing of the package: setup.py loads this file by its path.
"""

import hashlib
import importlib
import os
from pathlib import Path
import shutil
import warnings

#: The modules of twolink_reach_ros/core that have a compiled kernel.
KERNELS = ('minimum_time', 'relay', 'domain', 'moving_start', 'full_model')


def digest(source):
    """Return the hex SHA-256 of the module ``source`` (its .py path) and of its .pxd."""
    stem, _ = os.path.splitext(source)
    h = hashlib.sha256()
    for path in (stem + '.py', stem + '.pxd'):
        with open(path, 'rb') as stream:
            h.update(stream.read())
    return h.hexdigest()


def prepare(core, build):
    """
    Copy each kernel's .py and .pxd from ``core`` to ``build`` as ``_<name>``, stamped.

    Returns [(module name, path of the copied .py)] for setup.py to compile.
    The copy ends with ``SOURCE_DIGEST = '<digest>'`` (:func:`digest`); it
    lies in the package's folders under ``build`` (with empty __init__.py
    files), where Cython finds the .pxd of the module of that name.
    """
    folder = os.path.join(build, 'twolink_reach_ros', 'core')
    os.makedirs(folder, exist_ok=True)
    for init in (os.path.join(build, 'twolink_reach_ros', '__init__.py'),
                 os.path.join(folder, '__init__.py')):
        if not os.path.exists(init):
            open(init, 'w').close()
    found = []
    for name in KERNELS:
        source = os.path.join(core, name + '.py')
        target = os.path.join(folder, '_' + name + '.py')
        stamp = ('\n\n#: The digest of the source this kernel was built from (kernel.py).\n'
                 f'SOURCE_DIGEST = {digest(source)!r}\n')
        with open(source, encoding='utf-8') as stream:
            text = stream.read().rstrip('\n') + stamp
        if (not os.path.exists(target)
                or Path(target).read_text(encoding='utf-8') != text):
            with open(target, 'w', encoding='utf-8') as stream:
                stream.write(text)
            shutil.copyfile(os.path.join(core, name + '.pxd'),
                            os.path.join(folder, '_' + name + '.pxd'))
        found.append((f'twolink_reach_ros.core._{name}', target))
    return found


def load(module, names):
    """
    Replace ``names`` of ``module`` (its globals) with its compiled kernel's; return it or None.

    ``module`` is the namespace of a module of KERNELS, running as Python.
    The kernel is used only if its SOURCE_DIGEST is the digest of that
    module's source as it is now, and not with TWOLINK_PURE_PYTHON set.
    """
    package, _, base = module['__name__'].rpartition('.')
    if os.environ.get('TWOLINK_PURE_PYTHON') or not package:
        return None                             # (a module loaded by its path alone)
    try:
        kernel = importlib.import_module(f'{package}._{base}')
    except ImportError:
        return None
    try:
        current = digest(module['__file__'])
    except OSError:                             # an install without the .pxd: unverifiable
        warnings.warn(f'{base}.pxd is missing beside {base}.py: running {base} as Python',
                      RuntimeWarning, stacklevel=2)
        return None
    if getattr(kernel, 'SOURCE_DIGEST', None) != current:
        warnings.warn(f'{kernel.__file__} was built from another version of {base}.py: '
                      f'running {base} as Python; make venv builds it again',
                      RuntimeWarning, stacklevel=2)
        return None
    for name in names:
        module[name] = getattr(kernel, name)
    return kernel

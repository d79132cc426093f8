from glob import glob
import importlib.util
import os
import sys

from setuptools import find_packages, setup
from setuptools.command.build_ext import build_ext
from setuptools.errors import CCompilerError, ExecError, PlatformError

package_name = 'twolink_reach_ros'
HERE = os.path.dirname(os.path.abspath(__file__))


class OptionalBuildExt(build_ext):
    """Compile the kernels where a C compiler is at hand; else leave the modules as Python."""

    failed = ()

    def build_extension(self, ext):
        try:
            super().build_extension(ext)
        except (CCompilerError, ExecError, PlatformError, OSError) as error:
            print(f'warning: {ext.name} not compiled ({error}): it runs as Python, slower',
                  file=sys.stderr)
            self.failed += (ext.name,)

    def copy_extensions_to_source(self):
        built = self.extensions
        self.extensions = [ext for ext in built if ext.name not in self.failed]
        try:
            super().copy_extensions_to_source()
        finally:
            self.extensions = built


def kernel_modules():
    """
    Return the compiled kernels of the planner (twolink_reach_ros/core/kernel.py), or [].

    Cython compiles the modules of kernel.KERNELS with the C types of their
    .pxd files alone (annotation_typing off: the annotations are for mypy);
    without Cython, or with TWOLINK_PURE_PYTHON=1, the package runs them as
    Python (the same code, slower).
    """
    if os.environ.get('TWOLINK_PURE_PYTHON'):
        return []                               # (make venv compiles them afterwards)
    try:
        from Cython.Build import cythonize
    except ImportError:
        return []
    from setuptools import Extension
    spec = importlib.util.spec_from_file_location(
        'kernel', os.path.join(HERE, package_name, 'core', 'kernel.py'))
    kernel = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(kernel)
    build = os.path.join(HERE, 'build', 'kernel')
    core = os.path.join(HERE, package_name, 'core')
    sources = kernel.prepare(core, build)
    # without debugging symbols (a fifth of the compile time); the minimum-time
    # planner's kernels, the largest, at -O1: half the compile time of -O2 and
    # no slower in make bench
    planner = {f'{package_name}.core._{name}' for name in kernel.group(core, 'minimum_time')}
    extensions = [Extension(name, [path], extra_compile_args=[
        '-O1' if name in planner else '-O2', '-g0']) for name, path in sources]
    return cythonize(extensions, quiet=True,
                     compiler_directives={'language_level': 3, 'emit_code_comments': False,
                                          'annotation_typing': False})


setup(
    name=package_name,
    version='0.2.0',
    packages=find_packages(exclude=['test']),
    # the API's type hints (PEP 561); the kernels' C types: an installed kernel is checked
    # against its .py and .pxd
    package_data={package_name: ['py.typed'], package_name + '.core': ['*.pxd']},
    ext_modules=kernel_modules() if 'clean' not in sys.argv else [],
    cmdclass={'build_ext': OptionalBuildExt},
    data_files=[
        ('share/ament_index/resource_index/packages', ['resource/' + package_name]),
        ('share/' + package_name, ['package.xml']),
        ('share/' + package_name + '/config', glob('config/*.yaml') + glob('config/*.json') +
         glob('config/*.xml')),
        ('share/' + package_name + '/urdf', glob('urdf/*.urdf')),
    ],
    install_requires=['setuptools'],
    zip_safe=False,
    maintainer='twolink_reach_ros maintainers',
    maintainer_email='maintainers@twolink-reach.invalid',
    description='Time-optimal relay control and reachable domains of a two-link arm.',
    license='Apache-2.0',
    entry_points={
        'console_scripts': [
            'twolink_reach = twolink_reach_ros.apps.entry:main',
            'reach_server = twolink_reach_ros.ros.start:reach_server',
            'simulator = twolink_reach_ros.ros.start:simulator',
            'recorder = twolink_reach_ros.ros.start:recorder',
            'replay = twolink_reach_ros.apps.replay:main',
            'demo = twolink_reach_ros.apps.demo:main',
            'visualizer = twolink_reach_ros.ros.start:visualizer',
            'bridge = twolink_reach_ros.ros.start:bridge',
        ],
    },
)

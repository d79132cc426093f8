"""The package as setuptools and colcon see it: no warnings, the files a user needs."""

from pathlib import Path
import subprocess
import sys
import xml.etree.ElementTree as ElementTree

ROOT = Path(__file__).resolve().parents[1]


def _setup(*arguments):
    return subprocess.run([sys.executable, '-W', 'error', 'setup.py', *arguments], cwd=ROOT,
                          capture_output=True, text=True, timeout=60)


def test_setup_py_reads_without_a_warning():
    # setuptools warned "Unknown distribution option: 'tests_require'" at every make venv
    done = _setup('--name', '--version')
    assert done.returncode == 0 and done.stderr == '', done.stderr
    name, version = done.stdout.split()
    package = ElementTree.parse(ROOT / 'package.xml').getroot()
    assert (name, version) == (package.findtext('name'), package.findtext('version'))
    # the version the package itself reports, and the newest of the CHANGELOG
    init = (ROOT / 'twolink_reach_ros' / '__init__.py').read_text(encoding='utf-8')
    assert f"__version__ = '{version}'" in init
    changelog = (ROOT / 'CHANGELOG.md').read_text(encoding='utf-8')
    assert changelog.split('\n## [', 1)[1].startswith(f'{version}]')

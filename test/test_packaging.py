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

"""
``mypy --strict`` on the pure layers: core/, control/ and recording/.

The configuration is setup.cfg's ``[mypy]`` (strict, Python 3.11, and the
libraries that ship no annotations). The nodes (ros/), the tools (apps/)
and the pictures (viz/) are annotated too (test_annotations.py) but are
not held to --strict: rclpy's message classes are generated without
annotations, so strict checking there would be casts, not checks.
"""

from pathlib import Path
import subprocess
import sys

import pytest

ROOT = Path(__file__).resolve().parents[1]
#: The folders mypy --strict checks with no error.
STRICT = ('core', 'control', 'recording')


@pytest.mark.linter
def test_mypy_strict_finds_no_error_in_the_pure_layers():
    paths = [str(ROOT / 'twolink_reach_ros' / folder) for folder in STRICT]
    found = subprocess.run([sys.executable, '-m', 'mypy', '--strict',
                            '--config-file', str(ROOT / 'setup.cfg'), *paths],
                           cwd=ROOT, capture_output=True, text=True)
    assert found.returncode == 0, found.stdout + found.stderr

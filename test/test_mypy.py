"""
``mypy --strict`` on the whole package, with no error.

The configuration is setup.cfg's ``[mypy]``: strict, Python 3.11, and the
libraries that ship no annotations (the ROS message packages). The pure
layers, core/, control/ and recording/, are held to all of --strict. The
nodes (ros/), the tools (apps/) and the pictures (viz/) may call functions
that carry no annotations: much of rclpy does not, so holding them to that
rule would mean casts, not checks.
"""

from pathlib import Path
import subprocess
import sys

import pytest

ROOT = Path(__file__).resolve().parents[1]


@pytest.mark.linter
def test_mypy_strict_finds_no_error_in_the_package():
    paths = [str(ROOT / 'twolink_reach_ros')]
    found = subprocess.run([sys.executable, '-m', 'mypy', '--strict',
                            '--config-file', str(ROOT / 'setup.cfg'), *paths],
                           cwd=ROOT, capture_output=True, text=True)
    assert found.returncode == 0, found.stdout + found.stderr


@pytest.mark.linter
def test_the_configuration_finds_what_strict_finds(tmp_path):
    """An unannotated function and a wrong return are errors under this configuration."""
    sample = tmp_path / 'sample.py'
    sample.write_text('def untyped(a):\n    return a\n\n\n'
                      'def wrong() -> int:\n    return "one"\n')
    found = subprocess.run([sys.executable, '-m', 'mypy', '--strict', '--no-incremental',
                            '--config-file', str(ROOT / 'setup.cfg'), str(sample)],
                           cwd=tmp_path, capture_output=True, text=True)
    assert found.returncode == 1, found.stdout + found.stderr
    assert '[no-untyped-def]' in found.stdout and '[return-value]' in found.stdout

"""
The ROS linter flake8, as the ament_python template runs it.

The configuration is ament's, plus pep8-naming's ignore-names for the
paper's symbols (see test/flake8.ini).
"""

from pathlib import Path

from ament_flake8.main import main_with_errors
import pytest

CONFIG = Path(__file__).with_name('flake8.ini')


@pytest.mark.flake8
@pytest.mark.linter
def test_flake8():
    rc, errors = main_with_errors(argv=['--config', str(CONFIG)])
    assert rc == 0, 'Found %d code style errors / warnings:\n' % len(errors) + \
        '\n'.join(errors)

"""
The ROS linters flake8 and pep257, as the ament_python template runs them.

The configuration is ament's, plus pep8-naming's ignore-names for the
paper's symbols (see test/flake8.ini). flake8-docstrings checks every
pydocstyle code but ament_pep257's ignore list, which is what ament_pep257
checks, so one pass over the files does both linters' work.
"""

import configparser
from pathlib import Path

from ament_flake8.main import main_with_errors
from ament_pep257.main import _ament_ignore
import pytest

CONFIG = Path(__file__).with_name('flake8.ini')


def test_the_docstring_checks_are_ament_pep257s():
    flake8 = configparser.ConfigParser()
    flake8.read(CONFIG)
    section = flake8['flake8']
    assert section['docstring-convention'] == 'all'
    ignored = {code.strip() for code in section['extend-ignore'].split(',')}
    assert {code for code in ignored if code.startswith('D')} == set(_ament_ignore)


@pytest.mark.flake8
@pytest.mark.pep257
@pytest.mark.linter
def test_flake8():
    rc, errors = main_with_errors(argv=['--config', str(CONFIG)])
    assert rc == 0, 'Found %d code style errors / warnings:\n' % len(errors) + \
        '\n'.join(errors)

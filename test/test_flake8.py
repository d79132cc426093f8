"""
The ROS linters flake8 and pep257, as the ament_python template runs them.

The configuration is ament's, plus pep8-naming's ignore-names for the
paper's symbols (see test/flake8.ini). flake8-docstrings checks every
pydocstyle code but ament_pep257's ignore list, which is what ament_pep257
checks, so one pass over the files does both linters' work.

flake8 checks each file on its own, so its findings for a file depend only
on the file's path and bytes, the configuration and the installed linters.
They are kept in pytest's cache (.pytest_cache/) under those, and a run
lints again only the files that changed: a fresh clone lints every file,
a run after an edit the edited ones. ``pytest --cache-clear`` starts over.
"""

import configparser
import functools
import hashlib
import importlib.metadata
import os
from pathlib import Path
import subprocess
import sys

from ament_flake8.main import main_with_errors
from ament_pep257.main import _ament_ignore
from flake8.discover_files import expand_paths
import pytest

ROOT = Path(__file__).resolve().parents[1]
CONFIG = Path(__file__).with_name('flake8.ini')
CACHE_KEY = 'twolink_reach_ros/flake8'


def checked_files(root, config):
    """Return the files ament_flake8 checks under ``root`` (relative paths, sorted)."""
    # as ament_flake8.main: the configuration's exclude, and every directory
    # whose name starts with '.' or '_' (AMENT_IGNORE: none in this package)
    # (below an excluded directory nothing is checked, so the walk skips it)
    section = configparser.ConfigParser()
    section.read(config)
    exclude = [e.strip() for e in section['flake8'].get('exclude', '').split(',') if e.strip()]
    for _, dirnames, _ in os.walk(root):
        skipped = [d for d in dirnames if d[0] in '._' or d in exclude]
        exclude += [d for d in skipped if d not in exclude]
        dirnames[:] = [d for d in dirnames if d not in skipped]
    old = os.getcwd()
    try:
        os.chdir(root)
        found = expand_paths(paths=['.'], stdin_display_name='stdin',
                             filename_patterns=['*.py'], exclude=exclude)
        return sorted(os.path.relpath(path) for path in found)
    finally:
        os.chdir(old)


@functools.cache
def installed():
    """Return every installed distribution as name==version (sorted; read once)."""
    return tuple(sorted(f'{d.metadata["Name"]}=={d.version}'
                        for d in importlib.metadata.distributions()))


def linters_key(config):
    """Return what the findings depend on besides the files: configuration, linters, Python."""
    text = '\n'.join([Path(config).read_text(), sys.version, *installed()])
    return hashlib.sha256(text.encode()).hexdigest()


def lint(root, config, cache, lint_files=None):
    """
    Return the flake8 findings for ``root`` (one line each), linting only changed files.

    ``cache`` is pytest's (``get``/``set`` of JSON values); ``lint_files``
    lints a list of relative paths and returns their findings (ament_flake8
    by default).
    """
    lint_files = lint_files or _ament_flake8
    key = linters_key(config)
    stored = cache.get(CACHE_KEY, {})
    known = stored.get('files', {}) if stored.get('linters') == key else {}
    digests = {path: hashlib.sha256((Path(root) / path).read_bytes()).hexdigest()
               for path in checked_files(root, config)}
    stale = [path for path, digest in digests.items()
             if known.get(path, {}).get('sha256') != digest]
    found = {path: [] for path in stale}
    if stale:
        for line in lint_files(root, config, stale):
            found[line.split(':', 1)[0]].append(line)
    files = {path: known[path] if path not in found else
             {'sha256': digest, 'findings': found[path]} for path, digest in digests.items()}
    cache.set(CACHE_KEY, {'linters': key, 'files': files})
    return [line for path in sorted(files) for line in files[path]['findings']]


def _ament_flake8(root, config, paths):
    old = os.getcwd()
    try:
        os.chdir(root)
        _, errors = main_with_errors(argv=['--config', str(config), *paths])
        return [os.path.relpath(e.split(':', 1)[0]) + ':' + e.split(':', 1)[1] for e in errors]
    finally:
        os.chdir(old)


def test_the_docstring_checks_are_ament_pep257s():
    flake8 = configparser.ConfigParser()
    flake8.read(CONFIG)
    section = flake8['flake8']
    assert section['docstring-convention'] == 'all'
    ignored = {code.strip() for code in section['extend-ignore'].split(',')}
    assert {code for code in ignored if code.startswith('D')} == set(_ament_ignore)


class Cache(dict):
    """pytest's cache, in memory."""

    def set(self, key, value):     # noqa: A003 - the name of pytest's Cache.set
        self[key] = value


def test_only_changed_files_are_linted_again(tmp_path):
    (tmp_path / 'pkg').mkdir()
    (tmp_path / '.hidden').mkdir()
    good, bad = tmp_path / 'pkg' / 'good.py', tmp_path / 'pkg' / 'bad.py'
    good.write_text('"""Fine."""\n')
    bad.write_text('"""Unused."""\nimport os\n')
    (tmp_path / '.hidden' / 'x.py').write_text('import os\n')      # as ament: not checked
    config = tmp_path / 'flake8.ini'
    config.write_text('[flake8]\nmax-line-length = 99\n')
    cache, linted = Cache(), []

    def lint_files(root, config, paths):        # ament_flake8 itself, once
        linted.append(sorted(paths))
        return _ament_flake8(root, config, paths)
    findings = lint(tmp_path, config, cache, lint_files)
    assert linted == [['pkg/bad.py', 'pkg/good.py']]
    assert len(findings) == 1 and findings[0].startswith('pkg/bad.py:2:1: F401')

    def count_lines(root, config, paths):       # a stand-in: one finding per line
        linted.append(sorted(paths))
        return [f'{path}:{n}:1: X000 line' for path in paths
                for n in range(1, len((Path(root) / path).read_text().splitlines()) + 1)]
    assert lint(tmp_path, config, cache, count_lines) == findings    # from the cache
    assert len(linted) == 1
    bad.write_text('"""Unused."""\nimport os\nimport sys\n')       # an edit: that file again
    assert lint(tmp_path, config, cache, count_lines) == [
        f'pkg/bad.py:{n}:1: X000 line' for n in (1, 2, 3)]
    assert linted[1:] == [['pkg/bad.py']]
    config.write_text('[flake8]\nmax-line-length = 79\n')          # new configuration: all
    assert len(lint(tmp_path, config, cache, count_lines)) == 4
    assert linted[2:] == [['pkg/bad.py', 'pkg/good.py']]
    good.unlink()                                                    # a file gone: forgotten
    assert len(lint(tmp_path, config, cache, count_lines)) == 3
    assert set(cache[CACHE_KEY]['files']) == {'pkg/bad.py'} and len(linted) == 3


def test_every_python_file_of_the_package_is_checked():
    # git's tracked and new (not ignored) Python files are exactly the linted ones
    if not (ROOT / '.git').exists():
        pytest.skip('not a git work tree')
    listed = subprocess.run(['git', 'ls-files', '--cached', '--others', '--exclude-standard',
                             '--deduplicate', '*.py'], cwd=ROOT, capture_output=True,
                            text=True, check=True).stdout.split()
    files = {path for path in listed if (ROOT / path).exists()}     # not deleted ones
    assert len(files) > 50 and files == set(checked_files(ROOT, CONFIG))


@pytest.mark.flake8
@pytest.mark.pep257
@pytest.mark.linter
def test_flake8(request):
    errors = lint(ROOT, CONFIG, request.config.cache)
    assert not errors, 'Found %d code style errors / warnings:\n' % len(errors) + \
        '\n'.join(errors)

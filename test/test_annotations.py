"""
How much of the package is annotated, folder by folder.

``mypy --strict`` checks the annotations that are written; this counts
where they are. A function is annotated when every argument (``self`` and
``cls`` aside) and its return carry one. Of the folders in
:data:`CHECKED`, at least :data:`MINIMUM` of all functions must be
annotated, and every public one (a function of a module or a method of a
public class whose name has no leading underscore; dunders count) without
exception. ``python test/test_annotations.py`` prints the figures of every
folder.

The figure is the whole package's (issue 26: at least 95 %).
"""

import ast
from pathlib import Path
import sys
from typing import Iterator, NamedTuple, Optional

PACKAGE = Path(__file__).resolve().parents[1] / 'twolink_reach_ros'
#: The package's folders; '' is its top level (__init__.py, __main__.py).
FOLDERS = ('', 'core', 'control', 'recording', 'viz', 'ros', 'apps')
#: The folders held to the bar: all of them.
CHECKED = FOLDERS
#: The share of annotated functions below which the package may not fall.
MINIMUM = 0.95


class Function(NamedTuple):
    """One function of the package: where it is, whether it is public and annotated."""

    where: str
    public: bool
    annotated: bool


def _annotated(node: ast.FunctionDef | ast.AsyncFunctionDef, method: bool) -> bool:
    """Say whether every argument and the return of ``node`` are annotated."""
    arguments = node.args
    positional = arguments.posonlyargs + arguments.args
    static = any(isinstance(d, ast.Name) and d.id == 'staticmethod'
                 for d in node.decorator_list)
    if method and not static:
        positional = positional[1:]             # self, or cls
    every = positional + arguments.kwonlyargs + [
        a for a in (arguments.vararg, arguments.kwarg) if a is not None]
    return node.returns is not None and all(a.annotation is not None for a in every)


def functions(path: Path, name: Optional[str] = None) -> Iterator[Function]:
    """Yield every function of the module ``path`` (methods and nested ones too)."""
    name = name or str(path.relative_to(PACKAGE.parent))
    tree = ast.parse(path.read_text(encoding='utf-8'))

    def walk(node: ast.AST, method: bool, public: bool) -> Iterator[Function]:
        for child in ast.iter_child_nodes(node):
            if isinstance(child, (ast.FunctionDef, ast.AsyncFunctionDef)):
                shown = public and (not child.name.startswith('_')
                                    or child.name.startswith('__'))
                yield Function(f'{name}:{child.lineno} {child.name}', shown,
                               _annotated(child, method))
                yield from walk(child, False, False)
            elif isinstance(child, ast.ClassDef):
                yield from walk(child, True, public and not child.name.startswith('_'))
            else:
                yield from walk(child, method, public)
    yield from walk(tree, False, True)


def folder_functions(folder: str) -> list[Function]:
    """Return the functions of one folder of the package ('' for its top level)."""
    paths = sorted((PACKAGE / folder).glob('*.py'))
    return [f for path in paths for f in functions(path)]


def coverage(folders: tuple[str, ...]) -> tuple[int, int]:
    """Return (annotated functions, functions) of ``folders``."""
    found = [f for folder in folders for f in folder_functions(folder)]
    return sum(f.annotated for f in found), len(found)


def test_the_checked_folders_are_annotated_enough():
    annotated, total = coverage(CHECKED)
    assert total > 0
    assert annotated >= MINIMUM * total, f'{annotated} of {total} functions annotated'


def test_every_public_function_of_the_checked_folders_is_annotated():
    missing = [f.where for folder in CHECKED for f in folder_functions(folder)
               if f.public and not f.annotated]
    assert missing == []


def test_the_checked_folders_are_folders_of_the_package():
    assert set(CHECKED) <= set(FOLDERS)
    assert sorted(p.name for p in PACKAGE.iterdir()
                  if p.is_dir() and p.name != '__pycache__') == sorted(f for f in FOLDERS if f)


def test_the_count_sees_what_is_not_annotated(tmp_path):
    """A missing return, a missing argument, self and a nested function: each is seen."""
    path = tmp_path / 'sample.py'
    path.write_text('def full(a: int, *rest: int, key: str = "", **more: int) -> int:\n'
                    '    def inner(x):\n'
                    '        return x\n'
                    '    return a\n'
                    'def no_return(a: int):\n'
                    '    pass\n'
                    'def _half(a, b: int) -> None:\n'
                    '    pass\n'
                    'class Thing:\n'
                    '    def method(self, a: int) -> int:\n'
                    '        return a\n'
                    '    @staticmethod\n'
                    '    def static(a) -> int:\n'
                    '        return a\n'
                    '    def __init__(self):\n'
                    '        pass\n'
                    'class _Hidden:\n'
                    '    def method(self) -> None:\n'
                    '        pass\n')
    assert list(functions(path, 'sample')) == [
        Function('sample:1 full', True, True),
        Function('sample:2 inner', False, False),
        Function('sample:5 no_return', True, False),
        Function('sample:7 _half', False, False),
        Function('sample:10 method', True, True),
        Function('sample:13 static', True, False),
        Function('sample:15 __init__', True, False),
        Function('sample:18 method', False, True),
    ]


if __name__ == '__main__':
    rows = [(folder or '(top level)', *coverage((folder,))) for folder in FOLDERS]
    annotated, total = coverage(FOLDERS)
    for label, done, count in rows + [('package', annotated, total)]:
        print(f'{label:<12} {done:4d} of {count:4d} functions annotated '
              f'({100.0 * done / max(count, 1):5.1f} %)')
    sys.exit(0)

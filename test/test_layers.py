"""
The package's layers are its folders, and every import runs downward.

core -> control -> recording -> viz -> ros -> apps: a module imports only
modules of its own layer or of the layers before it, no import runs in a
cycle, and nothing before ``ros/`` imports rclpy (or any other ROS client
library), so that the mathematics and the nodes' decisions run and are
tested without ROS. docs/design.md's table of modules names each one in its
folder.
"""

import ast
from pathlib import Path
import re

PACKAGE = Path(__file__).resolve().parents[1] / 'twolink_reach_ros'
LAYERS = ('core', 'control', 'recording', 'viz', 'ros', 'apps')
ROS_CLIENTS = ('rclpy', 'rcl_interfaces', 'launch', 'launch_ros')


def _modules():
    """Return {dotted module name: path} of every module in a layer folder."""
    found = {}
    for layer in LAYERS:
        for path in sorted((PACKAGE / layer).glob('*.py')):
            name = f'twolink_reach_ros.{layer}'
            if path.stem != '__init__':
                name += f'.{path.stem}'
            found[name] = path
    return found


def _imports(path):
    """Return the absolute module names ``path`` imports, at any depth of its code."""
    names = []
    for node in ast.walk(ast.parse(path.read_text(encoding='utf-8'))):
        if isinstance(node, ast.Import):
            names += [alias.name for alias in node.names]
        elif isinstance(node, ast.ImportFrom) and node.level == 0 and node.module:
            names.append(node.module)
            names += [f'{node.module}.{alias.name}' for alias in node.names]
    return names


def _layer(name):
    parts = name.split('.')
    return parts[1] if len(parts) > 1 and parts[0] == 'twolink_reach_ros' else None


def test_every_module_of_the_package_lives_in_a_layer():
    flat = sorted(p.name for p in PACKAGE.glob('*.py')
                  if p.name not in ('__init__.py', '__main__.py'))
    assert flat == []
    folders = sorted(p.name for p in PACKAGE.iterdir()
                     if p.is_dir() and p.name != '__pycache__')
    assert folders == sorted(LAYERS)


def test_every_import_runs_downward():
    modules = _modules()
    wrong = []
    for name, path in modules.items():
        own = LAYERS.index(_layer(name))
        for imported in _imports(path):
            layer = _layer(imported)
            if imported == 'twolink_reach_ros' or (layer is not None and layer not in LAYERS):
                wrong.append(f'{name} imports {imported}: the top of the package')
            elif layer is not None and LAYERS.index(layer) > own:
                wrong.append(f'{name} imports {imported}, a later layer')
    assert wrong == []


def test_no_layer_before_ros_imports_a_ros_client_library():
    wrong = [f'{name} imports {imported}'
             for name, path in _modules().items()
             if LAYERS.index(_layer(name)) < LAYERS.index('ros')
             for imported in _imports(path)
             if imported.split('.')[0] in ROS_CLIENTS]
    assert wrong == []


def test_the_modules_import_each_other_without_a_cycle():
    modules = _modules()
    edges = {name: {m for m in _imports(path) if m in modules and m != name}
             for name, path in modules.items()}
    state = {}

    def visit(name, trail):
        if state.get(name) == 'done':
            return None
        if state.get(name) == 'open':
            return trail[trail.index(name):] + [name]
        state[name] = 'open'
        for other in sorted(edges[name]):
            cycle = visit(other, trail + [name])
            if cycle:
                return cycle
        state[name] = 'done'
        return None
    cycles = [cycle for name in sorted(modules) if (cycle := visit(name, []))]
    assert cycles == []


def test_the_checks_see_a_wrong_import(tmp_path):
    """The walk finds imports inside functions too (the package imports lazily)."""
    path = tmp_path / 'late.py'
    path.write_text('def f():\n    from twolink_reach_ros.apps import cli\n    import rclpy\n')
    assert _imports(path) == ['twolink_reach_ros.apps', 'twolink_reach_ros.apps.cli', 'rclpy']


def test_the_design_notes_name_every_module_in_its_folder():
    """docs/design.md's table of modules says where each one lives (a moved module, too)."""
    table = {}
    folder = None
    text = (PACKAGE.parent / 'docs' / 'design.md').read_text(encoding='utf-8')
    for line in text.split('## Layers as folders', 1)[1].splitlines():
        cells = [cell.strip() for cell in line.split('|')[1:-1]]
        if len(cells) != 3 or cells[1] in ('module', '---'):
            continue
        named = re.match(r'`(\w+)/`', cells[0])
        folder = named.group(1) if named else folder
        for module in re.findall(r'`(\w+)\.py`', cells[1]):
            table.setdefault(module, []).append(folder)
    modules = {path.stem: [layer] for layer in LAYERS
               for path in sorted((PACKAGE / layer).glob('*.py')) if path.stem != '__init__'}
    assert table == modules

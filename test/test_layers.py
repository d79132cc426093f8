"""
The package's layers are its folders, and the imports between them are the graph LAYERS.

core -> control -> recording -> viz -> ros -> apps: a module imports only
modules of its own layer or of the layers LAYERS names for its own, every
layer named there is imported (the graph is the package's as it is, not a
bound it could drift under), no import runs in a cycle, and nothing before
``ros/`` imports rclpy (or any other ROS client library), so that the
mathematics and the nodes' decisions run and are tested without ROS.
Relative imports (``from . import x``, ``from ..core import y``) are
resolved and checked like absolute ones.

viz imports recording: ``viz/run_plot.py`` draws a recorded run and reads
it with the one reader of run files (``recording/run_file.read_run``). That
is where it belongs: drawing is viz's job, and the picture is of the
reader's records (a run, its trajectories and joint states), so viz
depends on recording whoever makes the call. Handing it the read run from
apps/ would only hide the dependency, and moving run_plot into recording/
would bring matplotlib into the layer that the recorder node imports.
docs/design.md's table of modules names each one in its folder.
"""

import ast
from pathlib import Path
import re

PACKAGE = Path(__file__).resolve().parents[1] / 'twolink_reach_ros'
#: The layers in their order, each with the layers it imports (docs/design.md).
LAYERS = {
    'core': (),
    'control': ('core',),
    'recording': ('core', 'control'),
    'viz': ('core', 'control', 'recording'),      # run_plot.py reads run files
    'ros': ('core', 'control', 'recording', 'viz'),
    'apps': ('core', 'recording', 'viz', 'ros'),
}
ORDER = tuple(LAYERS)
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


def _imports(path, name):
    """
    Return the absolute module names that ``path``, the module ``name``, imports.

    At any depth of its code (the package imports lazily). A relative
    import is resolved from ``name`` as Python resolves it; one that climbs
    above the top of the package keeps its dots (a wrong import).
    """
    package = name.split('.') if path.name == '__init__.py' else name.split('.')[:-1]
    names = []
    for node in ast.walk(ast.parse(path.read_text(encoding='utf-8'))):
        if isinstance(node, ast.Import):
            names += [alias.name for alias in node.names]
        elif isinstance(node, ast.ImportFrom):
            if node.level > len(package):
                names.append('.' * node.level + (node.module or ''))
                continue
            source = node.module
            if node.level:
                source = '.'.join(package[:len(package) - node.level + 1] +
                                  ([node.module] if node.module else []))
            names.append(source)
            names += [f'{source}.{alias.name}' for alias in node.names]
    return names


def _layer(name):
    parts = name.split('.')
    return parts[1] if len(parts) > 1 and parts[0] == 'twolink_reach_ros' else None


def _wrong_imports(modules):
    """Return a line for each import of ``modules`` that the graph LAYERS does not allow."""
    wrong = []
    for name, path in modules.items():
        own = _layer(name)
        for imported in _imports(path, name):
            layer = _layer(imported)
            if imported.startswith('.'):
                wrong.append(f'{name} imports {imported}: above the top of the package')
            elif imported == 'twolink_reach_ros' or (layer is not None and layer not in LAYERS):
                wrong.append(f'{name} imports {imported}: the top of the package')
            elif layer is not None and layer != own and layer not in LAYERS[own]:
                wrong.append(f'{name} imports {imported}: {own} does not import {layer}')
    return wrong


def _layer_graph(modules):
    """Return {layer: the other layers its modules import}."""
    graph = {layer: set() for layer in LAYERS}
    for name, path in modules.items():
        for imported in _imports(path, name):
            layer = _layer(imported)
            if layer in LAYERS and layer != _layer(name):
                graph[_layer(name)].add(layer)
    return graph


def test_every_module_of_the_package_lives_in_a_layer():
    flat = sorted(p.name for p in PACKAGE.glob('*.py')
                  if p.name not in ('__init__.py', '__main__.py'))
    assert flat == []
    folders = sorted(p.name for p in PACKAGE.iterdir()
                     if p.is_dir() and p.name != '__pycache__')
    assert folders == sorted(LAYERS)


def test_the_declared_graph_runs_downward():
    upward = [(layer, other) for layer, others in LAYERS.items() for other in others
              if ORDER.index(other) >= ORDER.index(layer)]
    assert upward == []


def test_every_import_follows_the_graph():
    assert _wrong_imports(_modules()) == []


def test_the_graph_is_the_package_as_it_is():
    """Every import the graph allows between two layers is made: it says no more than that."""
    graph = _layer_graph(_modules())
    unused = [f'{layer} imports nothing of {other}'
              for layer, others in LAYERS.items() for other in others
              if other not in graph[layer]]
    assert unused == []


def test_no_layer_before_ros_imports_a_ros_client_library():
    wrong = [f'{name} imports {imported}'
             for name, path in _modules().items()
             if ORDER.index(_layer(name)) < ORDER.index('ros')
             for imported in _imports(path, name)
             if imported.split('.')[0] in ROS_CLIENTS]
    assert wrong == []


def test_the_modules_import_each_other_without_a_cycle():
    modules = _modules()
    edges = {name: {m for m in _imports(path, name) if m in modules and m != name}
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
    """Imports inside functions and relative imports, upward or above the package, are seen."""
    path = tmp_path / 'late.py'
    path.write_text('def f():\n'
                    '    from twolink_reach_ros.apps import cli\n'
                    '    import rclpy\n'
                    '    from . import motion\n'
                    '    from ..viz.markers import Scene\n'
                    '    from .. import ros\n'
                    '    from .... import far\n')
    assert _imports(path, 'twolink_reach_ros.core.late') == [
        'twolink_reach_ros.apps', 'twolink_reach_ros.apps.cli', 'rclpy',
        'twolink_reach_ros.core', 'twolink_reach_ros.core.motion',
        'twolink_reach_ros.viz.markers', 'twolink_reach_ros.viz.markers.Scene',
        'twolink_reach_ros', 'twolink_reach_ros.ros', '....']
    init = tmp_path / '__init__.py'
    init.write_text('from . import stream\nfrom .. import core\n')
    assert _imports(init, 'twolink_reach_ros.control') == [
        'twolink_reach_ros.control', 'twolink_reach_ros.control.stream',
        'twolink_reach_ros', 'twolink_reach_ros.core']
    wrong = _wrong_imports({'twolink_reach_ros.core.late': path,
                            'twolink_reach_ros.control': init})
    assert wrong == [
        'twolink_reach_ros.core.late imports twolink_reach_ros.apps: core does not import apps',
        'twolink_reach_ros.core.late imports twolink_reach_ros.apps.cli: core does not import '
        'apps',
        'twolink_reach_ros.core.late imports twolink_reach_ros.viz.markers: core does not '
        'import viz',
        'twolink_reach_ros.core.late imports twolink_reach_ros.viz.markers.Scene: core does '
        'not import viz',
        'twolink_reach_ros.core.late imports twolink_reach_ros: the top of the package',
        'twolink_reach_ros.core.late imports twolink_reach_ros.ros: core does not import ros',
        'twolink_reach_ros.core.late imports ....: above the top of the package',
        'twolink_reach_ros.control imports twolink_reach_ros: the top of the package']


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

"""
A reader of the kernels' .pxd files that checks them against their .py (test_kernel.py).

Cython compiles each module of kernel.KERNELS with the C types of its .pxd
(pure Python mode), and not every drift between the two is a compile
error: a local declared for a name the code no longer has, an attribute
that only the Python sets, a new function left out of the .pxd (it then
runs as Python, slowly). Here Cython's own parser reads the .pxd and
Python's ast the .py, and :func:`disagreements` says where they differ.

A .pxd says which functions stay Python on purpose, in a comment
``# python: name, Class.method, ...`` (the list may go on over the next
comment lines and ends at a parenthesis or an empty comment line).
"""

import ast
from dataclasses import dataclass, field
from pathlib import Path
import re

from Cython.Compiler import ExprNodes, Nodes
from Cython.Compiler.TreeFragment import parse_from_strings

from twolink_reach_ros.core import kernel

#: The annotation of a Python value that each C type holds.
PYTHON_TYPES = {'double': 'float', 'int': 'int', 'long': 'int', 'Py_ssize_t': 'int',
                'bint': 'bool', 'void': 'None'}


@dataclass
class Function:
    """A function or method declared in a .pxd: its arguments, return type and locals."""

    name: str
    line: int
    args: list = field(default_factory=list)        # (name, C type, has a default)
    returns: str = 'object'
    typed_locals: dict = field(default_factory=dict)    # name: C type


@dataclass
class Class:
    """A cdef class declared in a .pxd: its attributes (name: C type) and methods."""

    name: str
    line: int
    attributes: dict = field(default_factory=dict)
    methods: dict = field(default_factory=dict)
    base: str = ''                                  # its base class: 'Base', 'other.Base'


@dataclass
class Declarations:
    """What a .pxd declares."""

    cimports: list = field(default_factory=list)    # (line, module, name, as name)
    variables: dict = field(default_factory=dict)   # module-level C variables: C type
    functions: dict = field(default_factory=dict)
    classes: dict = field(default_factory=dict)
    python: list = field(default_factory=list)      # the names left as Python on purpose


def _type_name(base):
    """Return the C type of a base type node: 'double', 'Path', 'paths.Path'."""
    if base.name is None:                           # (no type: a Python object)
        return 'object'
    return '.'.join([*getattr(base, 'module_path', []), base.name])


def _declared(base, declarator):
    """Return (name, C type) of a declarator on a base type (arrays, pointers)."""
    if isinstance(declarator, Nodes.CNameDeclaratorNode):
        if not declarator.name:                     # an untyped argument: the base is its name
            return base.name, 'object'
        return declarator.name, _type_name(base)
    inner, ctype = _declared(base, declarator.base)
    if isinstance(declarator, Nodes.CPtrDeclaratorNode):
        return inner, ctype + '*'
    if isinstance(declarator, Nodes.CArrayDeclaratorNode):
        return inner, f'{ctype}[{declarator.dimension.value}]'
    raise ValueError(f'unknown declarator {type(declarator).__name__}')


def _local_type(node):
    """Return the C type of a value of cython.locals: cython.double, Path, paths.Path, ...[n]."""
    if isinstance(node, ExprNodes.IndexNode):
        return f'{_local_type(node.base)}[{node.index.value}]'
    if isinstance(node, ExprNodes.AttributeNode):
        if node.obj.name == 'cython':
            return node.attribute
        return f'{node.obj.name}.{node.attribute}'
    return node.name


def _function(stat):
    """Return the Function of a CVarDefNode that declares one, else None."""
    declarator = stat.declarators[0]
    if not isinstance(declarator, Nodes.CFuncDeclaratorNode):
        return None
    function = Function(declarator.base.name, stat.pos[1], returns=_type_name(stat.base_type))
    for arg in declarator.args:
        name, ctype = _declared(arg.base_type, arg.declarator)
        function.args.append((name, ctype, arg.default is not None))
    for decorator in stat.decorators or ():
        call = decorator.decorator
        if not (isinstance(call.function, ExprNodes.AttributeNode)
                and call.function.attribute == 'locals'):
            raise ValueError(f'line {stat.pos[1]}: an unknown decorator')
        for item in call.keyword_args.key_value_pairs:
            function.typed_locals[item.key.value] = _local_type(item.value)
    return function


def _python_list(text):
    """Return the names of the ``# python:`` comment of a .pxd."""
    names = []
    lines = text.splitlines()
    for i, line in enumerate(lines):
        if not line.startswith('# python:'):
            continue
        words = line[len('# python:'):]
        for follow in lines[i + 1:]:
            if '(' in words or not follow.startswith('# ') or not follow[2:].strip():
                break
            words += ' ' + follow[2:]
        names += [name.strip() for name in words.split('(')[0].split(',') if name.strip()]
    return names


def read_pxd(text, name='pxd'):
    """Return the Declarations of the text of a .pxd (Cython's parser)."""
    tree = parse_from_strings(name, text, level='module_pxd')
    found = Declarations(python=_python_list(text))
    stats = tree.body.stats if isinstance(tree.body, Nodes.StatListNode) else [tree.body]
    for stat in stats:
        if isinstance(stat, Nodes.StatListNode):
            stats += stat.stats
        elif isinstance(stat, Nodes.CImportStatNode):
            found.cimports.append((stat.pos[1], stat.module_name, None, stat.as_name))
        elif isinstance(stat, Nodes.FromCImportStatNode):
            for _, imported, as_name in stat.imported_names:
                found.cimports.append((stat.pos[1], stat.module_name, imported, as_name))
        elif isinstance(stat, Nodes.CVarDefNode):
            function = _function(stat)
            if function is not None:
                found.functions[function.name] = function
            else:
                for declarator in stat.declarators:
                    name_, ctype = _declared(stat.base_type, declarator)
                    found.variables[name_] = ctype
        elif isinstance(stat, Nodes.CClassDefNode):
            found.classes[stat.class_name] = _class(stat)
        elif not isinstance(stat, (Nodes.SingleAssignmentNode, Nodes.PassStatNode)):
            raise ValueError(f'line {stat.pos[1]}: {type(stat).__name__} is not read here')
    return found


def _class(stat):
    """Return the Class of a CClassDefNode."""
    bases = stat.bases.args if stat.bases is not None else []
    declared = Class(stat.class_name, stat.pos[1],
                     base=', '.join(_local_type(base) for base in bases))
    body = stat.body.stats if isinstance(stat.body, Nodes.StatListNode) else [stat.body]
    for member in body:
        if isinstance(member, Nodes.PassStatNode):
            continue
        function = _function(member)
        if function is not None:
            declared.methods[function.name] = function
            continue
        for declarator in member.declarators:
            name, ctype = _declared(member.base_type, declarator)
            declared.attributes[name] = ctype
    return declared


# ---------------------------------------------------------------------------
# The .py side


def _split_union(annotation):
    """Return the alternatives of an annotation 'a | b' (not those inside brackets)."""
    parts, depth, start = [], 0, 0
    for i, char in enumerate(annotation):
        depth += char in '[(' and 1 or (-1 if char in '])' else 0)
        if char == '|' and depth == 0:
            parts.append(annotation[start:i].strip())
            start = i + 1
    return [*parts, annotation[start:].strip()]


def compatible(ctype, annotation):
    """Return whether a Python annotation (text) holds the values of a C type."""
    options = _split_union(annotation.replace(' ', ''))
    if ctype == 'object':
        return True
    if ctype in PYTHON_TYPES:
        return options == [PYTHON_TYPES[ctype]]
    array = re.fullmatch(r'(\w+)(\*|\[\d+\])', ctype)
    if array:
        return options == [f'list[{PYTHON_TYPES.get(array.group(1), array.group(1))}]']
    if ctype == 'memoryview':                      # a typed memoryview: a numpy array
        return all(o.startswith('npt.NDArray[') for o in options)
    if ctype in ('tuple', 'list', 'dict'):
        return all(o == 'None' or o == ctype or o.startswith(ctype + '[') for o in options)
    # an extension type (the function may give None for it)
    kept = [o for o in options if o != 'None']
    return len(kept) == 1 and kept[0].rsplit('.', 1)[-1] == ctype.rsplit('.', 1)[-1]


def _assigned_names(function):
    """Return the names that a function's body binds (not its nested functions')."""
    names = set()
    todo = list(function.body)
    while todo:
        node = todo.pop()
        if isinstance(node, (ast.FunctionDef, ast.AsyncFunctionDef, ast.Lambda, ast.ClassDef)):
            continue
        if isinstance(node, ast.Name) and isinstance(node.ctx, ast.Store):
            names.add(node.id)
        todo.extend(ast.iter_child_nodes(node))
    return names


def _annotated_locals(function):
    """Return {name: annotation text} of the annotated assignments of a function's body."""
    return {node.target.id: ast.unparse(node.annotation) for node in ast.walk(function)
            if isinstance(node, ast.AnnAssign) and isinstance(node.target, ast.Name)}


def _signature(where, declared, node):
    """Return the disagreements of a declared Function and its def ``node``."""
    out = []
    args = [*node.args.posonlyargs, *node.args.args]
    if node.args.vararg or node.args.kwarg or node.args.kwonlyargs:
        out.append(f'{where}: *args, **kwargs or keyword-only arguments in the .py')
    names = [a.arg for a in args]
    declared_names = [name for name, _, _ in declared.args]
    if names != declared_names:
        out.append(f'{where}: arguments {declared_names} in the .pxd, {names} in the .py')
        return out
    defaults = [False] * (len(args) - len(node.args.defaults)) + [True] * len(node.args.defaults)
    for (name, ctype, has_default), arg, default in zip(declared.args, args, defaults):
        if has_default != default:
            out.append(f'{where}: argument {name} has a default in only one of .pxd and .py')
        if arg.annotation is not None and not compatible(ctype, ast.unparse(arg.annotation)):
            out.append(f'{where}: argument {name} is {ctype} in the .pxd, '
                       f'{ast.unparse(arg.annotation)} in the .py')
    if node.returns is not None and not compatible(declared.returns, ast.unparse(node.returns)):
        out.append(f'{where}: returns {declared.returns} in the .pxd, '
                   f'{ast.unparse(node.returns)} in the .py')
    assigned = _assigned_names(node)
    annotated = _annotated_locals(node)
    for name, ctype in declared.typed_locals.items():
        if name in names:
            out.append(f'{where}: {name} is an argument, declared again as a local')
        elif name not in assigned:
            out.append(f'{where}: local {name} is declared but the .py has no such variable')
        elif name in annotated and not compatible(ctype, annotated[name]):
            out.append(f'{where}: local {name} is {ctype} in the .pxd, {annotated[name]} in '
                       'the .py')
    return out


def _defs(body):
    """Return {name: node} of the function definitions of a body."""
    return {node.name: node for node in body if isinstance(node, ast.FunctionDef)}


def _module_names(tree):
    """Return the names bound at module level (assignments, defs, classes, imports)."""
    names = set()
    for node in tree.body:
        if isinstance(node, (ast.FunctionDef, ast.ClassDef)):
            names.add(node.name)
        elif isinstance(node, (ast.Assign, ast.AnnAssign, ast.AugAssign)):
            targets = node.targets if isinstance(node, ast.Assign) else [node.target]
            for target in targets:
                names.update(n.id for n in ast.walk(target) if isinstance(n, ast.Name))
        elif isinstance(node, (ast.Import, ast.ImportFrom)):
            names.update((a.asname or a.name).split('.')[0] for a in node.names)
    return names


def _attribute_uses(node, variables):
    """Yield (variable, attribute, line) of each use of ``variable.attribute`` in ``node``."""
    for child in ast.walk(node):
        if (isinstance(child, ast.Attribute) and isinstance(child.value, ast.Name)
                and child.value.id in variables):
            yield child.value.id, child.attr, child.lineno


def _inherited(declared_class, methods, others):
    """
    Return (Class, Python methods) of a cdef class with what it inherits from its bases.

    A base ``other.Base`` is looked up in ``others`` (the kernels' texts by
    name: a .pxd cimports ``_other as other``), and its own bases after it.
    """
    module, _, base = declared_class.base.rpartition('.')
    if not base or module not in others:
        return declared_class, methods
    base_class = read_pxd(others[module][0], module).classes.get(base)
    if base_class is None:
        return declared_class, methods
    base_nodes = {n.name: n for n in ast.parse(others[module][1]).body
                  if isinstance(n, ast.ClassDef)}
    base_methods = set(_defs(base_nodes[base].body)) if base in base_nodes else set()
    base_class, base_methods = _inherited(base_class, base_methods, others)
    merged = Class(declared_class.name, declared_class.line,
                   {**base_class.attributes, **declared_class.attributes},
                   {**base_class.methods, **declared_class.methods}, declared_class.base)
    return merged, base_methods | methods


def disagreements(name, pxd_text, py_text, others=None):
    """
    Return where the .pxd of kernel ``name`` and its .py disagree (messages; none: they agree).

    ``others``: {kernel name: (pxd text, py text)} of the kernels it cimports,
    and of those that they cimport (where a base class of its classes is).
    """
    others = others or {}
    declared = read_pxd(pxd_text, name)
    tree = ast.parse(py_text)
    out = []
    functions = _defs(tree.body)
    classes = {node.name: node for node in tree.body if isinstance(node, ast.ClassDef)}
    module_names = _module_names(tree)
    # cimports: the kernels of the group, imported as modules by the .py too
    imported = {a.name for node in tree.body if isinstance(node, ast.ImportFrom)
                and node.module == kernel.PACKAGE for a in node.names if a.asname is None}
    linked = {}
    for line, module, cimported, as_name in declared.cimports:
        if module == 'cython' and cimported is None:
            continue
        if module == 'libc' and cimported == 'math' and as_name is None:
            # C's math functions: the same IEEE functions the .py calls through math
            if 'math' not in {a.name for node in tree.body if isinstance(node, ast.Import)
                              for a in node.names}:
                out.append(f'line {line}: libc.math is cimported but the .py does not '
                           'import math')
            continue
        other = (cimported or '')[1:]
        if (module != kernel.PACKAGE or not (cimported or '').startswith('_')
                or other not in kernel.KERNELS or as_name != other):
            out.append(f'line {line}: cimport as "from {kernel.PACKAGE} cimport _<kernel> '
                       'as <kernel>" only')
        elif other not in imported:
            out.append(f'line {line}: {other} is cimported but the .py does not import it '
                       f'(from {kernel.PACKAGE} import {other})')
        else:
            linked[other] = others.get(other)
    # the cdef classes that this module's code may use: its own and the linked ones
    # (by their names in its .pxd), with the names of their Python methods
    types = {}
    for other, texts in linked.items():
        if texts is None:
            continue
        other_declared = read_pxd(texts[0], other)
        other_tree = ast.parse(texts[1])
        other_names = _module_names(other_tree)
        for attribute, line in sorted({(a, n) for _, a, n in _attribute_uses(tree, {other})}):
            if attribute in other_declared.variables or not (
                    attribute in other_declared.functions
                    or attribute in other_declared.classes or attribute in other_names):
                out.append(f'line {line}: {other}.{attribute} is not visible in the kernel '
                           f'_{other} (a C variable, or not there)')
        other_classes = {n.name: n for n in other_tree.body if isinstance(n, ast.ClassDef)}
        for class_name, declared_class in other_declared.classes.items():
            methods = set(_defs(other_classes[class_name].body)) if (
                class_name in other_classes) else set()
            types[f'{other}.{class_name}'] = _inherited(declared_class, methods, others)
    for variable in declared.variables:
        if variable not in module_names:
            out.append(f'{variable}: a C variable of the .pxd that the .py does not assign')
    # functions and classes
    for function in declared.functions.values():
        node = functions.get(function.name)
        if node is None:
            out.append(f'{function.name} (line {function.line}): declared, not in the .py')
        else:
            out += _signature(function.name, function, node)
    stores = {n.attr for n in ast.walk(tree)
              if isinstance(n, ast.Attribute) and isinstance(n.ctx, ast.Store)}
    for declared_class in declared.classes.values():
        node = classes.get(declared_class.name)
        if node is None:
            out.append(f'{declared_class.name}: a cdef class of the .pxd, not in the .py')
            continue
        bases = ', '.join(ast.unparse(base) for base in node.bases)
        if bases != declared_class.base:
            out.append(f'{declared_class.name}: its base is {declared_class.base or "none"} in '
                       f'the .pxd, {bases or "none"} in the .py')
        methods = _defs(node.body)
        for method in declared_class.methods.values():
            if method.name not in methods:
                out.append(f'{declared_class.name}.{method.name}: declared, not in the .py')
            else:
                out += _signature(f'{declared_class.name}.{method.name}', method,
                                  methods[method.name])
        for attribute in declared_class.attributes:
            if attribute not in stores:
                out.append(f'{declared_class.name}.{attribute}: declared, never set in the .py')
    for class_name, declared_class in declared.classes.items():
        methods = set(_defs(classes[class_name].body)) if class_name in classes else set()
        types[class_name] = _inherited(declared_class, methods, others)
    # the attributes used on objects of a declared type: its fields, or its methods
    checked = [(None, node) for node in functions.values()] + [
        (class_node.name, method) for class_node in classes.values()
        if class_node.name in declared.classes for method in _defs(class_node.body).values()]
    for owner, node in checked:
        where = f'{owner}.{node.name}' if owner else node.name
        function = (declared.classes[owner].methods if owner else declared.functions).get(
            node.name, Function(node.name, 0))
        typed = {name: ctype for name, ctype, _ in function.args}
        typed.update(function.typed_locals)
        if owner is not None:
            typed['self'] = owner
        typed = {name: types[ctype] for name, ctype in typed.items() if ctype in types}
        for variable, attribute, line in _attribute_uses(node, set(typed)):
            declared_class, methods = typed[variable]
            if not (attribute in declared_class.attributes or attribute in declared_class.methods
                    or attribute in methods):
                out.append(f'{where}, line {line}: {variable}.{attribute} is not a field of '
                           f'the cdef class {declared_class.name}')
    # what is hot is declared: every def and class, or it stays Python on purpose
    listed = set(declared.python)
    everything = set(functions) | set(classes) | {
        f'{class_name}.{method}' for class_name in declared.classes if class_name in classes
        for method in _defs(classes[class_name].body) if not method.startswith('__')}
    declared_names = set(declared.functions) | set(declared.classes) | {
        f'{c.name}.{m}' for c in declared.classes.values() for m in c.methods}
    for name_ in sorted(everything - declared_names - listed):
        out.append(f'{name_}: in the .py, neither declared in the .pxd nor listed in its '
                   '"# python:" comment')
    for name_ in sorted(listed - everything):
        out.append(f'{name_}: listed in "# python:", not in the .py')
    for name_ in sorted(listed & declared_names):
        out.append(f'{name_}: listed in "# python:" and declared')
    return out


def linked(core, name):
    """Return the kernels that ``name`` cimports, and those that they cimport, and so on."""
    found = []
    todo = list(kernel.cimported(core, name))
    while todo:                                     # (where base classes may be)
        other = todo.pop(0)
        if other not in found:
            found.append(other)
            todo += kernel.cimported(core, other)
    return found


def check_kernel(core, name):
    """Return the disagreements of kernel ``name`` in the folder ``core`` (kernel.py's)."""
    def texts(module):
        return (Path(core, module + '.pxd').read_text(encoding='utf-8'),
                Path(core, module + '.py').read_text(encoding='utf-8'))
    others = {other: texts(other) for other in linked(core, name)}
    return disagreements(name, *texts(name), others)

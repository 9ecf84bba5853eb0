"""The house's shape, as its imports draw it: no circle among the package's modules, and
no arrow back up (the physics knows nothing of the rest, and its rooms, laws, components,
assembly, numerics, each nothing of those after it; the recording nothing of the nodes
or the physics; the configuration nothing of the commands or the nodes)."""
import ast
from pathlib import Path

PACKAGE = Path(__file__).resolve().parent.parent / 'pneumatic_suspension'


def _module_name(path: Path) -> str:
    parts = path.relative_to(PACKAGE.parent).with_suffix('').parts
    return '.'.join(parts[:-1] if parts[-1] == '__init__' else parts)


def imports() -> dict:
    """``{module: {modules of the package it imports}}``, every import (at the top and in
    functions), resolved to modules of the package (a package's name to its __init__)."""
    modules = {_module_name(p): p for p in PACKAGE.rglob('*.py') if 'msg' not in p.parts}
    graph = {}
    for name, path in modules.items():
        package = name if path.name == '__init__.py' else name.rpartition('.')[0]
        found = set()
        for node in ast.walk(ast.parse(path.read_text())):
            if isinstance(node, ast.ImportFrom) and node.level:
                base = package.rsplit('.', node.level - 1)[0] if node.level > 1 else package
                target = f'{base}.{node.module}' if node.module else base
                candidates = [target] + [f'{target}.{a.name}' for a in node.names]
            elif isinstance(node, ast.ImportFrom) and node.module:
                candidates = [node.module] + [f'{node.module}.{a.name}' for a in node.names]
            elif isinstance(node, ast.Import):
                candidates = [a.name for a in node.names]
            else:
                continue
            found |= {c for c in candidates if c in modules and c != name}
        graph[name] = found
    return graph


def test_no_module_imports_itself_through_others():
    """Depth first through the imports: an import of a module still open is a circle
    (config.py and circuit_config.py imported each other before configuration/)."""
    graph = imports()
    state, cycles = {}, []

    def visit(node, stack):
        state[node] = 'open'
        for target in sorted(graph[node]):
            if state.get(target) == 'open':
                cycles.append(stack[stack.index(target):] + [target])
            elif target not in state:
                visit(target, stack + [target])
        state[node] = 'done'
    for node in sorted(graph):
        if node not in state:
            visit(node, [node])
    assert not cycles, cycles


def test_no_arrow_back_up():
    graph = imports()
    # Each room, and the rooms it may import (the package itself: its version, its name).
    base = ('physics.model', 'physics._jit')
    rules = {'physics': ('physics',), 'recording': ('recording', 'files'),
             'configuration': ('configuration', 'physics'),
             # physics/ in rooms, each on those before it only.
             'physics.laws': ('physics.laws', *base),
             'physics.components': ('physics.components', 'physics.laws', *base),
             'physics.assembly': ('physics.assembly', 'physics.components', 'physics.laws',
                                  *base),
             'physics.model': ('physics._jit',), 'physics._jit': ()}
    for module, targets in graph.items():
        for room, allowed in rules.items():
            if not module.startswith(f'pneumatic_suspension.{room}'):
                continue
            wrong = [t for t in targets if t not in ('pneumatic_suspension',
                                                     'pneumatic_suspension.physics') and not any(
                t == f'pneumatic_suspension.{a}' or t.startswith(f'pneumatic_suspension.{a}.')
                for a in allowed)]
            assert not wrong, f'{module} imports {wrong}'

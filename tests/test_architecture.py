"""The import architecture of the workbench, read from the source with ``ast`` (nothing imported).

Three rules (``tricycle_workbench/__init__.py`` documents the layers):

(a) layers: ``core`` imports none of ``plant``, ``design``, ``validation``; ``plant`` imports
    only ``core`` and itself; ``design`` only ``core``, ``plant`` and itself; ``validation``
    anything;
(b) no import cycle between files: the module-level graph, with the imports inside functions
    included, is acyclic;
(c) no import statement inside a function body in library modules (outside
    ``validation/cli/``, the command line, which defers its imports for start-up time), except
    the genuinely optional dependencies of :data:`FUNCTION_IMPORT_ALLOWED`.

The graph: one node per file (a package is its ``__init__.py``). ``import a.b`` is an edge to
``a.b``; ``from X import name`` an edge to ``X.name`` when that is a module of the workbench,
to ``X`` otherwise. Relative imports are resolved against the file's package. The implicit
import of a parent package (importing ``a.b.c`` runs ``a/__init__.py`` and ``a/b/__init__.py``
first) is not an edge: a package's ``__init__`` may re-export its submodules.
"""

import ast
from pathlib import Path

import pytest

REPO = Path(__file__).resolve().parents[1]
ROOT = "tricycle_workbench"
#: Folder of each package of the namespace (pyproject.toml's ``package-dir``).
FOLDERS = {
    ROOT: REPO / "tricycle_workbench",
    f"{ROOT}.plant": REPO / "plant",
    f"{ROOT}.design": REPO / "design",
    f"{ROOT}.validation": REPO / "validation",
}
#: Packages each layer may import, besides itself and the standard / third-party libraries.
LAYERS = {
    f"{ROOT}.core": (),
    f"{ROOT}.plant": (f"{ROOT}.core",),
    f"{ROOT}.design": (f"{ROOT}.core", f"{ROOT}.plant"),
    f"{ROOT}.validation": (f"{ROOT}.core", f"{ROOT}.plant", f"{ROOT}.design"),
}
#: Folder of the command line, whose handlers import lazily (start-up time of ``--help``).
CLI_PACKAGE = f"{ROOT}.validation.cli"
#: Imports allowed inside a function of a library module: (module, imported module) → reason.
FUNCTION_IMPORT_ALLOWED = {
    (f"{ROOT}.design.gains", f"{ROOT}.design.linear"): "python-control costs ~1 s to import; "
    "only GainTable.to_ss / to_tf need it, never loading or checking a table",
    (f"{ROOT}.notebook", "ipympl.backend_nbagg"): "ipympl is optional (notebook extra): "
    "interactive canvas only when installed",
    (f"{ROOT}.notebook", "IPython.display"): "IPython exists only inside a notebook kernel",
    (f"{ROOT}.notebook", "IPython"): "IPython exists only inside a notebook kernel",
    (f"{ROOT}.validation.campaign", "dask.distributed"): "dask is optional (cluster extra): "
    "only for the campaign's --cluster option",
    (f"{ROOT}.design.margins", "control"): "python-control costs ~1 s to import and only the "
    "optional --margins python-control engine needs it in check",
}


def _module_files():
    """``{module name: path}`` of every file of the namespace (``__main__`` included)."""
    out = {}
    for package, folder in FOLDERS.items():
        for path in sorted(folder.rglob("*.py")):
            parts = list(path.relative_to(folder).with_suffix("").parts)
            if parts[-1] == "__init__":
                parts = parts[:-1]
            out[".".join([package, *parts])] = path
    return out


MODULES = _module_files()
TREES = {
    name: ast.parse(path.read_text(encoding="utf-8"), str(path)) for name, path in MODULES.items()
}


def _is_package(name):
    return MODULES[name].name == "__init__.py"


def _imports(name, tree):
    """Every import of a module: ``(target module, lineno, inside a function, imported)``.

    ``target`` is the workbench module the statement reaches (None for an outside library),
    ``imported`` the dotted name (the target, or the outside module as written; for the
    allow-list).
    """
    found = []

    def visit(node, in_function):
        for child in ast.iter_child_nodes(node):
            inner = in_function or isinstance(child, (ast.FunctionDef, ast.AsyncFunctionDef))
            if isinstance(child, ast.Import):
                for alias in child.names:
                    found.append((_resolve(alias.name), child.lineno, in_function, alias.name))
            elif isinstance(child, ast.ImportFrom):
                base = child.module or ""
                if child.level:
                    package = name if _is_package(name) else name.rpartition(".")[0]
                    for _ in range(child.level - 1):
                        package = package.rpartition(".")[0]
                    base = f"{package}.{base}" if base else package
                for alias in child.names:
                    sub = f"{base}.{alias.name}"
                    target = sub if sub in MODULES else _resolve(base)
                    found.append((target, child.lineno, in_function, target or base))
            visit(child, inner)

    visit(tree, False)
    return found


def _resolve(dotted):
    """The workbench module ``dotted`` names (its longest prefix that is one), or None."""
    parts = dotted.split(".")
    for k in range(len(parts), 0, -1):
        candidate = ".".join(parts[:k])
        if candidate in MODULES:
            return candidate
    return None


IMPORTS = {name: _imports(name, tree) for name, tree in TREES.items()}


def _layer(module):
    """The layer (key of :data:`LAYERS`) a module belongs to, or None (root modules)."""
    for layer in sorted(LAYERS, key=len, reverse=True):
        if module == layer or module.startswith(layer + "."):
            return layer
    return None


def layer_violations(imports=IMPORTS):
    """``module:line -> target`` for every import that points up or sideways."""
    bad = []
    for name, found in imports.items():
        layer = _layer(name)
        if layer is None:
            continue
        for target, line, _, _ in found:
            if target is None:
                continue
            other = _layer(target)
            if other is None:
                bad.append(f"{name}:{line} -> {target} (outside every layer)")
            elif other != layer and other not in LAYERS[layer]:
                bad.append(f"{name}:{line} -> {target}")
    return bad


def import_graph(imports=IMPORTS):
    """``{module: set of workbench modules it imports}`` (self-imports dropped)."""
    return {
        name: {t for t, _, _, _ in found if t is not None and t != name}
        for name, found in imports.items()
    }


def find_cycles(graph):
    """Every strongly connected component of more than one module, each as a cycle's list.

    Tarjan's algorithm (iterative); each component is reported as one cycle through it,
    found by a walk inside the component, closed by its first module.
    """
    index, low, on_stack, stack, comps = {}, {}, set(), [], []
    counter = 0
    for start in sorted(graph):
        if start in index:
            continue
        work = [(start, iter(sorted(graph[start])))]
        index[start] = low[start] = counter
        counter += 1
        stack.append(start)
        on_stack.add(start)
        while work:
            node, children = work[-1]
            child = next(children, None)
            if child is not None:
                if child not in index:
                    index[child] = low[child] = counter
                    counter += 1
                    stack.append(child)
                    on_stack.add(child)
                    work.append((child, iter(sorted(graph.get(child, ())))))
                elif child in on_stack:
                    low[node] = min(low[node], index[child])
                continue
            work.pop()
            if work:
                parent = work[-1][0]
                low[parent] = min(low[parent], low[node])
            if low[node] == index[node]:
                comp = []
                while True:
                    m = stack.pop()
                    on_stack.discard(m)
                    comp.append(m)
                    if m == node:
                        break
                if len(comp) > 1:
                    comps.append(set(comp))
    return [_cycle_in(graph, comp) for comp in comps]


def _cycle_in(graph, comp):
    """One cycle through the first module of a strongly connected component (BFS)."""
    first = min(comp)
    parent = {first: None}
    queue = [first]
    while queue:
        node = queue.pop(0)
        for child in sorted(graph[node] & comp):
            if child == first:
                path = [node]
                while parent[path[-1]] is not None:
                    path.append(parent[path[-1]])
                return [*reversed(path), first]
            if child not in parent:
                parent[child] = node
                queue.append(child)
    raise AssertionError(f"no cycle in component {sorted(comp)}")


def function_imports(imports=IMPORTS):
    """``module:line imported`` of every import inside a function of a library module."""
    bad = []
    for name, found in imports.items():
        if name == CLI_PACKAGE or name.startswith(CLI_PACKAGE + "."):
            continue
        for _, line, in_function, imported in found:
            text = f"{name}:{line} {imported}"
            if in_function and (name, imported) not in FUNCTION_IMPORT_ALLOWED and text not in bad:
                bad.append(text)
    return bad


def test_every_module_parsed():
    # the walk found the four folders (a wrong REPO path would make every rule pass)
    for package in (*FOLDERS, *LAYERS):
        assert package in MODULES
    assert len(MODULES) > 50


def test_layers():
    bad = layer_violations()
    assert bad == [], "imports against the layer rule:\n" + "\n".join(bad)


def test_no_cycle_between_files():
    cycles = find_cycles(import_graph())
    text = "\n".join(" -> ".join(c) for c in cycles)
    assert cycles == [], f"import cycles:\n{text}"


def test_no_import_inside_functions():
    bad = function_imports()
    assert bad == [], "imports inside functions (move to the top, or allow-list):\n" + "\n".join(
        bad
    )


def test_allow_list_is_used():
    # an allow-list entry nobody needs any more hides nothing but must go
    used = {(n, imp) for n, found in IMPORTS.items() for _, _, f, imp in found if f}
    assert set(FUNCTION_IMPORT_ALLOWED) <= used, set(FUNCTION_IMPORT_ALLOWED) - used


# --- the checks can fail: synthetic graphs and sources --------------------------------------


def _fake(name, source):
    return {name: _imports(name, ast.parse(source))}


@pytest.mark.parametrize(
    ("name", "source"),
    [
        (f"{ROOT}.plant.vehicle", f"from {ROOT}.validation import metrics\n"),
        (f"{ROOT}.plant.vehicle", f"import {ROOT}.design.gains\n"),
        (f"{ROOT}.core.angles", f"from {ROOT}.plant.robot import Robot\n"),
        (f"{ROOT}.design.gains", f"def f():\n    from {ROOT}.validation import metrics\n"),
    ],
)
def test_layer_rule_catches_upward_imports(name, source):
    assert len(layer_violations(_fake(name, source))) == 1


def test_cycle_detection_reports_the_modules():
    graph = {"a": {"b"}, "b": {"c"}, "c": {"a", "d"}, "d": set(), "e": {"e"} - {"e"}}
    assert find_cycles(graph) == [["a", "b", "c", "a"]]
    assert find_cycles({"a": {"b"}, "b": set()}) == []


def test_function_import_detected():
    name = f"{ROOT}.plant.vehicle"
    src = "import math\n\nclass A:\n    def f(self):\n        import scipy.optimize\n"
    assert function_imports(_fake(name, src)) == [f"{name}:5 scipy.optimize"]
    assert function_imports(_fake(f"{CLI_PACKAGE}.check", src)) == []

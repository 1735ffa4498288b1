"""The package's structure, checked on the source alone (no import, no JAX): no import circle
among the modules of rotorjax/, and no module over `MAX_LINES` lines without its reason."""

import ast
import pathlib

ROOT = pathlib.Path(__file__).resolve().parents[1] / "rotorjax"
#: a module longer than this states why at its top
MAX_LINES = 600
#: the line of the module docstring that says why
REASON = "Over 600 lines because"


def module_name(path: pathlib.Path) -> str:
    parts = path.relative_to(ROOT.parent).with_suffix("").parts
    return ".".join(parts[:-1] if parts[-1] == "__init__" else parts)


def modules() -> dict:
    """{dotted name: path} of every module of rotorjax/ (a package is its __init__)."""
    return {module_name(p): p for p in sorted(ROOT.rglob("*.py"))}


def _imports(tree, deferred: bool):
    """The import statements of a module: those that run when it is imported (at its top, in
    `if`, `try`, `with` blocks and class bodies), and with `deferred` also those inside
    functions; never those under `if TYPE_CHECKING:` (which never runs)."""
    todo = [tree]
    while todo:
        node = todo.pop()
        if isinstance(node, (ast.Import, ast.ImportFrom)):
            yield node
            continue
        if isinstance(node, (ast.FunctionDef, ast.AsyncFunctionDef, ast.Lambda)) and not deferred:
            continue
        if isinstance(node, ast.If) and "TYPE_CHECKING" in ast.unparse(node.test):
            todo.extend(node.orelse)
            continue
        todo.extend(ast.iter_child_nodes(node))


def import_graph(*, deferred: bool = False) -> dict:
    """{module: set of modules of rotorjax it imports}.

    Module-level imports only by default: the statements that run when the module is imported
    (`if TYPE_CHECKING:` blocks left out); these are the circles that break an import (a
    module reads a name of one that is still loading). An import inside a function runs when
    the function is called, after every module has loaded, and is the usual way to defer a
    dependency: `deferred=True` counts those too (`test_deferred_circles_are_known`).
    Relative and absolute imports count alike. An edge goes to the module named, not to the
    packages above it (importing a.b.c runs a and a.b first, but they are already loading or
    loaded when a module below them runs); `from P import x` is an edge to P.x when x is a
    module, else to P."""
    mods = modules()
    graph = {name: set() for name in mods}
    for name, path in mods.items():
        package = name if path.name == "__init__.py" else name.rpartition(".")[0]
        for node in _imports(ast.parse(path.read_text(encoding="utf-8")), deferred):
            if isinstance(node, ast.Import):
                targets = [a.name for a in node.names]
            else:
                if node.level:
                    base = package.split(".")
                    base = base[: len(base) - (node.level - 1)]
                    target = ".".join(base + ([node.module] if node.module else []))
                else:
                    target = node.module
                targets = [f"{target}.{a.name}" if f"{target}.{a.name}" in mods else target for a in node.names]
            graph[name] |= {t for t in targets if t in mods and t != name}
    return graph


def circles(graph: dict) -> list:
    """The strongly connected components of more than one module (Tarjan), each sorted."""
    index, low, stack, on, out = {}, {}, [], set(), []

    def visit(v):
        index[v] = low[v] = len(index)
        stack.append(v)
        on.add(v)
        for w in sorted(graph[v]):
            if w not in index:
                visit(w)
                low[v] = min(low[v], low[w])
            elif w in on:
                low[v] = min(low[v], index[w])
        if low[v] == index[v]:
            comp = []
            while True:
                w = stack.pop()
                on.discard(w)
                comp.append(w)
                if w == v:
                    break
            if len(comp) > 1:
                out.append(sorted(comp))

    for v in sorted(graph):
        if v not in index:
            visit(v)
    return out


def cycle_in(graph: dict, comp: list) -> list:
    """One import cycle through the first module of a component: [a, b, ..., a]."""
    inside = set(comp)
    start = comp[0]
    paths = {start: [start]}
    todo = [start]
    while todo:
        v = todo.pop(0)
        for w in sorted(graph[v] & inside):
            if w == start:
                return paths[v] + [start]
            if w not in paths:
                paths[w] = paths[v] + [w]
                todo.append(w)
    return comp  # pragma: no cover - a component always has a cycle


def test_the_graph_sees_imports():
    """The graph is not empty by mistake: edges the package is known to have are there."""
    g = import_graph()
    assert "rotorjax.identify.kinds" in g["rotorjax.identify"]
    assert "rotorjax.identify.kinds.spectral" in g["rotorjax.identify.kinds"]
    assert "rotorjax.identify._tables" in g["rotorjax.identify.kinds.natural_frequency"]


def test_circles_are_found():
    """The check itself: a two-module circle and a three-module one are reported as such."""
    g = {"a": {"b"}, "b": {"a"}, "c": {"d"}, "d": {"e"}, "e": {"c"}, "f": {"a"}}
    assert circles(g) == [["a", "b"], ["c", "d", "e"]]
    assert cycle_in(g, ["c", "d", "e"]) == ["c", "d", "e", "c"]


def test_no_import_circle():
    """No two modules of rotorjax/ import each other, directly or through others, at module
    level (`import_graph`): each circle is named as a cycle of imports."""
    g = import_graph()
    found = [" -> ".join(cycle_in(g, c)) for c in circles(g)]
    assert not found, "import circles: " + "; ".join(found)


#: the circles that deferred (in-function) imports close, each with its reason; a new one fails
#: `test_deferred_circles_are_known` (rotorjax.identify._measurements and kinds/__init__ were
#: one, before the spectral kinds became modules of kinds/)
DEFERRED_CIRCLES = {
    frozenset({"rotorjax.examples", "rotorjax.model", "rotorjax.model._build"}): (
        "load_model resolves an example's name (EXAMPLES), and an example loads through load_model"
    ),
}


def test_deferred_circles_are_known():
    """Imports inside functions close no circle but those of `DEFERRED_CIRCLES` (each with
    its reason): deferring an import hides a circle from the import system, not from the
    design."""
    g = import_graph(deferred=True)
    found = {frozenset(c): " -> ".join(cycle_in(g, c)) for c in circles(g)}
    new = [cycle for comp, cycle in found.items() if comp not in DEFERRED_CIRCLES]
    assert not new, "import circles through imports inside functions: " + "; ".join(new)
    gone = [sorted(c) for c in DEFERRED_CIRCLES if c not in found]
    assert not gone, f"no longer circles (remove them from DEFERRED_CIRCLES): {gone}"


def test_long_modules_say_why():
    """A module over `MAX_LINES` lines has a line in its docstring that starts with `REASON`
    ("Over 600 lines because ..."): a long module is a decision, not an accident."""
    bad = []
    for path in modules().values():
        text = path.read_text(encoding="utf-8")
        n = len(text.splitlines())
        if n <= MAX_LINES:
            continue
        doc = ast.get_docstring(ast.parse(text)) or ""
        if not any(line.strip().startswith(REASON) for line in doc.splitlines()):
            bad.append(f"{path.relative_to(ROOT.parent)} ({n} lines)")
    assert not bad, f"over {MAX_LINES} lines without a line '{REASON} ...' in the module docstring: " + ", ".join(bad)

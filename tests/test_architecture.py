"""The architecture, checked from the source: layers, no import circles, short functions, small files.

Every ``import`` in ``src/binpick`` (at module level and inside functions alike: a lazy import is
still a dependency) is read with :mod:`ast`.  The layer map here is the one in
``binpick/__init__.py``'s docstring; a new module must be placed in it.
"""

from __future__ import annotations

import ast
from pathlib import Path

SOURCE = Path(__file__).resolve().parents[1] / "src"

CORE = {
    "binpick", "binpick.auth", "binpick.bags", "binpick.camera", "binpick.cell", "binpick.config", "binpick.errors",
    "binpick.jit", "binpick.frame", "binpick.geometry", "binpick.gripper", "binpick.handeye", "binpick.info",
    "binpick.lateral",
    "binpick.lazy_exports", "binpick.ortho", "binpick.stats", "binpick.synthetic", "binpick.view", "binpick.window",
    "binpick.workspace",
}  # fmt: skip
"""The core (NumPy, numba, OpenCV): top-level modules and packages, each with its sub-modules."""

LAYERS = {
    "core": {"core"},
    "pretrained": {"core"},
    "model": {"core", "pretrained"},
    "sim": {"core"},
    "bullet": {"core"},
    "planner": {"core", "model"},
    "data": {"core"},
    "drivers": {"core", "planner"},
    "learn": {"core", "model", "planner", "data", "pretrained"},
    "eval": {"core", "model", "sim", "planner", "data", "learn", "pretrained", "drivers"},
    "serve": {"core", "model", "planner", "pretrained"},
    "cli": {"core", "pretrained", "model", "sim", "planner", "data", "learn", "eval", "serve", "drivers"},
}
"""What each layer may import besides itself."""


def _layer(module: str) -> str:
    top = ".".join(module.split(".")[:2])
    if top in CORE:
        return "core"
    if top == "binpick.__main__":
        return "cli"
    layer = module.split(".")[1]
    assert layer in LAYERS, f"{module} is in no layer: add it to tests/test_architecture.py and the package map"
    return layer


def _modules() -> dict[str, tuple[Path, bool]]:
    found = {}
    for path in sorted((SOURCE / "binpick").rglob("*.py")):
        parts = list(path.relative_to(SOURCE).with_suffix("").parts)
        package = parts[-1] == "__init__"
        found[".".join(parts[:-1] if package else parts)] = (path, package)
    return found


def _imported_names(module: str, path: Path, package: bool) -> list[tuple[str, int]]:
    """(dotted name, line) of everything ``module`` imports, relative imports resolved."""
    here = module if package else module.rpartition(".")[0]
    names = []
    for node in ast.walk(ast.parse(path.read_text())):
        if isinstance(node, ast.Import):
            names += [(alias.name, node.lineno) for alias in node.names]
        elif isinstance(node, ast.ImportFrom):
            base = node.module or ""
            if node.level:
                parts = here.split(".")
                base = ".".join(parts[: len(parts) - node.level + 1] + ([node.module] if node.module else []))
            names += [(base, node.lineno)] + [(f"{base}.{alias.name}", node.lineno) for alias in node.names]
    return names


def _graph() -> dict[str, dict[str, int]]:
    """Module -> {binpick module it imports: the line}."""
    modules = _modules()
    graph = {}
    for module, (path, package) in modules.items():
        edges = {}
        for name, line in _imported_names(module, path, package):
            parts = name.split(".")
            while parts and ".".join(parts) not in modules:
                parts.pop()
            target = ".".join(parts)
            if parts and target != module and not module.startswith(target + "."):
                edges.setdefault(target, line)
        graph[module] = edges
    return graph


def test_every_layer_imports_only_the_layers_below_it():
    wrong = [
        f"{module}:{line} imports {target} ({_layer(module)} -> {_layer(target)})"
        for module, edges in _graph().items()
        for target, line in edges.items()
        if _layer(target) != _layer(module) and _layer(target) not in LAYERS[_layer(module)]
    ]
    assert not wrong, "\n".join(wrong)


def test_learn_never_imports_the_simulator_and_serve_never_imports_eval():
    graph = _graph()
    for source, forbidden in (("binpick.learn", "binpick.sim"), ("binpick.serve", "binpick.eval")):
        found = [f"{m} -> {t}" for m, e in graph.items() if m.startswith(source) for t in e if t.startswith(forbidden)]
        assert not found, found


def test_nothing_in_the_package_imports_experiments_or_benchmarks():
    found = [
        f"{module}:{line} {name}"
        for module, (path, package) in _modules().items()
        for name, line in _imported_names(module, path, package)
        if name.split(".")[0] in ("experiments", "benchmarks", "tests")
    ]
    assert not found, found


def _circles(graph: dict[str, dict[str, int]]) -> list[list[str]]:
    """The strongly connected components with more than one module (Tarjan)."""
    index, low, stack, on_stack, circles = {}, {}, [], set(), []

    def visit(node: str) -> None:
        index[node] = low[node] = len(index)
        stack.append(node)
        on_stack.add(node)
        for target in graph.get(node, {}):
            if target not in index:
                visit(target)
                low[node] = min(low[node], low[target])
            elif target in on_stack:
                low[node] = min(low[node], index[target])
        if low[node] == index[node]:
            component = []
            while True:
                member = stack.pop()
                on_stack.discard(member)
                component.append(member)
                if member == node:
                    break
            if len(component) > 1:
                circles.append(sorted(component))

    for node in sorted(graph):
        if node not in index:
            visit(node)
    return circles


def test_no_import_circles():
    assert _circles(_graph()) == []
    assert _circles({"a": {"b": 1}, "b": {"c": 1}, "c": {"a": 1}, "d": {"a": 1}}) == [["a", "b", "c"]]  # it finds one


MAX_FUNCTION_LINES = 60
MAX_FILE_LINES = 450


def test_functions_are_short_and_files_small():
    long_functions, large_files = [], []
    for path, _ in _modules().values():
        text = path.read_text()
        if text.count("\n") > MAX_FILE_LINES:
            large_files.append(f"{path.relative_to(SOURCE)}: {text.count(chr(10))} lines")
        for node in ast.walk(ast.parse(text)):
            if isinstance(node, (ast.FunctionDef, ast.AsyncFunctionDef)):
                length = node.end_lineno - node.lineno + 1
                if length > MAX_FUNCTION_LINES:
                    long_functions.append(f"{path.relative_to(SOURCE)}:{node.lineno} {node.name}: {length} lines")
    assert not large_files, large_files
    assert not long_functions, long_functions

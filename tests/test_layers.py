"""The import graph of src/evobt: no cycles, and each module imports only from its own layer or lower ones.

Every ``import`` and ``from ... import`` counts, at module level or inside a function,
and so does ``importlib.import_module`` with a literal name; imports by computed names
(plug-in tables, the command list of the CLI) cannot be seen here.
"""

from __future__ import annotations

import ast
from collections.abc import Iterator
from pathlib import Path

import pytest

SOURCE = Path(__file__).resolve().parents[1] / "src"

# Lowest first. A layer is a top-level part of evobt: a sub-package, a module, or the
# package itself ("evobt": its __init__, which holds the version and the public API).
LAYERS: tuple[tuple[str, ...], ...] = (
    ("errors", "rng", "stats", "version"),
    ("genome",),
    ("engine",),
    ("tasks",),
    ("plan",),
    ("gp",),
    ("fast",),
    ("evaluate",),
    ("export",),
    ("interop",),
    ("sims",),
    ("evobt",),
    ("learn",),
    ("fitting",),
    ("experiments",),
    ("view",),
    ("bench",),
    ("cli", "__main__"),
)
RANK = {part: rank for rank, parts in enumerate(LAYERS) for part in parts}


def module_name(path: Path) -> str:
    parts = path.relative_to(SOURCE).with_suffix("").parts
    return ".".join(parts[:-1] if parts[-1] == "__init__" else parts)


def modules() -> dict[str, Path]:
    """Every module of evobt; compiled extensions are named by their ``.c`` source."""
    found = {module_name(path): path for path in (SOURCE / "evobt").rglob("*.py")}
    found.update({module_name(path): path for path in (SOURCE / "evobt").rglob("*.c")})
    return found


def _imported_names(tree: ast.AST, package: str, known: dict[str, Path]) -> Iterator[str]:
    for node in ast.walk(tree):
        if isinstance(node, ast.Import):
            yield from (alias.name for alias in node.names)
        elif isinstance(node, ast.ImportFrom):
            base = node.module or ""
            if node.level:
                anchor = package.split(".")[: len(package.split(".")) - node.level + 1]
                base = ".".join([*anchor, base] if base else anchor)
            for alias in node.names:
                submodule = f"{base}.{alias.name}"
                yield submodule if submodule in known else base
        elif (
            isinstance(node, ast.Call)
            and isinstance(node.func, ast.Attribute)
            and node.func.attr == "import_module"
            and node.args
            and isinstance(node.args[0], ast.Constant)
            and isinstance(node.args[0].value, str)
        ):
            yield node.args[0].value


def import_graph() -> dict[str, set[str]]:
    """Module -> the evobt modules it imports (a name resolves to its longest module prefix)."""
    known = modules()
    graph: dict[str, set[str]] = {}
    for name, path in known.items():
        graph[name] = set()
        if path.suffix != ".py":
            continue
        package = name if path.name == "__init__.py" else name.rpartition(".")[0]
        for imported in _imported_names(ast.parse(path.read_text(encoding="utf-8")), package, known):
            target = imported
            while target and target not in known:
                target = target.rpartition(".")[0]
            if target.split(".")[0] == "evobt" and target != name:
                graph[name].add(target)
    return graph


def layer_of(module: str) -> str:
    parts = module.split(".")
    return parts[1] if len(parts) > 1 else parts[0]


def find_cycle(graph: dict[str, set[str]]) -> list[str] | None:
    """One import cycle as a list of modules (the first repeated at the end), or None."""
    finished: set[str] = set()
    path: list[str] = []

    def visit(module: str) -> list[str] | None:
        if module in path:
            return [*path[path.index(module):], module]
        if module in finished:
            return None
        path.append(module)
        for target in sorted(graph[module]):
            cycle = visit(target)
            if cycle is not None:
                return cycle
        path.pop()
        finished.add(module)
        return None

    for module in sorted(graph):
        cycle = visit(module)
        if cycle is not None:
            return cycle
    return None


@pytest.fixture(scope="module")
def graph() -> dict[str, set[str]]:
    return import_graph()


def test_the_graph_sees_imports_inside_functions_and_of_compiled_modules(graph: dict[str, set[str]]) -> None:
    assert "evobt.fast._variation" in graph["evobt.fast.variation"]
    assert "evobt.sims.mujoco.transfer" in graph["evobt.cli.transfer"]  # imported inside a function
    assert "evobt.tasks.check" in graph["evobt.tasks.registry"]  # the same
    assert find_cycle({"a": {"b"}, "b": {"c"}, "c": {"a"}}) == ["a", "b", "c", "a"]
    assert find_cycle({"a": {"b", "c"}, "b": {"c"}, "c": set()}) is None


def test_there_is_no_import_cycle(graph: dict[str, set[str]]) -> None:
    cycle = find_cycle(graph)
    assert cycle is None, "import cycle: " + " -> ".join(cycle or [])


def test_every_part_of_evobt_has_a_layer(graph: dict[str, set[str]]) -> None:
    assert {layer_of(module) for module in graph} <= set(RANK)


def test_imports_go_to_the_same_layer_or_below(graph: dict[str, set[str]]) -> None:
    upward = [
        f"{module} -> {target}"
        for module in sorted(graph)
        for target in sorted(graph[module])
        if RANK[layer_of(target)] > RANK[layer_of(module)]
    ]
    assert not upward, "imports from a higher layer: " + "; ".join(upward)

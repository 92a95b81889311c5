"""The tree as a Python module that builds it with py_trees 2.x.

The module defines ``create_root(leaf)``: ``leaf(token)`` makes the py_trees behaviour
of each leaf token, so the same tree runs on any robot's behaviours.
``evobt.interop.pytrees_engine.leaf_factory(world)`` gives the ones bound to evobt's
simulator. Composites are ``Sequence`` and ``Selector`` with ``memory=False``. Nodes are
built bottom-up, one assignment per line, so a tree of any depth stays valid Python.
"""

from __future__ import annotations

from collections.abc import Sequence

from evobt.genome.spans import fold_tree
from evobt.genome.tokens import SEQUENCE


def to_pytrees_source(tree: Sequence[str]) -> str:
    """Python source of a module whose ``create_root(leaf)`` builds the tree."""
    body: list[str] = []
    names = iter(f"n{count}" for count in range(len(tree)))

    def leaf_line(token: str) -> str:
        name = next(names)
        body.append(f"    {name} = leaf({token!r})")
        return name

    def control_line(kind: str, children: list[str]) -> str:
        name = next(names)
        composite = "Sequence" if kind == SEQUENCE else "Selector"
        label = "Sequence" if kind == SEQUENCE else "Fallback"
        body.append(f'    {name} = {composite}("{label}", memory=False, children=[{", ".join(children)}])')
        return name

    root = fold_tree(tree, leaf_line, control_line)
    header = [
        '"""A py_trees 2.x tree exported by evobt; TOKENS is the same tree in evobt\'s token form."""',
        "",
        "from py_trees.composites import Selector, Sequence",
        "",
        f"TOKENS = {tuple(tree)!r}",
        "",
        "",
        "def create_root(leaf):",
        '    """The tree\'s root; ``leaf(token)`` returns the py_trees behaviour of a leaf token."""',
    ]
    return "\n".join(header + body + [f"    return {root}", ""])

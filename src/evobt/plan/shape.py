"""The planner's working tree: nodes that remember why they are there.

The planner grows a tree by replacing leaves, so it keeps a tree of objects rather than
tokens: a :class:`Step` (a leaf) remembers the rule its action is there for, or the rule
whose needs its condition checks, and whether its action already got the actions that
bring its unchecked needs about. :func:`normalize` keeps the tree within the GP's
structural rules as it grows; :func:`to_tokens` writes it out.
"""

from __future__ import annotations

from collections.abc import Iterator
from dataclasses import dataclass, field

from evobt.genome.tokens import SEQUENCE, UP, Tree
from evobt.tasks.planning import ActionRule


@dataclass(eq=False)
class Step:
    """A leaf. ``rule``: the rule an action is there for; ``wanted_by``: the rule whose
    needs a condition checks; ``prepared``: the action's unchecked needs were seen to;
    ``added``: the repair that put it in (0: planned)."""

    token: str
    rule: ActionRule | None = None
    wanted_by: ActionRule | None = None
    prepared: bool = False
    added: int = 0


@dataclass(eq=False)
class Control:
    """A Sequence (``s(``) or Fallback (``f(``) of children, in tick order; ``added``: the
    repair that put it in (0: planned)."""

    kind: str
    children: list[Node] = field(default_factory=list)
    added: int = 0


Node = Step | Control


def normalize(node: Node, is_condition: set[str]) -> Node:
    """The same behaviour within the structural rules: a child of the same kind is merged
    into its parent, a control node of one child is that child, and of two identical
    conditions side by side one goes."""
    if isinstance(node, Step):
        return node
    children: list[Node] = []
    for child in (normalize(child, is_condition) for child in node.children):
        parts = child.children if isinstance(child, Control) and child.kind == node.kind else [child]
        for part in parts:
            previous = children[-1] if children else None
            if (isinstance(part, Step) and isinstance(previous, Step) and part.token == previous.token
                    and part.token in is_condition):
                continue
            children.append(part)
    if len(children) == 1:
        return children[0]
    node.children = children
    return node


def leaves(node: Node) -> Iterator[Step]:
    """The leaves in token order."""
    if isinstance(node, Step):
        yield node
        return
    for child in node.children:
        yield from leaves(child)


def to_tokens(node: Node) -> Tree:
    if isinstance(node, Step):
        return (node.token,)
    inner: list[str] = [node.kind]
    for child in node.children:
        inner.extend(to_tokens(child))
    inner.append(UP)
    return tuple(inner)


def parent_of(root: Node, target: Node) -> Control | None:
    """The control node holding ``target``, or None for the root."""
    if isinstance(root, Step):
        return None
    for child in root.children:
        if child is target:
            return root
        found = parent_of(child, target)
        if found is not None:
            return found
    return None


def replace(root: Node, old: Node, new: Node) -> Node:
    """``root`` with ``old`` replaced by ``new`` (the new root when ``old`` was the root)."""
    if root is old:
        return new
    parent = parent_of(root, old)
    assert parent is not None, "replace() is only asked for nodes of the tree"
    parent.children[parent.children.index(old)] = new
    return root


def last_child_conditions(node: Node, is_condition: set[str]) -> Iterator[Step]:
    """Conditions that are the last child of a control node (the rules forbid them)."""
    if isinstance(node, Step):
        return
    last = node.children[-1]
    if isinstance(last, Step) and last.token in is_condition:
        yield last
    for child in node.children:
        yield from last_child_conditions(child, is_condition)


def sequence(children: list[Node]) -> Control:
    return Control(SEQUENCE, children)


def clone(node: Node) -> Node:
    """A copy of the tree: new nodes, the same rules."""
    if isinstance(node, Step):
        return Step(node.token, node.rule, node.wanted_by, node.prepared, node.added)
    return Control(node.kind, [clone(child) for child in node.children], node.added)


def mark(node: Node, added: int) -> Node:
    """``node`` and everything in it marked as put in by repair ``added``."""
    node.added = added
    if isinstance(node, Control):
        for child in node.children:
            mark(child, added)
    return node


def without(root: Node, added: int) -> Node:
    """``root`` without what repair ``added`` put in (a new root, when that leaves one)."""
    tree = clone(root)
    assert isinstance(tree, Control), "repairs are put into control nodes"

    def prune(node: Control) -> None:
        node.children = [child for child in node.children if child.added != added]
        for child in node.children:
            if isinstance(child, Control):
                prune(child)
        node.children = [child for child in node.children if isinstance(child, Step) or child.children]

    prune(tree)
    return tree


Path = tuple[int, ...]
"""A node's place: the child index at each level from the root."""


def path_to(root: Node, target: Node) -> Path | None:
    """Where ``target`` is in ``root``, or None."""
    if root is target:
        return ()
    if isinstance(root, Control):
        for index, child in enumerate(root.children):
            found = path_to(child, target)
            if found is not None:
                return (index, *found)
    return None


def node_at(root: Node, path: Path) -> Node:
    node = root
    for index in path:
        assert isinstance(node, Control), "a path goes through control nodes"
        node = node.children[index]
    return node


def insert_before(root: Node, path: Path, new: Node) -> Node:
    """``root`` with ``new`` run right before the node at ``path``: a sibling before it in a
    Sequence, else the node becomes ``s( new node )``."""
    target = node_at(root, path)
    parent = node_at(root, path[:-1]) if path else None
    if isinstance(parent, Control) and parent.kind == SEQUENCE:
        parent.children.insert(path[-1], new)
        return root
    return replace(root, target, sequence([new, target]))

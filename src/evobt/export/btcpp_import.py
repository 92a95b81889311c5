"""Reading BehaviorTree.CPP v4 XML back into tokens, refusing anything hostile.

The file may come from anyone, so it is parsed with ``defusedxml`` and no document type
declaration is accepted at all (that rules out entity expansion and external entities
before they can act). Size, element count and nesting depth are bounded while parsing,
so a huge or absurdly deep file stops early. Only what :mod:`evobt.export.btcpp` writes
is understood: ``ReactiveSequence``, ``ReactiveFallback`` and the vocabulary's leaves,
in compact form (``<HaveBlock/>``) or explicit form (``<Condition ID="HaveBlock"/>``).
Every problem is an :class:`EvobtError` with a one-line message.
"""

from __future__ import annotations

import difflib
import io
import xml.etree.ElementTree as ElementTree

import defusedxml.ElementTree as SafeElementTree
from defusedxml import DTDForbidden, EntitiesForbidden, ExternalReferenceForbidden, NotSupportedError

from evobt.errors import EvobtError
from evobt.export.btcpp import MAX_CONTROL_DEPTH, REACTIVE_FALLBACK, REACTIVE_SEQUENCE, NodeIds
from evobt.genome.forms import MAX_TREE_TOKENS
from evobt.genome.rules import check_well_formed
from evobt.genome.tokens import FALLBACK, SEQUENCE, UP, Tree, Vocabulary
from evobt.tasks.pickplace.behaviors import VOCABULARY

MAX_XML_BYTES = 16 * 1024 * 1024
MAX_ELEMENTS = MAX_TREE_TOKENS + 10_000
# root, BehaviorTree, the control nodes and a leaf.
MAX_ELEMENT_DEPTH = MAX_CONTROL_DEPTH + 3

_CONTROLS = {REACTIVE_SEQUENCE: SEQUENCE, REACTIVE_FALLBACK: FALLBACK}
_EXPLICIT_LEAVES = ("Action", "Condition")
_NON_REACTIVE = {"Sequence": REACTIVE_SEQUENCE, "Fallback": REACTIVE_FALLBACK, "SequenceWithMemory": REACTIVE_SEQUENCE}


def _parse(data: bytes) -> ElementTree.Element:
    """The document's root element, parsed safely and within the size limits."""
    if len(data) > MAX_XML_BYTES:
        raise EvobtError(f"the XML is larger than {MAX_XML_BYTES // 2**20} MiB")
    depth = elements = 0
    root: ElementTree.Element | None = None
    try:
        for event, element in SafeElementTree.iterparse(io.BytesIO(data), events=("start", "end"), forbid_dtd=True):
            if event == "end":
                depth -= 1
                continue
            depth += 1
            elements += 1
            if root is None:
                root = element
            if depth > MAX_ELEMENT_DEPTH:
                raise EvobtError(f"the XML nests elements deeper than {MAX_ELEMENT_DEPTH} levels")
            if elements > MAX_ELEMENTS:
                raise EvobtError(f"the XML has more than {MAX_ELEMENTS} elements")
    except EvobtError:
        raise
    except DTDForbidden:
        raise EvobtError(
            "the XML has a document type declaration (<!DOCTYPE>), which could expand entities or "
            "load external files; it is refused"
        ) from None
    except EntitiesForbidden:
        raise EvobtError("the XML declares entities; they are refused") from None
    except ExternalReferenceForbidden:
        raise EvobtError("the XML refers to an external resource; it is refused") from None
    except NotSupportedError as exc:
        raise EvobtError(f"the XML uses a feature that is refused: {exc}") from None
    except ElementTree.ParseError as exc:
        raise EvobtError(f"not well-formed XML: {exc}") from None
    except (ValueError, LookupError, RecursionError) as exc:
        raise EvobtError(f"unreadable XML: {exc}") from None
    if root is None:
        raise EvobtError("the XML has no root element")
    return root


def _local(tag: str) -> str:
    return tag.rsplit("}", 1)[-1]


def _select_tree(root: ElementTree.Element, tree_id: str | None) -> ElementTree.Element:
    if _local(root.tag) != "root":
        raise EvobtError(f"the root element is <{_local(root.tag)}>, not <root>")
    version = root.get("BTCPP_format")
    if version is not None and version.strip() != "4":
        raise EvobtError(f"BTCPP_format {version!r} is not read; evobt reads BehaviorTree.CPP format 4")
    trees = [child for child in root if _local(child.tag) == "BehaviorTree"]
    if not trees:
        raise EvobtError("the XML has no <BehaviorTree>")
    ids = [tree.get("ID") for tree in trees]
    if any(identifier is None for identifier in ids):
        raise EvobtError("a <BehaviorTree> has no ID attribute")
    wanted = tree_id or root.get("main_tree_to_execute")
    if wanted is None:
        if len(trees) > 1:
            raise EvobtError(f"the XML holds several trees ({', '.join(map(str, ids))}) and names no main tree")
        return trees[0]
    for tree, identifier in zip(trees, ids, strict=True):
        if identifier == wanted:
            return tree
    raise EvobtError(f"tree ID {wanted!r} is not in the XML (it has: {', '.join(map(str, ids))})")


def _node_elements(element: ElementTree.Element) -> list[ElementTree.Element]:
    return [child for child in element if isinstance(child.tag, str)]


def _leaf_token(element: ElementTree.Element, path: str, ids: NodeIds) -> str:
    tag = _local(element.tag)
    identifier = element.get("ID") if tag in _EXPLICIT_LEAVES else tag
    if identifier is None:
        raise EvobtError(f"<{tag}> at {path} has no ID attribute")
    token = ids.token_of.get(identifier)
    if token is None:
        if identifier in _NON_REACTIVE:
            raise EvobtError(
                f"node {identifier!r} at {path} is not reactive (it does not re-tick earlier children); "
                f"evobt trees use {_NON_REACTIVE[identifier]}"
            )
        near = difflib.get_close_matches(identifier, list(ids.token_of) + list(_CONTROLS), n=1)
        hint = f"; did you mean {near[0]!r}?" if near else ""
        raise EvobtError(f"unknown node ID {identifier!r} at {path}{hint}")
    if tag in _EXPLICIT_LEAVES and (tag == "Condition") != ids.is_condition_id(identifier):
        kind = "a condition" if ids.is_condition_id(identifier) else "an action"
        raise EvobtError(f"<{tag} ID={identifier!r}> at {path}: {identifier!r} is {kind}")
    if _node_elements(element):
        raise EvobtError(f"leaf {identifier!r} at {path} has child elements")
    return token


def _tokens(top: ElementTree.Element, ids: NodeIds) -> list[str]:
    """Prefix-order tokens of the element tree under ``top``, without recursion."""
    tokens: list[str] = []
    # Each entry: the element still to emit, or None for a pending ")".
    pending: list[tuple[ElementTree.Element | None, str]] = [(top, "/0")]
    while pending:
        element, path = pending.pop()
        if element is None:
            tokens.append(UP)
            continue
        tag = _local(element.tag)
        if tag in _CONTROLS:
            children = _node_elements(element)
            if not children:
                raise EvobtError(f"<{tag}> at {path} has no children")
            tokens.append(_CONTROLS[tag])
            pending.append((None, path))
            for index in range(len(children) - 1, -1, -1):
                pending.append((children[index], f"{path}/{index}"))
        else:
            tokens.append(_leaf_token(element, path, ids))
    return tokens


def from_btcpp_xml(
    data: bytes | str, vocabulary: Vocabulary = VOCABULARY, tree_id: str | None = None
) -> Tree:
    """The tokens of the tree ``tree_id`` (default: the main tree) in a BT.CPP v4 document.

    Node positions in messages are paths of child indices from the tree's top node,
    e.g. ``/0/1/2``.
    """
    raw = data.encode("utf-8") if isinstance(data, str) else data
    tree = _select_tree(_parse(raw), tree_id)
    nodes = _node_elements(tree)
    if len(nodes) != 1:
        raise EvobtError(f"<BehaviorTree ID={tree.get('ID')!r}> must hold exactly one node, not {len(nodes)}")
    tokens = tuple(_tokens(nodes[0], NodeIds.of(vocabulary)))
    check_well_formed(tokens, vocabulary)
    return tokens

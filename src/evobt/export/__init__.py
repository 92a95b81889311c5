"""Trees that leave evobt: BehaviorTree.CPP XML (both ways), py_trees code, DOT, SVG,
PNG and the terminal.

The names below are loaded from their modules on first use, so that a learning run,
which only draws ``tree.png``, does not import the XML readers and writers.
"""

from __future__ import annotations

import importlib

_MODULES = {
    "from_btcpp_xml": "btcpp_import",
    "render_terminal": "terminal",
    "to_btcpp_xml": "btcpp",
    "to_dot": "dot",
    "to_pytrees_source": "pytrees_source",
    "write_png": "picture",
    "write_svg": "picture",
}

__all__ = sorted(_MODULES)


def __getattr__(name: str) -> object:
    if name not in _MODULES:
        raise AttributeError(f"module {__name__!r} has no attribute {name!r}")
    return getattr(importlib.import_module(f"{__name__}.{_MODULES[name]}"), name)

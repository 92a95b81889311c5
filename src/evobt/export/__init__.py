"""Trees that leave evobt: BehaviorTree.CPP XML (both ways), py_trees code, DOT, SVG,
PNG and the terminal."""

from evobt.export.btcpp import to_btcpp_xml
from evobt.export.btcpp_import import from_btcpp_xml
from evobt.export.dot import to_dot
from evobt.export.picture import write_png, write_svg
from evobt.export.pytrees_source import to_pytrees_source
from evobt.export.terminal import render_terminal

__all__ = [
    "from_btcpp_xml",
    "render_terminal",
    "to_btcpp_xml",
    "to_dot",
    "to_pytrees_source",
    "write_png",
    "write_svg",
]

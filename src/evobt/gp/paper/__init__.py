"""The paper's GP (section III-A, Table I): the generation loop, variation, operators, selection.

The racing search (:mod:`evobt.gp.racing`) keeps this representation, these operators
and this selection, and adds its own parts around them.
"""

from evobt.gp.paper.loop import Evolution
from evobt.gp.paper.operators import Operators

__all__ = ["Evolution", "Operators"]

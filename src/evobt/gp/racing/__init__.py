"""evobt's own search: islands whose members race for episodes, newcomers and grafts, and a
final choice that selects, polishes and confirms the reported tree on unseen episodes."""

from evobt.gp.racing.search import RacingSearch

__all__ = ["RacingSearch"]

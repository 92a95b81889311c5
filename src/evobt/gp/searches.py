"""The searches by name: ``search`` in ``config.toml`` says which one made a run."""

from __future__ import annotations

from evobt.gp.cache import BatchScorer
from evobt.gp.config import LearnConfig
from evobt.gp.paper.loop import Evolution
from evobt.gp.racing.search import RacingSearch
from evobt.gp.search import Search

SEARCHES = {Evolution.name: Evolution, RacingSearch.name: RacingSearch}


def make_search(
    config: LearnConfig, conditions: tuple[str, ...], actions: tuple[str, ...], scorer: BatchScorer
) -> Search:
    """The search ``config.search`` names, over one pool of leaves and one batch scorer."""
    return SEARCHES[config.search](config, conditions, actions, scorer)

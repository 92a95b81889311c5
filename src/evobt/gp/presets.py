"""Presets: named starting points of a configuration.

Four are offered:

- ``default``: evobt's best search of this version (see ``CHANGELOG.md`` for what it is
  and how it changed). Today: the racing search, started from the planner's tree, which
  tries uncertain actions in turn and is repaired on sampled episodes of the run's level,
  its chosen tree polished with single edits and guarded branches, on at most 5 million
  episodes.
- ``racing``: the racing search from random trees, with neither planning nor polishing.
- ``paper``: the paper's GP (Table I).
- ``authors-code``: the paper's GP as the authors' script runs it (4 mutants per
  mutation parent; mutation 50 % add, 20 % delete, 30 % change).

The steps from ``racing`` to ``default`` are switches of the configuration
(``start_from_plan``, ``plan_alternatives``, ``plan_repair``, ``polish_edits``, ``polish_branches``, ...),
which ``evobt experiment search`` sets one by one.

Earlier versions named each step a preset. Those names stay, frozen, so that a
``config.toml`` that names one gives the run it gave (:data:`RECORDED_PRESETS`); they are
not offered for new runs. A preset never changes once a version has shipped it, except
``default``, whose run folders repeat from the values their ``config.toml`` records.
"""

from __future__ import annotations

from typing import Any

_RACING: dict[str, Any] = {
    "search": "racing", "generations": 8000, "episode_budget": 7_000_000, "migrate_every": 0,
    "race_start": 5, "race_step": 5, "race_max": 200, "restart_after": 150,
}
_PLAN_RACING = {**_RACING, "start_from_plan": True}
_PLAN_RACING_POLISH = {**_PLAN_RACING, "polish_edits": 20, "simplify": False}
_PLAN_RACING_POLISH_BRANCHES = {
    **_PLAN_RACING_POLISH, "polish_branches": True, "polish_quick_screen": 100, "polish_share": 0.6,
}
_PLAN_ALTERNATIVES_RACING_POLISH_BRANCHES = {
    **_PLAN_RACING_POLISH_BRANCHES, "plan_alternatives": True, "episode_budget": 5_000_000,
}

OFFERED_PRESETS: dict[str, dict[str, Any]] = {
    "default": {**_PLAN_ALTERNATIVES_RACING_POLISH_BRANCHES, "stop_patience": 1.0, "stop_min_generations": 1000,
                "tidy_episodes": 20_000, "plan_repair": True, "stepping_stones": 500_000,
                "stepping_stones_archives": 2},
    "racing": dict(_RACING),
    "paper": {"search": "paper-gp"},
    "authors-code": {"search": "paper-gp", "mutation_offspring": 4, "p_add": 0.5, "p_delete": 0.2, "p_change": 0.3},
}
RECORDED_PRESETS: dict[str, dict[str, Any]] = {
    "plan-racing": _PLAN_RACING,
    "plan-racing-polish": _PLAN_RACING_POLISH,
    "plan-racing-polish-branches": _PLAN_RACING_POLISH_BRANCHES,
    "plan-alternatives-racing-polish-branches": _PLAN_ALTERNATIVES_RACING_POLISH_BRANCHES,
}
"""Presets of evobt 0.1.0 that are steps of the default's design, kept for their run folders."""
PRESETS: dict[str, dict[str, Any]] = {**OFFERED_PRESETS, **RECORDED_PRESETS}
DEFAULT_PRESET = "default"

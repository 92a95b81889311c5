"""A fitted model's episodes on the compiled loop (``_machine.c``): its tables, made once.

The compiled loop numbers states. The model's states are closed under every change its
actions make (a change can land on any state a run of the tree reaches, not only the one
it was seen from), and each table is laid out per state number: the conditions' values,
the restart rules' verdicts, the outcomes of each action (a failure with the action's
mean time where the data never saw the pair, as :meth:`FittedModel.outcomes` says), and
where each change leads. A model whose closure exceeds :data:`MAX_STATES` plays on the
Python behaviors instead; so does a machine where the loop was not built.
"""

from __future__ import annotations

import functools
import hashlib
from array import array
from pathlib import Path
from types import ModuleType

from evobt.engine.flat import flat_tree
from evobt.genome.tokens import UP, Tree
from evobt.tasks.fitted.model import FittedModel
from evobt.tasks.fitted.record import Change, State, with_change

MAX_STATES = 200_000
MAX_TABLE_ENTRIES = 50_000_000
"""Most entries of the change table (states x changes) before the Python behaviors are used."""


def _load() -> ModuleType | None:
    try:
        from evobt.tasks.fitted import _machine
    except ImportError:
        return None
    source = Path(__file__).with_name("_machine.c")
    if source.exists() and hashlib.sha256(source.read_bytes()).hexdigest() != _machine.SOURCE_SHA256:
        return None
    return _machine


MACHINE = _load()


class MachineTables:
    """The tables of one model for ``_machine.play``, and the states by number."""

    def __init__(self, model: FittedModel, states: list[State], changes: list[Change]) -> None:
        self.states = states
        number = {state: index for index, state in enumerate(states)}
        change_id = {change: index for index, change in enumerate(changes)}
        actions = model.vocabulary.actions
        conditions = model.vocabulary.conditions
        features = model.condition_features
        self.action_code = {action: index for index, action in enumerate(actions)}
        self.condition_code = {condition: -1 - index for index, condition in enumerate(conditions)}
        cond = bytearray()
        keep = bytearray()
        pair_first, pair_count, pair_fallback = array("i"), array("i"), bytearray()
        result, change, ticks, per_tick, cumulative = bytearray(), array("i"), array("i"), array("d"), array("q")
        rules = {a: model.restart_rules.get(a) for a in actions}
        for state in states:
            cond.extend(int(state[features[c]] != 0) for c in conditions)
            for action in actions:
                rule = rules[action]
                keep.append(int(rule is not None and any(state[i] == v for i, v in rule)))
                outcomes, fallback = model.outcomes(state, action)
                pair_first.append(len(ticks))
                pair_count.append(len(outcomes))
                pair_fallback.append(int(fallback))
                running = 0
                for o in outcomes:
                    result.append(int(o.result))
                    change.append(change_id[o.change] if o.change else -1)
                    ticks.append(o.ticks)
                    per_tick.append(o.time / o.ticks)
                    running += o.count
                    cumulative.append(running)
        apply = array("i", (number[with_change(state, c)] for c in changes for state in states))
        launch = array("i", (change_id[model.launches[a]] if model.launches.get(a) else -1 for a in actions))
        start_first, start_state, start_time, start_cumulative = array("i"), array("i"), array("d"), array("q")
        for world in model.starts:
            start_first.append(len(start_state))
            running = 0
            for state, (count, time) in world.items():
                start_state.append(number[state])
                start_time.append(time)
                running += count
                start_cumulative.append(running)
        start_first.append(len(start_state))
        sizes = array("i", (len(states), len(actions), len(conditions)))
        self.tables = tuple(bytes(part) for part in (
            sizes, cond, keep, pair_first, pair_count, pair_fallback, result, change, ticks, per_tick, cumulative,
            apply, launch, start_first, start_state, start_time, start_cumulative))

    @functools.lru_cache(maxsize=4096)  # noqa: B019 - one tables object per task, trees scored many times
    def program(self, tree: Tree) -> tuple[bytes, bytes, bytes] | None:
        """The tree's kinds, subtree ends and leaf codes, or None when it is not well formed."""
        flat = flat_tree(tree)
        if flat is None:
            return None
        tokens = [token for token in tree if token != UP]
        codes = array("i", (self.action_code.get(t, self.condition_code.get(t, 0)) if kind == 0 else 0
                            for t, kind in zip(tokens, flat.kinds, strict=True)))
        return bytes(flat.kinds), array("i", flat.ends).tobytes(), codes.tobytes()


def machine_tables(model: FittedModel) -> MachineTables | None:
    """The model's tables, or None where the compiled loop is missing or the closure too large."""
    if MACHINE is None:
        return None
    changes = sorted({c for c in model.launches.values() if c}
                     | {o.change for outcomes in model.transitions.values() for o in outcomes if o.change})
    states = sorted({*model.states, *(s for world in model.starts for s in world), *(s for s, _ in model.transitions)})
    seen = set(states)
    frontier = list(states)
    while frontier:
        state = frontier.pop()
        for change in changes:
            after = with_change(state, change)
            if after not in seen:
                if len(seen) >= MAX_STATES or len(seen) * len(changes) >= MAX_TABLE_ENTRIES:
                    return None
                seen.add(after)
                frontier.append(after)
    return MachineTables(model, sorted(seen), changes)

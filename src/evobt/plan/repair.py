"""Repairing a plan on the run's own fault level, where the start is not the tidy one.

The tidy plan (:mod:`evobt.plan.planner`) knows one episode of a level where nothing
fails. Repair, in the manner of Colledanchise, Almeida and Ögren (ICRA 2019), who expand
a tree where it is stuck while it acts, plays the plan in sampled episodes of the run's
own level, from streams of the run's seed (so the plan is reproducible). Where an episode
ends short of the goal, the leaf whose failure stopped the tree on its last tick says what
is missing: a condition that fails, or the needs of an action that do not hold (of its
rule that lacks least). Each way of bringing it about is a candidate tree:

- a rule that makes the failing condition true, ``f( C s( checks A ) )``, as the tidy
  planner expands one;
- another rule that makes true the condition an achiever's branch is for, as one more
  child of that branch's Fallback: rules whose needs only the world makes true
  (``pick_mug_from_floor`` needs ``mug_on_floor?``) are tried where those hold;
- the shortest run of actions that brings the missing needs about, which may undo what
  blocks them (a brick on the goal spot, on the brick to pick), guarded by a condition of
  the pool that is false where it starts and true after it, ``f( G s( A1 .. Ak ) )``.

Each goes at the failing leaf's place and, as the paper resolves conflicts, further left:
before each earlier sibling and each enclosing node. A run of actions put further left is
found from what held there, and keeps what the nodes it moves past need (unless their
guard holds). Every candidate plays the episode that failed; those that do better there
play every sampled episode; the best is kept when it completes more of them with no lower
mean fitness. Then the next failing episode, until every sampled episode completes, those
left fail by faults (their stopping leaf had what it needs), or no candidate helps.
"""

from __future__ import annotations

import math
from collections.abc import Callable, Iterator, Sequence
from dataclasses import dataclass
from typing import Any, Protocol

from evobt.genome.rules import rule_violations
from evobt.genome.tokens import FALLBACK, SEQUENCE, Tree
from evobt.plan.prepare import apply, shortest_runs
from evobt.plan.shape import (
    Control,
    Node,
    Path,
    Step,
    clone,
    insert_before,
    leaves,
    mark,
    node_at,
    normalize,
    path_to,
    replace,
    sequence,
    to_tokens,
    without,
)
from evobt.plan.trace import Trace, simulate
from evobt.rng import RandomStream, mix64, stream_state
from evobt.tasks.planning import ActionRule, PlanningModel

SAMPLED_EPISODES = 100
"""Episodes of the run's level the plan is repaired on."""
HELD_OUT = 200
"""Episodes more, of the same level and seed, that check each repair before it is kept."""
MAX_REPAIRS = 24
"""Expansions kept at most."""
SCREEN = 5
"""Failing episodes every candidate plays first: the one it is made for and the next ones."""
SHORTLIST = 4
"""Candidates, of those that do better on those, that may play every sampled episode."""
GUARDS = 2
"""Guards tried for one run of actions."""
RUNS = 4
"""Shortest runs of actions tried for one place, each ending in a different state."""
SIGNIFICANCE = 0.05
"""How unlikely by luck a repair's gain in completed episodes must be (sampled and held-out
episodes together)."""
REPAIR_SEED_SALT = 0x5245504149522121
"""Mixed into the run's seed, so the sampled episodes are none of those learning scores."""


def repair_seed(seed: int) -> int:
    """The seed of the sampled episodes of a run with ``seed``."""
    return mix64(seed ^ REPAIR_SEED_SALT) >> 1


BatchScorer = Callable[[Sequence[Tree], Sequence[int]], tuple[Sequence[float], Sequence[bool]]]
"""Scores (tree, episode) pairs, episode ``k`` drawing from the stream of ``(seed, k)``."""

_scorers: list[Callable[[Any, str, int], BatchScorer]] = []


def register_scorer(make_scorer: Callable[[Any, str, int], BatchScorer]) -> None:
    """Play sampled episodes with ``make_scorer(task, faults, seed)`` (evobt's evaluator
    registry, which has the paper's task compiled; ``import evobt`` registers it, as this
    package sits below it) instead of each task's ``score_episode``. It must give the
    same outcomes."""
    _scorers[:] = [make_scorer]


def _episode_scorer(task: Any, faults: str, seed: int) -> BatchScorer:
    if _scorers:
        return _scorers[0](task, faults, seed)

    def score(trees: Sequence[Tree], episodes: Sequence[int]) -> tuple[list[float], list[bool]]:
        outcomes = [task.score_episode(tree, faults, RandomStream.for_episode(seed, k))
                    for tree, k in zip(trees, episodes, strict=True)]
        return [float(outcome.fitness) for outcome in outcomes], [bool(outcome.completed) for outcome in outcomes]

    return score


class Expander(Protocol):
    """What repair needs of the tidy planner: its setting and how it expands a condition."""

    task: Any
    model: PlanningModel
    pool: str
    goal: tuple[str, ...]
    checked: set[str]
    actions: set[str]
    conditions: set[str]

    def attempt(self, rule: ActionRule, state: frozenset[str]) -> Control: ...

    def usable_achievers(self, name: str) -> list[ActionRule]: ...


@dataclass(frozen=True)
class Repair:
    """What repairing a plan did: ``completed_before`` and ``completed`` of ``episodes``
    sampled episodes of ``level`` (from ``seed``), ``expansions`` kept, ``played``
    episodes played in all (its cost), and ``outcome``, why it ended."""

    level: str
    seed: int
    episodes: int
    completed_before: int
    completed: int
    expansions: int
    played: int
    outcome: str


Outcomes = list[tuple[float, bool]]


def _gain(a: Outcomes, b: Outcomes) -> tuple[int, int, float]:
    """The episodes ``a`` completes and ``b`` does not, the other way round, and the gain
    in total fitness, on the same episodes."""
    wins = sum(done_a and not done_b for (_, done_a), (_, done_b) in zip(a, b, strict=True))
    losses = sum(done_b and not done_a for (_, done_a), (_, done_b) in zip(a, b, strict=True))
    return wins, losses, math.fsum(fitness for fitness, _ in a) - math.fsum(fitness for fitness, _ in b)


def _by_chance(wins: int, losses: int) -> float:
    """How likely so many wins are, or more, where only one tree completes, if both were as good."""
    differing = wins + losses
    return sum(math.comb(differing, count) for count in range(wins, differing + 1)) / 2**differing


def _rank(outcomes: Outcomes, tree: Tree) -> tuple[int, float, int]:
    return sum(done for _, done in outcomes), sum(fitness for fitness, _ in outcomes), -len(tree)


class _Repairer:
    def __init__(self, planner: Expander, level: str, seed: int, episodes: int) -> None:
        self.planner, self.level, self.seed = planner, level, seed
        self.task, self.model = planner.task, planner.model
        self.streams = [stream_state(repair_seed(seed), k) for k in range(episodes)]
        self.held_out = list(range(episodes, episodes + HELD_OUT))
        self.batch = _episode_scorer(self.task, level, repair_seed(seed))
        self.rules = [rule for rule in planner.model.rules if rule.action in planner.actions]
        self.pool_leaves = set(planner.task.pools[planner.pool].leaves)
        self.played = 0
        self.scored: dict[tuple[Tree, bool], Outcomes] = {}
        self.mark = 1
        """What marks the subtrees the next repair puts in (:func:`~evobt.plan.shape.without`)."""

    # ----- playing -----

    def play(self, tree: Tree, episodes: list[int]) -> Outcomes:
        fitness, completed = self.batch([tree] * len(episodes), episodes)
        self.played += len(episodes)
        return [(float(value), bool(done)) for value, done in zip(fitness, completed, strict=True)]

    def score(self, tree: Tree, held_out: bool = False) -> Outcomes:
        """The outcomes of ``tree`` on every sampled episode, or on the held-out ones."""
        key = (tree, held_out)
        if key not in self.scored:
            self.scored[key] = self.play(tree, self.held_out if held_out else list(range(len(self.streams))))
        return self.scored[key]

    def trace(self, root: Node, k: int) -> Trace:
        self.played += 1
        return simulate(self.task, self.level, self.model, root, self.planner.goal, self.streams[k], record=True)

    # ----- the loop -----

    def run(self, root: Node) -> tuple[Node, Repair]:
        outcomes = self.score(to_tokens(root))
        before = sum(done for _, done in outcomes)
        expansions = 0
        outcome = ""
        while not outcome:
            failing = [k for k, (_, done) in enumerate(outcomes) if not done]
            if not failing:
                outcome = "it completes every sampled episode"
                break
            if expansions >= MAX_REPAIRS:
                outcome = f"{MAX_REPAIRS} expansions were kept; {len(failing)} episodes still fail"
                break
            found, by_faults = self.repair_one(root, outcomes, failing)
            if found is None:
                outcome = (f"the {len(failing)} episodes it does not complete fail by faults"
                           if by_faults == len(failing) else
                           f"no rule helps the {len(failing) - by_faults} episodes stuck on what they lack"
                           + (f" ({by_faults} more fail by faults)" if by_faults else ""))
                break
            root, outcomes = found
            expansions += 1
            self.mark = expansions + 1
        root, outcomes = self.pruned(root, outcomes, expansions)
        completed = sum(done for _, done in outcomes)
        return root, Repair(self.level, self.seed, len(self.streams), before, completed, expansions, self.played,
                            outcome)

    def pruned(self, root: Node, outcomes: Outcomes, expansions: int) -> tuple[Node, Outcomes]:
        """``root`` without each subtree a repair put in that later ones made needless: one
        whose removal loses no episode and no fitness, sampled or held out."""
        for added in range(1, expansions + 1):
            smaller = normalize(without(root, added), self.planner.conditions)
            tree, current = to_tokens(smaller), to_tokens(root)
            if tree == current or rule_violations(tree, self.task.vocabulary, self.pool_leaves):
                continue
            gains = (_gain(self.score(tree, held_out), self.score(current, held_out)) for held_out in (False, True))
            if all(wins >= losses and fitness >= 0 for wins, losses, fitness in gains):
                root, outcomes = smaller, self.score(tree)
        return root, outcomes

    def repair_one(self, root: Node, outcomes: Outcomes, failing: list[int]) -> tuple[tuple[Node, Outcomes] | None,
                                                                                      int]:
        """The first kept expansion for a failing episode, and how many failing episodes
        failed by faults (their stopping leaf had what it needs)."""
        by_faults = 0
        tried: set[tuple[int, frozenset[str]]] = set()
        for k in failing:
            trace = self.trace(root, k)
            culprit = trace.culprit(root)
            if culprit is None:
                continue
            missing = self.missing(culprit, trace.state)
            if not missing:
                by_faults += 1
                continue
            if (id(culprit), missing) in tried:
                continue
            tried.add((id(culprit), missing))
            screen = failing[failing.index(k):][:SCREEN]
            found = self.best(root, self.candidates(root, culprit, missing, trace), screen, outcomes)
            if found is not None:
                return found, by_faults
        return None, by_faults

    def best(self, root: Node, candidates: Iterator[Node], screen: list[int],
             outcomes: Outcomes) -> tuple[Node, Outcomes] | None:
        """A candidate better than ``root``, with its outcomes, or None. Those that do
        better than ``root`` on the failing episodes ``screen`` are ranked by how well
        (then by size); in that order, up to :data:`SHORTLIST` of them play every sampled
        episode, and the first that completes more of them than ``root`` with no lower
        fitness, does no worse on the held-out episodes, and gains on both more than luck
        would give (:data:`SIGNIFICANCE`) is kept."""
        now = [outcomes[k] for k in screen]
        bar = (sum(done for _, done in now), math.fsum(fitness for fitness, _ in now))
        seen: set[Tree] = set()
        screened: list[tuple[tuple[int, float, int], Tree, Node]] = []
        for candidate in candidates:
            tree = to_tokens(candidate)
            if tree in seen or rule_violations(tree, self.task.vocabulary, self.pool_leaves):
                continue
            seen.add(tree)
            there = self.play(tree, screen)
            key = (sum(done for _, done in there), math.fsum(fitness for fitness, _ in there))
            if key > bar:
                screened.append(((*key, -len(tree)), tree, candidate))
        screened.sort(key=lambda entry: entry[0], reverse=True)
        current = to_tokens(root)
        for _, tree, candidate in screened[:SHORTLIST]:
            wins, losses, fitness = _gain(self.score(tree), outcomes)
            if wins <= losses or fitness < 0:
                continue
            more_wins, more_losses, fitness = _gain(self.score(tree, held_out=True), self.score(current, held_out=True))
            if more_wins > more_losses and fitness >= 0 and _by_chance(wins + more_wins,
                                                                       losses + more_losses) < SIGNIFICANCE:
                return candidate, self.score(tree)
        return None

    # ----- what is missing -----

    def missing(self, culprit: Step, state: frozenset[str]) -> frozenset[str]:
        """What the stopping leaf lacked: a condition itself; for an action, the needs that
        do not hold of its rule that lacks fewest (none: it failed by a fault)."""
        if culprit.token in self.planner.conditions:
            return frozenset((culprit.token,))
        rule = self.lacking_rule(culprit, state)
        return frozenset(rule.needs) - state if rule is not None else frozenset()

    def lacking_rule(self, action: Step, state: frozenset[str]) -> ActionRule | None:
        """The rule of ``action`` whose needs lack fewest in ``state`` (its own first)."""
        rules = [rule for rule in self.model.rules if rule.action == action.token]
        if action.rule is not None:
            rules = [action.rule, *(rule for rule in rules if rule is not action.rule)]
        return min(rules, key=lambda rule: len(set(rule.needs) - state), default=None)

    # ----- candidates -----

    def candidates(self, root: Node, culprit: Step, missing: frozenset[str], trace: Trace) -> Iterator[Node]:
        """Every candidate tree for a leaf that lacked ``missing``, the smallest changes first."""
        path = path_to(root, culprit)
        assert path is not None, "the culprit is a leaf of the tree"
        if culprit.token in self.planner.conditions:
            for rule in self.planner.usable_achievers(culprit.token):
                expansion = Control(FALLBACK, [Step(culprit.token, wanted_by=culprit.wanted_by),
                                               self.planner.attempt(rule, trace.state)])
                yield normalize(_replaced(root, path, expansion), self.planner.conditions)
        yield from self.alternatives(root, path, trace.state)
        if culprit.token not in self.planner.conditions:
            yield from self.guarded_attempts(root, path, trace)
        for position in _positions(root, path):
            yield from self.runs_before(root, position, path, missing, trace)

    def alternatives(self, root: Node, path: Path, state: frozenset[str]) -> Iterator[Node]:
        """Another rule for the condition of the nearest achiever branch around the leaf at
        ``path``, as one more child of its Fallback, first or last, where what only the world
        makes true of its needs holds."""
        for depth in range(len(path) - 1, -1, -1):
            fallback = node_at(root, path[:depth])
            if not (isinstance(fallback, Control) and fallback.kind == FALLBACK):
                continue
            head = fallback.children[0]
            if not (isinstance(head, Step) and head.token in self.planner.conditions):
                continue
            present = {leaf.token for leaf in leaves(fallback)}
            world_made = set(self.model.world_made())
            for rule in self.planner.usable_achievers(head.token):
                if rule.action in present or not (set(rule.needs) & world_made) <= state:
                    continue
                for at in (1, len(fallback.children)):
                    tree = clone(root)
                    node = node_at(tree, path[:depth])
                    assert isinstance(node, Control)
                    node.children.insert(at, mark(self.planner.attempt(rule, state), self.mark))
                    yield normalize(tree, self.planner.conditions)
            return

    def guarded_attempts(self, root: Node, path: Path, trace: Trace) -> Iterator[Node]:
        """The failing action A, with a run of actions before it that brings about all its
        rule's needs, guarded by a condition of the pool it makes true: ``f( G s( A1 .. A ) )``
        in its place. After A, what the later nodes need still holds."""
        action = node_at(root, path)
        assert isinstance(action, Step)
        rule = self.lacking_rule(action, trace.state)
        if rule is None or id(action) not in trace.seen:
            return
        kept_steps = [(guard, step) for guard, step in self.moved_past(root, path, path) if step is not action]
        needs = frozenset(rule.needs)
        for start in dict.fromkeys(trace.seen[id(action)]):
            kept = [(guard, self.rule_needs(step, start) & start) for guard, step in kept_steps]

            def reached(holding: frozenset[str], kept: list = kept) -> bool:
                if not needs <= holding:
                    return False
                done = apply(holding, rule)
                return all(guard in done or kept_needs <= done for guard, kept_needs in kept)

            for run in shortest_runs(start, reached, self.rules, RUNS):
                after = start
                for step_rule in [*run, rule]:
                    after = apply(after, step_rule)
                steps: list[Node] = [Step(r.action, rule=r, prepared=True) for r in run]
                attempt = sequence([*steps, Step(action.token, rule=rule, prepared=True)])
                for guard in self.guards([*run, rule], start, after):
                    yield normalize(_replaced(root, path, Control(FALLBACK, [Step(guard), attempt])),
                                    self.planner.conditions)

    def runs_before(self, root: Node, position: Path, culprit_path: Path, missing: frozenset[str],
                    trace: Trace) -> Iterator[Node]:
        """Guarded runs of actions that bring ``missing`` about, put before the node at
        ``position``, found from what held as that node was first and last ticked."""
        first_leaf = next(leaves(node_at(root, position)))
        if id(first_leaf) not in trace.seen:
            return
        starts = dict.fromkeys(trace.seen[id(first_leaf)])
        moved_past = self.moved_past(root, position, culprit_path)
        for start in starts:
            kept = [(guard, self.rule_needs(step, start) & start) for guard, step in moved_past]

            def reached(holding: frozenset[str], kept: list = kept) -> bool:
                return missing <= holding and all(guard in holding or needs <= holding for guard, needs in kept)

            for run in shortest_runs(start, reached, self.rules, RUNS):
                if not run:
                    continue
                after = start
                for rule in run:
                    after = apply(after, rule)
                actions: list[Node] = [Step(rule.action, rule=rule, prepared=True) for rule in run]
                for guard in self.guards(run, start, after):
                    yield self.inserted(root, position, Control(FALLBACK, [Step(guard), sequence(actions)]))
                yield self.inserted(root, position, sequence(list(actions)))

    def moved_past(self, root: Node, position: Path, culprit_path: Path) -> list[tuple[str | None, Step]]:
        """The actions that run after a subtree put before the node at ``position``: from that
        node to the end of the Sequence it is in (or of the node itself, when it is in none),
        each with the guard of its nearest achiever branch that does not hold the culprit."""
        parent = node_at(root, position[:-1]) if position else None
        in_sequence = isinstance(parent, Control) and parent.kind == SEQUENCE
        span = parent.children[position[-1]:] if in_sequence else [node_at(root, position)]
        passed = []
        for step in (leaf for node in span for leaf in leaves(node)):
            if step.token in self.planner.conditions:
                continue
            step_path = path_to(root, step)
            assert step_path is not None
            guard = None
            for depth in range(len(step_path) - 1, -1, -1):
                if culprit_path[:depth] == step_path[:depth]:
                    break
                node = node_at(root, step_path[:depth])
                head = node.children[0] if isinstance(node, Control) and node.kind == FALLBACK else None
                if isinstance(head, Step) and head.token in self.planner.conditions:
                    guard = head.token
                    break
            passed.append((guard, step))
        return passed

    def rule_needs(self, step: Step, state: frozenset[str]) -> frozenset[str]:
        """The needs of the rule ``step`` is there for, as planned; else of the rule its
        action acts by in ``state`` (none, if none applies)."""
        if step.rule is not None:
            return frozenset(step.rule.needs)
        for rule in self.model.rules:
            if rule.action == step.token and set(rule.needs) <= state:
                return frozenset(rule.needs)
        return frozenset()

    def guards(self, run: list[ActionRule], start: frozenset[str], after: frozenset[str]) -> list[str]:
        """Conditions of the pool false at ``start`` and true after ``run``: those its last
        rule makes true first."""
        made = [name for rule in reversed(run) for name in rule.makes_true]
        found = [name for name in dict.fromkeys([*made, *sorted(after)])
                 if name in self.planner.checked and name not in start and name in after]
        return found[:GUARDS]

    def inserted(self, root: Node, position: Path, new: Node) -> Node:
        return normalize(insert_before(clone(root), position, mark(new, self.mark)), self.planner.conditions)


def _replaced(root: Node, path: Path, new: Node) -> Node:
    tree = clone(root)
    return replace(tree, node_at(tree, path), new)


def _positions(root: Node, path: Path) -> list[Path]:
    """Where a new subtree may go, nearest first: before the leaf at ``path``, before each
    earlier sibling in a Sequence, then the same around each enclosing node."""
    found: dict[Path, None] = {}
    for depth in range(len(path), -1, -1):
        here = path[:depth]
        found.setdefault(here)
        parent = node_at(root, here[:-1]) if here else None
        if isinstance(parent, Control) and parent.kind == SEQUENCE:
            for index in range(here[-1] - 1, -1, -1):
                found.setdefault((*here[:-1], index))
    return list(found)


def repair_plan(planner: Expander, root: Node, level: str, seed: int,
                episodes: int = SAMPLED_EPISODES) -> tuple[Node, Repair]:
    """``root`` repaired on ``episodes`` sampled episodes of ``level`` from ``seed``."""
    return _Repairer(planner, level, seed, episodes).run(root)


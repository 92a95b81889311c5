"""Repairing a plan on the run's own fault level, where the start is not the tidy one.

The tidy plan (:mod:`evobt.plan.planner`) knows one episode of a level where nothing
fails. Repair, in the manner of Colledanchise, Almeida and Ögren (ICRA 2019), who expand
a tree where it is stuck while it acts, plays the plan in sampled episodes of the run's
own level, from a seed of the run's own (so the plan is reproducible, and none of the
episodes is one learning scores); a task whose episodes are expensive may name a
``planning_task`` to play them on instead (MuJoCo names the state machine). Where an
episode ends short of the goal, the leaf whose failure stopped the tree on its last tick
says what is missing, and each way of bringing it about is a candidate tree
(:mod:`evobt.plan.candidates`). A leaf that had what it needs failed by a fault, which no
rule undoes, unless the world made what another way needs true (a parcel on the floor):
then that way is tried as well.

Each candidate plays the episode that failed and the next failing ones; the best there
(then the smallest) play every sampled episode, and the first that completes more of them
with no lower fitness is checked on held-out episodes of the same seed: it must complete
more of those too with no lower fitness, and the gain on both must be more than luck
would give (a sign test over the episodes only one of the two trees completes). The first
that passes is kept. Then again, until every sampled episode completes, those left fail
by faults, or no candidate helps; and what a later repair made needless (its removal loses
no episode and no fitness) is taken out.
"""

from __future__ import annotations

import math
from collections.abc import Iterator
from dataclasses import dataclass

from evobt.errors import EvobtError
from evobt.genome.rules import rule_violations
from evobt.genome.tokens import Tree
from evobt.plan.candidates import Candidates, Expander
from evobt.plan.scoring import episode_scorer
from evobt.plan.shape import Node, normalize, to_tokens, without
from evobt.plan.trace import Trace, simulate
from evobt.rng import mix64, stream_state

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
SIGNIFICANCE = 0.05
"""How unlikely by luck a repair's gain in completed episodes must be (sampled and held-out
episodes together)."""
REPAIR_SEED_SALT = 0x5245504149522121
"""Mixed into the run's seed, so the sampled episodes are none of those learning scores."""


def repair_seed(seed: int) -> int:
    """The seed of the sampled episodes of a run with ``seed``."""
    return mix64(seed ^ REPAIR_SEED_SALT) >> 1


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


def _episodes(count: int) -> str:
    return f"{count} episode{'' if count == 1 else 's'}"


def _why_not(failing: int, by_faults: int) -> str:
    """Why repair stopped with ``failing`` sampled episodes not completed, ``by_faults`` of
    them failed by faults."""
    if by_faults == failing:
        return f"the {_episodes(failing)} it does not complete fail by faults"
    more = f" ({by_faults} more fail by faults)" if by_faults else ""
    return f"no rule helps the {_episodes(failing - by_faults)} stuck on what they lack{more}"


class _Repairer:
    def __init__(self, planner: Expander, level: str, seed: int, episodes: int) -> None:
        self.planner, self.level, self.seed = planner, level, seed
        self.task, self.model = planner.task, planner.model
        self.streams = [stream_state(repair_seed(seed), k) for k in range(episodes)]
        self.held_out = list(range(episodes, episodes + HELD_OUT))
        self.batch = episode_scorer(getattr(self.task, "planning_task", self.task), level, repair_seed(seed))
        self.candidates = Candidates(planner)
        self.pool_leaves = set(planner.task.pools[planner.pool].leaves)
        self.world_made = frozenset(self.model.world_made())
        self.played = 0
        self.scored: dict[tuple[Tree, bool], Outcomes] = {}

    # ----- playing -----

    def play(self, tree: Tree, episodes: list[int]) -> Outcomes:
        try:
            fitness, completed = self.batch([tree] * len(episodes), episodes)
        except EvobtError:
            raise
        except Exception as exc:
            raise EvobtError(f"the task's simulator failed while repairing the plan: {type(exc).__name__}: {exc}"
                             ) from None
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
        while True:
            failing = [k for k, (_, done) in enumerate(outcomes) if not done]
            if not failing:
                outcome = "it completes every sampled episode"
                break
            if expansions >= MAX_REPAIRS:
                outcome = f"{MAX_REPAIRS} expansions were kept; {_episodes(len(failing))} still fail"
                break
            found, by_faults = self.repair_one(root, outcomes, failing)
            if found is None:
                outcome = _why_not(len(failing), by_faults)
                break
            root, outcomes = found
            expansions += 1
            self.candidates.mark = expansions + 1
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
            missing = self.candidates.missing(culprit, trace.state)
            screen = failing[failing.index(k):][:SCREEN]
            if not missing:
                # Every declared need held: a fault, unless the world's state made the way impossible.
                mark = (id(culprit), trace.state & self.world_made)
                if mark[1] and mark not in tried:
                    tried.add(mark)
                    found = self.best(root, self.candidates.world_alternatives(root, culprit, trace.state), screen,
                                      outcomes)
                    if found is not None:
                        return found, by_faults
                by_faults += 1
                continue
            if (id(culprit), missing) in tried:
                continue
            tried.add((id(culprit), missing))
            found = self.best(root, self.candidates.for_leaf(root, culprit, missing, trace), screen, outcomes)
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

def repair_plan(planner: Expander, root: Node, level: str, seed: int,
                episodes: int = SAMPLED_EPISODES) -> tuple[Node, Repair]:
    """``root`` repaired on ``episodes`` sampled episodes of ``level`` from ``seed``."""
    return _Repairer(planner, level, seed, episodes).run(root)


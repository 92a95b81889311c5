"""A workcell that machines parts: a chain of a chosen length per part, then shipping.

One to three raw parts lie in a bin (drawn per episode). For each, the robot checks the
bin, fetches a part into the fixture, runs the operations in order (drill, deburr, ...:
``steps`` actions from fetching to stowing, three to nine) and stows the finished part in
the crate; once the bin is empty it ships the crate, which ends the work: a part left in
the bin is lost with it. Each operation needs the one before it, and what it did stays
true of the part (a deburred part is still drilled).

What the robot knows of the bin is what it saw when it last checked (``part_seen?``,
``bin_seen_empty?``). Now and then an operation fails, and now and then a part slips out
of the fixture back into the bin, its work undone.

The task declares no preconditions and effects, and pays at the end::

    fitness = 100 * (task done) + 5 * (parts stowed) - time - length

``steps`` sets the chain's length, which is what the limit of learning without a path
is measured against (docs/search.md).
"""

from __future__ import annotations

from collections.abc import Callable, Mapping
from dataclasses import dataclass

from evobt.engine.episode import EpisodeLimits
from evobt.errors import EvobtError
from evobt.genome.tokens import Vocabulary
from evobt.rng import RandomStream
from evobt.tasks.base import Pool
from evobt.tasks.chores.base import ChoreTask

OPERATIONS = ("drill", "deburr", "tap", "wash", "paint", "dry", "polish")
"""The operations between fetching and stowing, in order; ``steps - 2`` of them are used."""
DONE_CONDITIONS = {"drill": "drilled?", "deburr": "deburred?", "tap": "tapped?", "wash": "washed?",
                   "paint": "painted?", "dry": "dried?", "polish": "polished?"}
CHECK_S, FETCH_S, OPERATION_S, STOW_S, SHIP_S = 1, 2, 2, 2, 1
MIN_STEPS, MAX_STEPS = 3, 2 + len(OPERATIONS)


@dataclass(frozen=True)
class CellFaults:
    """A level: how many parts (fixed, or drawn from one to three), the chance that an
    operation fails, and the chance per operation that the part slips back into the bin."""

    parts: int = 2
    draw_parts: bool = False
    operation_fail: float = 0.0
    slip: float = 0.0

    @property
    def noise_free(self) -> bool:
        return not (self.draw_parts or self.operation_fail or self.slip)


FAULT_LEVELS: Mapping[str, CellFaults] = {
    "deterministic": CellFaults(),
    "noisy": CellFaults(draw_parts=True, operation_fail=0.1, slip=0.02),
    "hard": CellFaults(draw_parts=True, operation_fail=0.2, slip=0.05),
}


class Cell:
    """One episode's workcell; every random number comes from ``stream``."""

    def __init__(self, faults: CellFaults, operations: tuple[str, ...], stream: RandomStream) -> None:
        self.faults, self.operations, self.stream = faults, operations, stream
        self.in_bin = 1 + stream.below(3) if faults.draw_parts else faults.parts
        self.in_fixture = False
        self.stage = 0  # how many operations the part in the fixture has had
        self.stowed = 0
        self.shipped = False
        self.seen: bool | None = None  # what the last check saw: a part in the bin or not
        self.time = 0

    def check(self) -> bool:
        self.time += CHECK_S
        self.seen = self.in_bin > 0
        return True

    def fetch(self) -> bool:
        self.time += FETCH_S
        if self.in_fixture or not self.in_bin or self.shipped:
            return False
        self.in_bin -= 1
        self.in_fixture, self.stage = True, 0
        return True

    def operate(self, index: int) -> bool:
        self.time += OPERATION_S
        if not self.in_fixture or self.stage != index:
            return self.in_fixture and self.stage > index  # done already: nothing to do
        if self.stream.random() < self.faults.slip:
            self.in_bin += 1
            self.in_fixture, self.stage = False, 0
            return False
        if self.stream.random() < self.faults.operation_fail:
            return False
        self.stage += 1
        return True

    def stow(self) -> bool:
        self.time += STOW_S
        if not self.in_fixture or self.stage != len(self.operations):
            return False
        self.in_fixture, self.stage = False, 0
        self.stowed += 1
        return True

    def ship(self) -> bool:
        self.time += SHIP_S
        if self.shipped or self.in_fixture:
            return False
        self.shipped = True
        return True

    def done(self) -> bool:
        return self.shipped and not self.in_bin

    @property
    def finished_items(self) -> int:
        return self.stowed


class AssemblyTask(ChoreTask):
    """Every part machined and stowed, then the crate shipped, with no planning model."""

    default_pool = "all"
    fault_levels = FAULT_LEVELS
    default_faults = "noisy"
    limits = EpisodeLimits(max_ticks=500, max_failures=40, successes_in_a_row=2)

    def __init__(self, steps: int = 6) -> None:
        if not isinstance(steps, int) or not MIN_STEPS <= steps <= MAX_STEPS:
            raise EvobtError(f"an assembly chain has {MIN_STEPS} to {MAX_STEPS} steps, not {steps!r}")
        self.steps = steps
        self.operations = OPERATIONS[: steps - 2]
        self.name = "assembly" if steps == 6 else f"assembly-{steps}"
        done = [DONE_CONDITIONS[operation] for operation in self.operations]
        self.conditions: dict[str, Callable[[Cell], bool]] = {
            "shipped?": lambda c: c.shipped,
            "part_seen?": lambda c: c.seen is True,
            "bin_seen_empty?": lambda c: c.seen is False,
            "part_in_fixture?": lambda c: c.in_fixture,
            **{name: (lambda c, k=index: c.in_fixture and c.stage > k) for index, name in enumerate(done)},
        }
        self.glances: dict[str, Callable[[Cell], bool]] = {"check_bin": Cell.check}
        self.actions: dict[str, tuple[Callable[[Cell], bool], Callable[[Cell], bool], Callable[[Cell], bool]]] = {
            # name: (done already, possible, perform)
            "fetch_part": (lambda c: c.in_fixture, lambda c: not c.shipped, Cell.fetch),
            **{f"{operation}_part": (lambda c, k=index: c.in_fixture and c.stage > k,
                                     lambda c, k=index: c.in_fixture and c.stage == k,
                                     lambda c, k=index: c.operate(k))
               for index, operation in enumerate(self.operations)},
            "stow_part": (lambda c: False, lambda c: c.in_fixture and c.stage == len(c.operations), Cell.stow),
            "ship_crate": (lambda c: c.shipped, lambda c: not c.in_fixture, Cell.ship),
        }
        self.vocabulary = Vocabulary(tuple(self.conditions), (*self.glances, *self.actions))
        self.pools = {"all": Pool("all", "every leaf", self.vocabulary)}

    def __reduce__(self) -> tuple[type, tuple[int]]:
        return AssemblyTask, (self.steps,)

    @property
    def solved_tree(self) -> str:
        """The robust tree: with the fixture empty, check the bin and fetch a part if the check
        sees one; do each operation not yet done, stow; ship only on a fresh check that sees
        the bin empty."""
        operations = " ".join(f"f( {DONE_CONDITIONS[operation]} {operation}_part )" for operation in self.operations)
        return (
            "f( shipped? "
            f"s( f( part_in_fixture? s( check_bin part_seen? fetch_part ) ) {operations} stow_part ) "
            "s( check_bin bin_seen_empty? ship_crate ) )"
        )

    def reset(self, faults: CellFaults, stream: RandomStream) -> Cell:
        return Cell(faults, self.operations, stream)


def __getattr__(name: str) -> AssemblyTask:
    """``ASSEMBLY_8`` and the like: the chain of that many steps, for the task registry."""
    prefix = "ASSEMBLY_"
    if name.startswith(prefix) and name[len(prefix):].isdigit():
        return AssemblyTask(int(name[len(prefix):]))
    raise AttributeError(f"module {__name__!r} has no attribute {name!r}")

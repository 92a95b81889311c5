"""Restocking a shop shelf: a chain of six actions per gap, then a report from the office.

One to three slots of the shelf are empty (drawn per episode). For each gap the robot
goes to the shelf, scans it (it sees the shelf from there only), goes to the storeroom,
takes a box, goes back to the shelf, opens the box and fills the gap; once a scan sees
the shelf full it goes to the office and reports. A report while a gap is left is
refused at once.

What the robot knows of the shelf is what its last scan saw (``gap_seen?``,
``shelf_seen_full?``): now and then a customer empties a slot again (the world undoing
work), so an old scan may be wrong either way. Taking a box and opening it fail now and
then.

The task declares no preconditions and effects, and pays at the end: a bonus when the
report is made with the shelf full, a little per gap filled, less for time and length::

    fitness = 100 * (task done) + 5 * (gaps filled) - time - length
"""

from __future__ import annotations

from collections.abc import Callable, Mapping
from dataclasses import dataclass

from evobt.engine.episode import EpisodeLimits
from evobt.genome.tokens import Vocabulary
from evobt.rng import RandomStream
from evobt.tasks.base import Pool
from evobt.tasks.chores.base import ChoreTask

DOCK, STOREROOM, SHELF, OFFICE = "dock", "storeroom", "shelf", "office"
SCAN_S, MOVE_S, TAKE_S, OPEN_S, FILL_S, REPORT_S = 1, 3, 1, 1, 2, 1


@dataclass(frozen=True)
class ShopFaults:
    """A level: how many gaps (fixed, or drawn from one to three), the chances of a failed
    take and a failed opening, and of a customer emptying a slot per move."""

    gaps: int = 2
    draw_gaps: bool = False
    take_fail: float = 0.0
    open_fail: float = 0.0
    customer: float = 0.0

    @property
    def noise_free(self) -> bool:
        return not (self.draw_gaps or self.take_fail or self.open_fail or self.customer)


FAULT_LEVELS: Mapping[str, ShopFaults] = {
    "deterministic": ShopFaults(),
    "noisy": ShopFaults(draw_gaps=True, take_fail=0.1, open_fail=0.15, customer=0.03),
    "hard": ShopFaults(draw_gaps=True, take_fail=0.2, open_fail=0.25, customer=0.06),
}


class Shop:
    """One episode's shop; every random number comes from ``stream``."""

    def __init__(self, faults: ShopFaults, stream: RandomStream) -> None:
        self.faults, self.stream = faults, stream
        self.gaps = 1 + stream.below(3) if faults.draw_gaps else faults.gaps
        self.robot = DOCK
        self.box: str | None = None  # "closed" or "open"
        self.filled = 0
        self.reported = False
        self.seen: bool | None = None  # what the last scan saw: a gap or not
        self.time = 0

    def scan(self) -> bool:
        self.time += SCAN_S
        if self.robot != SHELF:
            return False  # the shelf is seen from the shelf only
        self.seen = self.gaps > 0
        return True

    def go_to(self, place: str) -> bool:
        self.time += MOVE_S
        self.robot = place
        if not self.reported and self.filled and self.stream.random() < self.faults.customer:
            self.gaps += 1
        return True

    def take(self) -> bool:
        self.time += TAKE_S
        if self.robot != STOREROOM or self.box is not None:
            return False
        if self.stream.random() < self.faults.take_fail:
            return False
        self.box = "closed"
        return True

    def open(self) -> bool:
        self.time += OPEN_S
        if self.box is None:
            return False
        if self.box == "closed" and self.stream.random() < self.faults.open_fail:
            return False
        self.box = "open"
        return True

    def fill(self) -> bool:
        self.time += FILL_S
        if self.robot != SHELF or self.box != "open" or not self.gaps:
            return False
        self.box = None
        self.gaps -= 1
        self.filled += 1
        return True

    def report(self) -> bool:
        self.time += REPORT_S
        if self.robot != OFFICE or self.gaps or self.reported:
            return False
        self.reported = True
        return True


    def done(self) -> bool:
        return self.reported and not self.gaps

    @property
    def finished_items(self) -> int:
        return self.filled


CONDITIONS: dict[str, Callable[[Shop], bool]] = {
    "reported?": lambda s: s.reported,
    "gap_seen?": lambda s: s.seen is True,
    "shelf_seen_full?": lambda s: s.seen is False,
    "holding_box?": lambda s: s.box is not None,
    "box_open?": lambda s: s.box == "open",
    "at_storeroom?": lambda s: s.robot == STOREROOM,
    "at_shelf?": lambda s: s.robot == SHELF,
    "at_office?": lambda s: s.robot == OFFICE,
}
GLANCES: dict[str, Callable[[Shop], bool]] = {"scan_shelf": Shop.scan}
ACTIONS: dict[str, tuple[Callable[[Shop], bool], Callable[[Shop], bool], Callable[[Shop], bool]]] = {
    # name: (done already, possible, perform)
    "go_to_storeroom": (lambda s: s.robot == STOREROOM, lambda s: True, lambda s: s.go_to(STOREROOM)),
    "take_box": (lambda s: s.box is not None, lambda s: s.robot == STOREROOM, Shop.take),
    "go_to_shelf": (lambda s: s.robot == SHELF, lambda s: True, lambda s: s.go_to(SHELF)),
    "open_box": (lambda s: s.box == "open", lambda s: s.box is not None, Shop.open),
    "fill_gap": (lambda s: False, lambda s: s.robot == SHELF and s.box == "open", Shop.fill),
    "go_to_office": (lambda s: s.robot == OFFICE, lambda s: True, lambda s: s.go_to(OFFICE)),
    "report_stocked": (lambda s: s.reported, lambda s: s.robot == OFFICE and not s.gaps, Shop.report),
}

SOLVED_TREE = (
    "f( reported? s( shelf_seen_full? f( at_office? go_to_office ) report_stocked ) "
    "s( f( holding_box? s( f( at_storeroom? s( f( at_shelf? go_to_shelf ) scan_shelf gap_seen? go_to_storeroom ) ) "
    "take_box ) ) f( box_open? open_box ) f( at_shelf? go_to_shelf ) fill_gap ) )"
)
"""The robust tree: once a scan has seen the shelf full, go to the office and report;
otherwise go to the shelf and scan, and while the scan sees a gap fetch a box, open it and
fill the gap. A failed take or opening is tried again on the next tick; a slot a customer
empties on the way to the office gets the report refused, and the robot goes back to scan."""


class RestockTask(ChoreTask):
    """Every gap of the shelf filled, then reported, with no planning model."""

    name = "restock"
    vocabulary = Vocabulary(tuple(CONDITIONS), (*GLANCES, *ACTIONS))
    pools = {"all": Pool("all", "every leaf", vocabulary)}
    default_pool = "all"
    fault_levels = FAULT_LEVELS
    default_faults = "noisy"
    limits = EpisodeLimits(max_ticks=400, max_failures=40, successes_in_a_row=2)

    conditions, glances, actions = CONDITIONS, GLANCES, ACTIONS

    def reset(self, faults: ShopFaults, stream: RandomStream) -> Shop:
        return Shop(faults, stream)

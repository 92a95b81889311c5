"""Loading the dishwasher: a chain of seven actions per dish, then one step that ends it.

One to three dirty dishes lie on the counter (drawn per episode). For each, the robot
looks at the counter, goes there, grasps a dish, takes it to the sink, rinses it, takes it
to the dishwasher and loads it; once the counter is clear it starts the dishwasher, which
locks its door: a dish left on the counter then stays dirty and the task is lost.

What the robot knows of the counter is what it saw when it last looked
(``dish_seen?``, ``counter_seen_empty?``): a housemate now and then puts another used
cup there (the world undoing work), so a tree that trusts an old look starts the
dishwasher too early. Grasps and rinses fail now and then.

The task declares no preconditions and effects, and pays at the end: a bonus when every
dish is in the running dishwasher, a little per dish loaded, less for time and length::

    fitness = 100 * (task done) + 5 * (dishes loaded) - time - length
"""

from __future__ import annotations

from collections.abc import Callable, Mapping
from dataclasses import dataclass

from evobt.engine.episode import EpisodeLimits
from evobt.genome.tokens import Vocabulary
from evobt.rng import RandomStream
from evobt.tasks.base import Pool
from evobt.tasks.chores.base import ChoreTask

DOCK, COUNTER, SINK, DISHWASHER = "dock", "counter", "sink", "dishwasher"
LOOK_S, MOVE_S, GRASP_S, RINSE_S, LOAD_S, START_S = 1, 3, 1, 2, 1, 1


@dataclass(frozen=True)
class DishFaults:
    """A level: how many dishes (fixed, or drawn from one to three), and the chances of a
    failed grasp, a failed rinse and a housemate's cup per move."""

    dishes: int = 2
    draw_dishes: bool = False
    grasp_fail: float = 0.0
    rinse_fail: float = 0.0
    new_cup: float = 0.0

    @property
    def noise_free(self) -> bool:
        return not (self.draw_dishes or self.grasp_fail or self.rinse_fail or self.new_cup)


FAULT_LEVELS: Mapping[str, DishFaults] = {
    "deterministic": DishFaults(),
    "noisy": DishFaults(draw_dishes=True, grasp_fail=0.1, rinse_fail=0.1, new_cup=0.03),
    "hard": DishFaults(draw_dishes=True, grasp_fail=0.2, rinse_fail=0.2, new_cup=0.06),
}


class Kitchen:
    """One episode's kitchen; every random number comes from ``stream``."""

    def __init__(self, faults: DishFaults, stream: RandomStream) -> None:
        self.faults, self.stream = faults, stream
        self.on_counter = 1 + stream.below(3) if faults.draw_dishes else faults.dishes
        self.robot = DOCK
        self.hand: str | None = None  # "dirty" or "clean"
        self.loaded = 0
        self.running = False
        self.seen: bool | None = None  # what the last look saw: a dish on the counter or not
        self.time = 0

    def look(self) -> bool:
        self.time += LOOK_S
        self.seen = self.on_counter > 0
        return True

    def go_to(self, place: str) -> bool:
        self.time += MOVE_S
        self.robot = place
        if not self.running and self.stream.random() < self.faults.new_cup:
            self.on_counter += 1
        return True

    def grasp(self) -> bool:
        self.time += GRASP_S
        if self.robot != COUNTER or self.hand is not None or not self.on_counter:
            return False
        if self.stream.random() < self.faults.grasp_fail:
            return False
        self.on_counter -= 1
        self.hand = "dirty"
        return True

    def rinse(self) -> bool:
        self.time += RINSE_S
        if self.robot != SINK or self.hand is None:
            return False
        if self.hand == "dirty" and self.stream.random() < self.faults.rinse_fail:
            return False
        self.hand = "clean"
        return True

    def load(self) -> bool:
        self.time += LOAD_S
        if self.robot != DISHWASHER or self.hand != "clean" or self.running:
            return False
        self.hand = None
        self.loaded += 1
        return True

    def start(self) -> bool:
        self.time += START_S
        if self.robot != DISHWASHER or self.running:
            return False
        self.running = True
        return True

    def done(self) -> bool:
        return self.running and not self.on_counter and self.hand is None

    @property
    def finished_items(self) -> int:
        return self.loaded


CONDITIONS: dict[str, Callable[[Kitchen], bool]] = {
    "dishwasher_running?": lambda k: k.running,
    "dish_seen?": lambda k: k.seen is True,
    "counter_seen_empty?": lambda k: k.seen is False,
    "holding_dish?": lambda k: k.hand is not None,
    "dish_rinsed?": lambda k: k.hand == "clean",
    "at_counter?": lambda k: k.robot == COUNTER,
    "at_sink?": lambda k: k.robot == SINK,
    "at_dishwasher?": lambda k: k.robot == DISHWASHER,
}
GLANCES: dict[str, Callable[[Kitchen], bool]] = {"look_at_counter": Kitchen.look}
ACTIONS: dict[str, tuple[Callable[[Kitchen], bool], Callable[[Kitchen], bool], Callable[[Kitchen], bool]]] = {
    # name: (done already, possible, perform)
    "go_to_counter": (lambda k: k.robot == COUNTER, lambda k: True, lambda k: k.go_to(COUNTER)),
    "grasp_dish": (lambda k: k.hand is not None, lambda k: k.robot == COUNTER, Kitchen.grasp),
    "go_to_sink": (lambda k: k.robot == SINK, lambda k: True, lambda k: k.go_to(SINK)),
    "rinse_dish": (lambda k: k.hand == "clean", lambda k: k.robot == SINK and k.hand is not None, Kitchen.rinse),
    "go_to_dishwasher": (lambda k: k.robot == DISHWASHER, lambda k: True, lambda k: k.go_to(DISHWASHER)),
    "load_dish": (lambda k: False, lambda k: k.robot == DISHWASHER and k.hand == "clean" and not k.running,
                  Kitchen.load),
    "start_dishwasher": (lambda k: k.running, lambda k: k.robot == DISHWASHER and k.hand is None, Kitchen.start),
}

SOLVED_TREE = (
    "f( dishwasher_running? "
    "s( f( holding_dish? s( look_at_counter dish_seen? f( at_counter? go_to_counter ) grasp_dish ) ) "
    "f( dish_rinsed? s( f( at_sink? go_to_sink ) rinse_dish ) ) f( at_dishwasher? go_to_dishwasher ) load_dish ) "
    "s( look_at_counter counter_seen_empty? f( at_dishwasher? go_to_dishwasher ) start_dishwasher ) )"
)
"""The robust tree: with the hand empty, look at the counter; while the look sees a dish,
fetch, rinse and load it; start the dishwasher only on a fresh look that sees the counter
clear. A failed grasp or rinse is tried again on the next tick."""


class DishesTask(ChoreTask):
    """Every dish rinsed and loaded, then the dishwasher started, with no planning model."""

    name = "dishes"
    vocabulary = Vocabulary(tuple(CONDITIONS), (*GLANCES, *ACTIONS))
    pools = {"all": Pool("all", "every leaf", vocabulary)}
    default_pool = "all"
    fault_levels = FAULT_LEVELS
    default_faults = "noisy"
    limits = EpisodeLimits(max_ticks=400, max_failures=40, successes_in_a_row=2)
    fitness_threshold = 50.0

    conditions, glances, actions = CONDITIONS, GLANCES, ACTIONS

    def reset(self, faults: DishFaults, stream: RandomStream) -> Kitchen:
        return Kitchen(faults, stream)

"""Two small correct tasks that an over-strict checker would refuse.

- :class:`FloorCupTask`: a rule needs a condition no action makes true. The cup slips off
  the gripper to the floor (at the ``slippery`` level), which only the world does, and
  ``pick_from_floor`` needs it there.
- :class:`VaultTask`: a vault opens after four dials turned in order; only opening it
  draws from the stream (the door may jam for good). Random trees never get that far.
"""

from __future__ import annotations

from evobt.engine import Condition
from evobt.genome import Vocabulary, tree_length
from evobt.tasks import ActionRule, EpisodeOutcome, PlanningModel, Pool, SimulatorTask


class Cup:
    """Where the cup is: 'table', 'hand', 'floor' or 'shelf'."""

    def __init__(self, slip: float, stream) -> None:
        self.slip, self.stream = slip, stream
        self.place = "table"
        self.time = 0

    def take(self, source: str) -> bool:
        self.time += 2 if source == "table" else 4
        if self.place != source:
            return False
        self.place = "hand"
        if self.slip and self.stream.random() < self.slip:
            self.place = "floor"
            return False
        return True

    def place_on_shelf(self) -> bool:
        self.time += 1
        if self.place != "hand":
            return False
        self.place = "shelf"
        return True


CUP_VOCABULARY = Vocabulary(("cup_on_shelf?", "holding?", "cup_on_table?", "cup_on_floor?"),
                            ("grasp", "pick_from_floor", "place_on_shelf"))


class FloorCupTask(SimulatorTask):
    name = "floor-cup"
    vocabulary = CUP_VOCABULARY
    pools = {"all": Pool("all", "every leaf", CUP_VOCABULARY)}
    default_pool = "all"
    fault_levels = {"deterministic": 0.0, "slippery": 0.4}
    default_faults = "slippery"
    planning_model = PlanningModel(goal=("cup_on_shelf?",), rules=(
        ActionRule("grasp", needs=("cup_on_table?",), makes_true=("holding?",), makes_false=("cup_on_table?",)),
        ActionRule("pick_from_floor", needs=("cup_on_floor?",), makes_true=("holding?",),
                   makes_false=("cup_on_floor?",)),
        ActionRule("place_on_shelf", needs=("holding?",), makes_true=("cup_on_shelf?",), makes_false=("holding?",)),
    ))
    """``cup_on_floor?`` (and ``cup_on_table?``, true at the start) only the world makes true."""

    def reset(self, slip: float, stream) -> Cup:
        return Cup(slip, stream)

    def make_behavior(self, token: str, cup: Cup) -> Condition:
        return Condition({
            "cup_on_shelf?": lambda: cup.place == "shelf", "holding?": lambda: cup.place == "hand",
            "cup_on_table?": lambda: cup.place == "table", "cup_on_floor?": lambda: cup.place == "floor",
            "grasp": lambda: cup.take("table"), "pick_from_floor": lambda: cup.take("floor"),
            "place_on_shelf": cup.place_on_shelf,
        }[token])

    def outcome(self, cup: Cup, tree, ticks: int) -> EpisodeOutcome:
        done = cup.place == "shelf"
        return EpisodeOutcome(100.0 * done - tree_length(tree) - cup.time, done, cup.time, ticks)


DIALS = ("dial_1", "dial_2", "dial_3", "dial_4")
VAULT_VOCABULARY = Vocabulary(("open?", "locked?"), (*DIALS, "open_vault", "knock", "wait"))


class Vault:
    def __init__(self, jam: float, stream) -> None:
        self.jam, self.stream = jam, stream
        self.turned = 0
        self.open = self.jammed = False

    def turn(self, dial: int) -> bool:
        """Turn dial ``dial`` (1 to 4): only the next one turns."""
        if self.turned != dial - 1:
            self.turned = 0
            return False
        self.turned = dial
        return True

    def open_vault(self) -> bool:
        if self.open or self.turned < len(DIALS) or self.jammed:
            return self.open
        self.jammed = bool(self.jam) and self.stream.random() < self.jam
        self.open = not self.jammed
        return self.open


class VaultTask(SimulatorTask):
    name = "vault"
    vocabulary = VAULT_VOCABULARY
    pools = {"all": Pool("all", "every leaf", VAULT_VOCABULARY)}
    default_pool = "all"
    fault_levels = {"deterministic": 0.0, "jammy": 0.5}
    default_faults = "jammy"

    def reset(self, jam: float, stream) -> Vault:
        return Vault(jam, stream)

    def make_behavior(self, token: str, vault: Vault) -> Condition:
        leaves = {"open?": lambda: vault.open, "locked?": lambda: not vault.open, "open_vault": vault.open_vault,
                  "knock": lambda: True, "wait": lambda: False}
        leaves.update({dial: (lambda number=number: vault.turn(number)) for number, dial in enumerate(DIALS, 1)})
        return Condition(leaves[token])

    def outcome(self, vault: Vault, tree, ticks: int) -> EpisodeOutcome:
        return EpisodeOutcome(100.0 * vault.open + 10.0 * vault.turned - tree_length(tree), vault.open, 0.0, ticks)

# lift_task.py
"""A robot arm lifts a cube off a table; at 'slippery' a fifth of grasps and lifts let go.

`LiftTask` is the cheap model that evobt learns in; `LiftInRobosuite` is the same task
played in robosuite's own Lift scene (lift_scene.py, run in robosuite's interpreter).
"""
from evobt.engine import Condition, InstantAction
from evobt.genome import Vocabulary, tree_length
from evobt.sims.robosuite.link import play_in_robosuite
from evobt.tasks import EpisodeOutcome, Pool, SimulatorTask

VOCABULARY = Vocabulary(("hand_above_cube?", "cube_grasped?", "cube_lifted?"), ("reach", "grasp", "lift", "open"))
SECONDS = {"reach": 0.6, "grasp": 1.0, "lift": 0.8, "open": 0.3, "refused": 0.05}
"""What each action takes in robosuite (measured there: see the docs), and a refusal."""


def lift_fitness(lifted, seconds, tree):
    return 100 * lifted - seconds - tree_length(tree)


class Bench:
    """The model's world: the hand is 'away', 'above' the cube or 'at' it; the cube is on
    the 'table', 'held' or 'lifted'. Every random number comes from `stream`."""

    def __init__(self, slip, stream):
        self.slip, self.stream = slip, stream
        self.hand, self.cube, self.time = "away", "table", 0.0

    def took(self, action):
        self.time += SECONDS[action]

    def reach(self):  # the hand above the cube, the gripper open (a held cube drops)
        self.took("reach")
        self.hand, self.cube = "above", "table"
        return True

    def grasp(self):
        if self.hand != "above" or self.cube != "table":
            self.took("refused")
            return False
        self.took("grasp")
        self.hand = "at"
        if self.stream.random() < self.slip:
            return False
        self.cube = "held"
        return True

    def lift(self):
        if self.cube == "lifted":
            self.took("refused")
            return True
        if self.cube != "held":
            self.took("refused")
            return False
        self.took("lift")
        if self.stream.random() < self.slip:  # it slips out on the way up and falls back
            self.hand, self.cube = "above", "table"
            return False
        self.cube = "lifted"
        return True

    def open(self):
        self.took("open")
        if self.cube != "table":
            self.cube = "table"
        return True


class LiftTask(SimulatorTask):
    name = "lift"
    vocabulary = VOCABULARY
    pools = {"all": Pool("all", "every leaf", VOCABULARY)}
    default_pool = "all"
    fault_levels = {"deterministic": 0.0, "slippery": 0.2}
    default_faults = "slippery"

    def reset(self, slip, stream):
        return Bench(slip, stream)

    def make_behavior(self, token, bench):
        answers = {"hand_above_cube?": lambda: bench.hand == "above",
                   "cube_grasped?": lambda: bench.cube in ("held", "lifted"),
                   "cube_lifted?": lambda: bench.cube == "lifted"}
        return Condition(answers[token]) if token in answers else InstantAction(getattr(bench, token))

    def outcome(self, bench, tree, ticks):
        lifted = bench.cube == "lifted"
        return EpisodeOutcome(lift_fitness(lifted, bench.time, tree), lifted, bench.time, ticks)


class LiftInRobosuite:
    """The lift task's leaves and levels, each episode played in robosuite by lift_scene's task."""

    name = "lift-robosuite"
    vocabulary, pools, default_pool = LiftTask.vocabulary, LiftTask.pools, LiftTask.default_pool
    fault_levels, default_faults = LiftTask.fault_levels, LiftTask.default_faults

    def score_episode(self, tree, faults, stream):
        return play_in_robosuite("lift_scene:LiftScene", tree, faults, stream)

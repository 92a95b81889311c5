"""``evobt trace``: episode K traced is episode K scored, the ticks and statuses are the
engine's, what changed and why the episode ended are told right, and the outputs
(terminal, PNG, SVG, BehaviorTree.CPP's .btlog) hold what the trace says."""

from __future__ import annotations

import contextlib
import io
import json
import subprocess
import sys
import textwrap
import xml.etree.ElementTree as ElementTree
from pathlib import Path

import pytest
from PIL import Image

import evobt
from evobt.bench.trees import FIG1, standard_trees
from evobt.cli import main
from evobt.engine.build import build_tree
from evobt.engine.episode import EpisodeLimits, run_episode
from evobt.engine.status import Status
from evobt.errors import EvobtError
from evobt.evaluate.trace import trace_episode
from evobt.evaluate.trace_record import LeafWatcher, leaf_tokens, root_status, trace_from_data, trace_to_data
from evobt.export.trace_picture import STATUS_COLOURS, trace_png, trace_svg
from evobt.export.trace_text import render_trace
from evobt.genome import read_tree
from evobt.rng import RandomStream
from evobt.tasks import load_task
from evobt.tasks.bricks.clutter import SOLVED_TREE as CLUTTER_TREE
from evobt.tasks.bricks.task import SOLVED_TREE as BRICKS_TREE
from evobt.tasks.check import random_trees
from evobt.tasks.pickplace.behaviors import VOCABULARY, make_behavior
from evobt.tasks.pickplace.simulator import PickPlaceWorld
from evobt.tasks.pickplace.task import PickPlaceTask
from support import run_cli

# A user's task: a door seen through a noisy sensor (its condition draws from the stream,
# so asking it must not change the episode), and one whose condition wears the door out.
USER_TASKS = textwrap.dedent(
    '''
    from evobt.engine import Condition, Status
    from evobt.genome import Vocabulary, tree_length
    from evobt.tasks import EpisodeOutcome, Pool, SimulatorTask


    class World:
        def __init__(self, stick, stream):
            self.stick, self.stream = stick, stream
            self.open = self.through = False
            self.wear = 0

        def seen_open(self):
            return self.open and self.stream.random() < 0.9

        def open_door(self):
            if self.stream.random() < self.stick:
                return False
            self.open = True
            return True


    class Act:
        def __init__(self, act):
            self.act, self.started = act, False

        def initialise(self):
            self.started = False

        def update(self):
            if not self.started:
                self.started = True
                return Status.RUNNING
            return Status.SUCCESS if self.act() else Status.FAILURE


    class DoorTask(SimulatorTask):
        name = "noisy-door"
        vocabulary = Vocabulary(("seen_open?", "through?"), ("open_door", "walk_through"))
        pools = {"all": Pool("all", "every leaf", vocabulary)}
        default_pool = "all"
        fault_levels = {"deterministic": 0.0, "sticky": 0.4}
        default_faults = "sticky"

        def reset(self, stick, stream):
            return World(stick, stream)

        def make_behavior(self, token, world):
            def walk():
                world.through = world.through or world.open
                return world.through

            if token == "seen_open?":
                return Condition(world.seen_open)
            if token == "through?":
                return Condition(lambda: world.through)
            return Act(world.open_door if token == "open_door" else walk)

        def outcome(self, world, tree, ticks):
            return EpisodeOutcome(10.0 * world.through - tree_length(tree) - world.wear - ticks / 10, world.through)


    class WearingDoorTask(DoorTask):
        name = "wearing-door"

        def make_behavior(self, token, world):
            if token == "through?":
                def through():
                    world.wear += 1
                    return world.through

                return Condition(through)
            return super().make_behavior(token, world)
    '''
)
DOOR_TREE = "f( through? s( f( seen_open? open_door ) walk_through ) )"


@pytest.fixture(scope="module")
def user_module(tmp_path_factory: pytest.TempPathFactory) -> str:
    folder = tmp_path_factory.mktemp("user_task")
    (folder / "door_tasks.py").write_text(USER_TASKS, encoding="utf-8")
    sys.path.insert(0, str(folder))
    yield str(folder)
    sys.path.remove(str(folder))
    sys.modules.pop("door_tasks", None)


def _random(task, count: int) -> list:
    """Random well-formed trees of several leaves over the task's vocabulary."""
    leaves = task.vocabulary.leaves
    return random_trees(leaves, count)[len(leaves):]


def _same_as_scored(task_name: str, trees: list, faults: str, episodes: int, seed: int, task=None) -> int:
    task = task if task is not None else load_task(task_name)
    checked = 0
    for tree in trees:
        tokens = read_tree(tree, task.vocabulary) if isinstance(tree, str) else tree
        scored = evobt.evaluate(tokens, task=task, faults=faults, episodes=episodes, seed=seed)
        for k in range(episodes):
            trace = trace_episode(tokens, task, faults, seed, k)
            assert (trace.fitness, trace.completed) == (scored.fitness[k], scored.completed[k]), (tree, k)
            assert not trace.warnings
            checked += 1
    return checked


@pytest.mark.parametrize(("scenario", "faults"), [(1, "stoch3"), (1, "safety"), (2, "stoch4"), (3, "stoch3")])
def test_a_traced_episode_of_the_papers_task_is_the_scored_one(scenario: int, faults: str) -> None:
    task = PickPlaceTask(scenario, delta=150.0 if faults == "safety" else 0.0)
    trees = [read_tree(FIG1, VOCABULARY), *standard_trees(count=8, seed=scenario)[:-1]]
    seed = 7
    for tree in trees:
        scored = evobt.evaluate(tree, scenario=scenario, faults=faults, delta=task.delta, episodes=25, seed=seed)
        for k in range(25):
            trace = trace_episode(tree, task, faults, seed, k)
            assert (trace.fitness, trace.completed) == (scored.fitness[k], scored.completed[k]), (tree, k)
            assert len(trace.plays) == (3 if scenario == 2 else 1)


def test_a_traced_episode_of_the_brick_tasks_and_a_users_task_is_the_scored_one(user_module: str) -> None:
    bricks, clutter = load_task("bricks"), load_task("bricks-clutter")
    assert _same_as_scored("bricks", [BRICKS_TREE, *_random(bricks, 5)], "hard", 60, 3) == 360
    assert _same_as_scored("bricks-clutter", [CLUTTER_TREE, *_random(clutter, 4)], "noisy", 60, 4) == 300
    assert _same_as_scored("door_tasks:DoorTask", [DOOR_TREE, "s( open_door walk_through )"], "sticky", 100, 5) == 200


def test_a_condition_that_changes_the_world_is_reported(user_module: str) -> None:
    task = load_task("door_tasks:WearingDoorTask", check=False)
    trace = trace_episode(read_tree(DOOR_TREE, task.vocabulary), task, "sticky", 0, 0)
    assert len(trace.warnings) == 1 and "asking the conditions changed this episode" in trace.warnings[0]
    assert "warning: asking the conditions changed this episode" in render_trace(trace)


class _CountedRoot:
    def __init__(self, root) -> None:
        self.root, self.statuses = root, []

    def tick(self) -> Status:
        self.statuses.append(self.root.tick())
        return self.statuses[-1]

    def halt(self) -> None:
        self.root.halt()


def test_a_trace_sent_as_json_reads_back_unchanged() -> None:
    trace = trace_episode(read_tree(FIG1, VOCABULARY), PickPlaceTask(2), "stoch3", 3, 4)
    assert trace_from_data(json.loads(json.dumps(trace_to_data(trace)))) == trace


def test_the_root_status_derived_from_the_leaves_is_the_engines() -> None:
    for index, tree in enumerate(standard_trees(count=150, seed=11)):
        world = PickPlaceWorld([0], PickPlaceTask().fault_levels["stoch4"], RandomStream.for_episode(1, index))
        watcher = LeafWatcher(tree)
        root = _CountedRoot(build_tree(tree, lambda token, w=world, seen=watcher: seen.watch(make_behavior(token, w))))
        ticks = run_episode(root, EpisodeLimits())
        assert [tick.root for tick in watcher.finish(ticks)] == root.statuses


def test_root_status_follows_the_reactive_rules() -> None:
    tree = read_tree("f( have_block? s( localise up ) pick )", VOCABULARY)
    assert leaf_tokens(tree) == ("have_block?", "localise", "up", "pick")
    assert root_status(tree, {0: Status.SUCCESS}) == Status.SUCCESS
    assert root_status(tree, {0: Status.FAILURE, 1: Status.RUNNING}) == Status.RUNNING
    assert root_status(tree, {0: Status.FAILURE, 1: Status.SUCCESS, 2: Status.SUCCESS}) == Status.SUCCESS
    assert root_status(tree, {0: Status.FAILURE, 1: Status.FAILURE, 3: Status.FAILURE}) == Status.FAILURE


def test_each_ending_is_told_with_its_tick() -> None:
    task = PickPlaceTask()
    solved = trace_episode(read_tree(FIG1, VOCABULARY), task, "deterministic", 0, 0).plays[0]
    assert (solved.ending.reason, solved.goal) == ("successes", True)
    assert solved.ending.tick == len(solved.ticks) and [t.root for t in solved.ticks[-2:]] == [Status.SUCCESS] * 2
    failing = trace_episode(read_tree("s( pick )", VOCABULARY), task, "deterministic", 0, 0).plays[0]
    assert (failing.ending.reason, failing.ending.tick, failing.goal) == ("failures", 10, False)
    assert failing.ending.describe() == "the root failed for the 5th time"
    assert sum(tick.root == Status.FAILURE for tick in failing.ticks) == 5
    running = trace_episode(read_tree("s( localise up tuck move_rand_1 move_rand_2 )", VOCABULARY), task,
                            "deterministic", 0, 0).plays[0]
    assert (running.ending.reason, running.ending.tick) == ("ticks", 60)
    assert running.ending.describe() == "the 60 ticks ran out"


def test_what_changed_is_the_world_state_at_the_tick_that_changed_it() -> None:
    trace = trace_episode(read_tree(FIG1, VOCABULARY), PickPlaceTask(), "deterministic", 0, 0)
    play = trace.plays[0]
    assert play.start["localised"] == "no" and play.start["pose"] == "spawn" and play.start["holding"] == "nothing"
    changes = {(change.name, change.before, change.after): tick for tick in play.ticks for change in tick.changes}
    localised = changes[("localised", "no", "yes")]
    assert (trace.leaves.index("localise"), Status.SUCCESS) in localised.leaves
    assert changes[("holding", "nothing", "cube0")].leaves[-2:] == ((7, Status.SUCCESS), (8, Status.RUNNING))
    assert ("cube0", "held", "at goal") in {(c.name, c.before, c.after) for c in play.ticks[-2].changes}
    assert play.ticks[0].clock == 0.0 and play.ticks[-1].clock > 50.0
    bricks = load_task("bricks")
    brick_trace = trace_episode(read_tree(BRICKS_TREE, bricks.vocabulary), bricks, "deterministic", 0, 0)
    first = brick_trace.plays[0]
    assert set(first.start) == set(bricks.vocabulary.conditions)
    picked = next(tick for tick in first.ticks if tick.changes)
    assert ("holding_blue?", "false", "true") in {(c.name, c.before, c.after) for c in picked.changes}
    assert "each asked after every tick" in brick_trace.world_note


def test_a_task_that_scores_its_own_episodes_is_refused() -> None:
    class OwnEpisodes:
        name = "own"
        vocabulary = VOCABULARY
        fault_levels = {"deterministic": 0}

    with pytest.raises(EvobtError, match="scores its own episodes"):
        trace_episode(read_tree("s( pick )", VOCABULARY), OwnEpisodes(), "deterministic", 0, 0)
    with pytest.raises(EvobtError, match="unknown fault level 'loud' of task pickplace"):
        trace_episode(read_tree("s( pick )", VOCABULARY), PickPlaceTask(), "loud", 0, 0)


def test_the_picture_has_a_cell_per_leaf_result_in_the_status_colours() -> None:
    trace = trace_episode(read_tree(FIG1, VOCABULARY), PickPlaceTask(2), "stoch3", 0, 1)
    results = sum(len(tick.leaves) + 1 for play in trace.plays for tick in play.ticks)
    svg = ElementTree.fromstring(trace_svg(trace))
    fills = [rect.get("fill") for rect in svg.iter("{http://www.w3.org/2000/svg}rect")]
    assert sum(fill in STATUS_COLOURS.values() for fill in fills) == results + 3  # and the legend's three
    texts = [text.text for text in svg.iter("{http://www.w3.org/2000/svg}text")]
    assert "layout 2 of 3: the cube on pick table 1" in texts and "  localise" in texts
    image = Image.open(io.BytesIO(trace_png(trace))).convert("RGB")
    colours = {tuple(int(hex_[k : k + 2], 16) for k in (1, 3, 5)) for hex_ in STATUS_COLOURS.values()}
    seen = {image.getpixel((x, y)) for x in range(0, image.width, 3) for y in range(0, image.height, 3)}
    assert colours <= seen


def test_the_command_prints_the_ticks_and_writes_the_pictures(tmp_path: Path) -> None:
    png, svg = tmp_path / "trace.png", tmp_path / "trace.svg"
    done = subprocess.run(
        [sys.executable, "-m", "evobt", "trace", FIG1, "--faults", "stoch3", "--episode", "3", "--seed", "2",
         "-o", str(png), "--output", str(svg)],
        capture_output=True, text=True, timeout=60, check=True,
    )
    trace = trace_episode(read_tree(FIG1, VOCABULARY), PickPlaceTask(), "stoch3", 2, 3)
    assert done.stdout.startswith(render_trace(trace))
    assert f"wrote {png}" in done.stdout and Image.open(png).format == "PNG"
    assert svg.read_text(encoding="utf-8") == trace_svg(trace)
    scored = evobt.evaluate(FIG1, faults="stoch3", episodes=4, seed=2).fitness[3]
    assert f"episode 3 of seed 2: fitness {scored:.2f}" in done.stdout


@pytest.mark.parametrize(
    ("args", "message"),
    [
        (["--episode", "-1"], "argument --episode: -1 is out of range"),
        (["--episode", "two"], "argument --episode: 'two' is not a whole number"),
        ([], "the following arguments are required: --episode"),
        (["--episode", "0", "--task", "nowhere.module:Task"], "cannot import task module 'nowhere.module'"),
        (["--episode", "0", "--task", "bricks"], "token 1 'localise' is not in the vocabulary"),
        (["--episode", "0", "--faults", "stoch9"], "unknown fault level 'stoch9' of task pickplace"),
        (["--episode", "0", "-o", "trace.jpg"], "its name must end in .png, .svg, .btlog"),
        (["--episode", "0", "--sim", "mujoco", "-o", "t.btlog"], "a .btlog records BehaviorTree.CPP"),
        (["--episode", "0", "--sim", "mujoco", "--task", "bricks"], "--sim mujoco plays the pickplace task only"),
        (["--episode", "0", "--task", "mujoco"], "traced as --task pickplace --sim mujoco"),
        (["--episode", "0", "--task", "robosuite"], "traced as --task pickplace --sim robosuite"),
        (["--episode", "0", "--sim", "robosuite", "-o", "t.btlog"], "not robosuite"),
        (["--episode", "0", "--sim", "robosuite", "--task", "bricks"], "--sim robosuite plays the pickplace task only"),
    ],
)
def test_bad_input_is_one_error_line(args: list[str], message: str, tmp_path: Path,
                                     monkeypatch: pytest.MonkeyPatch) -> None:
    monkeypatch.chdir(tmp_path)
    code, err = run_cli("trace", "s( localise pick )", *args)
    assert code == 2 and err.count("\n") == 1 and err.startswith("error: ") and message in err, err


def test_a_malformed_tree_is_one_error_line() -> None:
    code, err = run_cli("trace", "s( localise", "--episode", "0")
    assert code == 2 and err.startswith("error: ") and err.count("\n") == 1


def test_the_docs_show_what_the_command_prints(tmp_path: Path, monkeypatch: pytest.MonkeyPatch) -> None:
    docs = (Path(__file__).resolve().parents[1] / "docs" / "trace.md").read_text(encoding="utf-8")
    command, shown = docs.split("```sh\n", 1)[1].split("```", 1)[0], docs.split("```\ntick", 1)[1].split("```", 1)[0]
    tree = command.split('T="', 1)[1].split('"', 1)[0]
    assert '--faults stoch3 --episode 17 --output trace.png' in command
    monkeypatch.chdir(tmp_path)
    printed = io.StringIO()
    with contextlib.redirect_stdout(printed):
        assert main(["trace", tree, "--faults", "stoch3", "--episode", "17", "--output", "trace.png"]) == 0
    lines = printed.getvalue().splitlines()
    for line in ("tick" + shown).splitlines():
        assert line.strip() == "..." or line in lines, line
    assert (tmp_path / "trace.png").read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"

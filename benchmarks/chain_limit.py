"""How long a chain stepping stones reach: the assembly task from three steps to nine.

For each chain length and seed, the stepping stones search of a default run (its budget,
its stopping rule) on ``assembly-N`` at ``noisy``; one JSON line each (episodes spent,
seconds, whether it stopped on a tree that completes the task, and the share of 200 fresh
episodes the best handed-on tree completes), and a plot of episodes against length.

    .venv/bin/python benchmarks/chain_limit.py --seeds 1,2 --out docs/images/chain-limit.png

(or two processes, ``--steps 3,4,5,6 > a.jsonl`` and ``--steps 7,8,9 > b.jsonl``, then
``--from-lines a.jsonl b.jsonl --out ...``)
"""

from __future__ import annotations

import argparse
import json
import time
from pathlib import Path

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402

from evobt.evaluate.scoring import make_task_scorer  # noqa: E402
from evobt.gp.presets import PRESETS  # noqa: E402
from evobt.gp.stepping_stones import STOP_COMPLETED, stepping_stones  # noqa: E402
from evobt.tasks.chores import AssemblyTask  # noqa: E402

BUDGET = PRESETS["default"]["stepping_stones"]
ARCHIVES = PRESETS["default"]["stepping_stones_archives"]
FRESH = 200


def measure(steps: int, seed: int) -> dict[str, object]:
    task = AssemblyTask(steps)
    vocabulary = task.vocabulary
    started = time.perf_counter()
    found = stepping_stones(task, "noisy", vocabulary.conditions, vocabulary.actions, seed=seed, budget=BUDGET,
                            archives=ARCHIVES, hand_on=30, initial_length=4)
    wall_s = time.perf_counter() - started
    score = make_task_scorer(task, "noisy", 4242)
    best = max((sum(score([tree] * FRESH, range(FRESH))[1]) / FRESH for tree in found.trees), default=0.0) \
        if found else 0.0
    return {"steps": steps, "seed": seed, "episodes": found.episodes if found else 0, "wall_s": round(wall_s, 1),
            "stopped_on_a_completing_tree": bool(found and found.completes >= STOP_COMPLETED
                                                 and found.episodes < BUDGET),
            "best_handed_on_success": best}


def plot(rows: list[dict[str, object]], out: str) -> None:
    figure, axes = plt.subplots(figsize=(6, 3.6))
    for found, marker, label in ((True, "o", "a completing tree found"), (False, "x", "budget spent")):
        chosen = [row for row in rows if row["stopped_on_a_completing_tree"] is found]
        axes.scatter([row["steps"] for row in chosen], [row["episodes"] for row in chosen], marker=marker, label=label)
    axes.axhline(BUDGET, linestyle="--", linewidth=1, color="grey")
    axes.set_xlabel("actions per item (assembly-N)")
    axes.set_ylabel("stepping-stone episodes")
    axes.set_title("Episodes to a tree that completes the task, by chain length")
    axes.legend(loc="upper left")
    figure.tight_layout()
    figure.savefig(out, dpi=120)


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--steps", default="3,4,5,6,7,8,9")
    parser.add_argument("--seeds", default="1,2")
    parser.add_argument("--out", default="chain-limit.png")
    parser.add_argument("--from-lines", nargs="+", metavar="FILE",
                        help="plot the JSON lines of earlier measurements (say, of two processes) instead")
    args = parser.parse_args()
    if args.from_lines:
        lines = [line for name in args.from_lines for line in Path(name).read_text().splitlines()]
        plot([json.loads(line) for line in lines if line.strip()], args.out)
        return
    rows = []
    for steps in map(int, args.steps.split(",")):
        for seed in map(int, args.seeds.split(",")):
            rows.append(measure(steps, seed))
            print(json.dumps(rows[-1]), flush=True)
    plot(rows, args.out)


if __name__ == "__main__":
    main()

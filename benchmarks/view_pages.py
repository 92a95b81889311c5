"""How fast the pages of ``evobt view`` are, in headless Chromium, and their screenshots.

Copies a run folder ``--runs`` times into a fresh folder (as many runs as the paper
experiment has), serves it, and measures in the browser: the run table listing every
run, a run page showing its curve, tree and success, and an episode of 60 ticks or more
replayed at the page's fastest rate. Medians of ``--repeat`` openings.

    .venv/bin/python benchmarks/view_pages.py --source runs/demo --runs 130
    .venv/bin/python benchmarks/view_pages.py --source runs/demo --experiment experiments/chores \
        --screenshots docs/images
"""

from __future__ import annotations

import argparse
import shutil
import statistics
import tempfile
import time
from pathlib import Path
from urllib.parse import urlencode

from playwright.sync_api import sync_playwright

from evobt.view.server import ViewServer

FLAGS = ["--headless", "--no-sandbox", "--disable-gpu", "--disable-quic", "--no-first-run",
         "--disable-background-networking", "--disable-component-update", "--disable-sync"]
MIN_TICKS = 60


def long_episode() -> tuple[str, int]:
    """The expert's scenario 3 tree and the first stoch4 episode of seed 0 of 60 ticks or more."""
    from evobt.evaluate.trace import trace_episode
    from evobt.experiments.definitions import THREE_CUBES
    from evobt.genome import read_tree
    from evobt.tasks.pickplace.task import PickPlaceTask

    task = PickPlaceTask(3, 0.0)
    tree = read_tree(THREE_CUBES, task.vocabulary)
    for episode in range(5000):
        if len(trace_episode(tree, task, "stoch4", 0, episode).plays[0].ticks) >= MIN_TICKS:
            return " ".join(tree), episode
    raise SystemExit("no episode of 60 ticks")


def opened(page, url: str, ready: str) -> float:  # type: ignore[no-untyped-def]
    started = time.perf_counter()
    page.goto(url)
    page.wait_for_selector(ready)
    return time.perf_counter() - started


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--source", required=True, help="a finished run folder to copy")
    parser.add_argument("--runs", type=int, default=130)
    parser.add_argument("--repeat", type=int, default=5)
    parser.add_argument("--experiment", help="an experiment folder to show (and screenshot)")
    parser.add_argument("--screenshots", help="a folder for view-*.png")
    args = parser.parse_args()
    root = Path(tempfile.mkdtemp(prefix="evobt-view-"))
    for index in range(args.runs):
        shutil.copytree(args.source, root / "many" / f"run-{index + 1}", ignore=shutil.ignore_patterns("checkpoint"))
    shutil.copytree(args.source, root / "demo")
    if args.experiment:
        shutil.copytree(args.experiment, root / "experiment", ignore=shutil.ignore_patterns("checkpoint"))
    server = ViewServer(root, port=0)
    server.serve_in_thread()
    url = server.url
    with sync_playwright() as playwright:
        browser = playwright.chromium.launch(executable_path=shutil.which("chromium"), args=FLAGS)
        page = browser.new_page(viewport={"width": 1400, "height": 1000})
        rows = f"#runs tbody tr:nth-child({args.runs + 1})"
        listing = [opened(page, url + f"#/?{index}", rows) for index in range(args.repeat)]
        run_page = [opened(page, url + f"#/run?path=demo&{index}", "#curve .uplot") for index in range(args.repeat)]
        print(f"run table of {args.runs + 1} runs: median {statistics.median(listing):.3f} s")
        print(f"run page (curve, tree, success): median {statistics.median(run_page):.3f} s")
        tree, number = long_episode()
        episode = urlencode({"tree": tree, "task": "pickplace", "scenario": 3, "faults": "stoch4", "seed": 0,
                             "episode": number})
        opened(page, url + "#/episode?" + episode, "#tick-slider")
        last = int(page.get_attribute("#tick-slider", "max"))
        page.select_option("#tick-speed", "50")
        started = time.perf_counter()
        page.click("#tick-play")
        while int(page.evaluate("document.querySelector('#tick-slider').value")) < last:
            time.sleep(0.01)
        print(f"episode of {last + 1} ticks replayed at {last / (time.perf_counter() - started):.1f} ticks a second")
        if args.screenshots:
            out = Path(args.screenshots)
            shots = [("view-runs.png", url + "#/", "#runs"), ("view-run.png", url + "#/run?path=demo", "#curve .uplot"),
                     ("view-episode.png", url + "#/episode?" + episode, "#tick-slider")]
            if args.experiment:
                shots.append(("view-experiment.png", url + "#/experiment?path=experiment", "#experiment-curve"))
            for name, address, ready in shots:
                opened(page, address, ready)
                if name == "view-episode.png":
                    page.eval_on_selector("#tick-slider", "(s) => { s.value = 5; s.dispatchEvent(new Event('input')) }")
                page.screenshot(path=str(out / name), full_page=False)
                print(f"wrote {out / name}")
        browser.close()
    server.shutdown()
    shutil.rmtree(root)


if __name__ == "__main__":
    main()

"""``evobt view`` in a real browser: Debian's Chromium, headless, driven by Playwright.

Skipped, with one line saying why, where no Chromium is installed (``make install``
installs it on a Debian machine run as root, as CI is).
"""

from __future__ import annotations

import re
import shutil
import subprocess
import sys
import time
from collections.abc import Iterator
from pathlib import Path
from typing import Any
from urllib.parse import urlencode

import pytest

from evobt.genome.tokens import tree_length
from evobt.view.server import ViewServer
from view_fixtures import HOSTILE_TREE, log_rows, make_runs

CHROMIUM = shutil.which("chromium") or shutil.which("chromium-browser")
sync_api = pytest.importorskip("playwright.sync_api", reason="no Playwright: pip install -e '.[dev]'")
if CHROMIUM is None:
    pytest.skip("no Chromium: 'make install' installs Debian's chromium when run as root", allow_module_level=True)

pytestmark = pytest.mark.xdist_group("browser")
FLAGS = ["--headless", "--no-sandbox", "--disable-gpu", "--disable-quic", "--no-first-run",
         "--disable-background-networking", "--disable-component-update", "--disable-sync"]


@pytest.fixture(scope="module")
def root(tmp_path_factory: pytest.TempPathFactory) -> Path:
    folder = tmp_path_factory.mktemp("view-browser")
    make_runs(folder)
    return folder


@pytest.fixture(scope="module")
def server(root: Path) -> Iterator[str]:
    view = ViewServer(root, port=0)
    view.serve_in_thread()
    yield view.url
    view.shutdown()
    view.server_close()


@pytest.fixture(scope="module")
def browser() -> Iterator[Any]:
    with sync_api.sync_playwright() as playwright:
        chromium = playwright.chromium.launch(executable_path=CHROMIUM, args=FLAGS)
        yield chromium
        chromium.close()


class Page:
    """A browser page that keeps every console error and uncaught exception."""

    def __init__(self, browser: Any) -> None:
        self.page = browser.new_page(viewport={"width": 1400, "height": 1000})
        self.errors: list[str] = []
        self.page.on("console", lambda message: self.errors.append(message.text) if message.type == "error" else None)
        self.page.on("pageerror", lambda error: self.errors.append(str(error)))

    def open(self, url: str) -> Any:
        self.page.goto(url)
        self.page.wait_for_selector("body[data-ready=yes]")
        return self.page


@pytest.fixture
def page(browser: Any) -> Iterator[Page]:
    opened = Page(browser)
    yield opened
    opened.page.close()


def test_the_run_table_lists_every_run_and_sorts_and_filters(server: str, page: Page) -> None:
    tab = page.open(server)
    paths = tab.eval_on_selector_all("#runs tbody tr", "rows => rows.map(row => row.dataset.path)")
    experiment = [f"experiments/faults/{level}/run-{run}" for level in ("deterministic", "stoch1", "stoch2", "stoch3",
                                                                         "stoch4") for run in (1, 2)]
    assert sorted(paths) == sorted(["chores/dishes-1", "odd/broken", "odd/hostile", "paper/stoch3-1",
                                    "paper/stoch3-2", *experiment])
    assert "cannot read this run" in tab.inner_text("tr[data-path='odd/broken']")
    assert tab.eval_on_selector_all("main a[href^='#/experiment']", "links => links.length") == 1
    tab.fill("#run-filter", "paper/")
    tab.click("th[data-key=seed]")
    tab.click("th[data-key=seed]")
    assert tab.eval_on_selector_all("#runs tbody tr", "rows => rows.map(row => row.dataset.path)") == [
        "paper/stoch3-2", "paper/stoch3-1"]
    tab.fill("#run-filter", "dishes")
    assert tab.eval_on_selector_all("#runs tbody tr", "rows => rows.length") == 1
    assert page.errors == []


def test_a_run_page_shows_its_whole_curve_its_tree_node_for_node_and_its_success(
    server: str, page: Page, root: Path
) -> None:
    started = time.perf_counter()
    tab = page.open(server + "#/run?path=paper/stoch3-1")
    tab.wait_for_selector("#curve .uplot")
    shown_s = time.perf_counter() - started
    points = tab.evaluate("document.querySelector('#curve').dataset.points")
    assert int(points) == log_rows(root / "paper" / "stoch3-1")
    plotted = tab.evaluate("window.evobtPlots[0].data[0].length")
    assert plotted == log_rows(root / "paper" / "stoch3-1")
    final = (root / "paper" / "stoch3-1" / "final.json").read_text()
    text = tab.inner_text("#best-tree-text")
    assert text in final and tab.eval_on_selector_all("#best-tree g.node", "nodes => nodes.length") == tree_length(
        text.split())
    assert "success" in tab.inner_text("#run-success")
    tab.click("#best-tree g.node.control >> nth=0")  # fold the root: only it stays
    assert tab.eval_on_selector_all("#best-tree g.node", "nodes => nodes.length") == 1
    print(f"run page: curve, tree and success shown {shown_s:.3f} s after opening")
    assert page.errors == []


def test_a_history_that_holds_a_script_shows_it_as_text(server: str, page: Page) -> None:
    tab = page.open(server + "#/run?path=odd/hostile")
    assert HOSTILE_TREE in tab.inner_text("#history")
    assert tab.evaluate("window.pwned") is None
    assert tab.eval_on_selector_all("main script", "nodes => nodes.length") == 0


def test_a_broken_run_shows_a_notice_and_the_rest_of_its_page(server: str, page: Page) -> None:
    tab = page.open(server + "#/run?path=odd/broken")
    notices = tab.inner_text("main")
    assert "meta.json" in notices and "final.json" in notices
    tab.wait_for_selector("#curve .uplot")


INNER_TEXTS = "items => items.map(item => item.innerText)"


def wait_until(tab: Any, expression: str, timeout_s: float = 30.0) -> None:
    """Until ``expression`` holds in the page (polled from here: the page's policy forbids
    the string evaluation of Playwright's own waiting)."""
    deadline = time.monotonic() + timeout_s
    while not tab.evaluate(expression):
        assert time.monotonic() < deadline, f"never held: {expression}"
        time.sleep(0.05)


def move_slider(tab: Any, step: int) -> None:
    tab.eval_on_selector("#tick-slider", f"(s) => {{ s.value = {step}; s.dispatchEvent(new Event('input')); }}")


def traced_statuses(tree: str, task: str, faults: str, seed: int, episode: int) -> dict[int, list[tuple[str, str]]]:
    """What ``evobt trace`` prints of each tick: the leaves that ran, with their letters."""
    printed = subprocess.run([sys.executable, "-m", "evobt", "trace", tree, "--task", task, "--faults", faults,
                              "--seed", str(seed), "--episode", str(episode)],
                             capture_output=True, text=True, check=True, timeout=120).stdout
    ticks = {}
    for line in printed.splitlines():
        match = re.match(r"^\s*(\d+)\s+(?:[\d.]+\s+)?(running|success|failure)\s+(.*)$", line)
        if match:
            words = match.group(3).split()
            ticks[int(match.group(1))] = list(zip(words[::2], words[1::2], strict=True))
    return ticks


def test_the_slider_at_tick_k_shows_what_evobt_trace_prints_at_tick_k_and_plays_fast(server: str, page: Page) -> None:
    tree = "f( task_done? s( localise up move_pick0 down pick f( have_block? localise ) up move_place down place ) )"
    expected = traced_statuses(tree, "pickplace", "stoch3", 0, 2)
    query = urlencode({"tree": tree, "task": "pickplace", "faults": "stoch3", "seed": 0, "episode": 2})
    tab = page.open(server + "#/episode?" + query)
    tab.wait_for_selector("#tick-slider")
    last = int(tab.get_attribute("#tick-slider", "max"))
    assert last + 1 == len(expected)
    assert "null" not in tab.inner_text("main") and "undefined" not in tab.inner_text("main")
    for k in (0, 3, last // 2, last):
        move_slider(tab, k)
        shown = [tuple(item.split()) for item in tab.eval_on_selector_all("#tick-leaves li", INNER_TEXTS)]
        assert [(name, status[0]) for name, status in shown] == expected[k + 1]
        coloured = tab.eval_on_selector_all(".play g.node[data-leaf]", "nodes => nodes.filter(n => n.dataset.status)")
        assert len(coloured) == len(expected[k + 1])
    move_slider(tab, 0)
    tab.select_option("#tick-speed", "50")
    started = time.perf_counter()
    tab.click("#tick-play")
    wait_until(tab, f"document.querySelector('#tick-slider').value == {min(last, 30)}", 20)
    rate = min(last, 30) / (time.perf_counter() - started)
    print(f"episode replay: {rate:.1f} ticks a second at 50 a second asked")
    assert page.errors == []


def test_a_live_run_curve_grows_while_it_learns(root: Path, server: str, page: Page) -> None:
    folder = root / "live" / "run"
    learning = subprocess.Popen([sys.executable, "-m", "evobt", "learn", "--faults", "stoch3", "--seed", "3",
                                 "--generations", "400", "--workers", "1", "--quiet", "--out", str(folder)],
                                stdout=subprocess.DEVNULL, stderr=subprocess.PIPE, text=True)
    try:
        deadline = time.monotonic() + 60
        while not (folder / "log.csv").exists() or log_rows(folder) < 2:
            assert time.monotonic() < deadline and learning.poll() is None
            time.sleep(0.1)
        tab = page.open(server + "#/run?path=live/run")
        assert "learning now" in tab.inner_text("#run-summary")
        first = int(tab.evaluate("document.querySelector('#curve').dataset.points"))
        wait_until(tab, f"Number(document.querySelector('#curve').dataset.points) > {first}", 30)
        grown = int(tab.evaluate("document.querySelector('#curve').dataset.points"))
        wait_until(tab, f"Number(document.querySelector('#curve').dataset.points) > {grown}"
                        " || document.querySelector('#run-summary').innerText.includes('finished')", 30)
    finally:
        _, errors = learning.communicate(timeout=300)
    assert learning.returncode == 0, errors  # the page read the folder and left the run alone
    wait_until(tab, "document.querySelector('#run-summary').innerText.includes('finished')", 30)
    assert int(tab.evaluate("document.querySelector('#curve').dataset.points")) == log_rows(folder)
    assert page.errors == []


def test_a_btcpp_log_replays_transition_by_transition(server: str, page: Page, tmp_path: Path) -> None:
    pytest.importorskip("behaviortreepy")
    log = tmp_path / "episode.btlog"
    subprocess.run([sys.executable, "-m", "evobt", "trace", "f( task_done? s( localise up move_pick0 ) )",
                    "--faults", "stoch3", "--episode", "1", "-o", str(log)], check=True, capture_output=True,
                   timeout=120)
    tab = page.open(server + "#/open")
    tab.set_input_files("#open-file", str(log))
    tab.wait_for_selector("#tick-slider")
    assert tab.eval_on_selector_all("#open-out g.node", "nodes => nodes.length") == 6
    last = int(tab.get_attribute("#tick-slider", "max"))
    move_slider(tab, last)
    assert "transition" in tab.inner_text("#tick-label")
    assert page.errors == []


def test_the_report_file_works_offline(root: Path, page: Page, tmp_path: Path) -> None:
    report = tmp_path / "report.html"
    subprocess.run([sys.executable, "-m", "evobt", "report", "--html", str(root), "-o", str(report)], check=True,
                   capture_output=True, timeout=120)
    page.page.route("**/*", lambda route: route.continue_() if route.request.url.startswith("file:") else route.abort())
    tab = page.open(report.as_uri())
    assert tab.eval_on_selector_all("#runs tbody tr", "rows => rows.length") >= 5
    tab.click("a[href='#/run?path=paper%2Fstoch3-1']")
    tab.wait_for_selector("body[data-ready=yes] #curve .uplot")
    assert int(tab.evaluate("document.querySelector('#curve').dataset.points")) == log_rows(root / "paper" / "stoch3-1")
    assert HOSTILE_TREE not in report.read_text().split("window.EVOBT_DATA", 1)[1].split("</script>", 1)[0]
    assert page.errors == []


def test_an_experiment_page_has_its_report_its_curves_and_a_link_to_every_run(server: str, page: Page) -> None:
    tab = page.open(server + "#/experiment?path=experiments/faults")
    assert tab.evaluate("window.evobtPlots[0].series.length") == 1 + 5  # episodes, then a curve per level
    claims = tab.eval_on_selector_all("#report table.claims tr", "rows => rows.length")
    assert claims == 1 + 5
    links = tab.eval_on_selector_all("table.condition-runs a", "links => links.map(link => link.hash)")
    assert len(links) == 10 and all(link.startswith("#/run?path=experiments%2Ffaults%2F") for link in links)
    tab.click("table.condition-runs a >> nth=0")
    tab.wait_for_selector("body[data-ready=yes] #curve .uplot")
    assert page.errors == []

"""Tidying the reported tree: every edit that only takes away, judged on common episodes."""

from __future__ import annotations

from evobt.evaluate.scoring import make_task_scorer
from evobt.genome.tokens import Tree
from evobt.gp.config import make_config
from evobt.gp.racing.tidy import one_child_nodes, take_aways, tidy
from evobt.gp.structure import StructureChecker
from evobt.tasks.pickplace.task import PickPlaceTask

FIG1 = "f( task_done? s( localise up f( have_block? s( tuck move_pick0 ) ) down pick move_place place ) )"


def tokens(text: str) -> Tree:
    return tuple(text.split())


def test_take_aways_remove_each_leaf_and_dissolve_each_one_child_node() -> None:
    edits = {option.tree: option.dissolves for option in take_aways(tokens("s( a f( b ) c )"))}
    assert edits == {
        tokens("s( f( b ) c )"): False, tokens("s( a f( ) c )"): False, tokens("s( a f( b ) )"): False,
        tokens("s( a b c )"): True,
    }
    merged = {option.tree for option in take_aways(tokens("s( a f( s( b c ) ) d )")) if option.dissolves}
    assert merged == {tokens("s( a b c d )")}  # the child's children join a parent of its kind
    assert {o.tree for o in take_aways(tokens("f( s( b c ) )")) if o.dissolves} == {tokens("s( b c )")}
    assert one_child_nodes(tokens("s( a f( s( b c ) ) f( d ) )")) == 2 and one_child_nodes(tokens(FIG1)) == 0


def scorer_for(faults: str):
    task = PickPlaceTask(1)
    score = make_task_scorer(task, faults, seed=7)

    def score_on(trees: list[Tree], base: int, count: int) -> list[list[float]]:
        values, _ = score([tree for tree in trees for _ in range(count)], [base + k for k in range(count)] * len(trees))
        return [list(values[k : k + count]) for k in range(0, len(values), count)]

    vocabulary = task.pools["scenario1"].vocabulary
    return score_on, StructureChecker(vocabulary.conditions, vocabulary.actions)


def test_a_stray_leaf_and_a_one_child_node_are_taken_away_and_nothing_else() -> None:
    cluttered = tokens(FIG1.replace("s( tuck move_pick0 )", "s( tuck tuck move_pick0 )").replace(
        "down pick", "f( down ) pick"))
    score_on, checker = scorer_for("deterministic")
    result = tidy(cluttered, score_on, checker, base=0, count=1)
    assert result.tree == tokens(FIG1) and result.edits == 2
    again = tidy(tokens(FIG1), score_on, checker, base=0, count=1)
    assert again.tree == tokens(FIG1) and again.edits == 0 and again.episodes == len(take_aways(tokens(FIG1))) + 1


def test_under_faults_a_leaf_goes_when_the_tree_does_better_without_it() -> None:
    """At stoch3 a second ``localise`` in a row costs its time in every episode: it goes. A
    second ``tuck`` does worse without it on these episodes (-0.16 +- 1.4): it stays."""
    score_on, checker = scorer_for("stoch3")
    doubled = tokens(FIG1.replace("localise", "localise localise"))
    result = tidy(doubled, score_on, checker, base=1000, count=20_000)
    assert result.tree == tokens(FIG1) and result.edits == 1
    tucked = tokens(FIG1.replace("s( tuck move_pick0 )", "s( tuck tuck move_pick0 )"))
    assert tidy(tucked, score_on, checker, base=1000, count=20_000).tree == tucked


def test_a_small_gain_within_its_noise_removes_a_leaf_and_a_small_loss_does_not() -> None:
    tree = tokens("s( a b c )")
    gains = {tokens("s( a c )"): 0.1, tokens("s( b c )"): -0.1}

    def score_on(trees: list[Tree], base: int, count: int) -> list[list[float]]:
        """Paired gains of +-1 around each option's mean: well within two standard errors."""
        return [[gains.get(option, -5.0) + (1.0 if k % 2 else -1.0) if option != tree else 0.0 for k in range(count)]
                for option in trees]

    checker = StructureChecker(("x?",), ("a", "b", "c"))
    result = tidy(tree, score_on, checker, base=0, count=100)
    assert result.tree == tokens("s( a c )") and result.edits == 1


def test_the_default_search_tidies_its_reported_tree_and_records_it() -> None:
    config = make_config({})
    assert config.tidy_episodes == 20_000
    assert make_config({"preset": "plan-alternatives-racing-polish-branches"}).tidy_episodes == 0


def test_a_report_counts_what_a_reader_would_strike_out() -> None:
    from evobt.experiments.tidiness import tidiness

    score_on, checker = scorer_for("deterministic")
    task = PickPlaceTask(1)
    scorer = make_task_scorer(task, "deterministic", seed=7)
    assert tidiness(tokens(FIG1), scorer, checker, 1).tidy
    cluttered = tidiness(tokens(FIG1.replace("down pick", "f( down ) pick")), scorer, checker, 1)
    assert cluttered.one_child_nodes == 1 and cluttered.gaining_take_aways >= 1 and not cluttered.tidy

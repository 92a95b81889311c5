"""Preconditions and effects of the paper's actions, as far as its conditions can say.

The reference vocabulary checks whether a cube is held, placed or the task done, and
(in the larger pools) whether the robot is localised or its arm tucked. It has no
condition for where the robot stands, where the head points, or which cube is held, so
those are *facts* here (``at_pick0``, ``head_up``, ``carrying0``, ...): the planner brings
them about with actions run unconditionally before the action that needs them
(``up move_place down`` before ``place``), never with a condition. The rules describe
the nominal case: what a transition does when no fault strikes. Scenario 2's cube lies
at one of the three pick tables and no condition says which: its picks are uncertain
rules that mark their table visited (``tried``), which the planner can try in turn.

Left out, because no plan needs them: picking at the place table, the distractor moves
and the arm moves other than ``tuck`` (which all only make things false).
"""

from __future__ import annotations

from evobt.tasks.planning import ActionRule, PlanningModel

TABLES = (0, 1, 2)
PLACES = (*(f"at_pick{table}" for table in TABLES), "at_place")
MOVES = {**{f"move_pick{table}": f"at_pick{table}" for table in TABLES}, "move_place": "at_place",
         "move_pick_s": "at_pick0", "move_place_s": "at_place"}
FACTS = ("head_up", "head_down", *PLACES, *(f"carrying{cube}" for cube in TABLES))
CARRYING = tuple(f"carrying{cube}" for cube in TABLES)
PLACED = tuple(f"cube{cube}_placed?" for cube in TABLES)


def _pick_tables(scenario: int, cube: int) -> tuple[int, ...]:
    """Where ``cube`` may lie: at its own table; in scenario 2 at any of the three, so a
    pick at one of them is uncertain, and marks its table visited either way."""
    if scenario == 2:
        return TABLES
    return (cube,) if scenario == 3 else (0,)


def _rules(scenario: int) -> list[ActionRule]:
    rules = [
        ActionRule("localise", makes_true=("localised?",)),
        ActionRule("tuck", makes_true=("tucked?", "not_have_block?"), makes_false=("have_block?", *CARRYING)),
        ActionRule("up", makes_true=("head_up",), makes_false=("head_down",)),
        ActionRule("down", makes_true=("head_down",), makes_false=("head_up",)),
    ]
    for move, place in MOVES.items():
        elsewhere = tuple(other for other in PLACES if other != place)
        for arm in ("tucked?", "have_block?"):  # ready to move: the arm tucked, or holding a cube
            rules.append(ActionRule(move, ("localised?", "head_up", arm), (place,), elsewhere))
    cubes = (0,) if scenario != 3 else TABLES
    for cube in cubes:
        tables = _pick_tables(scenario, cube)
        for table in tables:
            visited = f"table{table}_visited?"
            rules.append(ActionRule(
                "pick", ("localised?", "head_down", "tucked?", f"at_pick{table}"),
                ("have_block?", f"carrying{cube}", visited),
                ("tucked?", "not_have_block?", *PLACED), tried=visited if len(tables) > 1 else ""))
    for cube in cubes:
        done = ("task_done?",) if scenario != 3 else ()
        rules.append(ActionRule(
            "place", ("have_block?", f"carrying{cube}", "localised?", "head_down", "at_place"),
            (f"cube{cube}_placed?", "not_have_block?", *done), ("have_block?", f"carrying{cube}")))
    return rules


def planning_model(scenario: int) -> PlanningModel:
    """Scenario 3's goal is each cube placed in turn: ``task_done?`` has no one action
    that makes it true, since ``cubeN_placed?`` is false while another cube is held."""
    goal = ("task_done?",) if scenario != 3 else PLACED
    return PlanningModel(goal, tuple(_rules(scenario)), FACTS)

"""Running evobt trees in other behavior-tree libraries, on evobt's own simulator.

``btcpp_engine`` runs the exported XML in BehaviorTree.CPP (through ``behaviortreepy``),
``pytrees_engine`` builds py_trees 2.x trees. Both are evaluators (``--engine btcpp``,
``--engine pytrees``); their packages are optional and imported only when used.
"""

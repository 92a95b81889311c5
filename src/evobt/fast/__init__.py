"""Compiled code: the pick-and-place evaluator "fast" here, the GP's variation in :mod:`.variation`.

The evaluator runs the whole episode loop in C and gives the same results as the
readable ``reference`` engine, bit for bit (the differential tests compare them tree by
tree), over a hundred times faster. Each extension is optional: when the evaluator's was
not built, this package still imports but has none of the names below, and evobt runs on
``reference``.

API (``settings`` is a :class:`~evobt.tasks.pickplace.settings.PickPlaceSettings`; a tree
is a sequence of tokens, or the ``bytes`` of :func:`encode`, which skips the token look-up):

- ``FastEvaluator().score(tree, settings, seed, episodes)`` -> ``(fitness, completed)``:
  the :class:`~evobt.evaluate.evaluators.Evaluator` protocol, one tree on many episodes.
- ``score_batch(trees, settings, seed, episodes)`` -> ``(fitness, completed)``: entry ``k``
  is ``trees[k]`` in episode ``episodes[k]``; both lists as long as ``trees``. One call for
  a whole generation avoids the per-call overhead; trees are compiled inside the call
  (microseconds), and a tree object repeated in a row is compiled once.
- ``score_each(trees, settings, seed, episodes)`` -> per tree ``(fitness, completed)``:
  every tree on the same episodes, in one call.
- ``encode(tree)`` -> ``bytes`` and ``decode(codes)`` -> tokens; ``TOKENS[code]`` is the
  token of a code.

Trees nested deeper than the compiled recursion allows (5000 levels) are scored by the
readable engine instead, with the same results.

Episode ``k`` draws from the stream of ``(seed, k)`` as everywhere in evobt, so results do
not depend on batching or order. The GIL is released while episodes run, so threads
scoring separate batches use separate cores.

The GP's inner loops (offspring, survivor tournament, cache requests) have compiled
versions too, in :mod:`evobt.fast.variation`; :mod:`evobt.gp.compiled` says when they are
used.
"""

import contextlib

# Not built: ``from evobt.fast import FastEvaluator`` raises ImportError, the other modules still load.
with contextlib.suppress(ImportError):
    from evobt.fast.evaluator import TOKENS as TOKENS
    from evobt.fast.evaluator import FastEvaluator as FastEvaluator
    from evobt.fast.evaluator import decode as decode
    from evobt.fast.evaluator import encode as encode
    from evobt.fast.evaluator import score_batch as score_batch
    from evobt.fast.evaluator import score_each as score_each

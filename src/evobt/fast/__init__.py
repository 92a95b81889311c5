"""The compiled evaluator: the whole pick-and-place episode loop in C, registered as "fast".

It gives the same results as the readable ``reference`` engine, bit for bit (the
differential tests compare them tree by tree), over a hundred times faster. Importing
this package raises :class:`ImportError` when the extension was not built; evobt then
runs on ``reference``.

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
"""

from evobt.fast.evaluator import TOKENS, FastEvaluator, decode, encode, score_batch, score_each

__all__ = ["TOKENS", "FastEvaluator", "decode", "encode", "score_batch", "score_each"]

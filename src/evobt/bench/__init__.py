"""``evobt bench``: how fast each evaluator scores the standard benchmark set, and a learning run."""

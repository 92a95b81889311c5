"""Fitting a task's cheap model from its detailed episodes (``evobt model fit``), checking
it (``evobt model check``) and the loop that learns through it (``evobt learn --via-model``)."""

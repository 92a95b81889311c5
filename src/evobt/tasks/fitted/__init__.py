"""A cheap model of a task fitted from its detailed episodes (``evobt model fit``,
``--task model:PATH``): what the episodes record, the model made from them, and the
task that plays it."""

"""The paper's experiments: many learning runs per condition, run in parallel, reported."""

from evobt.experiments.definitions import EXPERIMENTS, Condition, Experiment, experiment, task_faults_experiment
from evobt.experiments.runner import ExperimentResult, run_experiment

__all__ = [
    "EXPERIMENTS",
    "Condition",
    "Experiment",
    "ExperimentResult",
    "experiment",
    "run_experiment",
    "task_faults_experiment",
]

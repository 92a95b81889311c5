"""Learning runs in run folders: start, checkpoint, resume, write results."""

from evobt.learn.population import last_population
from evobt.learn.session import RunResult, learn, resume

__all__ = ["RunResult", "last_population", "learn", "resume"]

"""Learning runs in run folders: start, checkpoint, resume, write results."""

from evobt.learn.session import RunResult, learn, resume

__all__ = ["RunResult", "learn", "resume"]

"""The four statuses a node can have."""

from enum import IntEnum


class Status(IntEnum):
    """INVALID means never ticked or halted since; conditions never return RUNNING."""

    INVALID = 0
    RUNNING = 1
    SUCCESS = 2
    FAILURE = 3

"""Errors a user can cause.

Every problem with input (a tree, a flag, a file) raises :class:`EvobtError`; the
command line prints its message on one line and exits with code 2. Anything else that
escapes is a bug in evobt, not in the input.
"""


class EvobtError(ValueError):
    """A problem with user input, described in one line."""


class TreeError(EvobtError):
    """A token list that is not a tree, or breaks a structural rule."""

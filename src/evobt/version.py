"""The version of evobt, at the bottom of the layers so that every part can record it."""

__version__ = "0.15.0"

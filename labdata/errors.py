"""Exceptions shared by every bitrock package except ``dem`` (which has its own).

Every error a user can cause carries the place (file, line, channel or argument),
the bad value and what is allowed, so the CLI can print it without a traceback.
"""
from __future__ import annotations

__all__ = ["BitrockError", "FormatError", "UnitError", "InputError", "QCError"]


class BitrockError(Exception):
    """Base class of every user-facing bitrock error."""


class FormatError(BitrockError, ValueError):
    """A file cannot be parsed.

    Parameters
    ----------
    path : str
        The file that failed.
    problem : str
        What is wrong, in words.
    line : int, optional
        1-based line number in a text file, when known.
    channel : str, optional
        Column, channel or sheet name, when known.
    """

    def __init__(self, path, problem, line=None, channel=None):
        self.path = str(path) if path is not None else "<input>"
        self.problem = problem
        self.line = line
        self.channel = channel
        where = self.path
        if line is not None:
            where += f", line {line}"
        if channel is not None:
            where += f", channel {channel!r}"
        super().__init__(f"{where}: {problem}")


class UnitError(BitrockError, ValueError):
    """An unknown unit, or a unit of the wrong dimension for a quantity."""


class InputError(BitrockError, ValueError):
    """An analysis was given data it cannot turn into an honest number
    (too few cycles, no motion, clipped signal, inconsistent metadata, ...)."""


class QCError(InputError):
    """A record failed a quality check that the caller asked to be fatal."""

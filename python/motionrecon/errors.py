"""Exceptions raised by motionrecon.

Every error that bad input can cause is one of these (all are ``ValueError``
subclasses), raised before any output is written. The C++ core's errors are
translated into them by the ``_core`` module.
"""

from __future__ import annotations

__all__ = ["MotionreconError", "InvalidArgumentError", "FileFormatError"]


class MotionreconError(ValueError):
    """Base class of all motionrecon errors."""


class InvalidArgumentError(MotionreconError):
    """An argument is inconsistent or out of range; the message names it."""


class FileFormatError(MotionreconError):
    """A file cannot be read or parsed.

    Attributes:
        path: the file, as given.
        line: the 1-based line of the problem, or 0 when it concerns the whole file.
    """

    def __init__(self, message: str, path: str | None = None, line: int = 0) -> None:
        super().__init__(message)
        self.path = path
        self.line = line

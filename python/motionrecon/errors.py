"""Exceptions raised by motionrecon.

Every error that bad input can cause is one of these (all are ``ValueError``
subclasses; an argument of the wrong type raises :class:`ArgumentTypeError`, which is
also a ``TypeError``), raised before any output is written. The C++ core's and the
bindings' errors are translated into them by the ``_core`` module. (A call whose
arguments match none of a ``_core`` function's signatures still gets pybind11's own
``TypeError``: the package's functions check their arguments before they get there.)
"""

from __future__ import annotations

__all__ = ["MotionreconError", "InvalidArgumentError", "ArgumentTypeError", "FileFormatError"]


class MotionreconError(ValueError):
    """Base class of all motionrecon errors."""


class InvalidArgumentError(MotionreconError):
    """An argument is inconsistent or out of range; the message names it."""


class ArgumentTypeError(InvalidArgumentError, TypeError):
    """An argument is of the wrong type (e.g. a string where a list of names is expected)."""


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

"""The exception hierarchy shared by every layer.

Every error mocapflow raises on purpose derives from :class:`MocapflowError`, so
a caller (the CLI, the server, a notebook) can tell "bad input" from a bug.
"""

from __future__ import annotations

__all__ = ["MocapflowError", "ParameterError", "FormatError", "GraphError"]


class MocapflowError(Exception):
    """Base class of all mocapflow errors."""


class ParameterError(MocapflowError, ValueError):
    """A function was called with an impossible argument (shape, range, mode...)."""


class FormatError(MocapflowError):
    """A file could not be read or written.

    Parameters
    ----------
    message : str
        What is wrong, in words.
    path : str, optional
        The file concerned.
    line : int, optional
        1-based line number in a text file.
    offset : int, optional
        Byte offset in a binary file.
    """

    def __init__(self, message: str, path: str | None = None, *,
                 line: int | None = None, offset: int | None = None) -> None:
        self.message = message
        self.path = None if path is None else str(path)
        self.line = line
        self.offset = offset
        where = []
        if self.path is not None:
            where.append(self.path)
        if line is not None:
            where.append(f"line {line}")
        if offset is not None:
            where.append(f"byte {offset}")
        super().__init__(f"{': '.join([', '.join(where), message]) if where else message}")


class GraphError(MocapflowError):
    """A data-flow graph is invalid or failed to load.

    Parameters
    ----------
    message : str
        A summary.
    problems : list, optional
        Every problem found, each an object or dict naming its node and pin.
    """

    def __init__(self, message: str, problems: list | None = None) -> None:
        self.message = message
        self.problems = list(problems or [])
        text = message
        if self.problems:
            text += "".join(f"\n  - {p}" for p in self.problems)
        super().__init__(text)

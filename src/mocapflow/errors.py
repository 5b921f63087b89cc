"""The exception hierarchy shared by every layer.

Every error mocapflow raises on purpose derives from :class:`MocapflowError`, so
a caller (the CLI, the server, a notebook) can tell "bad input" from a bug.
"""

from __future__ import annotations

__all__ = ["MocapflowError", "ParameterError", "UnknownNameError", "FormatError", "GraphError"]


class MocapflowError(Exception):
    """Base class of all mocapflow errors."""


class ParameterError(MocapflowError, ValueError):
    """A function was called with an impossible argument (shape, range, mode...)."""


class UnknownNameError(ParameterError, KeyError):
    """A name (marker, analog or recording channel) that is not there; the message names the close ones
    (:func:`difflib.get_close_matches`, also on the names without their ``Subject:`` prefix).

    Parameters
    ----------
    what : str
        What was looked up (``"marker"``, ``"channel"``).
    name : str
        The name asked for.
    names : list of str
        The names there are.

    >>> raise UnknownNameError("channel", "LKneeAngle", ["LKneeAngles", "RKneeAngles", "LHipAngles"])
    Traceback (most recent call last):
    ...
    mocapflow.errors.UnknownNameError: unknown channel 'LKneeAngle'; did you mean 'LKneeAngles', 'RKneeAngles', \
'LHipAngles'? (3 channels)
    """

    def __init__(self, what: str, name: object, names: list[str]) -> None:
        import difflib

        self.name = name
        names = [str(n) for n in names]
        self.close = difflib.get_close_matches(str(name), names, n=3)
        bare = str(name).rsplit(":", 1)[-1]   # a Vicon "Subject:" prefix aside
        self.close += [n for n in names if ":" in n and n not in self.close
                       and difflib.get_close_matches(bare, [n.rsplit(":", 1)[-1]])][:3 - len(self.close)]
        hint = f"did you mean {', '.join(map(repr, self.close))}?" if self.close else \
            f"{what}s: {', '.join(map(str, names[:20]))}{' ...' if len(names) > 20 else ''}"
        self.message = f"unknown {what} {name!r}; {hint} ({len(names)} {what}{'' if len(names) == 1 else 's'})"
        super().__init__(self.message)

    def __str__(self) -> str:   # KeyError's own str() would quote the message
        return self.message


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

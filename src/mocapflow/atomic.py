"""Atomic file writes: write to a temporary file beside the target, then rename.

A reader never sees a half-written file, and a crash or a kill during a write
leaves the previous file intact. The file gets the permissions a plain ``open`` would
give it (``0o666`` less the umask), or keeps those of the file it replaces: the
temporary file's own are owner-only. Every writer in mocapflow goes through
:func:`atomic_write` (text or bytes) or :func:`atomic_path` (for libraries such as
ezc3d that insist on writing to a path themselves).
"""

from __future__ import annotations

import contextlib
import os
import tempfile
from pathlib import Path
from typing import IO, Iterator

__all__ = ["atomic_write", "atomic_path"]


def _umask() -> int:
    """The process's umask, read without changing it where Linux tells it (``/proc``)."""
    try:
        for line in Path("/proc/self/status").read_text().splitlines():
            if line.startswith("Umask:"):
                return int(line.split()[1], 8)
    except (OSError, ValueError):
        pass
    mask = os.umask(0o022)  # elsewhere: set and restore (the one moment it differs is this line's)
    os.umask(mask)
    return mask


def _mode_for(target: Path) -> int:
    try:
        return target.stat().st_mode & 0o7777
    except FileNotFoundError:
        return 0o666 & ~_umask()


@contextlib.contextmanager
def atomic_path(path: str | os.PathLike, suffix: str | None = None) -> Iterator[Path]:
    """Yield a temporary path in the target's folder; on success rename it onto ``path``.

    The temporary file keeps the target's suffix (``suffix`` overrides it), as some
    writers choose the format from it. On an exception the temporary file is removed
    and ``path`` is untouched.

    Parameters
    ----------
    path : str or os.PathLike
        The file to write.
    suffix : str, optional
        The temporary file's suffix, instead of the target's.

    Yields
    ------
    pathlib.Path
        The temporary path, to write to.
    """
    target = Path(path)
    target.parent.mkdir(parents=True, exist_ok=True)
    fd, tmp = tempfile.mkstemp(prefix=f".{target.name}.", suffix=suffix if suffix is not None else target.suffix
                               + ".tmp" + target.suffix, dir=target.parent)
    os.close(fd)
    tmp_path = Path(tmp)
    try:
        yield tmp_path
        os.chmod(tmp_path, _mode_for(target))
        os.replace(tmp_path, target)
    except BaseException:
        with contextlib.suppress(FileNotFoundError):
            tmp_path.unlink()
        raise


@contextlib.contextmanager
def atomic_write(path: str | os.PathLike, mode: str = "w", encoding: str | None = "utf-8",
                 newline: str | None = None) -> Iterator[IO]:
    """Open a temporary file for writing (``"w"`` text or ``"wb"`` bytes); rename onto ``path`` on success.

    The data are flushed and fsync'ed before the rename.

    Parameters
    ----------
    path : str or os.PathLike
        The file to write.
    mode : {"w", "wb"}
        Text or bytes.
    encoding : str, optional
        The text encoding (text mode only).
    newline : str, optional
        As for :func:`open` (text mode only).

    Yields
    ------
    file object
        The temporary file, open for writing.
    """
    if mode not in ("w", "wb"):
        raise ValueError(f"atomic_write mode must be 'w' or 'wb', got {mode!r}")
    with atomic_path(path) as tmp:
        kwargs = {} if "b" in mode else {"encoding": encoding, "newline": newline}
        with open(tmp, mode, **kwargs) as fh:
            yield fh
            fh.flush()
            os.fsync(fh.fileno())

"""Dataset: the recordings under a folder or glob, listed with their headers only.

>>> from mocapflow.io.dataset import Dataset
>>> ds = Dataset("/data/cmu/**/*.bvh")          # doctest: +SKIP
>>> [e.metadata["n_frames"] for e in ds]        # headers only, no samples parsed  # doctest: +SKIP

Iterating gives lazy :class:`~mocapflow.data.Recording` objects (samples parsed on
first access). Files whose header cannot be read are kept in ``errors`` (path ->
message) rather than stopping the listing.
"""

from __future__ import annotations

import glob as _glob
import warnings
from pathlib import Path

from mocapflow.data.recording import Recording
from mocapflow.errors import MocapflowError, ParameterError

__all__ = ["Dataset"]


class Dataset:
    """Recordings under ``root`` (a folder, searched recursively, or a glob pattern).

    Parameters
    ----------
    root : str or path
        A folder (every file of a known extension below it) or a glob such as
        ``"data/**/*.c3d"``.
    formats : list of str, optional
        Keep only these formats (``["bvh", "c3d"]``).
    """

    def __init__(self, root, formats=None) -> None:
        from mocapflow import io as mio

        known = {ext: f.name for f in mio.formats() for ext in f.extensions}
        root_s = str(root)
        if any(ch in root_s for ch in "*?["):
            paths = [Path(p) for p in _glob.glob(root_s, recursive=True)]
        else:
            base = Path(root)
            if not base.is_dir():
                raise ParameterError(f"dataset root {root_s!r} is neither a folder nor a glob pattern")
            paths = [p for p in base.rglob("*")]
        paths = sorted(p for p in paths if p.is_file() and p.suffix.lower() in known)
        if formats is not None:
            wanted = {f.lower() for f in formats}
            paths = [p for p in paths if known[p.suffix.lower()] in wanted]
        self.root = root_s
        self.errors: dict[str, str] = {}
        self._items: list[Recording] = []
        for p in paths:
            try:
                with warnings.catch_warnings():
                    warnings.simplefilter("ignore")
                    self._items.append(mio.open(p))
            except MocapflowError as exc:
                self.errors[str(p)] = str(exc)

    def __len__(self) -> int:
        return len(self._items)

    def __iter__(self):
        return iter(self._items)

    def __getitem__(self, i: int) -> Recording:
        return self._items[i]

    @property
    def paths(self) -> list[str]:
        return [r.path for r in self._items]

    def headers(self) -> list[dict]:
        """The metadata of every recording (no samples read)."""
        return [dict(r.metadata) for r in self._items]

    def __repr__(self) -> str:
        return f"Dataset({self.root!r}, {len(self)} recordings, {len(self.errors)} unreadable)"

"""Dataset: the recordings under a folder or glob, local or on any fsspec store, listed with their headers only.

>>> from mocapflow.io.dataset import Dataset, find
>>> ds = Dataset("/data/cmu/**/*.bvh")          # doctest: +SKIP
>>> [e.metadata["n_frames"] for e in ds]        # headers only, no samples parsed  # doctest: +SKIP
>>> find("https://lab.example.org/walks/")      # the motion files of a remote folder  # doctest: +SKIP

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

__all__ = ["Dataset", "find"]


def find(root, formats=None) -> list[str]:
    """The motion files under ``root``, sorted: local paths, or URLs for an fsspec URL.

    Parameters
    ----------
    root : str or path
        A folder (every file of a known extension below it), a glob such as
        ``"data/**/*.c3d"`` or one file; any of them may be an fsspec URL
        (``"s3://lab/walks/**/*.c3d"``, ``"https://host/data/"``: a folder there is listed recursively).
    formats : list of str, optional
        Keep only these formats (``["bvh", "c3d"]``).

    Raises
    ------
    ParameterError
        If ``root`` is neither a folder, a file nor a glob, or its store cannot be listed.
    """
    from mocapflow import io as mio
    from mocapflow.io.sources import is_url

    known = {ext: f.name for f in mio.formats() for ext in f.extensions}
    root_s = str(root)
    glob = any(ch in root_s for ch in "*?[")
    if is_url(root_s):
        import fsspec

        try:
            fs, base = fsspec.core.url_to_fs(root_s)
            listed = fs.glob(base) if glob else fs.find(base) if fs.isdir(base) else [base] if fs.isfile(base) \
                else None
        except (ImportError, ValueError, OSError) as exc:
            raise ParameterError(f"cannot list {root_s!r}: {type(exc).__name__}: {exc}") from None
        if listed is None:
            raise ParameterError(f"dataset root {root_s!r} is neither a folder, a file nor a glob pattern")
        paths = [(fs.unstrip_protocol(p), p) for p in listed]
    elif glob:
        paths = [(p, p) for p in _glob.glob(root_s, recursive=True) if Path(p).is_file()]
    else:
        base = Path(root_s)
        if base.is_file():
            paths = [(root_s, root_s)]
        elif base.is_dir():
            paths = [(str(p), str(p)) for p in base.rglob("*") if p.is_file()]
        else:
            raise ParameterError(f"dataset root {root_s!r} is neither a folder, a file nor a glob pattern")
    wanted = None if formats is None else {f.lower() for f in formats}
    return sorted(name for name, bare in paths if known.get(Path(bare.split("?", 1)[0]).suffix.lower())
                  and (wanted is None or known[Path(bare.split("?", 1)[0]).suffix.lower()] in wanted))


class Dataset:
    """Recordings under ``root`` (a folder, searched recursively, or a glob pattern; local or a URL).

    Parameters
    ----------
    root : str or path
        A folder (every file of a known extension below it) or a glob such as
        ``"data/**/*.c3d"``; see :func:`find`.
    formats : list of str, optional
        Keep only these formats (``["bvh", "c3d"]``).
    """

    def __init__(self, root, formats=None) -> None:
        from mocapflow import io as mio

        root_s = str(root)
        paths = find(root, formats)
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
        """The path of each recording, in the dataset's order."""
        return [r.path for r in self._items]

    def headers(self) -> list[dict]:
        """The metadata of every recording (no samples read)."""
        return [dict(r.metadata) for r in self._items]

    def __repr__(self) -> str:
        return f"Dataset({self.root!r}, {len(self)} recordings, {len(self.errors)} unreadable)"

"""Sources: deliver a file named by a local path or any fsspec URL to local disk.

Local paths and ``file://`` URLs are used in place (never copied, never
modified). Other protocols (``memory://``, ``s3://``, ``https://``...) are copied
once into a cache folder (``$MOCAPFLOW_CACHE`` or ``~/.cache/mocapflow``), under
a name derived from the URL and the remote size and modification stamp, so a
changed remote file is fetched again.
"""

from __future__ import annotations

import hashlib
import os
from pathlib import Path

from mocapflow.atomic import atomic_write
from mocapflow.errors import FormatError

__all__ = ["fetch", "is_url", "default_cache_dir"]


def is_url(path) -> bool:
    """True for ``protocol://...`` strings (Windows drive letters are not URLs).

    Parameters
    ----------
    path : object
        A path or URL.

    Returns
    -------
    bool
    """
    s = str(path)
    return "://" in s and len(s.split("://", 1)[0]) > 1


def default_cache_dir() -> Path:
    """Where remote files are cached: ``$MOCAPFLOW_CACHE``, else ``~/.cache/mocapflow``."""
    return Path(os.environ.get("MOCAPFLOW_CACHE", Path.home() / ".cache" / "mocapflow"))


def fetch(path_or_url, cache_dir=None) -> Path:
    """A local path holding the content of ``path_or_url``.

    Parameters
    ----------
    path_or_url : str or os.PathLike
        A local path, or an fsspec URL (``s3://``, ``https://``, ...).
    cache_dir : str or os.PathLike, optional
        Where a URL's content is kept; ``None`` for :func:`default_cache_dir`.

    Returns
    -------
    pathlib.Path

    Raises
    ------
    FormatError
        If the file does not exist or cannot be fetched.
    """
    if not is_url(path_or_url):
        p = Path(path_or_url)
        if not p.is_file():
            raise FormatError("no such file" if not p.exists() else "not a file", str(p))
        return p
    import fsspec

    url = str(path_or_url)
    try:
        fs, fpath = fsspec.core.url_to_fs(url)
    except (ValueError, ImportError) as exc:
        raise FormatError(f"cannot open URL: {exc}", url) from None
    protocols = (fs.protocol,) if isinstance(fs.protocol, str) else tuple(fs.protocol)
    if "file" in protocols or "local" in protocols:
        return fetch(fpath)
    try:
        info = fs.info(fpath)
    except (FileNotFoundError, OSError) as exc:
        raise FormatError(f"cannot fetch: {exc}", url) from None
    stamp = f"{url}|{info.get('size')}|{info.get('mtime') or info.get('LastModified') or info.get('ETag') or info.get('created')}"
    key = hashlib.sha256(stamp.encode()).hexdigest()[:16]
    cache = Path(cache_dir) if cache_dir is not None else default_cache_dir()
    name = Path(fpath).name or "download"
    local = cache / key / name
    if local.is_file() and (info.get("size") is None or local.stat().st_size == info.get("size")):
        return local
    with fs.open(fpath, "rb") as src, atomic_write(local, "wb") as dst:
        while True:
            block = src.read(1 << 20)
            if not block:
                break
            dst.write(block)
    return local

"""Result caching: keys (what a result depends on) separate from stores (where results live).

A job's key is a hash of its node type id and version, its settings and the
keys of its inputs (:func:`job_key`), so changing one setting changes the keys
of that node and of everything downstream, and nothing else. A source item's
key is its source's key, its index and, for small scalar items, their value.

Stores: :class:`MemoryCache` (LRU, bounded by entries and by bytes) and
:class:`NoCache` (caching switched off). Any object with ``get(key)`` →
value or :data:`MISS` and ``put(key, value)`` can serve.
"""

from __future__ import annotations

import hashlib
import json
import sys
import threading
from collections import OrderedDict
from typing import Any

__all__ = ["MISS", "static_key", "job_key", "item_key", "MemoryCache", "NoCache", "size_of"]

MISS = object()
"""Returned by a store's ``get`` when it has no entry."""


def _digest(text: str) -> str:
    return hashlib.blake2b(text.encode(), digest_size=16).hexdigest()


def static_key(node_type: str, version: int, settings: dict) -> str:
    """The part of a node's key known before running: type, version and settings.

    Parameters
    ----------
    node_type : str
        The node type's id.
    version : int
        Its version.
    settings : dict
        The node's settings (JSON-able).

    Returns
    -------
    str
        A hex digest.
    """
    return _digest(json.dumps([node_type, version, settings], sort_keys=True, default=str))


def job_key(static: str, input_keys: tuple) -> str:
    """The key of one firing: the node's static key and its inputs' keys (by pin, in order).

    Parameters
    ----------
    static : str
        The node's :func:`static_key`.
    input_keys : tuple of str
        The keys of the values on its inputs.

    Returns
    -------
    str
    """
    return _digest(static + "|" + "|".join(map(str, input_keys)))


def item_key(source: str, index: int, value: Any) -> str:
    """The key of item ``index`` of a source; small scalar items (paths, numbers) add their value.

    Parameters
    ----------
    source : str
        The source node's path.
    index : int
        The item's position in the stream.
    value : object
        The item.

    Returns
    -------
    str
    """
    fingerprint = repr(value) if isinstance(value, (str, int, float, bool)) or hasattr(value, "__fspath__") \
        else type(value).__qualname__
    return _digest(f"{source}|{index}|{fingerprint}")


def size_of(value: Any) -> int:
    """Approximate bytes held by a value (``nbytes`` of arrays, recursing into tuples and lists).

    Parameters
    ----------
    value : object
        Any value.

    Returns
    -------
    int
    """
    if hasattr(value, "nbytes"):
        return int(value.nbytes)
    if isinstance(value, (tuple, list)):
        return sum(size_of(v) for v in value) + sys.getsizeof(value)
    return sys.getsizeof(value)


class NoCache:
    """The store that keeps nothing."""

    enabled = False

    def get(self, key: str) -> Any:
        """Always :data:`MISS`: nothing is stored.

        Parameters
        ----------
        key : str
            A :func:`job_key`.

        Returns
        -------
        object
        """
        return MISS

    def put(self, key: str, value: Any) -> None:
        """Drop ``value``: nothing is stored.

        Parameters
        ----------
        key : str
            A :func:`job_key`.
        value : object
            The value.
        """
        pass


class MemoryCache:
    """An in-memory LRU store bounded by ``max_entries`` and ``max_bytes`` (either may be ``None``).

    Examples
    --------
    >>> c = MemoryCache(max_entries=2)
    >>> c.put("a", 1); c.put("b", 2); c.put("c", 3)
    >>> c.get("a") is MISS, c.get("c"), len(c)
    (True, 3, 2)
    """

    enabled = True

    def __init__(self, max_entries: int | None = 10_000, max_bytes: int | None = 1 << 30) -> None:
        self.max_entries = max_entries
        self.max_bytes = max_bytes
        self.bytes = 0
        self._data: OrderedDict[str, tuple[Any, int]] = OrderedDict()
        self._lock = threading.Lock()

    def get(self, key: str) -> Any:
        """The value stored under ``key`` (now the most recently used), or :data:`MISS`.

        Parameters
        ----------
        key : str
            A :func:`job_key`.

        Returns
        -------
        object
        """
        with self._lock:
            entry = self._data.get(key)
            if entry is None:
                return MISS
            self._data.move_to_end(key)
            return entry[0]

    def put(self, key: str, value: Any) -> None:
        """Store ``value`` under ``key``, evicting the least recently used entries beyond the bounds.

        A value larger than ``max_bytes`` on its own is not stored.

        Parameters
        ----------
        key : str
            A :func:`job_key`.
        value : object
            The value.
        """
        size = size_of(value)
        if self.max_bytes is not None and size > self.max_bytes:
            return
        with self._lock:
            old = self._data.pop(key, None)
            if old is not None:
                self.bytes -= old[1]
            self._data[key] = (value, size)
            self.bytes += size
            while self._data and ((self.max_entries is not None and len(self._data) > self.max_entries)
                                  or (self.max_bytes is not None and self.bytes > self.max_bytes)):
                _, (_, freed) = self._data.popitem(last=False)
                self.bytes -= freed

    def clear(self) -> None:
        """Remove every entry."""
        with self._lock:
            self._data.clear()
            self.bytes = 0

    def __len__(self) -> int:
        return len(self._data)

"""A run's state from its events, aggregated: what the workbench shows, in memory that does not
grow with the events.

Each node keeps one byte per item (the state of its job for that item) and counts of its jobs by
state; the run keeps one byte per item (whether the item is through) and its counts. An item is
*through* when every per-item node of the plan has ended it, or when one of its jobs failed, was
skipped or cancelled and none is queued or running any more (a failure at the source, or a cancel,
leaves the later nodes without a job for it). A late WebSocket gets this state instead of every
event since the start.
"""

from __future__ import annotations

from typing import Any

__all__ = ["RunTally", "NodeTally", "STATES"]

STATES = ("queued", "started", "finished", "cached", "failed", "skipped", "cancelled")
"""The job states a node's counts are kept by (a job's last event of these kinds)."""

_CODE = {kind: code for code, kind in enumerate(STATES, start=1)}
_ACTIVE = {_CODE["queued"], _CODE["started"]}
_BROKEN = {_CODE["failed"], _CODE["skipped"], _CODE["cancelled"]}


class NodeTally:
    """One node's jobs: per item state codes, counts by state, its once-only job, progress, warnings."""

    __slots__ = ("codes", "counts", "once", "progress", "warnings", "version")

    def __init__(self) -> None:
        self.codes = bytearray()
        self.counts = dict.fromkeys(STATES, 0)
        self.once: str | None = None
        self.progress: tuple[float, float] | None = None
        self.warnings = 0
        self.version = 0

    def code(self, item: int) -> int:
        """The state code of ``item``'s job (0: none yet, else 1 + its index in :data:`STATES`).

        Parameters
        ----------
        item : int
            The item's index (0-based).

        Returns
        -------
        int
        """
        return self.codes[item] if item < len(self.codes) else 0

    def set(self, item: int, kind: str) -> None:
        """Record that ``item``'s job is now in state ``kind`` (one of :data:`STATES`), moving the counts.

        Parameters
        ----------
        item : int
            The item's index (0-based).
        kind : str
            One of :data:`STATES`.
        """
        if item >= len(self.codes):
            self.codes.extend(bytes(item + 1 - len(self.codes)))
        old = self.codes[item]
        if old:
            self.counts[STATES[old - 1]] -= 1
        self.codes[item] = _CODE[kind]
        self.counts[kind] += 1

    def to_dict(self) -> dict[str, Any]:
        """``{"per_item", "counts", "once", "progress", "warnings"}``: ``counts`` of its per-item jobs by
        their state now (``queued`` and ``started`` are those in flight), ``once`` the state of its
        once-only job (``None`` without one), ``progress`` ``[value, max]`` of its last report."""
        return {"per_item": bool(self.codes), "counts": dict(self.counts), "once": self.once,
                "progress": list(self.progress) if self.progress else None, "warnings": self.warnings}


class RunTally:
    """The aggregated state of one run, fed its events in order (not thread-safe: the caller locks)."""

    def __init__(self, per_item: list[str]) -> None:
        self.per_item = list(per_item)
        self.nodes: dict[str, NodeTally] = {}
        self.done = bytearray()  # per item: 1 once it is through
        self.through = 0
        self.version = 0

    def node(self, path: str) -> NodeTally:
        """The tally of the node at ``path`` (``group/node`` inside groups), made on first use.

        Parameters
        ----------
        path : str
            The node's path in the flattened graph.

        Returns
        -------
        NodeTally
        """
        tally = self.nodes.get(path)
        if tally is None:
            tally = self.nodes[path] = NodeTally()
        return tally

    def add(self, kind: str, node: str | None, item: int | None, data: dict | None) -> None:
        """Count one event (of :data:`mocapflow.flow.events.KINDS`).

        Parameters
        ----------
        kind : str
            The event's kind: a job state of :data:`STATES`, ``"progress"`` or ``"log"`` (its warnings
            counted); other kinds are ignored.
        node : str or None
            The node's path (``None``: a run event, ignored).
        item : int or None
            The item (``None``: the node's once-only job).
        data : dict or None
            The event's data (``value`` and ``max`` of a progress, ``level`` of a log).
        """
        if node is None:
            return
        if kind == "progress":
            value, top = (data or {}).get("value"), (data or {}).get("max")
            tally = self.node(node)
            tally.progress = (float(value or 0), float(top or 0))
        elif kind == "log":
            if str((data or {}).get("level", "")).lower() != "warning":
                return
            tally = self.node(node)
            tally.warnings += 1
        elif kind in _CODE:
            tally = self.node(node)
            if item is None:
                tally.once = kind
            else:
                tally.set(item, kind)
                self._settle(item)
            if kind not in ("queued", "started"):
                tally.progress = None
        else:
            return
        self.version += 1
        tally.version = self.version

    def _settle(self, item: int) -> None:
        """Whether ``item`` is through now, counted once."""
        if item < len(self.done) and self.done[item]:
            return
        codes = [self.node(n).code(item) for n in self.per_item] or [0]
        if all(c > len(_ACTIVE) for c in codes) or (any(c in _BROKEN for c in codes)
                                                   and not any(c in _ACTIVE for c in codes)):
            if item >= len(self.done):
                self.done.extend(bytes(item + 1 - len(self.done)))
            self.done[item] = 1
            self.through += 1

    def state(self, since: int = 0) -> dict[str, Any]:
        """``{"version", "through", "nodes": {path: NodeTally.to_dict()}}``, only the nodes changed after
        version ``since`` (all of them for 0).

        Parameters
        ----------
        since : int
            A version a client has (0: none).

        Returns
        -------
        dict
            JSON-able; ``through`` is the number of items through.
        """
        return {"version": self.version, "through": self.through,
                "nodes": {p: t.to_dict() for p, t in self.nodes.items() if t.version > since}}

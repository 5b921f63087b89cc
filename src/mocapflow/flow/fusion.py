"""Fusion: the jobs of one item's chain run as one call, on one worker.

On an executor where each job costs a round trip (a pipe to a worker process, a task on a Dask
cluster), a dataset's items are many chains of short jobs (20-40 ms each), and passing every value
between them through the scheduler pickles a whole motion out and in again at each stage (275 MB
through the pipes for 72 clips of the scale benchmark, 0.4 MB fused). So on such an executor (:attr:`~mocapflow.flow.executors.Executor.fuses`)
the scheduler runs each *group* of an item as one call (:class:`Fused`) that gives back only the values
that leave the group.

Which steps fuse (:func:`groups`): the per-item functions without a time limit whose inputs all come
from sources or from other such steps, joined by their connections into groups of two or more. A
group's inputs are thus only source items, there as soon as its item is admitted; nodes after a
once-only node, a timed node or a sink stay jobs of their own.

Each member still fires as itself: it is ``queued``, ``started`` and ends ``finished``, ``failed``,
``skipped`` or ``cancelled`` under its own path, its declared output types are checked (on the
worker, since its values may never leave it), and one that fails skips only the members that need
it. What is lost: the members after the first are reported ``started`` when the group's call
returns, and a worker that dies fails the group's first members (the others are skipped).
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Any

__all__ = ["Group", "Fused", "groups"]


@dataclass(frozen=True, slots=True)
class Group:
    """Steps that fuse: ``members``, step indices in topological order."""

    members: tuple[int, ...]


@dataclass(frozen=True, slots=True)
class Fused:
    """What a worker runs for a group on one item (the ``impl`` of that item's
    :class:`~mocapflow.flow.executors.JobCall`, whose ``kwargs`` hold the source items it takes).

    Parameters
    ----------
    calls : tuple of JobCall
        One per member, in order, with its settings as ``kwargs``.
    feeds : tuple of tuple of (pin, where)
        Per member, where each input comes from: ``where`` is a name in the fused call's
        ``kwargs`` (a source's item) or ``(member, output position)`` of an earlier member.
    wanted : tuple of (member, output position)
        The outputs the call returns, in this order: those used outside the group.
    """

    calls: tuple
    feeds: tuple[tuple[tuple[str, Any], ...], ...]
    wanted: tuple[tuple[int, int], ...]


def groups(steps: list) -> list[Group]:
    """The groups of ``steps`` (a plan's, in topological order) that fuse.

    Parameters
    ----------
    steps : list of Step
        A plan's steps (:attr:`mocapflow.flow.plan.Plan.steps`), in topological order.

    Returns
    -------
    list of Group
        Each of two or more steps, in the order of their first member.

    Examples
    --------
    >>> from mocapflow.flow import Graph
    >>> from mocapflow.flow.plan import make_plan
    >>> g = Graph("chain")
    >>> for kind, name in [("mocapflow.io.folder", "ds"), ("mocapflow.select.motion", "m"),
    ...                    ("mocapflow.denoise.tangent", "lp")]:
    ...     _ = g.add(kind, name)
    >>> edges = [g.connect("ds", "m.recording"), g.connect("m", "lp.motion")]
    >>> steps = make_plan(g).steps
    >>> [[steps[i].path for i in group.members] for group in groups(steps)]
    [['m', 'lp']]
    """
    fusable: set[int] = set()
    for s in steps:
        if s.kind == "function" and s.per_item and s.timeout is None and all(
                steps[src].kind == "source" or src in fusable for _, src, _ in s.inputs):
            fusable.add(s.index)
    root = {i: i for i in fusable}

    def find(i: int) -> int:
        while root[i] != i:
            i = root[i] = root[root[i]]
        return i

    for i in fusable:
        for _, src, _ in steps[i].inputs:
            if src in fusable:
                root[find(i)] = find(src)
    joined: dict[int, list[int]] = {}
    for i in sorted(fusable):
        joined.setdefault(find(i), []).append(i)
    return [Group(tuple(members)) for members in joined.values() if len(members) > 1]

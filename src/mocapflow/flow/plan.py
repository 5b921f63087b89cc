"""Planning: from a graph to the steps the scheduler runs.

:func:`make_plan` validates the graph, flattens its groups, culls it to the
nodes needed for the requested targets (default: every node) and orders the
rest topologically. Each :class:`Step` says how its node fires:

* ``stream_out``: its outputs are per item (a source, or a function with a
  per-item input); otherwise it fires once and its outputs broadcast;
* ``per_item``: it has one job per item (a function or sink with a per-item input);
* ``results``: the output positions that nothing consumes; their values are the
  run's results (with a sink's ``result``);
* ``timeout``: the node's ``timeout_s`` (seconds a job may run, ``None``: no limit);
* ``checks``: ``(position, pin, type)`` of the outputs with a declared type
  other than ``Any``, which the scheduler checks what the node returns against.
"""

from __future__ import annotations

from dataclasses import dataclass, field
from typing import Any, Iterable

from mocapflow.registry import Recipe

from mocapflow.errors import GraphError
from mocapflow.flow.cache import static_key
from mocapflow.flow.graph import Graph, Problem, topological_order
from mocapflow.flow.spec import NodeSpec

__all__ = ["Step", "Plan", "make_plan"]


@dataclass
class Step:
    """One node of the flat graph, ready to fire."""

    index: int
    path: str
    spec: NodeSpec
    settings: dict
    inputs: tuple[tuple[str, int, int], ...]
    """``(pin, source step, source output position)`` per connected input."""
    stream_out: bool
    per_item: bool
    key: str
    results: tuple[int, ...] = ()
    consumers: list[int] = field(default_factory=list)
    timeout: float | None = None
    checks: tuple[tuple[int, str, Any], ...] = ()
    kind: str = field(init=False)
    """The node's kind (``source``, ``function``, ``sink``), its spec's."""

    def __post_init__(self) -> None:
        self.kind = self.spec.kind

    def call_settings(self) -> dict:
        """Settings converted for the call (``Path``, enum members, floats)."""
        return {s.name: s.to_call(self.settings[s.name]) for s in self.spec.settings}


@dataclass
class Plan:
    """Steps in topological order, and the recipe of the graph's registry that workers rebuild
    (:func:`mocapflow.registry.adopt`; ``None``: the workers' own default registry)."""

    steps: list[Step]
    recipe: Recipe | None = None


def _needed(targets: Iterable[str], edges) -> set[str]:
    parents: dict[str, set[str]] = {}
    for e in edges:
        parents.setdefault(e.dst, set()).add(e.src)
    seen, stack = set(targets), list(targets)
    while stack:
        for p in parents.get(stack.pop(), ()):
            if p not in seen:
                seen.add(p)
                stack.append(p)
    return seen


def make_plan(graph: Graph, targets: Iterable[str] | None = None) -> Plan:
    """The plan of ``graph``, culled to ``targets`` (node paths) and what they need.

    Parameters
    ----------
    graph : Graph
        The graph to plan (its groups flattened).
    targets : iterable of str, optional
        Node paths to run with what they need (``None``: every node).

    Returns
    -------
    Plan
        The steps in topological order.

    Raises
    ------
    GraphError
        Listing every problem, if the graph cannot run or a target is no node of it.
    """
    graph.check()
    flat = graph.flatten()
    if targets is not None:
        targets = list(targets)
        unknown = [t for t in targets if t not in flat.nodes]
        if unknown:
            raise GraphError("unknown target nodes", [Problem(t, None, "no such node") for t in unknown])
        keep = _needed(targets, flat.edges)
    else:
        keep = set(flat.nodes)
    edges = [e for e in flat.edges if e.src in keep and e.dst in keep]
    order = topological_order([p for p in flat.nodes if p in keep], edges)
    index = {path: i for i, path in enumerate(order)}
    steps: list[Step] = []
    problems: list[Problem] = []
    for i, path in enumerate(order):
        node = flat.nodes[path]
        spec = node.spec
        feeds = sorted(((e.dst_pin, index[e.src], [p.name for p in flat.nodes[e.src].spec.outputs].index(e.src_pin))
                        for e in edges if e.dst == path), key=lambda f: [p.name for p in spec.inputs].index(f[0]))
        streamed = any(steps[src].stream_out for _, src, _ in feeds)
        after_sink = [steps[src].path for _, src, _ in feeds if _after_sink(steps, src)]
        if streamed and after_sink:  # a per-item sink too: it would wait for the end of its own stream
            problems.append(Problem(path, None, f"a per-item node cannot use a sink's result ({after_sink[0]}), "
                                                "which exists only when the stream has ended"))
        step = Step(i, path, spec, dict(node.settings), tuple(feeds), spec.kind == "source" or
                    (streamed and spec.kind == "function"), streamed and spec.kind != "source",
                    static_key(spec.id, spec.version, node.settings), timeout=node.timeout_s,
                    checks=tuple((pos, p.name, p.type) for pos, p in enumerate(spec.outputs) if p.type is not Any))
        for _, src, _ in feeds:
            steps[src].consumers.append(i)
        steps.append(step)
    if problems:
        raise GraphError("the graph cannot run", problems)
    used = {(src, pos) for s in steps for _, src, pos in s.inputs}
    for s in steps:
        s.results = tuple(pos for pos in range(len(s.spec.outputs)) if (s.index, pos) not in used)
        s.consumers = sorted(set(s.consumers))
    return Plan(steps, graph.registry.worker_recipe())


def _after_sink(steps: list[Step], index: int) -> bool:
    """Whether step ``index`` is a sink or depends, through once-only steps, on one."""
    step = steps[index]
    if step.kind == "sink":
        return True
    return not step.stream_out and any(_after_sink(steps, src) for _, src, _ in step.inputs)

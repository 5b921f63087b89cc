"""Graphs as data: nodes, edges, groups (virtual nodes with exposed pins), annotations.

A :class:`Graph` holds :class:`Node` s and :class:`Group` s by string id, and
:class:`Edge` s from an output pin to an input pin, both named. An input pin
takes at most one edge; an output may feed many. A group holds an inner graph
and exposes some inner input pins (one exposed input may feed several inner
pins) and inner output pins under its own pin names; groups nest, and a node
inside one has the path ``group/node``. :meth:`Graph.flatten` removes groups.

Editing refuses impossible changes at once with a :class:`GraphError` saying
why; :meth:`Graph.validate` lists every remaining problem (unknown node types,
settings, pin names, types, missing required inputs, cycles) as :class:`Problem` s.
A node whose type is not in the catalog is kept as a *missing* placeholder
(``spec is None``) with its settings and pins, so that nothing is lost.

Besides its settings, a node may carry ``timeout_s`` (seconds, ``None`` for no
limit): a job of that node running longer is reported ``failed`` ("timed out
after N s") and its item's downstream ``skipped``. It belongs to the graph, not
to the node type, so any node can be given one without changing its code
(``g.add(fn, "n", timeout_s=5)``, ``node.timeout_s = 5``, ``"timeout_s"`` next
to ``"settings"`` in the file, ``mocapflow run --timeout n=5``).
"""

from __future__ import annotations

import itertools
import re
from dataclasses import dataclass, field
from typing import Any, Iterable

from mocapflow.errors import GraphError, ParameterError
from mocapflow.flow.catalog import Catalog
from mocapflow.flow.spec import NodeSpec, spec_of
from mocapflow.flow.types import is_assignable, type_name
from mocapflow.registry import Registry, default_registry

__all__ = ["Problem", "Node", "Group", "Edge", "Graph", "FlatGraph"]

_ID = re.compile(r"^[A-Za-z_][A-Za-z0-9_-]*$")


def is_valid_id(node_id: object) -> bool:
    """Node ids are letters, digits, ``_`` and ``-``, not starting with a digit or ``-``
    (``/`` separates group paths and ``.`` pins)."""
    return isinstance(node_id, str) and bool(_ID.match(node_id))


@dataclass(frozen=True)
class Problem:
    """One thing wrong with a graph: the ``node`` (path), the ``pin`` or setting, the ``message``;
    ``code`` is ``"missing-type"`` for a node whose type is not installed (a placeholder)."""

    node: str | None
    pin: str | None
    message: str
    code: str = ""

    def __str__(self) -> str:
        where = [f"node {self.node!r}"] if self.node else []
        where += [f"pin {self.pin!r}"] if self.pin else []
        return f"{' '.join(where)}: {self.message}" if where else self.message


@dataclass(frozen=True)
class Edge:
    """A connection from output ``src.src_pin`` to input ``dst.dst_pin`` (node ids or flat paths)."""

    src: str
    src_pin: str
    dst: str
    dst_pin: str

    def __str__(self) -> str:
        return f"{self.src}.{self.src_pin} -> {self.dst}.{self.dst_pin}"


@dataclass
class Node:
    """A node of a graph: its ``type`` id, ``settings`` by name and the resolved ``spec``.

    ``spec is None`` marks a missing placeholder: any pin name is accepted, with type ``Any``.
    """

    id: str
    type: str
    settings: dict = field(default_factory=dict)
    spec: NodeSpec | None = None
    label: str = ""
    ui: dict = field(default_factory=dict)
    type_version: int = 1
    origin: str = ""
    extra: dict = field(default_factory=dict)
    timeout_s: float | None = None
    """Seconds a job of this node may run before it is reported failed; ``None``: no limit."""

    def input_type(self, pin: str) -> Any | None:
        """The type of input ``pin``, ``None`` if there is no such pin.

        Parameters
        ----------
        pin : str
            The input's name.

        Returns
        -------
        type or None
        """
        if self.spec is None:
            return Any
        p = self.spec.input(pin)
        return None if p is None else p.type

    def output_type(self, pin: str) -> Any | None:
        """The type of output ``pin``, ``None`` if there is no such pin (``Any`` for a node without a spec).

        Parameters
        ----------
        pin : str
            The output's name.

        Returns
        -------
        type or None
        """
        if self.spec is None:
            return Any
        p = self.spec.output(pin)
        return None if p is None else p.type


@dataclass
class Group:
    """A virtual node: an inner :class:`Graph` with exposed pins.

    ``inputs`` maps an exposed input name to the inner ``(node, pin)`` targets it
    feeds; ``outputs`` maps an exposed output name to one inner ``(node, pin)``.
    """

    id: str
    graph: "Graph"
    inputs: dict[str, list[tuple[str, str]]] = field(default_factory=dict)
    outputs: dict[str, tuple[str, str]] = field(default_factory=dict)
    label: str = ""
    ui: dict = field(default_factory=dict)
    extra: dict = field(default_factory=dict)

    def input_type(self, pin: str) -> Any | None:
        """The type of exposed input ``pin``: that of the first inner pin it feeds, ``None`` if there is no such pin.

        Parameters
        ----------
        pin : str
            The exposed input's name.

        Returns
        -------
        type or None
        """
        targets = self.inputs.get(pin)
        if not targets:
            return None
        found = [self.graph.pin_type(n, p, "in") for n, p in targets]
        return next((t for t in found if t is not None), Any)

    def output_type(self, pin: str) -> Any | None:
        """The type of exposed output ``pin`` (its inner node's output), ``None`` if there is no such pin.

        Parameters
        ----------
        pin : str
            The exposed output's name.

        Returns
        -------
        type or None
        """
        if pin not in self.outputs:
            return None
        return self.graph.pin_type(*self.outputs[pin], "out")


@dataclass
class FlatGraph:
    """A graph without groups: nodes by path, edges between paths."""

    nodes: dict[str, Node]
    edges: list[Edge]


class Graph:
    """A data-flow graph. ``registry`` resolves node type ids and names types (default: the
    process's default registry, :func:`mocapflow.registry.default_registry`)."""

    def __init__(self, name: str = "", registry: Registry | None = None) -> None:
        self.name = name
        self.registry = registry if registry is not None else default_registry()
        self.catalog = Catalog(self.registry)
        self.nodes: dict[str, Node | Group] = {}
        self.edges: list[Edge] = []
        self.annotations: list[dict] = []
        self.extra: dict = {}

    # ---- nodes -------------------------------------------------------------------------------
    def _new_id(self, base: str) -> str:
        base = re.sub(r"[^A-Za-z0-9_-]", "_", base) or "node"
        return next(f"{base}{i}" for i in itertools.count(1) if f"{base}{i}" not in self.nodes)

    def _check_id(self, node_id: str) -> None:
        if not is_valid_id(node_id):
            raise GraphError(f"invalid node id {node_id!r}: use letters, digits, '_' and '-'")
        if node_id in self.nodes:
            raise GraphError(f"node id {node_id!r} is already used")

    def add(self, type: Any, id: str | None = None, settings: dict | None = None, *,
            label: str = "", ui: dict | None = None, timeout_s: float | None = None) -> Node:
        """Add a node of ``type`` (an id, a spec or a decorated function/class); returns it.

        ``timeout_s``: seconds a job of this node may run (default: no limit).

        Parameters
        ----------
        type : str, NodeSpec or callable
            A node type id of the graph's registry (``"mocapflow.io.read"``), a spec, or a function or class
            decorated with :func:`~mocapflow.flow.spec.node`.
        id : str, optional
            The node's id (letters, digits, ``_`` and ``-``); ``None`` makes one from the type's name.
        settings : dict, optional
            Settings that differ from the type's defaults.
        label : str, keyword-only
            A title shown instead of the type's.
        ui : dict, optional, keyword-only
            The editor's layout data (position, ...), kept as given.
        timeout_s : float, optional, keyword-only
            Seconds a job of this node may run (default: no limit).

        Returns
        -------
        Node

        Raises
        ------
        GraphError
            If the id is invalid or used, the timeout or a setting is wrong.
        ParameterError
            If ``type`` is an unknown id.
        """
        spec = self.catalog[type] if isinstance(type, str) else spec_of(type)
        node_id = id or self._new_id(spec.id.rsplit(".", 1)[-1])
        self._check_id(node_id)
        problem = timeout_problem(timeout_s)
        if problem:
            raise GraphError(f"node {node_id!r}: {problem}", [Problem(node_id, None, problem)])
        node = Node(node_id, spec.id, spec.default_settings(), spec, label, dict(ui or {}), spec.version,
                    spec.origin, timeout_s=timeout_s)
        self._apply_settings(node, settings or {})
        self.nodes[node_id] = node
        return node

    def _apply_settings(self, node: Node, settings: dict, path: str | None = None, *, text: bool = False) -> None:
        """The one check of settings: every name and value, all problems in one :class:`GraphError`
        (``text``: values are command-line text, parsed by each setting's kind first)."""
        path = path or node.id
        problems, parsed = [], {}
        for name, value in settings.items():
            setting = node.spec.setting(name) if node.spec is not None else None
            try:
                value = setting.parse(value) if text and setting is not None else value
            except ParameterError as exc:
                problems.append(Problem(path, name, str(exc)))
                continue
            found = _setting_problems(node, name, value)
            problems += [Problem(path, name, msg) for msg in found]
            parsed[name] = value
        if problems:
            raise GraphError(f"invalid settings for node {path!r}", problems)
        node.settings.update(parsed)

    def set(self, node_id: str, **settings: Any) -> None:
        """Change settings of node ``node_id`` (a path into groups: ``"group/node"``); :class:`GraphError`
        if the node, a name or a value is wrong.

        Parameters
        ----------
        node_id : str
            The node's id or path.
        **settings
            Setting name -> new value.
        """
        self._apply_settings(self._settable(node_id), settings, node_id)

    def set_from_text(self, node_id: str, settings: dict[str, str]) -> None:
        """:meth:`set` with values given as text (``mocapflow run --set``), parsed by each setting's kind.

        Parameters
        ----------
        node_id : str
            The node's id or path.
        settings : dict of str to str
            Setting name -> its value as text.

        Raises
        ------
        GraphError
            If the node, a name or a value is wrong.
        """
        self._apply_settings(self._settable(node_id), settings, node_id, text=True)

    def _settable(self, node_id: str) -> Node:
        node = self.node_at(node_id)
        if not isinstance(node, Node) or node.spec is None:
            what = "a group" if not isinstance(node, Node) else f"of unknown type {node.type!r}"
            raise GraphError(f"cannot set {node_id!r}: the node is {what}",
                             [Problem(node_id, None, f"the node is {what}")])
        return node

    def node_at(self, path: str) -> Node | Group:
        """The node or group at ``path`` (``"group/inner/node"``); :class:`GraphError` if none.

        Parameters
        ----------
        path : str
            Node ids joined by ``/``.

        Returns
        -------
        Node or Group
        """
        graph, item = self, None
        for part in path.split("/"):
            item = graph.nodes.get(part) if graph is not None else None
            if item is None:
                raise GraphError(f"no node {path!r}")
            graph = item.graph if isinstance(item, Group) else None
        return item

    def source_of(self, output: str) -> str:
        """The flat address (``"group/inner.pin"``) of the pin that computes ``output`` (``"path.pin"``
        at any level): an exposed output of a group is the inner pin behind it, at every depth.
        Addresses that name no group output are returned as they are.

        Parameters
        ----------
        output : str
            ``"path.pin"``.

        Returns
        -------
        str
        """
        path, _, pin = output.rpartition(".")
        parent, _, node_id = path.rpartition("/")
        try:
            holder = self.node_at(parent) if parent else None
        except GraphError:
            return output
        graph = holder.graph if isinstance(holder, Group) else self
        found = _resolve(graph, f"{parent}/" if parent else "", node_id, pin, "out")
        return f"{found[0][0]}.{found[0][1]}" if found else output

    def remove(self, node_id: str) -> None:
        """Remove a node or group and its edges.

        Parameters
        ----------
        node_id : str
            A top-level node's or group's id.

        Raises
        ------
        GraphError
            If there is no such node.
        """
        if node_id not in self.nodes:
            raise GraphError(f"no node {node_id!r} to remove")
        del self.nodes[node_id]
        self.edges = [e for e in self.edges if node_id not in (e.src, e.dst)]

    # ---- edges -------------------------------------------------------------------------------
    def pin_type(self, node_id: str, pin: str, side: str) -> Any | None:
        """The type of ``node_id``'s input (``side="in"``) or output pin; ``None`` if absent.

        Parameters
        ----------
        node_id : str
            A top-level node's or group's id.
        pin : str
            The pin's name.
        side : {"in", "out"}
            Input or output.

        Returns
        -------
        type or None
        """
        node = self.nodes.get(node_id)
        if node is None:
            return None
        return node.input_type(pin) if side == "in" else node.output_type(pin)

    def _parse_ref(self, ref: str, side: str) -> tuple[str, str]:
        node_id, dot, pin = ref.rpartition(".")
        if dot:
            return node_id, pin
        node = self.nodes.get(ref)
        pins = _pin_names(node, side) if node is not None else []
        if len(pins) != 1:
            raise GraphError(f"say which pin of {ref!r} to connect ('{ref}.PIN'); it has {pins}")
        return ref, pins[0]

    def connection_problem(self, edge: Edge) -> str | None:
        """Why ``edge`` cannot be added, or ``None`` if it can.

        Parameters
        ----------
        edge : Edge
            The connection that would be added.

        Returns
        -------
        str or None
        """
        for node_id in (edge.src, edge.dst):
            if node_id not in self.nodes:
                return f"no node {node_id!r}"
        src_t = self.pin_type(edge.src, edge.src_pin, "out")
        if src_t is None:
            return f"node {edge.src!r} has no output pin {edge.src_pin!r} (outputs: {_pin_names(self.nodes[edge.src], 'out')})"
        dst_t = self.pin_type(edge.dst, edge.dst_pin, "in")
        if dst_t is None:
            return f"node {edge.dst!r} has no input pin {edge.dst_pin!r} (inputs: {_pin_names(self.nodes[edge.dst], 'in')})"
        mismatch = _type_mismatch(self, edge, src_t, dst_t)
        if mismatch:
            return mismatch
        if any(e.dst == edge.dst and e.dst_pin == edge.dst_pin for e in self.edges):
            return f"input {edge.dst}.{edge.dst_pin} is already connected"
        if edge.src == edge.dst or edge.src in _downstream(self.edges, edge.dst):
            return f"connecting {edge} would make a cycle"
        return None

    def connect(self, src: str, dst: str) -> Edge:
        """Connect output ``"node.pin"`` to input ``"node.pin"`` (the pin may be left out when
        the node has only one); :class:`GraphError` with the reason if refused.

        Parameters
        ----------
        src : str
            The output, ``"node.pin"`` or ``"node"``.
        dst : str
            The input, ``"node.pin"`` or ``"node"``.

        Returns
        -------
        Edge
        """
        edge = Edge(*self._parse_ref(src, "out"), *self._parse_ref(dst, "in"))
        reason = self.connection_problem(edge)
        if reason:
            raise GraphError(f"cannot connect {edge}: {reason}", [Problem(edge.dst, edge.dst_pin, reason)])
        self.edges.append(edge)
        return edge

    def disconnect(self, src: str, dst: str) -> None:
        """Remove the edge from ``src`` to ``dst`` (``"node.pin"``, or ``"node"`` for a node with one pin on that side).

        Parameters
        ----------
        src, dst : str
            The edge's output and input.

        Raises
        ------
        GraphError
            No such edge.
        """
        edge = Edge(*self._parse_ref(src, "out"), *self._parse_ref(dst, "in"))
        if edge not in self.edges:
            raise GraphError(f"no edge {edge} to disconnect")
        self.edges.remove(edge)

    # ---- groups ------------------------------------------------------------------------------
    def group(self, node_ids: Iterable[str], id: str | None = None, label: str = "") -> Group:
        """Move ``node_ids`` into a new group; edges crossing its border become exposed pins.

        Parameters
        ----------
        node_ids : iterable of str
            Top-level nodes of this graph.
        id : str, optional
            The group's id; ``None`` makes one.
        label : str
            Its title.

        Returns
        -------
        Group

        Raises
        ------
        GraphError
            If a node is missing, none is given or the id is invalid or used.
        """
        members = list(dict.fromkeys(node_ids))
        missing = [n for n in members if n not in self.nodes]
        if missing or not members:
            raise GraphError(f"cannot group: no nodes {missing}" if missing else "cannot group no nodes")
        group_id = id or self._new_id("group")
        if group_id not in members:
            self._check_id(group_id)
        inner = Graph(registry=self.registry)
        inner.nodes = {n: self.nodes.pop(n) for n in members}
        group = Group(group_id, inner, label=label)
        outer: list[Edge] = []
        for e in self.edges:
            s_in, d_in = e.src in inner.nodes, e.dst in inner.nodes
            if s_in and d_in:
                inner.edges.append(e)
            elif d_in:
                name = _free_name(group.inputs, e.dst_pin, e.dst)
                group.inputs[name] = [(e.dst, e.dst_pin)]
                outer.append(Edge(e.src, e.src_pin, group_id, name))
            elif s_in:
                name = next((k for k, v in group.outputs.items() if v == (e.src, e.src_pin)), None) \
                    or _free_name(group.outputs, e.src_pin, e.src)
                group.outputs[name] = (e.src, e.src_pin)
                outer.append(Edge(group_id, name, e.dst, e.dst_pin))
            else:
                outer.append(e)
        self.edges = outer
        self.nodes[group_id] = group
        return group

    def ungroup(self, group_id: str) -> dict[str, str]:
        """Replace group ``group_id`` by its inner nodes; returns their old → new ids.

        Parameters
        ----------
        group_id : str
            A top-level group's id.

        Returns
        -------
        dict of str to str

        Raises
        ------
        GraphError
            If ``group_id`` is not a group.
        """
        group = self.nodes.get(group_id)
        if not isinstance(group, Group):
            raise GraphError(f"{group_id!r} is not a group")
        del self.nodes[group_id]
        renamed = {n: (n if n not in self.nodes else self._new_id(f"{group_id}_{n}")) for n in group.graph.nodes}
        for old, new in renamed.items():
            member = group.graph.nodes[old]
            member.id = new
            self.nodes[new] = member
        edges = [Edge(renamed[e.src], e.src_pin, renamed[e.dst], e.dst_pin) for e in group.graph.edges]
        for e in self.edges:
            if e.dst == group_id:
                edges += [Edge(e.src, e.src_pin, renamed[n], p) for n, p in group.inputs.get(e.dst_pin, [])]
            elif e.src == group_id:
                n, p = group.outputs[e.src_pin]
                edges.append(Edge(renamed[n], p, e.dst, e.dst_pin))
            else:
                edges.append(e)
        self.edges = edges
        return renamed

    # ---- whole-graph views -------------------------------------------------------------------
    def flatten(self) -> FlatGraph:
        """The same graph without groups; inner nodes are named by path (``group/node``)."""
        nodes: dict[str, Node] = {}
        edges: list[Edge] = []
        _flatten_into(self, "", nodes, edges)
        return FlatGraph(nodes, edges)

    def validate(self) -> list[Problem]:
        """Every problem of the graph, per node and pin; empty when it can run."""
        problems = _level_problems(self, "", self.extra.get("plugins"))
        flat = self.flatten()
        problems += _flat_problems(flat)
        return problems

    def check(self) -> None:
        """:class:`GraphError` listing every problem, if there is any."""
        problems = self.validate()
        if problems:
            raise GraphError(f"the graph has {len(problems)} problem(s)", problems)

    def _repr_html_(self) -> str:
        """The graph drawn for a notebook (:mod:`mocapflow.display`)."""
        from mocapflow.display import html

        return html(self)


# ---- pure helpers ----------------------------------------------------------------------------
def _pin_names(node: Node | Group | None, side: str) -> list[str]:
    if isinstance(node, Group):
        return list(node.inputs if side == "in" else node.outputs)
    if node is None or node.spec is None:
        return []
    return [p.name for p in (node.spec.inputs if side == "in" else node.spec.outputs)]


def _free_name(taken: dict, name: str, node_id: str) -> str:
    candidates = itertools.chain([name, f"{node_id}_{name}"], (f"{node_id}_{name}{i}" for i in itertools.count(2)))
    return next(c for c in candidates if c not in taken)


def _downstream(edges: Iterable[Edge], start: str) -> set[str]:
    """Every node reachable from ``start`` along ``edges``."""
    out: dict[str, list[str]] = {}
    for e in edges:
        out.setdefault(e.src, []).append(e.dst)
    seen, stack = set(), [start]
    while stack:
        for nxt in out.get(stack.pop(), ()):
            if nxt not in seen:
                seen.add(nxt)
                stack.append(nxt)
    return seen


def timeout_problem(value: Any) -> str | None:
    """Why ``value`` is not a valid ``timeout_s`` (a positive number of seconds or ``None``), else ``None``."""
    if value is None:
        return None
    if isinstance(value, bool) or not isinstance(value, (int, float)) or not value > 0 or value == float("inf"):
        return f"timeout_s must be a positive number of seconds, got {value!r}"
    return None


def _setting_problems(node: Node, name: str, value: Any) -> list[str]:
    if node.spec is None:
        return []
    setting = node.spec.setting(name)
    if setting is None:
        return [f"unknown setting (settings: {[s.name for s in node.spec.settings]})"]
    return [f"setting {name!r}: {m}" for m in setting.problems(value)]


def _resolve(graph: Graph, prefix: str, node_id: str, pin: str, side: str) -> list[tuple[str, str]]:
    """The flat ``(path, pin)`` endpoints behind ``node_id.pin`` (through groups)."""
    node = graph.nodes.get(node_id)
    if not isinstance(node, Group):
        return [(prefix + node_id, pin)]
    inner_prefix = f"{prefix}{node_id}/"
    if side == "in":
        return [r for n, p in node.inputs.get(pin, []) for r in _resolve(node.graph, inner_prefix, n, p, "in")]
    if pin not in node.outputs:
        return []
    return _resolve(node.graph, inner_prefix, *node.outputs[pin], "out")


def _flatten_into(graph: Graph, prefix: str, nodes: dict, edges: list) -> None:
    for node_id, node in graph.nodes.items():
        if isinstance(node, Group):
            _flatten_into(node.graph, f"{prefix}{node_id}/", nodes, edges)
        else:
            nodes[prefix + node_id] = node
    for e in graph.edges:
        for s in _resolve(graph, prefix, e.src, e.src_pin, "out"):
            edges.extend(Edge(*s, *d) for d in _resolve(graph, prefix, e.dst, e.dst_pin, "in"))


def _type_mismatch(graph: Graph, edge: Edge, src_t: Any, dst_t: Any) -> str | None:
    """The one type rule of a connection (:func:`~mocapflow.flow.types.is_assignable`), as a message."""
    if is_assignable(src_t, dst_t):
        return None
    return (f"type mismatch: {edge.src}.{edge.src_pin} gives {type_name(src_t, graph.registry)}, "
            f"{edge.dst}.{edge.dst_pin} takes {type_name(dst_t, graph.registry)}")


def _level_problems(graph: Graph, prefix: str, plugins: dict | None = None) -> list[Problem]:
    """Problems visible at one level: node types, settings, pin names and types of edges, group pins.
    ``plugins`` (distribution → version, as the file recorded them) names what a missing node needs."""
    problems: list[Problem] = []
    for node_id, node in graph.nodes.items():
        path = prefix + node_id
        if isinstance(node, Group):
            for name, targets in node.inputs.items():
                problems += [Problem(path, name, f"exposed input points to missing inner pin {n}.{p}")
                             for n, p in targets if node.graph.pin_type(n, p, "in") is None]
            for name, (n, p) in node.outputs.items():
                if node.graph.pin_type(n, p, "out") is None:
                    problems.append(Problem(path, name, f"exposed output points to missing inner pin {n}.{p}"))
            problems += _level_problems(node.graph, path + "/", plugins)
            continue
        if node.spec is None:
            version = (plugins or {}).get(node.origin, "")
            origin = f" (from {node.origin} {version})".replace(" )", ")") if node.origin else ""
            problems.append(Problem(path, None, f"unknown node type {node.type!r}{origin}: "
                                                "is its plug-in installed and imported?", "missing-type"))
            continue
        for name, value in node.settings.items():
            problems += [Problem(path, name, m) for m in _setting_problems(node, name, value)]
        if node.timeout_s is not None and timeout_problem(node.timeout_s):
            problems.append(Problem(path, None, timeout_problem(node.timeout_s)))
    for e in graph.edges:
        if e.src not in graph.nodes or e.dst not in graph.nodes:
            missing = e.src if e.src not in graph.nodes else e.dst
            problems.append(Problem(prefix + missing, None, f"edge {e} refers to a node that does not exist"))
            continue
        src_t, dst_t = graph.pin_type(e.src, e.src_pin, "out"), graph.pin_type(e.dst, e.dst_pin, "in")
        if src_t is None:
            problems.append(Problem(prefix + e.src, e.src_pin, f"no such output pin (edge {e})"))
        if dst_t is None:
            problems.append(Problem(prefix + e.dst, e.dst_pin, f"no such input pin (edge {e})"))
        mismatch = None if src_t is None or dst_t is None else _type_mismatch(graph, e, src_t, dst_t)
        if mismatch:
            problems.append(Problem(prefix + e.dst, e.dst_pin, mismatch))
    return problems


def _flat_problems(flat: FlatGraph) -> list[Problem]:
    """Problems of the flattened graph: doubly fed or unfed required inputs, cycles."""
    problems: list[Problem] = []
    fed: dict[tuple[str, str], int] = {}
    for e in flat.edges:
        fed[(e.dst, e.dst_pin)] = fed.get((e.dst, e.dst_pin), 0) + 1
    for (path, pin), count in fed.items():
        if count > 1:
            problems.append(Problem(path, pin, f"input has {count} connections; it takes one"))
    for path, node in flat.nodes.items():
        if node.spec is not None:
            problems += [Problem(path, p.name, "required input is not connected")
                         for p in node.spec.inputs if not p.optional and (path, p.name) not in fed]
    cyclic = _cycle_nodes(flat.nodes, flat.edges)
    if cyclic:
        problems.append(Problem(cyclic[0], None, f"cycle through nodes {cyclic}"))
    return problems


def _cycle_nodes(nodes: Iterable[str], edges: list[Edge]) -> list[str]:
    """The nodes on cycles (empty for a DAG): what is left after peeling off, repeatedly,
    nodes without inputs and nodes without outputs."""
    left = set(nodes)
    pairs = [(e.src, e.dst) for e in edges if e.src in left and e.dst in left]
    while True:
        has_in = {d for s, d in pairs}
        has_out = {s for s, d in pairs}
        keep = left & has_in & has_out
        if keep == left:
            return sorted(left)
        left = keep
        pairs = [(s, d) for s, d in pairs if s in left and d in left]


def topological_order(nodes: Iterable[str], edges: list[Edge]) -> list[str]:
    """Nodes in an order that respects ``edges`` (stable: ties keep the given order).

    :class:`ParameterError` on a cycle.
    """
    order_of = {n: i for i, n in enumerate(nodes)}
    indeg = dict.fromkeys(order_of, 0)
    out: dict[str, set[str]] = {}
    for e in edges:
        if e.dst not in out.setdefault(e.src, set()):
            out[e.src].add(e.dst)
            indeg[e.dst] += 1
    ready = sorted((n for n, d in indeg.items() if d == 0), key=order_of.get, reverse=True)
    order = []
    while ready:
        n = ready.pop()
        order.append(n)
        for nxt in sorted(out.get(n, ()), key=order_of.get, reverse=True):
            indeg[nxt] -= 1
            if indeg[nxt] == 0:
                ready.append(nxt)
    if len(order) != len(order_of):
        raise ParameterError(f"cycle through nodes {_cycle_nodes(order_of, edges)}")
    return order

"""The graph file format, shared by the editor, the CLI and the Python API.

::

    {"format": "mocapflow-graph", "version": 1, "name": "...",
     "generator": {"app": "mocapflow", "version": "0.1.0"},
     "nodes": {"read": {"type": "mocapflow.io.read", "type_version": 1, "origin": "mocapflow",
                        "settings": {"path": "a.c3d"}, "timeout_s": 600,
                        "label": "Trial", "ui": {"pos": [120, 80]}},
               "filt": {"group": {"nodes": {...}, "edges": [...],
                                  "inputs": {"signal": [{"node": "bw", "pin": "x"}]},
                                  "outputs": {"out": {"node": "bw", "pin": "y"}}}}},
     "edges": [{"from": {"node": "read", "pin": "out"}, "to": {"node": "filt", "pin": "signal"}}],
     "annotations": [{"text": "...", "ui": {...}}]}

Nodes are keyed by string id, settings and pins by name, groups inline under
``"group"``; editor state lives under ``ui``; unknown keys are kept. Output is
canonical (sorted keys, indent 2, edges sorted, trailing newline) so diffs stay
readable, and written atomically. ``"timeout_s"`` (optional, next to
``"settings"``) limits how long one job of the node may run (see
:mod:`mocapflow.flow.graph`). Loading migrates older format versions and
older node-type versions (``NodeSpec.migrate``), refuses a newer format, and
keeps a node of an unknown type as a placeholder with its settings, pins and origin.
"""

from __future__ import annotations

import json
import os
from pathlib import Path
from typing import Any, Callable

from mocapflow import __version__
from mocapflow.atomic import atomic_write
from mocapflow.errors import GraphError
from mocapflow.flow.graph import Edge, Graph, Group, Node, Problem, is_valid_id, timeout_problem
from mocapflow.registry import Registry, default_registry

__all__ = ["FORMAT", "VERSION", "to_dict", "from_dict", "dumps", "loads", "save", "load"]

#: The ``format`` field of a graph file.
FORMAT = "mocapflow-graph"
#: The version of the graph file format written; older files are migrated on load, newer ones refused.
VERSION = 1
MIGRATIONS: dict[int, Callable[[dict], dict]] = {}
"""``MIGRATIONS[n]`` turns a version-``n`` document into version ``n + 1``."""

_JSON_KIND = {dict: "object", list: "array", str: "string", int: "integer"}
_TOP_KEYS = {"format", "version", "name", "generator", "nodes", "edges", "annotations"}
_NODE_KEYS = {"type", "type_version", "origin", "settings", "timeout_s", "label", "ui", "group"}


def _ref(node: str, pin: str) -> dict:
    return {"node": node, "pin": pin}


def _graph_body(graph: Graph) -> dict:
    nodes = {}
    for node_id, n in graph.nodes.items():
        if isinstance(n, Group):
            entry = {"group": {**_graph_body(n.graph),
                               "inputs": {k: [_ref(*t) for t in v] for k, v in n.inputs.items()},
                               "outputs": {k: _ref(*v) for k, v in n.outputs.items()}}}
        else:
            entry = {"type": n.type, "type_version": n.type_version, "origin": n.origin,
                     "settings": dict(n.settings)} | ({} if n.timeout_s is None else {"timeout_s": n.timeout_s})
        entry |= ({"label": n.label} if n.label else {}) | ({"ui": n.ui} if n.ui else {}) | n.extra
        nodes[node_id] = entry
    edges = sorted(graph.edges, key=lambda e: (e.dst, e.dst_pin, e.src, e.src_pin))
    return {"nodes": nodes, "edges": [{"from": _ref(e.src, e.src_pin), "to": _ref(e.dst, e.dst_pin)} for e in edges]}


def _origins(graph: Graph) -> set[str]:
    """Origins of every node, groups included."""
    out: set[str] = set()
    for n in graph.nodes.values():
        out |= _origins(n.graph) if isinstance(n, Group) else {n.origin}
    return out


def _plugins(graph: Graph) -> dict:
    """``{distribution: version}`` of the plug-ins whose nodes the graph uses: the loaded
    version, else the one recorded when the file was read (its plug-in is missing now)."""
    loaded, recorded = graph.registry.distributions(), graph.extra.get("plugins") or {}
    return {o: loaded.get(o, recorded.get(o, "")) for o in sorted(_origins(graph))
            if o in loaded or o in recorded}


def to_dict(graph: Graph) -> dict:
    """The JSON document of ``graph``; ``plugins`` records the plug-ins its nodes come from.

    Parameters
    ----------
    graph : Graph
        The graph.

    Returns
    -------
    dict
    """
    doc = {**graph.extra, "format": FORMAT, "version": VERSION, "name": graph.name,
           "generator": {"app": "mocapflow", "version": __version__},
           **_graph_body(graph), "annotations": list(graph.annotations)}
    doc.pop("plugins", None)
    plugins = _plugins(graph)
    return doc | ({"plugins": plugins} if plugins else {})


def dumps(graph: Graph) -> str:
    """Canonical pretty JSON text of ``graph`` (sorted keys, indent 2, trailing newline).

    Parameters
    ----------
    graph : Graph
        The graph.

    Returns
    -------
    str
    """
    return json.dumps(to_dict(graph), sort_keys=True, indent=2, ensure_ascii=False) + "\n"


def save(graph: Graph, path: str | os.PathLike) -> None:
    """Write ``graph`` to ``path`` atomically.

    Parameters
    ----------
    graph : Graph
        The graph.
    path : str or os.PathLike
        The file to write.
    """
    text = dumps(graph)
    with atomic_write(path, "w") as fh:
        fh.write(text)


class _Reader:
    """Builds a graph from a document, collecting every problem instead of stopping at the first."""

    def __init__(self, registry: Registry) -> None:
        self.registry = registry
        self.problems: list[Problem] = []

    def bad(self, node: str | None, pin: str | None, message: str) -> None:
        self.problems.append(Problem(node, pin, message))

    def field(self, entry: dict, key: str, kind: type, default: Any, path: str | None) -> Any:
        """``entry[key]`` if it has the expected JSON kind, else ``default`` and a problem."""
        value = entry.get(key, default)
        if not isinstance(value, kind):
            self.bad(path, None, f"{key!r} must be a JSON {_JSON_KIND[kind]}, got {type(value).__name__}")
            return default
        return value

    def ref(self, value: Any, where: str) -> tuple[str, str] | None:
        if isinstance(value, dict) and isinstance(value.get("node"), str) and isinstance(value.get("pin"), str):
            return value["node"], value["pin"]
        self.bad(None, None, f"{where}: expected {{\"node\": ID, \"pin\": NAME}}, got {value!r}")
        return None

    def graph(self, body: dict, prefix: str, name: str = "") -> Graph:
        graph = Graph(name, self.registry)
        where = prefix.rstrip("/") or None
        nodes = self.field(body, "nodes", dict, {}, where)
        for node_id, entry in nodes.items():
            if not is_valid_id(node_id):
                self.bad(prefix + node_id, None, "invalid node id: use letters, digits, '_' and '-'")
                continue
            item = self.group(node_id, entry, prefix) if isinstance(entry, dict) and "group" in entry \
                else self.node(node_id, entry, prefix)
            if item is not None:
                graph.nodes[node_id] = item
        for i, e in enumerate(self.field(body, "edges", list, [], where)):
            src = self.ref(e.get("from") if isinstance(e, dict) else None, f"{prefix}edge {i} 'from'")
            dst = self.ref(e.get("to") if isinstance(e, dict) else None, f"{prefix}edge {i} 'to'")
            if src and dst:
                graph.edges.append(Edge(*src, *dst))
        return graph

    def node(self, node_id: str, entry: Any, prefix: str) -> Node | None:
        path = prefix + node_id
        if not isinstance(entry, dict) or not isinstance(entry.get("type"), str):
            self.bad(path, None, "a node needs a string 'type'")
            return None
        settings = self.field(entry, "settings", dict, {}, path)
        saved_version = self.field(entry, "type_version", int, 1, path)
        spec = self.registry.get("node", entry["type"])
        extra = {k: v for k, v in entry.items() if k not in _NODE_KEYS}
        node = Node(node_id, entry["type"], dict(settings), spec, self.field(entry, "label", str, "", path),
                    self.field(entry, "ui", dict, {}, path), saved_version,
                    self.field(entry, "origin", str, "", path), extra)
        timeout = entry.get("timeout_s")
        if timeout_problem(timeout):
            self.bad(path, None, timeout_problem(timeout))
        else:
            node.timeout_s = timeout
        if spec is not None:
            if saved_version > spec.version:
                self.bad(path, None, f"saved by version {saved_version} of node type {spec.id!r}; "
                                     f"this installation has version {spec.version}")
            else:
                node.settings = spec.default_settings() | spec.migrate(settings, saved_version)
                node.type_version, node.origin = spec.version, spec.origin
        return node

    def group(self, node_id: str, entry: dict, prefix: str) -> Group | None:
        path = prefix + node_id
        body = self.field(entry, "group", dict, None, path)
        if body is None:
            return None
        group = Group(node_id, self.graph(body, path + "/"), label=self.field(entry, "label", str, "", path),
                      ui=self.field(entry, "ui", dict, {}, path),
                      extra={k: v for k, v in entry.items() if k not in _NODE_KEYS})
        for name, targets in self.field(body, "inputs", dict, {}, path).items():
            refs = [self.ref(t, f"group {path} input {name!r}") for t in (targets if isinstance(targets, list) else [targets])]
            group.inputs[name] = [r for r in refs if r]
        for name, source in self.field(body, "outputs", dict, {}, path).items():
            ref = self.ref(source, f"group {path} output {name!r}")
            if ref:
                group.outputs[name] = ref
        return group


def _migrate(doc: dict) -> dict:
    version = doc.get("version")
    if not isinstance(version, int) or version < 1:
        raise GraphError(f"'version' must be a positive int, got {version!r}")
    if version > VERSION:
        raise GraphError(f"this graph was saved in format version {version}, newer than this mocapflow "
                         f"reads ({VERSION}); upgrade mocapflow")
    while doc["version"] < VERSION:
        doc = MIGRATIONS[doc["version"]](doc)
    return doc


def from_dict(doc: Any, registry: Registry | None = None, *, validate: bool = True) -> Graph:
    """A graph from its JSON document.

    With ``validate`` (the default) every problem except unknown node types
    (placeholders) raises one :class:`GraphError` listing them all.

    Parameters
    ----------
    doc : dict
        The document (as :func:`to_dict` writes it).
    registry : Registry, optional
        Where node types are looked up (default: the process's default registry).
    validate : bool, keyword-only
        Whether what :meth:`~mocapflow.flow.graph.Graph.validate` finds raises too (problems reading
        the document always do).

    Returns
    -------
    Graph

    Raises
    ------
    GraphError
        Not a graph document, or its problems, every one listed.
    """
    if not isinstance(doc, dict) or doc.get("format") != FORMAT:
        found = doc.get("format") if isinstance(doc, dict) else type(doc).__name__
        raise GraphError(f"not a mocapflow graph: expected \"format\": \"{FORMAT}\", got {found!r}")
    doc = _migrate(doc)
    reader = _Reader(registry if registry is not None else default_registry())
    graph = reader.graph(doc, "", reader.field(doc, "name", str, "", None))
    graph.annotations = list(reader.field(doc, "annotations", list, [], None))
    graph.extra = {k: v for k, v in doc.items() if k not in _TOP_KEYS}
    problems = reader.problems
    if validate:
        problems = problems + [p for p in graph.validate() if p.code != "missing-type" and p not in problems]
    if problems:
        raise GraphError(f"invalid graph: {len(problems)} problem(s)", problems)
    return graph


def loads(text: str, registry: Registry | None = None, *, validate: bool = True) -> Graph:
    """A graph from JSON text; :class:`GraphError` for malformed JSON or an invalid graph.

    Parameters
    ----------
    text : str
        The JSON text.
    registry : Registry, optional
        Where node types are looked up (default: the process's default registry).
    validate : bool, keyword-only
        As in :func:`from_dict`.

    Returns
    -------
    Graph
    """
    try:
        doc = json.loads(text)
    except json.JSONDecodeError as exc:
        raise GraphError(f"malformed JSON at line {exc.lineno}, column {exc.colno}: {exc.msg}") from None
    except RecursionError:
        raise GraphError("malformed JSON: nested too deep for Python's parser") from None
    return from_dict(doc, registry, validate=validate)


def load(path: str | os.PathLike, registry: Registry | None = None, *, validate: bool = True) -> Graph:
    """Read a graph file (see :func:`loads`); the file is only read.

    Parameters
    ----------
    path : str or os.PathLike
        The graph file (``.json``).
    registry : Registry, optional
        Where node types are looked up (default: the process's default registry).
    validate : bool, keyword-only
        As in :func:`from_dict`.

    Returns
    -------
    Graph
    """
    try:
        text = Path(path).read_text(encoding="utf-8")
    except (OSError, UnicodeDecodeError) as exc:
        raise GraphError(f"cannot read graph file {path}: {exc}") from None
    try:
        return loads(text, registry, validate=validate)
    except GraphError as exc:
        raise GraphError(f"{path}: {exc.message}", exc.problems) from None

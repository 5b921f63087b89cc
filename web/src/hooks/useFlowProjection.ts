// The document -> React Flow projection of the level on screen: its nodes, its edges, inside a group the
// group's boundary, at the root the comments (the document's annotations). React Flow keeps what it
// measured; node data objects are reused while their entry, problems and specs are unchanged.
import { useEffect, useRef, useState } from "react";
import type { Edge } from "@xyflow/react";
import type { Problem } from "../api";
import { type GraphDoc, type Level, type NodeEntry, type Ref, type SpecMap, edgeKey, getLevel, nodeTitle, pinsOf, posOf } from "../doc";
import type { Endpoint, FlowEdgeData, Side } from "../connect";
import type { CanvasNode, FlowNode, NodeData, NoteNode } from "../NodeView";
import { typeColor } from "../colors";

export const BOUNDARY_ID: Record<Side, string> = { inputs: "__inputs__", outputs: "__outputs__" };
export const NEW_PIN = "__new__"; // the boundary handle that exposes a new group pin
export type FlowEdge = Edge<FlowEdgeData>;

/** A comment (``ui.frame``: a coloured frame of ``ui.size`` behind nodes). */
export interface Annotation { text: string; ui?: { pos?: [number, number]; color?: string; frame?: boolean; size?: [number, number]; [k: string]: unknown }; [k: string]: unknown }
export const annotationsOf = (doc: GraphDoc): Annotation[] => (doc.annotations as Annotation[]) ?? [];
export const noteId = (i: number) => `annotation#${i}`;

function summaryOf(entry: NodeEntry, specs: SpecMap): string {
  if (entry.group) return `${Object.keys(entry.group.nodes).length} nodes`;
  const spec = entry.type ? specs.get(entry.type) : undefined;
  if (!spec) return "";
  const s = entry.settings ?? {};
  return spec.settings
    .filter((st) => s[st.name] !== undefined && s[st.name] !== "")
    .slice(0, 3)
    .map((st) => `${st.name}=${String(s[st.name]).slice(0, 18)}`)
    .join(" · ");
}

export function useFlowProjection(doc: GraphDoc, levelPath: string[], specs: SpecMap, problems: Problem[], selected: React.MutableRefObject<Set<string>>) {
  const [rfNodes, setRfNodes] = useState<CanvasNode[]>([]);
  const [rfEdges, setRfEdges] = useState<FlowEdge[]>([]);
  const endpoints = useRef(new Map<string, Endpoint>());
  const cache = useRef(new Map<string, { entry: NodeEntry; probs: string; data: NodeData; specs: SpecMap }>());
  const level: Level = getLevel(doc, levelPath) ?? doc;
  const prefix = levelPath.length ? levelPath.join("/") + "/" : "";

  useEffect(() => {
    const probsBy = new Map<string, string[]>();
    for (const p of problems) if (p.node) {
      if (!probsBy.has(p.node)) probsBy.set(p.node, []);
      probsBy.get(p.node)!.push((p.pin ? p.pin + ": " : "") + p.message);
    }
    const ends = new Map<string, Endpoint>();
    const nodes: CanvasNode[] = [];
    for (const [id, entry] of Object.entries(level.nodes)) {
      const key = prefix + id;
      const probs = probsBy.get(key) ?? [];
      const pkey = probs.join("\n");
      let c = cache.current.get(key);
      if (!c || c.entry !== entry || c.probs !== pkey || c.specs !== specs) {
        const pins = pinsOf(entry, specs, id, level);
        const kind = entry.group ? "group" : (entry.type ? specs.get(entry.type)?.kind : undefined) ?? "unknown";
        c = { entry, probs: pkey, specs, data: {
          entry, title: nodeTitle(entry, specs), typeId: entry.group ? "group" : entry.type ?? "", kind,
          inputs: pins.inputs, outputs: pins.outputs, summary: summaryOf(entry, specs), problems: probs,
        } };
        cache.current.set(key, c);
      }
      const p = posOf(entry) ?? [0, 0];
      ends.set(id, { kind: "node", id });
      nodes.push({ id, type: "mf", position: { x: p[0], y: p[1] }, data: c.data, selected: selected.current.has(id) });
    }
    const edges: FlowEdge[] = level.edges
      .filter((e) => level.nodes[e.from.node] && level.nodes[e.to.node])
      .map((e) => {
        const t = pinsOf(level.nodes[e.from.node], specs, e.from.node, level).outputs.find((p) => p.name === e.from.pin)?.type ?? "Any";
        return { id: edgeKey(e), source: e.from.node, sourceHandle: e.from.pin, target: e.to.node, targetHandle: e.to.pin,
          style: { stroke: typeColor(t), strokeWidth: 2 }, data: { kind: "edge", from: e.from, to: e.to } };
      });
    if (levelPath.length) {
      // the group's boundary: its exposed pins, and a handle to expose a new one on each side
      const g = level as Level & { inputs?: Record<string, Ref[]>; outputs?: Record<string, Ref> };
      const xs = nodes.map((n) => n.position.x), ys = nodes.map((n) => n.position.y);
      const minX = xs.length ? Math.min(...xs) : 0, maxX = xs.length ? Math.max(...xs) : 0, minY = ys.length ? Math.min(...ys) : 0;
      const outer = getLevel(doc, levelPath.slice(0, -1));
      const gEntry = outer?.nodes[levelPath[levelPath.length - 1]];
      const gp = gEntry ? pinsOf(gEntry, specs) : { inputs: [], outputs: [] };
      const mk = (side: Side, x: number): FlowNode => ({
        id: BOUNDARY_ID[side], type: "mf", position: { x, y: minY }, draggable: false, deletable: false, selectable: false,
        data: { entry: {}, title: side === "inputs" ? "group inputs" : "group outputs", typeId: "boundary", kind: "boundary",
          inputs: side === "outputs" ? [...gp.outputs, { name: NEW_PIN, type: "Any", isNew: true }] : [],
          outputs: side === "inputs" ? [...gp.inputs, { name: NEW_PIN, type: "Any", isNew: true }] : [], summary: "", problems: [], boundary: side },
      });
      nodes.push(mk("inputs", minX - 240), mk("outputs", maxX + 300));
      ends.set(BOUNDARY_ID.inputs, { kind: "boundary", side: "inputs" });
      ends.set(BOUNDARY_ID.outputs, { kind: "boundary", side: "outputs" });
      for (const [name, targets] of Object.entries(g.inputs ?? {}))
        for (const t of targets) edges.push({ id: `in:${name}->${t.node}.${t.pin}`, source: BOUNDARY_ID.inputs, sourceHandle: name, target: t.node,
          targetHandle: t.pin, style: { strokeDasharray: "4 3" }, data: { kind: "expose-in", name, target: t } });
      for (const [name, s] of Object.entries(g.outputs ?? {}))
        edges.push({ id: `out:${s.node}.${s.pin}->${name}`, source: s.node, sourceHandle: s.pin, target: BOUNDARY_ID.outputs, targetHandle: name,
          style: { strokeDasharray: "4 3" }, data: { kind: "expose-out", name, source: s } });
    } else {
      annotationsOf(doc).forEach((a, i) => {
        const p = Array.isArray(a.ui?.pos) ? a.ui!.pos! : [0, 0];
        const frame = a.ui?.frame === true;
        const size = Array.isArray(a.ui?.size) && a.ui!.size.length === 2 ? a.ui!.size as [number, number] : null;
        const note: NoteNode = { id: noteId(i), type: "note", position: { x: p[0], y: p[1] }, selected: selected.current.has(noteId(i)),
          // a frame lies behind the nodes it holds
          ...(frame ? { zIndex: -1, style: { width: size?.[0] ?? 420, height: size?.[1] ?? 260 } } : {}),
          data: { index: i, text: String(a.text ?? ""), color: typeof a.ui?.color === "string" ? a.ui.color : "", frame } };
        nodes.push(note);
      });
    }
    endpoints.current = ends;
    setRfNodes((prev) => {
      // keep what React Flow measured, or it hides the node until it measures it again
      const before = new Map(prev.map((n) => [n.id, n]));
      return nodes.map((n) => {
        const o = before.get(n.id);
        if (!o) return n;
        if (o.type === n.type && o.data === n.data && o.position.x === n.position.x && o.position.y === n.position.y && !!o.selected === !!n.selected && !o.dragging) return o;
        return (o.measured ? { ...n, measured: o.measured } : n) as CanvasNode;
      });
    });
    setRfEdges((old) => {
      const sel = new Set(old.filter((e) => e.selected).map((e) => e.id));
      return edges.map((e) => (sel.has(e.id) ? { ...e, selected: true } : e));
    });
  }, [level, levelPath, prefix, specs, problems, doc, selected]);

  /** What canvas node ``id`` stands for (a node of the level, or a side of the group's boundary). */
  const endpointOf = (id: string): Endpoint | undefined => endpoints.current.get(id);
  return { rfNodes, setRfNodes, rfEdges, setRfEdges, level, prefix, endpointOf };
}

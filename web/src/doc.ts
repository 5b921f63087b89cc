// The graph document (the mocapflow-graph file format) and the structural edits on it.
// Documents are treated as immutable: every edit returns a new document, so undo/redo
// keeps whole snapshots and unchanged parts are shared.
import type { NodeSpec, PinSpec } from "./api";

export interface Ref { node: string; pin: string }
export interface EdgeEntry { from: Ref; to: Ref; [k: string]: unknown }
export interface GroupBody {
  nodes: Record<string, NodeEntry>;
  edges: EdgeEntry[];
  inputs: Record<string, Ref[]>;
  outputs: Record<string, Ref>;
  [k: string]: unknown;
}
export interface NodeEntry {
  type?: string;
  type_version?: number;
  origin?: string;
  settings?: Record<string, unknown>;
  label?: string;
  ui?: { pos?: [number, number]; [k: string]: unknown };
  group?: GroupBody;
  [k: string]: unknown;
}
export interface Level { nodes: Record<string, NodeEntry>; edges: EdgeEntry[] }
export interface GraphDoc extends Level {
  format: "mocapflow-graph";
  version: number;
  name: string;
  annotations: unknown[];
  [k: string]: unknown;
}
export interface Pin { name: string; type: string; optional?: boolean; isNew?: boolean } // isNew: "expose a new group pin"

export type SpecMap = Map<string, NodeSpec>;

export function emptyDoc(name = "untitled"): GraphDoc {
  return {
    format: "mocapflow-graph", version: 1, name,
    generator: { app: "mocapflow-web", version: "0.1.0" },
    nodes: {}, edges: [], annotations: [],
  };
}

// ---- levels (the root graph or a group's inner graph, addressed by a path of group ids) ----

export function getLevel(doc: GraphDoc, path: string[]): Level | null {
  let level: Level = doc;
  for (const id of path) {
    const g = level.nodes[id]?.group;
    if (!g) return null;
    level = g;
  }
  return level;
}

export function setLevel(doc: GraphDoc, path: string[], level: Level): GraphDoc {
  if (path.length === 0) return { ...doc, nodes: level.nodes, edges: level.edges };
  const rec = (outer: Level, i: number): Level => {
    const id = path[i];
    const entry = outer.nodes[id];
    const inner = entry.group!;
    const next = i === path.length - 1 ? level : rec(inner, i + 1);
    return { ...outer, nodes: { ...outer.nodes, [id]: { ...entry, group: { ...inner, ...next } as GroupBody } } };
  };
  const top = rec(doc, 0);
  return { ...doc, nodes: top.nodes, edges: top.edges };
}

// ---- pins and types ------------------------------------------------------------------------

export function pinsOf(entry: NodeEntry, specs: SpecMap, id?: string, level?: Level): { inputs: Pin[]; outputs: Pin[] } {
  if (entry.group) {
    const g = entry.group;
    return {
      inputs: Object.entries(g.inputs || {}).map(([name, targets]) => ({
        name, type: targets.map((t) => innerPinType(g, t, "in", specs)).find((t) => t !== null) ?? "Any",
      })),
      outputs: Object.entries(g.outputs || {}).map(([name, src]) => ({
        name, type: innerPinType(g, src, "out", specs) ?? "Any",
      })),
    };
  }
  const spec = entry.type ? specs.get(entry.type) : undefined;
  if (spec) {
    const m = (p: PinSpec) => ({ name: p.name, type: p.type, optional: p.optional });
    return { inputs: spec.inputs.map(m), outputs: spec.outputs.map(m) };
  }
  // a placeholder of an unknown type: the pins its edges use
  const inputs = new Set<string>(), outputs = new Set<string>();
  if (id && level) {
    for (const e of level.edges) {
      if (e.to.node === id) inputs.add(e.to.pin);
      if (e.from.node === id) outputs.add(e.from.pin);
    }
  }
  return {
    inputs: [...inputs].map((name) => ({ name, type: "Any" })),
    outputs: [...outputs].map((name) => ({ name, type: "Any" })),
  };
}

function innerPinType(level: Level, ref: Ref, dir: "in" | "out", specs: SpecMap): string | null {
  const entry = level.nodes[ref.node];
  if (!entry) return null;
  const pins = pinsOf(entry, specs, ref.node, level);
  const pin = (dir === "in" ? pins.inputs : pins.outputs).find((p) => p.name === ref.pin);
  return pin ? pin.type : null;
}

export function unionMembers(t: string): string[] {
  return t.split("|").map((s) => s.trim()).filter(Boolean);
}

export type Assignable = Record<string, string[]>;

export function isAssignable(table: Assignable, src: string, dst: string): boolean {
  if (src === "Any" || dst === "Any" || src === dst) return true;
  const row = table[src];
  if (row) return row.includes(dst);
  // a type missing from the table (a group pin made of unions, a placeholder): members
  const s = unionMembers(src), d = unionMembers(dst);
  if (s.length > 1) return s.every((m) => isAssignable(table, m, dst));
  if (d.length > 1) return d.some((m) => isAssignable(table, src, m));
  return false;
}

// ---- ids and positions ---------------------------------------------------------------------

export function newId(base: string, taken: Record<string, unknown> | Set<string>): string {
  const b = (base.replace(/[^A-Za-z0-9_-]/g, "_") || "node").replace(/\d+$/, "") || "node";
  const has = (k: string) => (taken instanceof Set ? taken.has(k) : k in taken);
  for (let i = 1; ; i++) if (!has(`${b}${i}`)) return `${b}${i}`;
}

export function posOf(entry: NodeEntry): [number, number] | null {
  const p = entry.ui?.pos;
  return Array.isArray(p) && p.length === 2 && typeof p[0] === "number" ? [p[0], p[1]] : null;
}

/** Positions for nodes that have none: layered by the longest path from a source. */
export function autoLayout(level: Level, heightOf: (id: string, e: NodeEntry) => number = () => 100): Record<string, [number, number]> {
  const ids = Object.keys(level.nodes);
  const missing = ids.filter((id) => !posOf(level.nodes[id]));
  const out: Record<string, [number, number]> = {};
  if (!missing.length) return out;
  const depth: Record<string, number> = {};
  const preds: Record<string, string[]> = {};
  for (const id of ids) preds[id] = [];
  for (const e of level.edges) if (preds[e.to.node] && level.nodes[e.from.node]) preds[e.to.node].push(e.from.node);
  const visiting = new Set<string>();
  const d = (id: string): number => {
    if (id in depth) return depth[id];
    if (visiting.has(id)) return 0;
    visiting.add(id);
    const v = preds[id].length ? Math.max(...preds[id].map(d)) + 1 : 0;
    visiting.delete(id);
    return (depth[id] = v);
  };
  const colY: Record<number, number> = {};
  for (const id of ids) {
    const k = d(id);
    const y = colY[k] ?? 40;
    colY[k] = y + heightOf(id, level.nodes[id]) + 30;
    if (!posOf(level.nodes[id])) out[id] = [40 + k * 280, y];
  }
  return out;
}

export function withPositions(level: Level, pos: Record<string, [number, number]>): Level {
  if (!Object.keys(pos).length) return level;
  const nodes = { ...level.nodes };
  for (const [id, p] of Object.entries(pos)) {
    if (!nodes[id]) continue;
    nodes[id] = { ...nodes[id], ui: { ...(nodes[id].ui || {}), pos: [Math.round(p[0]), Math.round(p[1])] } };
  }
  return { ...level, nodes };
}

/** Give every node of every level a position (on load, so the file keeps the layout once saved). */
export function layoutAll(doc: GraphDoc, specs?: SpecMap): GraphDoc {
  const rec = (level: Level): Level => {
    const h = (id: string, e: NodeEntry) => {
      if (!specs) return 100;
      const p = pinsOf(e, specs, id, level);
      return 48 + 20 * Math.max(p.inputs.length, p.outputs.length, 1);
    };
    let l = withPositions(level, autoLayout(level, h));
    let changed = l !== level;
    const nodes = { ...l.nodes };
    for (const [id, e] of Object.entries(l.nodes)) {
      if (e.group) {
        const inner = rec(e.group);
        if (inner !== e.group) {
          nodes[id] = { ...e, group: { ...e.group, nodes: inner.nodes, edges: inner.edges } };
          changed = true;
        }
      }
    }
    return changed ? { ...l, nodes } : level;
  };
  const l = rec(doc);
  return l === doc ? doc : { ...doc, nodes: l.nodes, edges: l.edges };
}

// ---- structural edits (on one level) -------------------------------------------------------

export function removeNodes(level: Level, ids: Set<string>): Level {
  const nodes = { ...level.nodes };
  for (const id of ids) delete nodes[id];
  const edges = level.edges.filter((e) => !ids.has(e.from.node) && !ids.has(e.to.node));
  const out: Level = { ...level, nodes, edges };
  const g = level as Partial<GroupBody>;
  if (g.inputs || g.outputs) {
    const inputs: Record<string, Ref[]> = {};
    for (const [k, v] of Object.entries(g.inputs || {})) {
      const t = v.filter((r) => !ids.has(r.node));
      if (t.length) inputs[k] = t;
    }
    const outputs: Record<string, Ref> = {};
    for (const [k, v] of Object.entries(g.outputs || {})) if (!ids.has(v.node)) outputs[k] = v;
    (out as GroupBody).inputs = inputs;
    (out as GroupBody).outputs = outputs;
  }
  return out;
}

export const edgeKey = (e: EdgeEntry) => `${e.from.node}.${e.from.pin}->${e.to.node}.${e.to.pin}`;

export function removeEdges(level: Level, keys: Set<string>): Level {
  return { ...level, edges: level.edges.filter((e) => !keys.has(edgeKey(e))) };
}

/** Make the nodes ``ids`` of ``level`` one group; the edges crossing its boundary become its pins. */
export function groupNodes(level: Level, ids: Set<string>, groupId?: string): { level: Level; id: string } {
  const id = groupId ?? newId("group", level.nodes);
  const inner: Record<string, NodeEntry> = {};
  for (const n of ids) inner[n] = level.nodes[n];
  const innerEdges: EdgeEntry[] = [];
  const outerEdges: EdgeEntry[] = [];
  const inputs: Record<string, Ref[]> = {};
  const outputs: Record<string, Ref> = {};
  const inputBySource = new Map<string, string>();
  const outputBySource = new Map<string, string>();
  const unique = (base: string, taken: Record<string, unknown>) => {
    if (!(base in taken)) return base;
    for (let i = 2; ; i++) if (!(`${base}${i}` in taken)) return `${base}${i}`;
  };
  for (const e of level.edges) {
    const a = ids.has(e.from.node), b = ids.has(e.to.node);
    if (a && b) innerEdges.push(e);
    else if (!a && b) {
      const key = `${e.from.node}.${e.from.pin}`;
      let name = inputBySource.get(key);
      if (!name) {
        name = unique(e.to.pin, inputs);
        inputBySource.set(key, name);
        inputs[name] = [];
        outerEdges.push({ from: e.from, to: { node: id, pin: name } });
      }
      inputs[name].push(e.to);
    } else if (a && !b) {
      const key = `${e.from.node}.${e.from.pin}`;
      let name = outputBySource.get(key);
      if (!name) {
        name = unique(e.from.pin, outputs);
        outputBySource.set(key, name);
        outputs[name] = e.from;
      }
      outerEdges.push({ from: { node: id, pin: name }, to: e.to });
    } else outerEdges.push(e);
  }
  const ps = [...ids].map((n) => posOf(level.nodes[n]) ?? [0, 0]);
  const x = Math.min(...ps.map((p) => p[0])), y = Math.min(...ps.map((p) => p[1]));
  const nodes: Record<string, NodeEntry> = {};
  for (const [k, v] of Object.entries(level.nodes)) if (!ids.has(k)) nodes[k] = v;
  nodes[id] = { label: "Group", ui: { pos: [Math.round(x), Math.round(y)] }, group: { nodes: inner, edges: innerEdges, inputs, outputs } };
  return { level: { ...level, nodes, edges: outerEdges }, id };
}

/** Put a group's nodes back into ``level`` (ids renamed if taken), reconnecting its pins. */
export function ungroup(level: Level, id: string): { level: Level; ids: string[] } {
  const entry = level.nodes[id];
  const g = entry?.group;
  if (!g) return { level, ids: [] };
  const nodes: Record<string, NodeEntry> = {};
  for (const [k, v] of Object.entries(level.nodes)) if (k !== id) nodes[k] = v;
  const rename: Record<string, string> = {};
  const gp = posOf(entry) ?? [0, 0];
  const innerPos = Object.values(g.nodes).map((n) => posOf(n) ?? [0, 0]);
  const mx = innerPos.length ? Math.min(...innerPos.map((p) => p[0])) : 0;
  const my = innerPos.length ? Math.min(...innerPos.map((p) => p[1])) : 0;
  for (const [k, v] of Object.entries(g.nodes)) {
    const nk = k in nodes ? newId(k, nodes) : k;
    rename[k] = nk;
    const p = posOf(v) ?? [0, 0];
    nodes[nk] = { ...v, ui: { ...(v.ui || {}), pos: [Math.round(p[0] - mx + gp[0]), Math.round(p[1] - my + gp[1])] } };
  }
  const r = (ref: Ref): Ref => ({ node: rename[ref.node] ?? ref.node, pin: ref.pin });
  const edges: EdgeEntry[] = g.edges.map((e) => ({ ...e, from: r(e.from), to: r(e.to) }));
  for (const e of level.edges) {
    if (e.to.node === id) {
      for (const t of g.inputs[e.to.pin] || []) edges.push({ from: e.from, to: r(t) });
    } else if (e.from.node === id) {
      const src = g.outputs[e.from.pin];
      if (src) edges.push({ from: r(src), to: e.to });
    } else edges.push(e);
  }
  return { level: { ...level, nodes, edges }, ids: Object.values(rename) };
}

/** A copy of nodes ``ids`` with the edges among them (for the clipboard). */
export function extract(level: Level, ids: Set<string>): Level {
  const nodes: Record<string, NodeEntry> = {};
  for (const id of ids) if (level.nodes[id]) nodes[id] = level.nodes[id];
  return { nodes, edges: level.edges.filter((e) => ids.has(e.from.node) && ids.has(e.to.node)) };
}

/** Paste a clipboard level into ``level`` with fresh ids, shifted by ``offset``. */
export function paste(level: Level, clip: Level, offset: [number, number]): { level: Level; ids: string[] } {
  const nodes = { ...level.nodes };
  const rename: Record<string, string> = {};
  for (const [k, v] of Object.entries(clip.nodes)) {
    const nk = k in nodes ? newId(k, nodes) : k;
    rename[k] = nk;
    const p = posOf(v) ?? [0, 0];
    nodes[nk] = { ...structuredClone(v), ui: { ...(v.ui || {}), pos: [p[0] + offset[0], p[1] + offset[1]] } };
  }
  const edges = [...level.edges, ...clip.edges.map((e) => ({
    from: { node: rename[e.from.node], pin: e.from.pin }, to: { node: rename[e.to.node], pin: e.to.pin },
  }))];
  return { level: { ...level, nodes, edges }, ids: Object.values(rename) };
}

// ---- settings ------------------------------------------------------------------------------

export function settingError(spec: { kind: string; min: number | null; max: number | null; choices: string[] | null }, value: unknown): string | null {
  if (spec.kind === "int" || spec.kind === "float") {
    if (typeof value !== "number" || Number.isNaN(value)) return "a number is needed";
    if (spec.kind === "int" && !Number.isInteger(value)) return "a whole number is needed";
    if (spec.min !== null && value < spec.min) return `must be ≥ ${spec.min}`;
    if (spec.max !== null && value > spec.max) return `must be ≤ ${spec.max}`;
  }
  if (spec.kind === "enum" && spec.choices && !spec.choices.includes(String(value))) return `one of ${spec.choices.join(", ")}`;
  return null;
}

export function nodeTitle(entry: NodeEntry, specs: SpecMap): string {
  if (entry.label) return entry.label;
  if (entry.group) return "Group";
  return (entry.type && specs.get(entry.type)?.title) || entry.type || "?";
}

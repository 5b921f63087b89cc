// Connection rules and the edits they lead to, as pure functions on one level of the document.
// The canvas shows a level's nodes and, inside a group, the group's boundary (its exposed inputs
// and outputs); an `Endpoint` says which of these a canvas node is, so nothing is read from ids.
import { type Assignable, type GroupBody, type Level, type Ref, edgeKey, isAssignable, removeEdges, removeNodes } from "./doc";

export type Side = "inputs" | "outputs";
export type Endpoint = { kind: "node"; id: string } | { kind: "boundary"; side: Side };

/** One end of a wire: what it is attached to, the pin, whether it is the "expose a new pin" handle, its type. */
export interface PinEnd { end: Endpoint; pin: string; isNew: boolean; type: string | null }

/** What an edge on the canvas stands for. */
export type FlowEdgeData =
  | { kind: "edge"; from: Ref; to: Ref }
  | { kind: "expose-in"; name: string; target: Ref } // group input `name` feeds `target`
  | { kind: "expose-out"; name: string; source: Ref }; // group output `name` is `source`

export type Refusal = "self" | "direction" | "exposed" | "types" | "cycle" | "missing";
export type Verdict = { ok: true } | { ok: false; reason: Refusal; message: string };

const refuse = (reason: Refusal, message: string): Verdict => ({ ok: false, reason, message });

/** Where an input pin of a node is fed from at this level: an edge, an exposed group input, or nothing. */
export function feederOf(level: Level, node: string, pin: string): "edge" | "group-input" | null {
  if (level.edges.some((e) => e.to.node === node && e.to.pin === pin)) return "edge";
  const g = level as Partial<GroupBody>;
  if (Object.values(g.inputs ?? {}).some((ts) => ts.some((t) => t.node === node && t.pin === pin))) return "group-input";
  return null;
}

/** Whether wiring output ``src`` into input ``dst`` is allowed at ``level``, and why not. An input that is
 * already fed is no reason: the new wire replaces what fed it (see :func:`connect`). */
export function checkConnection(level: Level, src: PinEnd, dst: PinEnd, table: Assignable): Verdict {
  const a = src.end, b = dst.end;
  if (a.kind === "boundary" && a.side === "outputs") return refuse("direction", "wires leave a node from its outputs");
  if (b.kind === "boundary" && b.side === "inputs") return refuse("direction", "wires enter a node at its inputs");
  if (a.kind === "boundary" && b.kind === "boundary") return refuse("direction", "a group input cannot be wired straight to a group output");
  if (a.kind === "node" && b.kind === "node" && a.id === b.id) return refuse("self", "a node cannot feed itself");
  if (b.kind === "boundary") {
    // each exposed output has one source: only the "expose +" handle takes a new one
    return dst.isNew ? { ok: true } : refuse("exposed", `group output ${dst.pin} already has its source; drop on "expose +" for a new one`);
  }
  if (!src.type || !dst.type) return refuse("missing", "no such pin");
  if (!isAssignable(table, src.type, dst.type)) return refuse("types", `the types do not match: ${short(src.type)} into ${short(dst.type)}`);
  if (a.kind === "node" && reaches(level, b.id, a.id)) return refuse("cycle", "that wire would make a cycle");
  return { ok: true };
}

const short = (t: string) => t.split("|").map((s) => s.trim().replace(/^mocapflow\./, "").replace(/^builtins\./, "")).join(" | ");

/** Whether ``to`` can be reached from ``from`` along the level's edges. */
export function reaches(level: Level, from: string, to: string): boolean {
  const succ = new Map<string, string[]>();
  for (const e of level.edges) { if (!succ.has(e.from.node)) succ.set(e.from.node, []); succ.get(e.from.node)!.push(e.to.node); }
  const stack = [from], seen = new Set<string>();
  while (stack.length) {
    const n = stack.pop()!;
    if (n === to) return true;
    if (seen.has(n)) continue;
    seen.add(n);
    stack.push(...(succ.get(n) ?? []));
  }
  return false;
}

export function uniqueName(base: string, taken: Record<string, unknown>): string {
  if (!(base in taken)) return base;
  for (let i = 2; ; i++) if (!(`${base}${i}` in taken)) return `${base}${i}`;
}

/** ``level`` with nothing feeding input ``pin`` of node ``node``: neither an edge nor an exposed group input. */
export function unfed(level: Level, node: string, pin: string): Level {
  const fed = feederOf(level, node, pin);
  if (!fed) return level;
  if (fed === "edge") return { ...level, edges: level.edges.filter((e) => !(e.to.node === node && e.to.pin === pin)) };
  const inputs: Record<string, Ref[]> = {};
  for (const [k, ts] of Object.entries((level as GroupBody).inputs ?? {})) {
    const left = ts.filter((t) => !(t.node === node && t.pin === pin));
    if (left.length) inputs[k] = left;
  }
  return { ...level, inputs } as Level;
}

/** The level with the (already checked) wire from ``src`` to ``dst``: an edge, or an exposed group pin. A
 * node's input takes one wire: the one that fed it before is replaced. */
export function connect(level: Level, src: PinEnd, dst: PinEnd): Level {
  const a = src.end, b = dst.end;
  if (b.kind === "node") level = unfed(level, b.id, dst.pin);
  if (a.kind === "node" && b.kind === "node")
    return { ...level, edges: [...level.edges, { from: { node: a.id, pin: src.pin }, to: { node: b.id, pin: dst.pin } }] };
  const g = level as GroupBody;
  const inputs = { ...(g.inputs ?? {}) }, outputs = { ...(g.outputs ?? {}) };
  if (a.kind === "boundary" && b.kind === "node") {
    const name = src.isNew ? uniqueName(dst.pin, inputs) : src.pin;
    inputs[name] = [...(inputs[name] ?? []), { node: b.id, pin: dst.pin }];
  } else if (a.kind === "node") {
    outputs[uniqueName(src.pin, outputs)] = { node: a.id, pin: src.pin };
  }
  return { ...level, inputs, outputs } as Level;
}

/** The level without nodes ``ids`` and the wires ``wires`` (edges and exposed group pins). */
export function removeFromLevel(level: Level, ids: Set<string>, wires: FlowEdgeData[]): Level {
  const keys = new Set(wires.flatMap((w) => (w.kind === "edge" ? [edgeKey({ from: w.from, to: w.to })] : [])));
  let out = removeEdges(removeNodes(level, ids), keys);
  const exposed = wires.filter((w) => w.kind !== "edge");
  if (exposed.length && ("inputs" in out || "outputs" in out)) {
    const g = out as GroupBody;
    const inputs = { ...(g.inputs ?? {}) }, outputs = { ...(g.outputs ?? {}) };
    for (const w of exposed) {
      if (w.kind === "expose-in") inputs[w.name] = (inputs[w.name] ?? []).filter((t) => !(t.node === w.target.node && t.pin === w.target.pin));
      else if (w.kind === "expose-out") delete outputs[w.name];
    }
    for (const k of Object.keys(inputs)) if (!inputs[k].length) delete inputs[k];
    out = { ...g, inputs, outputs } as Level;
  }
  return out;
}

/** The outer level's edges that still end at pins group ``gid`` (with body ``g``) has. */
export function prunedGroupEdges(outer: Level, gid: string, g: GroupBody): Level {
  const edges = outer.edges.filter((e) => !(e.to.node === gid && !(e.to.pin in (g.inputs ?? {})))
    && !(e.from.node === gid && !(e.from.pin in (g.outputs ?? {}))));
  return edges.length === outer.edges.length ? outer : { ...outer, edges };
}

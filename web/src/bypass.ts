// Bypassed nodes (`ui.bypass: true`, kept in the file): the graph that runs has them taken out, each
// output wire fed instead by what feeds the node's first input of a type that fits that output.
import { type Assignable, type NodeEntry, type GraphDoc, type GroupBody, type Level, type Ref, type SpecMap, getLevel, isAssignable, pinsOf } from "./doc";

export const isBypassed = (e: NodeEntry) => e.ui?.bypass === true;

/** ``doc`` as it runs: bypassed nodes taken out and wired through; an error message if one cannot be. */
export function withoutBypassed(doc: GraphDoc, specs: SpecMap, table: Assignable): { doc: GraphDoc; error: string | null; count: number } {
  let error: string | null = null, count = 0;
  const rec = (level: Level, prefix: string): Level => {
    let nodes = level.nodes, edges = level.edges;
    const g = level as Partial<GroupBody>;
    let outputs = g.outputs;
    for (const [id, e] of Object.entries(level.nodes)) {
      if (e.group) {
        const inner = rec(e.group, `${prefix}${id}/`);
        if (inner !== e.group) nodes = { ...nodes, [id]: { ...e, group: inner as GroupBody } };
        continue;
      }
      if (!isBypassed(e)) continue;
      count++;
      const pins = pinsOf(e, specs, id, level);
      const feeds = new Map<string, Ref>(); // output pin -> what runs in its place
      for (const out of pins.outputs) {
        const through = pins.inputs.find((p) => isAssignable(table, p.type, out.type) && edges.some((x) => x.to.node === id && x.to.pin === p.name));
        const edge = through && edges.find((x) => x.to.node === id && x.to.pin === through.name);
        if (edge) feeds.set(out.name, edge.from);
      }
      const broken = edges.some((x) => x.from.node === id && !feeds.has(x.from.pin))
        || Object.values(outputs ?? {}).some((r) => r.node === id && !feeds.has(r.pin))
        || Object.values(g.inputs ?? {}).some((ts) => ts.some((t) => t.node === id));
      if (broken) {
        error ??= `${prefix}${id} cannot be bypassed: no wired input of its output's type (or a group pin ends at it)`;
        continue;
      }
      const { [id]: _gone, ...rest } = nodes;
      nodes = rest;
      edges = edges.filter((x) => x.to.node !== id).flatMap((x) => (x.from.node === id ? [{ ...x, from: feeds.get(x.from.pin)! }] : [x]));
      if (outputs) outputs = Object.fromEntries(Object.entries(outputs).map(([k, r]) => [k, r.node === id ? feeds.get(r.pin)! : r]));
    }
    if (nodes === level.nodes && edges === level.edges && outputs === g.outputs) return level;
    return { ...level, nodes, edges, ...(outputs ? { outputs } : {}) } as Level;
  };
  const l = rec(doc, "");
  return { doc: l === doc ? doc : { ...doc, nodes: l.nodes, edges: l.edges }, error, count };
}

/** The document with node ``id`` at level ``path`` bypassed, or no longer. */
export function toggleBypass(doc: GraphDoc, path: string[], id: string): Level | null {
  const l = getLevel(doc, path);
  const e = l?.nodes[id];
  if (!l || !e || e.group) return null;
  const ui = { ...(e.ui ?? {}) };
  if (isBypassed(e)) delete ui.bypass; else ui.bypass = true;
  return { ...l, nodes: { ...l.nodes, [id]: { ...e, ui } } };
}

export const isMuted = (e: NodeEntry) => e.ui?.mute === true;

/** The node paths to run when some top-level nodes are muted (`ui.mute`): every node but the muted ones
 * and what depends on them; ``null`` when nothing is muted. */
export function unmutedTargets(doc: GraphDoc, leaves: (level: Level, pre: string, ids?: string[]) => string[]): string[] | null {
  const muted = Object.keys(doc.nodes).filter((id) => isMuted(doc.nodes[id]));
  if (!muted.length) return null;
  const off = new Set(muted);
  for (let grew = true; grew;) {
    grew = false;
    for (const e of doc.edges) if (off.has(e.from.node) && !off.has(e.to.node)) { off.add(e.to.node); grew = true; }
  }
  return leaves(doc, "", Object.keys(doc.nodes).filter((id) => !off.has(id)));
}

/** The level with node ``id`` muted, or no longer (top level only). */
export function toggleMute(doc: GraphDoc, id: string): GraphDoc | null {
  const e = doc.nodes[id];
  if (!e) return null;
  const ui = { ...(e.ui ?? {}) };
  if (isMuted(e)) delete ui.mute; else ui.mute = true;
  return { ...doc, nodes: { ...doc.nodes, [id]: { ...e, ui } } };
}

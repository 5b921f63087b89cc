// Edits on the selection of the level on screen: add, delete, group/ungroup, clipboard, comments.
import { useCallback, useRef } from "react";
import type { NodeSpec } from "../api";
import { type GraphDoc, type GroupBody, type Level, type SpecMap, extract, getLevel, groupNodes, newId, paste, setLevel, ungroup } from "../doc";
import { type FlowEdgeData, prunedGroupEdges, removeFromLevel } from "../connect";
import type { DocHistory } from "./useHistory";
import { type Annotation, annotationsOf } from "./useFlowProjection";

const CLIP_KEY = "mocapflow.clipboard";

export interface Selection { nodes: string[]; notes: number[]; wires: FlowEdgeData[] }

export function newEntry(spec: NodeSpec, x: number, y: number) {
  const settings: Record<string, unknown> = {};
  for (const s of spec.settings) settings[s.name] = s.default;
  return { type: spec.id, type_version: spec.version, origin: spec.origin, settings, ui: { pos: [Math.round(x), Math.round(y)] as [number, number] } };
}

/** A box on the canvas, in flow units: top-left ``x``, ``y``, size ``w`` × ``h``. */
export interface Box { x: number; y: number; w: number; h: number }
/** A new comment's box before it is written in (its text field: 260 × 60 px, padding and border) and the
 * margin kept around it (flow units). */
export const NOTE_SIZE = { w: 280, h: 80 }, NOTE_GAP = 16;

const hits = (a: Box, b: Box, gap: number) =>
  a.x < b.x + b.w + gap && b.x < a.x + a.w + gap && a.y < b.y + b.h + gap && b.y < a.y + a.h + gap;

/** Where a new comment goes (its top-left, flow units) so that it covers no box of ``boxes`` (the nodes) and
 * lies inside ``view`` (the canvas on screen) when it can: beside the boxes ``around`` (the selection: right,
 * left, above, below) if one such side is free, else the free place nearest ``at`` (on a grid of 20 units, up
 * to 1 200 away; ``at`` itself if nothing is free). */
export function noteSpot(boxes: Box[], around: Box[], at: { x: number; y: number }, view: Box | null = null,
  size = NOTE_SIZE, gap = NOTE_GAP): { x: number; y: number } {
  const free = (p: { x: number; y: number }) => !boxes.some((b) => hits({ ...p, ...size }, b, gap));
  const seen = (p: { x: number; y: number }) => !view
    || (p.x >= view.x && p.y >= view.y && p.x + size.w <= view.x + view.w && p.y + size.h <= view.y + view.h);
  if (around.length) {
    const l = Math.min(...around.map((b) => b.x)), t = Math.min(...around.map((b) => b.y));
    const r = Math.max(...around.map((b) => b.x + b.w)), btm = Math.max(...around.map((b) => b.y + b.h));
    const sides = [{ x: r + gap * 2, y: t }, { x: l - size.w - gap * 2, y: t }, { x: l, y: t - size.h - gap * 2 }, { x: l, y: btm + gap * 2 }];
    const side = sides.find((p) => free(p) && seen(p));
    if (side) return side;
    at = sides[0];
  }
  const step = 20, reach = 60;
  const spots: { x: number; y: number; d: number }[] = [];
  for (let i = -reach; i <= reach; i++) for (let j = -reach; j <= reach; j++) spots.push({ x: at.x + i * step, y: at.y + j * step, d: i * i + j * j });
  spots.sort((a, b) => a.d - b.d);
  return spots.find((p) => free(p) && seen(p)) ?? spots.find(free) ?? at;
}

export function useEditing(hist: DocHistory, levelPath: string[], specs: SpecMap, setStatus: (s: string) => void, select: (ids: string[]) => void) {
  const { commit, editLevel, docRef } = hist;
  const pasteCount = useRef(0);
  const level = (): Level | null => getLevel(docRef.current, levelPath);

  /** Add a node of ``type`` at (x, y) of the canvas; its id. */
  const addNode = useCallback((type: string, x: number, y: number, then?: (l: Level, id: string) => Level): string | null => {
    const spec = specs.get(type);
    const l = getLevel(docRef.current, levelPath);
    if (!spec || !l) return null;
    const id = newId(type.split(".").pop() || "node", l.nodes);
    editLevel(levelPath, (lv) => {
      const added = { ...lv, nodes: { ...lv.nodes, [id]: newEntry(spec, x, y) } };
      return then ? then(added, id) : added;
    });
    select([id]);
    return id;
  }, [specs, docRef, levelPath, editLevel, select]);

  const remove = useCallback((sel: Selection) => {
    const ids = new Set(sel.nodes);
    if (!ids.size && !sel.wires.length && !sel.notes.length) return;
    const path = levelPath;
    commit((d) => {
      const l = getLevel(d, path);
      if (!l) return d;
      const inner = removeFromLevel(l, ids, sel.wires);
      let next = setLevel(d, path, inner);
      if (path.length) {
        // a group pin that is gone takes its outside edges with it
        const parent = getLevel(next, path.slice(0, -1))!;
        const pruned = prunedGroupEdges(parent, path[path.length - 1], inner as GroupBody);
        if (pruned !== parent) next = setLevel(next, path.slice(0, -1), pruned);
      }
      if (sel.notes.length && !path.length) {
        const drop = new Set(sel.notes);
        next = { ...next, annotations: annotationsOf(next).filter((_, i) => !drop.has(i)) };
      }
      return next;
    });
    select([]);
  }, [levelPath, commit, select]);

  const group = useCallback((nodes: string[]) => {
    const ids = new Set(nodes);
    if (!ids.size) { setStatus("select the nodes to group first"); return; }
    let gid = "";
    editLevel(levelPath, (l) => { const r = groupNodes(l, ids); gid = r.id; return r.level; });
    select([gid]);
    setStatus(`grouped ${ids.size} nodes`);
  }, [editLevel, levelPath, select, setStatus]);

  const ungroupIds = useCallback((nodes: string[]) => {
    const l = level();
    const ids = nodes.filter((id) => l?.nodes[id]?.group);
    if (!ids.length) { setStatus("select a group to ungroup"); return; }
    const all: string[] = [];
    editLevel(levelPath, (lv) => { let cur = lv; for (const id of ids) { const r = ungroup(cur, id); cur = r.level; all.push(...r.ids); } return cur; });
    select(all);
    // eslint-disable-next-line react-hooks/exhaustive-deps
  }, [editLevel, levelPath, select, setStatus, docRef]);

  const copy = useCallback((nodes: string[]) => {
    const l = level();
    if (!nodes.length || !l) return;
    localStorage.setItem(CLIP_KEY, JSON.stringify(extract(l, new Set(nodes))));
    pasteCount.current = 0;
    setStatus(`copied ${nodes.length} node(s)`);
    // eslint-disable-next-line react-hooks/exhaustive-deps
  }, [docRef, levelPath, setStatus]);

  const pasteClip = useCallback(() => {
    const raw = localStorage.getItem(CLIP_KEY);
    if (!raw) return;
    let clip: Level;
    try { clip = JSON.parse(raw) as Level; } catch { return; }
    pasteCount.current += 1;
    const off = 40 * pasteCount.current;
    let ids: string[] = [];
    editLevel(levelPath, (l) => { const r = paste(l, clip, [off, off]); ids = r.ids; return r.level; });
    select(ids);
  }, [editLevel, levelPath, select]);

  /** A comment (an annotation of the document) at (x, y); comments live at the top level. */
  const addNote = useCallback((x: number, y: number, text = "", frame = false) => {
    if (levelPath.length) { setStatus("comments go on the top level of the graph"); return; }
    const ui = { pos: [Math.round(x), Math.round(y)] as [number, number], ...(frame ? { frame: true, size: [420, 260], color: "#4f9dff" } : {}) };
    commit((d: GraphDoc) => ({ ...d, annotations: [...annotationsOf(d), { text, ui } as Annotation] }));
  }, [commit, levelPath, setStatus]);
  const editNote = useCallback((index: number, patch: Partial<Annotation>) => {
    commit((d) => ({ ...d, annotations: annotationsOf(d).map((a, i) => (i === index ? { ...a, ...patch, ui: { ...(a.ui ?? {}), ...(patch.ui ?? {}) } } : a)) }));
  }, [commit]);

  return { addNode, remove, group, ungroupIds, copy, pasteClip, addNote, editNote };
}

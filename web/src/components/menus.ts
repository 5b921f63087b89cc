// The right-click menus of the canvas, a node and a wire: what each offers, as data for ContextMenu.
import type { Level, SpecMap } from "../doc";
import type { CanvasNode } from "../NodeView";
import type { FlowEdge } from "../hooks/useFlowProjection";
import type { Selection } from "../hooks/useEditing";
import type { MenuItem } from "./Dialogs";

interface Point { x: number; y: number; fx: number; fy: number }
export interface MenuCtx {
  level: Level; specs: SpecMap; hasRun: boolean; running: boolean; minimap: boolean;
  selection: () => Selection;
  setQuick: (q: Point & { wire: null }) => void;
  /** Add a comment at (fx, fy) of the canvas, or the free place nearest it. */
  addComment: (fx: number, fy: number) => void;
  canvasPoint: (clientX: number, clientY: number) => Point;
  edit: {
    addNote: (x: number, y: number, text?: string, frame?: boolean) => void;
    editNote: (index: number, patch: { ui?: { color?: string } }) => void; pasteClip: () => void; copy: (ids: string[]) => void; group: (ids: string[]) => void;
    ungroupIds: (ids: string[]) => void; remove: (s: Selection) => void;
  };
  views: { open: (s: { output: string; label: string; item: number; type?: string }[], overlay: boolean) => void; sourceOf: (n: string, p: string) => { output: string; label: string; item: number; type?: string }; viewSink: (id: string) => void };
  select: (ids: string[]) => void;
  setLevelPath: (f: (p: string[]) => string[]) => void;
  runTo: (ids: string[]) => void;
  bypass: (ids: string[]) => void;
  mute: (ids: string[]) => void;
  fit: () => void; toggleMinimap: () => void; deleteSelected: () => void;
}

const COLOURS: [string, string][] = [["yellow", "#e0c050"], ["blue", "#4f9dff"], ["green", "#2ecc71"], ["red", "#ff6b6b"], ["purple", "#b07cff"]];

export function canvasMenu(c: MenuCtx, clientX: number, clientY: number): MenuItem[] {
  const p = c.canvasPoint(clientX, clientY);
  return [
    { label: "Add node…", testid: "add-node", hint: "Shift+A", onClick: () => c.setQuick({ ...p, wire: null }) },
    { label: "Add comment", testid: "add-comment", hint: "C", onClick: () => c.addComment(p.fx, p.fy) },
    { label: "Add frame", testid: "add-frame", onClick: () => c.edit.addNote(p.fx, p.fy, "", true) },
    { label: "Paste", testid: "paste", hint: "Ctrl+V", onClick: c.edit.pasteClip },
    { label: "Fit to screen", testid: "fit", hint: "F", onClick: c.fit },
    { label: c.minimap ? "Hide the minimap" : "Show the minimap", testid: "minimap", onClick: c.toggleMinimap },
  ];
}

export function nodeMenu(c: MenuCtx, n: CanvasNode): MenuItem[] {
  if (n.type === "note") {
    const i = n.data.index;
    return [
      ...COLOURS.map(([name, colour]) => ({ label: `Colour: ${name}`, testid: `colour-${name}`, onClick: () => c.edit.editNote(i, { ui: { color: colour } }) })),
      { label: n.data.frame ? "Delete frame" : "Delete comment", testid: "delete", onClick: () => c.edit.remove({ nodes: [], notes: [i], wires: [] }) },
    ];
  }
  const entry = c.level.nodes[n.id];
  if (!entry) return [];
  const sel = c.selection().nodes;
  const ids = sel.includes(n.id) ? sel : [n.id];
  const spec = entry.type ? c.specs.get(entry.type) : undefined;
  const items: MenuItem[] = [
    { label: ids.length > 1 ? `Run up to these ${ids.length} nodes` : "Run up to here", testid: "run-to", disabled: c.running, onClick: () => c.runTo(ids) },
  ];
  if (c.hasRun && n.data.outputs.length) {
    items.push({ label: `View ${n.data.outputs[0].name}`, testid: "view", onClick: () => c.views.open([c.views.sourceOf(n.id, n.data.outputs[0].name)], false) });
  }
  if (c.hasRun && spec?.kind === "sink") items.push({ label: "View this sink", testid: "view-sink", onClick: () => c.views.viewSink(n.id) });
  if (entry.group) {
    items.push({ label: "Open group", testid: "open-group", onClick: () => c.setLevelPath((p) => [...p, n.id]) });
    items.push({ label: "Ungroup", testid: "ungroup", hint: "Ctrl+Shift+G", onClick: () => c.edit.ungroupIds([n.id]) });
  } else if (ids.length > 1) {
    items.push({ label: "Group", testid: "group", hint: "Ctrl+G", onClick: () => c.edit.group(ids) });
  }
  if (!entry.group) items.push({ label: entry.ui?.bypass === true ? "Stop bypassing" : "Bypass", testid: "bypass", hint: "Ctrl+B", onClick: () => c.bypass(ids) });
  items.push({ label: entry.ui?.mute === true ? "Unmute" : "Mute", testid: "mute", hint: "Ctrl+M", onClick: () => c.mute(ids) });
  items.push({ label: "Copy", testid: "copy", hint: "Ctrl+C", onClick: () => c.edit.copy(ids) });
  items.push({ label: "Delete", testid: "delete", hint: "Delete", onClick: () => c.edit.remove({ nodes: ids, notes: [], wires: [] }) });
  return items;
}

export function edgeMenu(c: MenuCtx, e: FlowEdge): MenuItem[] {
  const d = e.data;
  if (!d) return [];
  const items: MenuItem[] = [{ label: d.kind === "edge" ? "Delete wire" : "Remove this group pin", testid: "delete", onClick: () => c.edit.remove({ nodes: [], notes: [], wires: [d] }) }];
  if (c.hasRun && d.kind === "edge") items.unshift({ label: "View what it carries", testid: "view", onClick: () => c.views.open([c.views.sourceOf(d.from.node, d.from.pin)], false) });
  return items;
}

// Wires at far zoom. Below EDGES_ZOOM React Flow's own edges are hidden and the wires are drawn here instead: one
// SVG path per colour, laid out when the nodes or the wires change, not on each frame. React Flow draws each edge as
// its own component with three store selectors, run on every frame of a pan or zoom (1000 wires: 3000 selectors and
// an edge position computed 1000 times a frame), and as two SVG paths (the wire and its wider invisible hit area).
// The curves are React Flow's own (getBezierPath), so that a wire does not move as the zoom crosses EDGES_ZOOM.
// Far out a wire is under a pixel wide on screen: it is not clickable there (no selection or menu on a wire).
// The pins are drawn here too, one path per pin colour: a node's own pins (its handles) are hidden there until the
// pointer is over the node or a wire is being drawn (lod.css), since a thousand nodes' handles cost the browser
// half of each zoomed frame (re-layerised on every one), drawn or transparent alike.
import { useMemo } from "react";
import { Position, ViewportPortal, getBezierPath, useStore, useStoreApi, type InternalNode } from "@xyflow/react";
import type { FlowEdge } from "./hooks/useFlowProjection";
import type { NodeData } from "./NodeView";
import { typeColor } from "./colors";
import "./lod.css";

/** Zoom below which the wires are drawn by FarEdges (a 2 px wire is half a pixel on screen there). */
export const EDGES_ZOOM = 0.25;

/** Side of a pin's square far out (flow px): styles.css's handle, 11 px x its far-zoom scale 3, and its 2 px border. */
const PIN = 37;
const PIN_BORDER = "#15181d";

/** Colour of a selected wire (React Flow's own selected edge's). */
const SELECTED = "#ffffff";

/** The end of a wire at handle ``handle`` of ``node``: React Flow's point (the middle of the handle's outer side), in flow px. */
function end(node: InternalNode | undefined, kind: "source" | "target", handle: string | null | undefined): [number, number, Position] | null {
  const hb = node?.internals.handleBounds?.[kind];
  const h = hb?.find((b) => b.id === (handle ?? null)) ?? (handle == null ? hb?.[0] : undefined);
  if (!node || !h) return null;
  const p = node.internals.positionAbsolute;
  const x = h.position === Position.Right ? h.x + h.width : h.position === Position.Left ? h.x : h.x + h.width / 2;
  return [p.x + x, p.y + h.y + h.height / 2, h.position];
}

/**
 * ``edges`` for React Flow: hidden below EDGES_ZOOM (then drawn by FarEdges), else themselves.
 *
 * Parameters
 * ----------
 * edges : the level's wires.
 *
 * Returns
 * -------
 * [edges for React Flow, whether the wires are far (drawn by FarEdges)]
 */
export function useFarEdges(edges: FlowEdge[]): [FlowEdge[], boolean] {
  const far = useStore((s) => s.transform[2] < EDGES_ZOOM); // one selector for all wires, re-rendering only as it crosses
  const shown = useMemo(() => (far ? edges.map((e) => ({ ...e, hidden: true })) : edges), [far, edges]);
  return [shown, far];
}

/** The wires ``edges`` drawn in the viewport as one SVG path per colour and dash, and the nodes' pins as one path per
 * colour (a child of ReactFlow, when far). */
export function FarEdges({ edges }: { edges: FlowEdge[] }) {
  const store = useStoreApi();
  const nodes = useStore((s) => s.nodes); // a new array when a node moves or is measured (its handles then known)
  const paths = useMemo(() => {
    const lookup = store.getState().nodeLookup;
    const byStyle = new Map<string, string[]>();
    for (const e of edges) {
      const s = end(lookup.get(e.source), "source", e.sourceHandle), t = end(lookup.get(e.target), "target", e.targetHandle);
      if (!s || !t) continue;
      const [d] = getBezierPath({ sourceX: s[0], sourceY: s[1], sourcePosition: s[2], targetX: t[0], targetY: t[1], targetPosition: t[2] });
      const key = `${e.selected ? SELECTED : (e.style?.stroke ?? "#b1b1b7")}|${e.style?.strokeDasharray ?? ""}`;
      const list = byStyle.get(key);
      if (list) list.push(d); else byStyle.set(key, [d]);
    }
    const wires = [...byStyle].map(([key, ds]) => { const [stroke, dash] = key.split("|"); return { stroke, dash, d: ds.join(" ") }; });
    const byColour = new Map<string, string[]>();
    for (const node of lookup.values()) {
      if (node.type !== "mf" || !node.internals.handleBounds) continue;
      const data = node.data as NodeData, p = node.internals.positionAbsolute;
      for (const [kind, pins] of [["target", data.inputs], ["source", data.outputs]] as const) {
        for (const h of node.internals.handleBounds[kind] ?? []) {
          const pin = pins.find((q) => q.name === h.id);
          if (!pin) continue;
          const x = p.x + h.x + h.width / 2 - PIN / 2 + 1, y = p.y + h.y + h.height / 2 - PIN / 2 + 1;
          const colour = typeColor(pin.type), list = byColour.get(colour), d = `M${x} ${y}h${PIN - 2}v${PIN - 2}h${2 - PIN}z`;
          if (list) list.push(d); else byColour.set(colour, [d]);
        }
      }
    }
    return { wires, pins: [...byColour].map(([fill, ds]) => ({ fill, d: ds.join("") })) };
  }, [store, nodes, edges]);
  return (
    <ViewportPortal>
      <svg className="mf-far-edges" data-testid="far-edges" width={1} height={1}>
        {paths.wires.map((p) => <path key={p.stroke + p.dash} d={p.d} stroke={p.stroke} strokeDasharray={p.dash || undefined} strokeWidth={2} fill="none" />)}
        <g className="mf-far-pins" stroke={PIN_BORDER} strokeWidth={2}>
          {paths.pins.map((p) => <path key={p.fill} d={p.d} fill={p.fill} />)}
        </g>
      </svg>
    </ViewportPortal>
  );
}

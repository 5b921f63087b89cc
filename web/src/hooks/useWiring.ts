// Wiring on the canvas: the pin ends React Flow reports, checked by the pure rules of connect.ts; refusals
// said in words; a wire dropped on empty canvas opens the node search filtered to what fits it.
import { useCallback, useMemo, useRef, useState } from "react";
import type { Connection, OnConnectStartParams, ReactFlowInstance } from "@xyflow/react";
import type { Catalog, NodeSpec } from "../api";
import { type Assignable, type GraphDoc, type Level, type SpecMap, getLevel, isAssignable } from "../doc";
import { type Endpoint, type PinEnd, checkConnection, connect } from "../connect";
import type { CanvasNode, Connecting } from "../NodeView";
import type { DocHistory } from "./useHistory";
import type { FlowEdge } from "./useFlowProjection";

export interface Quick { x: number; y: number; fx: number; fy: number; wire: Connecting | null }

export function useWiring(a: {
  hist: DocHistory; docRef: React.MutableRefObject<GraphDoc>; levelPath: string[]; assignable: Assignable; specs: SpecMap;
  catalog: Catalog | null; nodesRef: React.MutableRefObject<CanvasNode[]>; endpointOf: (id: string) => Endpoint | undefined;
  wrapper: React.RefObject<HTMLDivElement>; rf: ReactFlowInstance<CanvasNode, FlowEdge>; setStatus: (s: string) => void;
  addNode: (type: string, x: number, y: number, then?: (l: Level, id: string) => Level) => string | null;
}) {
  const { hist, docRef, levelPath, assignable, specs, catalog, nodesRef, endpointOf, wrapper, rf, setStatus } = a;
  const [quick, setQuick] = useState<Quick | null>(null);
  const [connecting, setConnectingState] = useState<Connecting | null>(null);
  // React Flow keeps the onConnectEnd of the moment a drag starts: the wire in flight is read from a ref
  const connectingRef = useRef<Connecting | null>(null);
  const setConnecting = useCallback((c: Connecting | null) => { connectingRef.current = c; setConnectingState(c); }, []);
  const pinEnd = useCallback((id: string | null | undefined, handle: string | null | undefined, dir: "in" | "out"): PinEnd | null => {
    if (!id || !handle) return null;
    const end = endpointOf(id);
    const n = nodesRef.current.find((x) => x.id === id);
    if (!end || !n || n.type !== "mf") return null;
    const pin = (dir === "in" ? n.data.inputs : n.data.outputs).find((p) => p.name === handle);
    return { end, pin: handle, isNew: !!pin?.isNew, type: pin?.type ?? null };
  }, [endpointOf]);
  const verdict = useCallback((c: Connection | FlowEdge) => {
    const src = pinEnd(c.source, c.sourceHandle, "out"), dst = pinEnd(c.target, c.targetHandle, "in");
    const l = getLevel(docRef.current, levelPath);
    if (!src || !dst || !l) return { ok: false as const, message: "no such pin", src, dst };
    return { ...checkConnection(l, src, dst, assignable), src, dst };
  }, [pinEnd, docRef, levelPath, assignable]);
  const isValidConnection = useCallback((c: Connection | FlowEdge) => verdict(c).ok, [verdict]);
  const onConnect = useCallback((c: Connection) => {
    const v = verdict(c);
    if (!v.ok) { setStatus(`that connection is refused: ${"message" in v ? v.message : ""}`); return; }
    hist.editLevel(levelPath, (l) => connect(l, v.src!, v.dst!));
    setStatus("");
  }, [verdict, hist, levelPath]);
  const onConnectStart = useCallback((_: unknown, p: OnConnectStartParams) => {
    const dir = p.handleType === "source" ? "out" : "in";
    const e = pinEnd(p.nodeId, p.handleId, dir);
    if (e?.type && p.nodeId && p.handleId) setConnecting({ dir, type: e.type, node: p.nodeId, pin: p.handleId });
  }, [pinEnd, setConnecting]);
  const onConnectEnd = useCallback((ev: MouseEvent | TouchEvent, state?: { isValid?: boolean | null; toHandle?: { nodeId: string; id?: string | null; type: string } | null }) => {
    const c = connectingRef.current;
    setConnecting(null);
    if (!c) return;
    const target = ev.target as Element | null;
    const handle = target?.closest?.(".react-flow__handle");
    // dropped on a pin that refused it: say why (from React Flow's state, or the pin under the pointer)
    const el = handle as HTMLElement | null | undefined;
    const th = state?.toHandle ?? (el?.dataset.nodeid ? { nodeId: el.dataset.nodeid, id: el.dataset.handleid ?? null, type: el.classList.contains("source") ? "source" : "target" } : null);
    if (th && !state?.isValid && th.type === (c.dir === "out" ? "target" : "source")) {
      const conn = c.dir === "out"
        ? { source: c.node, sourceHandle: c.pin, target: th.nodeId, targetHandle: th.id ?? null }
        : { source: th.nodeId, sourceHandle: th.id ?? null, target: c.node, targetHandle: c.pin };
      const v = verdict(conn as Connection);
      if (!v.ok && "message" in v) setStatus(`that connection is refused: ${v.message}`);
      return;
    }
    if (handle) return;
    // a wire dropped on empty canvas: search for a node that fits it
    const pt = "changedTouches" in ev ? ev.changedTouches[0] : ev;
    const under = document.elementFromPoint(pt.clientX, pt.clientY);
    if (!under || !wrapper.current?.contains(under) || under.closest(".react-flow__node, .react-flow__controls, .react-flow__minimap")) return;
    if (endpointOf(c.node)?.kind !== "node") return;
    const box = wrapper.current!.getBoundingClientRect();
    const fp = rf.screenToFlowPosition({ x: pt.clientX, y: pt.clientY });
    setQuick({ x: pt.clientX - box.left, y: pt.clientY - box.top, fx: fp.x, fy: fp.y, wire: c });
  }, [setConnecting, verdict, endpointOf, rf]);

  /** The input (or output) of ``spec`` that a wire ``w`` fits, if any. */
  const fitting = useCallback((spec: NodeSpec, w: Connecting) => (w.dir === "out"
    ? spec.inputs.find((p) => isAssignable(assignable, w.type, p.type))
    : spec.outputs.find((p) => isAssignable(assignable, p.type, w.type))), [assignable]);
  const quickSpecs = useMemo(() => {
    const all = catalog?.nodes ?? [];
    const w = quick?.wire;
    return w ? all.filter((s) => (w.dir === "out" ? s.kind !== "source" : s.kind !== "sink") && fitting(s, w)) : all;
  }, [catalog, quick, fitting]);
  const pickQuick = useCallback((type: string) => {
    if (!quick) return;
    const w = quick.wire, spec = specs.get(type);
    setQuick(null);
    if (!spec) return;
    const pin = w ? fitting(spec, w) : undefined;
    a.addNode(type, quick.fx, quick.fy - (w ? 20 : 0), w && pin ? (l: Level, id: string) => {
      const me: PinEnd = { end: { kind: "node", id }, pin: pin.name, isNew: false, type: pin.type };
      const other: PinEnd = { end: { kind: "node", id: w.node }, pin: w.pin, isNew: false, type: w.type };
      const [src, dst] = w.dir === "out" ? [other, me] : [me, other];
      return checkConnection(l, src, dst, assignable).ok ? connect(l, src, dst) : l;
    } : undefined);
  }, [quick, specs, fitting, a, assignable]);


  return { quick, setQuick, connecting, isValidConnection, onConnect, onConnectStart, onConnectEnd, quickSpecs, pickQuick };
}

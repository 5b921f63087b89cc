// A graph drawn read-only, as the editor draws it: the document laid out as on load (doc.layoutAll), the
// editor's projection (hooks/useFlowProjection) and node view (NodeView) in React Flow; groups open on a
// double-click (breadcrumb to go back). After a run, each node's job counts are replayed into the
// editor's run store, so the badges say what the workbench's say.
import { useEffect, useMemo, useRef, useState } from "react";
import { ReactFlow, ReactFlowProvider, Controls, applyNodeChanges, useReactFlow, type NodeChange } from "@xyflow/react";
import "@xyflow/react/dist/style.css";
import type { NodeSpec, Problem, RunEvent } from "../api";
import { type GraphDoc, type SpecMap, layoutAll } from "../doc";
import { LodSteps, NodeView, NoteView, EditorContext, type CanvasNode, type EditorCtx } from "../NodeView";
import { type FlowEdge, useFlowProjection } from "../hooks/useFlowProjection";
import { Breadcrumb } from "../components/Breadcrumb";
import { Grid } from "../components/Grid";
import { runStore } from "../runStore";

const ENDINGS = ["finished", "cached", "failed", "skipped", "cancelled"] as const;

/** The `graph` trait (mocapflow.display.widget.graph_payload). */
export interface GraphPayload {
  doc: GraphDoc;
  specs: NodeSpec[];
  problems: Problem[];
  leaves: string[];
  run: null | {
    run_id: string; status: string; items: number;
    states: Record<string, { per_item: boolean; counts: Record<string, number>; once: string | null; error: string | null }>;
  };
}

const nodeTypes = { mf: NodeView, note: NoteView };

/** The run's per-node counts as the job-ending events the run store counts (one per item's job, numbered
 * per node: which item ended how is not kept; then the once-only job), the item total, then the run's end. */
function replay(run: NonNullable<GraphPayload["run"]>, leaves: string[]) {
  const ev = (kind: string, node: string | null, item: number | null, data: RunEvent["data"] = null): RunEvent =>
    ({ kind, run_id: run.run_id, node, item, time: 0, data });
  runStore.reset();
  runStore.plan(leaves);
  runStore.apply(ev("run-started", null, null));
  for (const [node, s] of Object.entries(run.states)) {
    let item = 0, told = false;
    const data = (kind: string) => { if (kind !== "failed" || told) return null; told = true; return { error: s.error ?? "failed" }; };
    for (const kind of ENDINGS) {
      const n = s.counts[kind] ?? 0;
      for (let k = 0; k < n; k++) runStore.apply(ev(kind, node, item++, data(kind)));
    }
    if (s.once) runStore.apply(ev(s.once, node, null, data(s.once)));
  }
  runStore.apply(ev("items", null, null, { total: run.items, final: true } as RunEvent["data"]));
  runStore.settle(run.status, 0);
}

function Canvas({ payload, height }: { payload: GraphPayload; height: number }) {
  const specs: SpecMap = useMemo(() => new Map(payload.specs.map((s) => [s.id, s])), [payload]);
  const doc = useMemo(() => layoutAll(payload.doc, specs), [payload, specs]);
  useMemo(() => { if (payload.run) replay(payload.run, payload.leaves); else runStore.reset(); }, [payload]);
  const [levelPath, setLevelPath] = useState<string[]>([]);
  const [error, setError] = useState<{ path: string; text: string } | null>(null);
  const selected = useRef(new Set<string>());
  const { rfNodes, setRfNodes, rfEdges, prefix } = useFlowProjection(doc, levelPath, specs, payload.problems, selected);
  const rf = useReactFlow<CanvasNode, FlowEdge>();
  const [fitted, setFitted] = useState(""); // the level last fitted into view (data-fitted, for tests)
  useEffect(() => {
    let live = true;
    const level = levelPath.join("/");
    const t = setTimeout(() => { rf.fitView({ padding: 0.15, maxZoom: 1.2 }).then(() => { if (live) setFitted(level || "/"); }); }, 60);
    return () => { live = false; clearTimeout(t); };
  }, [rf, levelPath, doc]);
  const ctx: EditorCtx = useMemo(() => ({
    connecting: null, assignable: {}, prefix, connected: new Set<string>(),
    onPinClick: () => {}, onNoteText: () => {}, onNoteResize: () => {},
    onShowError: (path: string) => setError({ path, text: runStore.get(path)?.error ?? "failed" }),
    onOpenGroup: (id: string) => setLevelPath((p) => [...p, id]),
  }), [prefix]);
  const run = payload.run;
  return (
    <div className="mfw-graph" data-testid="mfw-graph" data-fitted={fitted} style={{ height }}>
      <div className="mfw-head">
        <Breadcrumb doc={doc} levelPath={levelPath} onGo={setLevelPath} />
        <span className="muted">{Object.keys(payload.doc.nodes).length} nodes · {payload.doc.edges.length} edges</span>
        {run && <span className={`run-status st-${run.status}`} data-testid="mfw-run-status">run {run.status}{run.items ? ` · ${run.items} items` : ""}</span>}
        {payload.problems.length > 0 && <span className="field-error">{payload.problems.length} problem{payload.problems.length > 1 ? "s" : ""}</span>}
      </div>
      <div className="canvas">
        <EditorContext.Provider value={ctx}>
          <LodSteps>
            <ReactFlow<CanvasNode, FlowEdge>
              nodes={rfNodes} edges={rfEdges} nodeTypes={nodeTypes}
              onNodesChange={(ch: NodeChange<CanvasNode>[]) => setRfNodes((ns) => applyNodeChanges(ch.filter((c) => c.type === "dimensions"), ns))}
              nodesDraggable={false} nodesConnectable={false} elementsSelectable={false} edgesFocusable={false}
              zoomOnScroll={false} preventScrolling={false} zoomOnDoubleClick={false} deleteKeyCode={null}
              // a handler keeps the nodes under the pointer (badges click, groups open), though nothing is editable
              onNodeClick={() => {}}
              minZoom={0.05} maxZoom={3} proOptions={{ hideAttribution: true }} colorMode="dark">
              <Grid />
              <Controls showInteractive={false} />
            </ReactFlow>
          </LodSteps>
        </EditorContext.Provider>
      </div>
      {error && (
        <pre className="mfw-error field-error" data-testid="mfw-error" onClick={() => setError(null)} title="click to close">
          {error.path} failed: {error.text}
        </pre>
      )}
    </div>
  );
}

export function GraphView({ payload, height }: { payload: GraphPayload; height: number }) {
  if (!payload?.doc) return <div className="muted">no graph</div>;
  return <ReactFlowProvider><Canvas payload={payload} height={height} /></ReactFlowProvider>;
}

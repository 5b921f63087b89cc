import { createContext, memo, useContext, useEffect, useMemo, useState, type ReactNode } from "react";
import { Handle, NodeResizer, Position, useStore, type NodeProps, type Node } from "@xyflow/react";
import type { NodeEntry, Pin, Assignable } from "./doc";
import { isAssignable } from "./doc";
import { shortType, typeColor } from "./colors";
import { badgeText, useNodeRunState } from "./runStore";
import { lodStep, lodTitle } from "./lod";
import "./lod.css";

export interface Connecting { dir: "out" | "in"; type: string; node: string; pin: string }

export interface EditorCtx {
  connecting: Connecting | null;
  assignable: Assignable;
  prefix: string; // "" at the root, "group1/" inside group1
  connected: Set<string>; // "node.pin" of connected inputs at this level
  onPinClick: (node: string, pin: string, dir: "in" | "out", ev: React.MouseEvent) => void;
  onShowError: (path: string) => void;
  onOpenGroup: (id: string) => void;
  onNoteText: (index: number, text: string) => void;
  onNoteResize: (index: number, x: number, y: number, w: number, h: number) => void;
}
export const EditorContext = createContext<EditorCtx>(null as unknown as EditorCtx);

export interface NodeData extends Record<string, unknown> {
  entry: NodeEntry;
  title: string;
  typeId: string;
  kind: string;
  inputs: Pin[];
  outputs: Pin[];
  summary: string;
  problems: string[];
  boundary?: "inputs" | "outputs";
}
export type FlowNode = Node<NodeData, "mf">;
/** A comment on the canvas: the document's annotation ``index``. */
export interface NoteData extends Record<string, unknown> { index: number; text: string; color: string; frame: boolean }
export type NoteNode = Node<NoteData, "note">;
export type CanvasNode = FlowNode | NoteNode;

/** How pin ``pin`` takes the wire being drawn: it fits, it fits and replaces the wire into an input already fed, or not. */
function compat(ctx: EditorCtx, nodeId: string, pin: Pin, dir: "in" | "out"): "" | " compatible" | " compatible replaces" | " incompatible" {
  const c = ctx.connecting;
  if (!c) return "";
  if (c.dir === dir) return c.node === nodeId && c.pin === pin.name ? "" : " incompatible";
  if (c.node === nodeId) return " incompatible";
  const ok = dir === "in" ? isAssignable(ctx.assignable, c.type, pin.type) : isAssignable(ctx.assignable, pin.type, c.type);
  const fed = ctx.connected.has(dir === "in" ? `${nodeId}.${pin.name}` : `${c.node}.${c.pin}`);
  return ok ? (fed ? " compatible replaces" : " compatible") : " incompatible";
}


/** ``text`` cut to ``n`` characters with an ellipsis: a node clips nothing (see styles.css), so long words are cut here. */
export function shorten(text: string, n: number): string { return text.length > n ? text.slice(0, n - 1) + "…" : text; }

const LodStepContext = createContext(0);
const FarContext = createContext(false);

/**
 * The canvas's zoom step (lod.ts lodStep) for the nodes in ``children``, read from React Flow's store by one selector
 * (a selector per node would run a thousand times on each frame of a pan); nodes re-render as it changes only.
 */
export function LodSteps({ children }: { children: ReactNode }) {
  const step = useStore((s) => lodStep(s.transform[2]));
  return <FarContext.Provider value={step > 0}><LodStepContext.Provider value={step}>{children}</LodStepContext.Provider></FarContext.Provider>;
}

/** A simplified node's title over its ``width`` x ``height`` box (flow px), laid out anew at each zoom step only. */
const LodTitleView = memo(function LodTitleView({ id, title, width, height }: { id: string; title: string; width: number; height: number }) {
  const step = useContext(LodStepContext);
  const lod = useMemo(() => (step > 0 ? lodTitle(title, width, height, step) : null), [step, title, width, height]);
  return (
    <div className="mf-lod-title" data-testid={`lod-title-${id}`} title={title} style={lod ? { fontSize: lod.font } : undefined}>
      {lod?.lines.map((l, i) => <div key={i}>{l}</div>)}
    </div>
  );
});

function NodeViewImpl({ id, data, selected, width, height }: NodeProps<FlowNode>) {
  const ctx = useContext(EditorContext);
  const run = useNodeRunState(ctx.prefix + id);
  const far = useContext(FarContext); // level of detail (lod.ts): simplified below LOD_ZOOM
  const isGroup = !!data.entry.group;
  const boundary = data.boundary;
  const rows = Math.max(data.inputs.length, data.outputs.length);
  return (
    <div
      className={`mf-node kind-${data.kind}${far ? " lod" : ""}${isGroup ? " is-group" : ""}${boundary ? " boundary" : ""}${selected ? " selected" : ""}${run ? " st-" + run.state : ""}${data.problems.length ? " has-problems" : ""}${data.entry.ui?.bypass === true ? " bypassed" : ""}${data.entry.ui?.mute === true ? " muted" : ""}`}
      data-testid={`node-${id}`}
      data-type={data.typeId}
      onDoubleClick={isGroup ? (e) => { e.stopPropagation(); ctx.onOpenGroup(id); } : undefined}
    >
      {far && !!width && !!height && <LodTitleView id={id} title={data.title} width={width} height={height} />}
      <div className="mf-node-title">
        <span className="mf-node-name" data-testid={`node-title-${id}`} title={data.title.length > 28 ? data.title : undefined}>{shorten(data.title, 28)}</span>
        {data.entry.ui?.mute === true && <span className="mf-badge st-muted" data-testid={`muted-${id}`} title="muted: it and what needs it do not run (Ctrl+M)">muted</span>}
        {data.entry.ui?.bypass === true && <span className="mf-badge st-bypassed" data-testid={`bypassed-${id}`} title="bypassed: its input passes through (Ctrl+B)">bypassed</span>}
        {run && (
          <span
            className={`mf-badge st-${run.state}`}
            data-testid={`state-${id}`}
            data-state={run.state}
            data-done={run.done}
            data-cancelled={run.cancelled}
            data-total={run.total ?? ""}
            title={run.error ? "click for the error" : run.state}
            onClick={run.state === "failed" ? (e) => { e.stopPropagation(); ctx.onShowError(ctx.prefix + id); } : undefined}
          >
            {badgeText(run)}
          </span>
        )}
        {run && run.warnings > 0 && (
          <span className="mf-badge st-warning" data-testid={`warnings-${id}`} data-count={run.warnings}
            title={[...run.warningTexts, ...(run.warnings > run.warningTexts.length ? [`… ${run.warnings - run.warningTexts.length} more in the log`] : [])].join("\n")}>
            ⚠ {run.warnings}
          </span>
        )}
      </div>
      {run?.state === "running" && run.progress !== null && (
        <div className="mf-progress"><div style={{ width: `${Math.round(run.progress * 100)}%` }} /></div>
      )}
      <div className="mf-pins" style={{ height: rows * 20 + 4 }}>
        {data.inputs.map((p, i) => (
          <div key={"i" + p.name} className="mf-pin in" style={{ top: i * 20 + 2 }} title={shortType(p.type)}>
            <Handle
              type="target"
              position={Position.Left}
              id={p.name}
              isConnectable
              className={"mf-handle" + compat(ctx, id, p, "in")}
              style={{ background: typeColor(p.type), top: 10 }}
              data-testid={`handle-${id}-in-${p.name}`}
              data-pintype={p.type}
              onClick={(e) => ctx.onPinClick(id, p.name, "in", e)}
            />
            <span className={p.optional ? "opt" : ""}>{p.isNew ? "+ expose" : p.name}</span>
          </div>
        ))}
        {data.outputs.map((p, i) => (
          <div key={"o" + p.name} className="mf-pin out" style={{ top: i * 20 + 2 }} title={shortType(p.type)}>
            <span>{p.isNew ? "expose +" : p.name}</span>
            <Handle
              type="source"
              position={Position.Right}
              id={p.name}
              isConnectable
              className={"mf-handle" + compat(ctx, id, p, "out")}
              style={{ background: typeColor(p.type), top: 10 }}
              data-testid={`handle-${id}-out-${p.name}`}
              data-pintype={p.type}
              onClick={(e) => ctx.onPinClick(id, p.name, "out", e)}
            />
          </div>
        ))}
      </div>
      {data.summary && <div className="mf-node-summary" data-testid={`summary-${id}`} title={data.summary}>{shorten(data.summary, 36)}</div>}
      {data.problems.length > 0 && <div className="mf-node-problems" title={data.problems.join("\n")}>⚠ {shorten(data.problems[0], 34)}</div>}
    </div>
  );
}

export const NodeView = memo(NodeViewImpl);

function NoteViewImpl({ data, selected }: NodeProps<NoteNode>) {
  const ctx = useContext(EditorContext);
  const [editing, setEditing] = useState(!data.text);
  const [text, setText] = useState(data.text);
  useEffect(() => setText(data.text), [data.text]);
  const tint = data.color || (data.frame ? "#4f9dff" : "");
  return (
    <div className={"mf-note" + (data.frame ? " frame" : "") + (selected ? " selected" : "")} data-testid={`note-${data.index}`}
      style={tint ? { borderColor: tint, ...(data.frame ? { background: `${tint}1f` } : {}) } : undefined}
      onDoubleClick={(e) => { e.stopPropagation(); setEditing(true); }}>
      {data.frame && <NodeResizer isVisible={!!selected} minWidth={160} minHeight={80} lineStyle={{ borderColor: tint }}
        onResizeEnd={(_, p) => ctx.onNoteResize(data.index, p.x, p.y, p.width, p.height)} />}
      {editing ? (
        <textarea className="nodrag" data-testid={`note-text-${data.index}`} autoFocus value={text} placeholder="a comment…"
          onChange={(e) => setText(e.target.value)}
          onBlur={() => { setEditing(false); if (text !== data.text) ctx.onNoteText(data.index, text); }}
          onKeyDown={(e) => { e.stopPropagation(); if (e.key === "Escape" || (e.key === "Enter" && (e.ctrlKey || e.metaKey))) (e.target as HTMLTextAreaElement).blur(); }} />
      ) : (
        <div className="mf-note-text">{data.text || <span className="muted">double-click to write</span>}</div>
      )}
    </div>
  );
}

export const NoteView = memo(NoteViewImpl);

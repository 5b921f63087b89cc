// The notebook widget of mocapflow.show (src/mocapflow/display/widget.py): an anywidget front-end module
// (`export default { render }`) that draws with the workbench's own code. A motion, marker set or
// recording opens the editor's 3D player and time plot (views/Player3D, views/TimePlot) side by side on
// one time cursor (runStore's timeCursor, linked to the model's `time` both ways); a graph is drawn
// read-only by the editor's React Flow projection and node view (hooks/useFlowProjection, NodeView),
// with the per-node states of a run replayed into the editor's runStore. The payloads are the server's
// previews (preview.ts), built by Python without a server and asked for by the `_payload` command (not
// synced traits: a saved notebook keeps only the small traits and the output's still image; asked again
// when `_revision` changes). The kernel sends this module to src/mocapflow/display/loader.js, which
// imports it once per widget (from a blob URL), so each widget has its own time cursor and run store.
import { createRoot } from "react-dom/client";
import { useEffect, useMemo, useRef, useState } from "react";
import "../styles.css";
import "./widget.css";
import { timeCursor } from "../runStore";
import type { Preview, ViewSource } from "../preview";
import { Player3D } from "../views/Player3D";
import { TimePlot } from "../views/TimePlot";
import { ViewBoundary } from "../views/misc";
import { GraphView, type GraphPayload } from "./GraphView";

/** The part of anywidget's model this module uses. */
export interface Model {
  get(name: string): any; // eslint-disable-line @typescript-eslint/no-explicit-any
  set(name: string, value: unknown): void;
  save_changes(): void;
  on(event: string, cb: () => void): void;
  off(event: string, cb: () => void): void;
}

/** anywidget's command call (`experimental.invoke`): resolves to the command's response and buffers. */
export type Invoke = (name: string, msg: unknown, options?: { signal?: AbortSignal }) => Promise<[any, DataView[]]>; // eslint-disable-line @typescript-eslint/no-explicit-any

/** What the `_payload` command answers: the timed views' previews or the graph's payload. */
interface Payload { previews: Preview[]; graph: GraphPayload }

/** The payload of the model, asked for again when Python changes it (its `_revision`); null until it came. */
function usePayload(model: Model, invoke: Invoke, signal: AbortSignal): Payload | null {
  const revision = useTrait<number>(model, "_revision");
  const [payload, setPayload] = useState<Payload | null>(null);
  useEffect(() => {
    let current = true;
    invoke("_payload", {}, { signal }).then(([got]) => { if (current) setPayload(got as Payload); }, () => {});
    return () => { current = false; };
  }, [model, invoke, signal, revision]);
  return payload;
}

/** A model trait as React state. */
function useTrait<T>(model: Model, name: string): T {
  const [v, setV] = useState<T>(() => model.get(name));
  useEffect(() => {
    const cb = () => setV(model.get(name));
    model.on(`change:${name}`, cb);
    return () => model.off(`change:${name}`, cb);
  }, [model, name]);
  return v;
}

const FROM_PYTHON = "python";
const SEND_MS = 100;

/** The time cursor and the model's `time`: a move in the views is sent (at most every SEND_MS, the last
 * one always; the value last sent is the `data-sent-time` of ``el``), a value set from Python moves the views. */
function useTimeLink(model: Model, el: React.RefObject<HTMLElement>) {
  useEffect(() => {
    let timer: ReturnType<typeof setTimeout> | null = null;
    let pending: number | null = null;
    let sent: number | null = null;
    let sending = false;
    const send = () => {
      timer = null;
      if (pending === null) return;
      sent = pending;
      pending = null;
      sending = true;
      try { model.set("time", sent); model.save_changes(); } finally { sending = false; }
      if (el.current) el.current.dataset.sentTime = String(sent);
    };
    const unsub = timeCursor.subscribe((t, src) => {
      if (src === FROM_PYTHON) return;
      pending = t;
      if (timer === null) timer = setTimeout(send, SEND_MS);
    });
    const onTime = () => {
      const t = Number(model.get("time"));
      if (sending || !Number.isFinite(t) || t === sent || t === timeCursor.get()) return;
      timeCursor.set(t, FROM_PYTHON);
    };
    model.on("change:time", onTime);
    return () => { unsub(); model.off("change:time", onTime); if (timer !== null) clearTimeout(timer); };
  }, [model, el]);
}

function TimedView({ model, previews }: { model: Model; previews: Preview[] }) {
  const labels = useTrait<string[]>(model, "labels");
  const views = useTrait<string[]>(model, "views");
  const height = useTrait<number>(model, "height");
  const root = useRef<HTMLDivElement>(null);
  useTimeLink(model, root);
  const sources = useMemo<ViewSource[]>(() => labels.map((label, i) => ({ output: `widget.${i}`, label, item: 0 })), [labels]);
  const both = views.includes("player") && views.includes("plot");
  return (
    <div className="mfw-timed" data-testid="mfw-timed" ref={root} style={{ height }}>
      {views.includes("player") && (
        <div className="mfw-pane" data-testid="mfw-player" style={{ flexBasis: both ? "50%" : "100%" }}>
          <ViewBoundary><Player3D viewId="player" previews={previews} sources={sources} /></ViewBoundary>
        </div>
      )}
      {views.includes("plot") && (
        <div className="mfw-pane" data-testid="mfw-plot" style={{ flexBasis: both ? "50%" : "100%" }}>
          <ViewBoundary><TimePlot viewId="plot" previews={previews} sources={sources} /></ViewBoundary>
        </div>
      )}
    </div>
  );
}

function GraphWidget({ model, payload }: { model: Model; payload: GraphPayload }) {
  const height = useTrait<number>(model, "height");
  return <ViewBoundary><GraphView payload={payload} height={height} /></ViewBoundary>;
}

function WidgetApp({ model, invoke, signal }: { model: Model; invoke: Invoke; signal: AbortSignal }) {
  const view = useTrait<string>(model, "view");
  const payload = usePayload(model, invoke, signal);
  if (payload === null) return <div className="mfw-wait">mocapflow: loading the data from the kernel…</div>;
  return view === "graph" ? <GraphWidget model={model} payload={payload.graph} />
    : <TimedView model={model} previews={payload.previews} />;
}

function render({ model, el, experimental, signal }: { model: Model; el: HTMLElement; experimental: { invoke: Invoke }; signal: AbortSignal }) {
  el.classList.add("mocapflow-widget");
  // typing in a view's inputs (the plot's search) is not a notebook shortcut
  const keys = (e: KeyboardEvent) => { if ((e.target as HTMLElement)?.closest?.("input, select, textarea")) e.stopPropagation(); };
  el.addEventListener("keydown", keys);
  const t = Number(model.get("time"));
  if (Number.isFinite(t)) timeCursor.set(t, FROM_PYTHON);
  const root = createRoot(el);
  root.render(<WidgetApp model={model} invoke={experimental.invoke} signal={signal} />);
  return () => { el.removeEventListener("keydown", keys); root.unmount(); };
}

export default { render };

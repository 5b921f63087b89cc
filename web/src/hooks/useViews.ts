// The views in the bottom panel: what is open, which one is active, and opening one from a pin or a sink.
import { useCallback, useState } from "react";
import { type GraphDoc, type SpecMap, getLevel, pinsOf } from "../doc";
import type { ViewSource } from "../preview";
import type { OutputSummary } from "../api";

export type ViewKind = "plot" | "player" | "events" | "table" | "text" | "image" | "auto" | `plugin:${string}`;
export interface ViewSpec { id: string; kind: ViewKind; sources: ViewSource[] }

const MAX_VIEWS = 4;
const newViewId = () => `v${Date.now().toString(36)}${Math.random().toString(36).slice(2, 5)}`;

/** The output address of pin ``pin`` of ``node`` at level ``path`` ("group/inner.pin" for a group's output). */
export function outputAddress(doc: GraphDoc, path: string[], node: string, pin: string): string {
  let p = path.slice(), n = node, q = pin;
  for (let guard = 0; guard < 50; guard++) {
    const e = getLevel(doc, p)?.nodes[n];
    const src = e?.group?.outputs[q];
    if (!src) break;
    p = [...p, n]; n = src.node; q = src.pin;
  }
  return `${p.length ? p.join("/") + "/" : ""}${n}.${q}`;
}

const FIGURE = /\.(png|svg|jpe?g)['"]/i;

export function useViews(docRef: React.MutableRefObject<GraphDoc>, levelPath: string[], specs: SpecMap, hasRun: boolean, setStatus: (s: string) => void,
  results: Record<string, OutputSummary>) {
  const [views, setViews] = useState<ViewSpec[]>([]);
  const [activeView, setActiveView] = useState<string | null>(null);

  const open = useCallback((sources: ViewSource[], overlay: boolean, kind: ViewKind = "auto") => {
    if (!hasRun) { setStatus("run the graph first, then click an output to view it"); return; }
    if (overlay && activeView && views.some((v) => v.id === activeView)) {
      setViews((vs) => vs.map((v) => (v.id === activeView ? { ...v, sources: [...v.sources, ...sources.filter((s) => !v.sources.some((x) => x.output === s.output))] } : v)));
      return;
    }
    const id = newViewId();
    setViews((vs) => [...vs.slice(1 - MAX_VIEWS), { id, kind, sources }]);
    setActiveView(id);
  }, [hasRun, activeView, views, setStatus]);

  /** The view source of output ``pin`` of ``node`` at the level on screen. */
  const sourceOf = useCallback((node: string, pin: string): ViewSource => {
    const doc = docRef.current;
    const l = getLevel(doc, levelPath);
    const e = l?.nodes[node];
    const type = e && l ? pinsOf(e, specs, node, l).outputs.find((p) => p.name === pin)?.type : undefined;
    return { output: outputAddress(doc, levelPath, node, pin), label: `${e?.label || node}.${pin}`, item: 0, type };
  }, [docRef, levelPath, specs]);

  /** Open what feeds input ``pin`` of ``node``. */
  const sourceFeeding = useCallback((node: string, pin: string): ViewSource | null => {
    const e = getLevel(docRef.current, levelPath)?.edges.find((x) => x.to.node === node && x.to.pin === pin);
    return e ? sourceOf(e.from.node, e.from.pin) : null;
  }, [docRef, levelPath, sourceOf]);

  /** A sink: its own output if it has a viewable one, else what feeds it. */
  const viewSink = useCallback((id: string) => {
    const l = getLevel(docRef.current, levelPath);
    const e = l?.nodes[id];
    const spec = e?.type ? specs.get(e.type) : undefined;
    if (!l || !e || !spec) return;
    // its own result if it is a value to look at, or the figure files it wrote; else what it was fed
    const direct = spec.outputs.filter((o) => (o.type !== "list" && o.type !== "Any")
      || FIGURE.test(results[outputAddress(docRef.current, levelPath, id, o.name)]?.summary ?? ""));
    if (direct.length) { open([sourceOf(id, direct[0].name)], false); return; }
    const srcs = spec.inputs.map((inp) => sourceFeeding(id, inp.name)).filter((s): s is ViewSource => s !== null);
    if (srcs.length) open(srcs, false);
  }, [docRef, levelPath, specs, open, sourceOf, sourceFeeding, results]);

  /** Close view ``id``; the last one left becomes the active one (what "+plot" adds to). */
  const close = useCallback((id: string) => {
    const left = views.filter((x) => x.id !== id);
    setViews(left);
    if (activeView === id || !left.some((v) => v.id === activeView)) setActiveView(left.length ? left[left.length - 1].id : null);
  }, [views, activeView]);
  const closeAll = useCallback(() => { setViews([]); setActiveView(null); }, []);
  const setKind = useCallback((id: string, kind: ViewKind) => setViews((vs) => vs.map((x) => (x.id === id ? { ...x, kind } : x))), []);
  const openAs = useCallback((from: ViewSpec, kind: ViewKind) => {
    const id = newViewId();
    setViews((vs) => [...vs.slice(1 - MAX_VIEWS), { id, kind, sources: from.sources }]);
    setActiveView(id);
  }, []);
  const setItem = useCallback((id: string, item: number) => setViews((vs) => vs.map((x) => (x.id === id ? { ...x, sources: x.sources.map((s) => ({ ...s, item })) } : x))), []);

  return { views, activeView, setActiveView, open, sourceOf, sourceFeeding, viewSink, close, closeAll, setKind, openAs, setItem };
}

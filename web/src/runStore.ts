// Per-node run state, kept outside React so that one event re-renders only its node.
import { useSyncExternalStore } from "react";
import type { RunEvent } from "./api";

export type NodeStateName = "queued" | "running" | "cached" | "done" | "failed" | "skipped" | "cancelled";
export interface NodeRunState {
  state: NodeStateName;
  progress: number | null; // 0..1 while running
  error?: string;
  traceback?: string;
  items: number; // items seen
  ended: number; // items ended (finished, cached, failed, skipped, cancelled)
}

const END: Record<string, NodeStateName> = { finished: "done", cached: "cached", failed: "failed", skipped: "skipped", cancelled: "cancelled" };

class RunStore {
  private perItem = new Map<string, Map<string, string>>(); // node -> item -> kind
  private states = new Map<string, NodeRunState>();
  private progress = new Map<string, number>();
  private errors = new Map<string, { error: string; traceback: string }>();
  private listeners = new Set<() => void>();
  private version = 0;

  reset() {
    this.perItem.clear(); this.states.clear(); this.progress.clear(); this.errors.clear();
    this.bump();
  }

  private bump() { this.version++; for (const l of this.listeners) l(); }

  apply(e: RunEvent) {
    if (!e.node) return;
    const item = String(e.item ?? "-");
    let m = this.perItem.get(e.node);
    if (!m) this.perItem.set(e.node, (m = new Map()));
    if (e.kind === "progress") {
      const v = Number(e.data?.value ?? 0), mx = Number(e.data?.max ?? 0);
      if (mx > 0) this.progress.set(e.node, Math.max(0, Math.min(1, v / mx)));
    } else if (e.kind === "log") {
      return;
    } else {
      m.set(item, e.kind);
      if (e.kind === "failed") this.errors.set(e.node, { error: String(e.data?.error ?? "failed"), traceback: String(e.data?.traceback ?? "") });
    }
    this.recompute(e.node);
    this.bump();
  }

  private recompute(node: string) {
    const kinds = [...(this.perItem.get(node)?.values() ?? [])];
    let state: NodeStateName;
    if (kinds.includes("failed")) state = "failed";
    else if (kinds.includes("started")) state = "running";
    else if (kinds.includes("queued")) state = "queued";
    else if (kinds.includes("cancelled")) state = "cancelled";
    else if (kinds.length && kinds.every((k) => k === "cached")) state = "cached";
    else if (kinds.includes("finished") || kinds.includes("cached")) state = "done";
    else if (kinds.includes("skipped")) state = "skipped";
    else return;
    const err = this.errors.get(node);
    const ended = kinds.filter((k) => k in END).length;
    this.states.set(node, { state, progress: state === "running" ? this.progress.get(node) ?? null : null, items: kinds.length, ended, ...(err ? err : {}) });
  }

  /** Mark every node still queued or running as cancelled (the run ended without telling). */
  private planned: string[] = [];
  /** The leaf node paths of the graph being run (those never reached are marked when it ends). */
  plan(paths: string[]) { this.planned = paths; }

  settle(status: string) {
    if (status === "cancelled" || status === "failed") {
      for (const p of this.planned) if (!this.states.has(p)) this.states.set(p, { state: status === "failed" ? "skipped" : "cancelled", progress: null, items: 0, ended: 0 });
    }
    for (const [node, s] of this.states) {
      if (s.state === "queued" || s.state === "running") this.states.set(node, { ...s, state: status === "failed" ? "skipped" : "cancelled", progress: null });
    }
    this.bump();
  }

  /** The state of a node path; for a group path, the summary of its inner nodes. */
  get(path: string): NodeRunState | undefined {
    const s = this.states.get(path);
    if (s) return s;
    const inner = [...this.states.entries()].filter(([k]) => k.startsWith(path + "/")).map(([, v]) => v);
    if (!inner.length) return undefined;
    const order: NodeStateName[] = ["failed", "running", "queued", "cancelled", "skipped", "done", "cached"];
    const has = (n: NodeStateName) => inner.some((s) => s.state === n);
    let state: NodeStateName = order.find(has) ?? "done";
    if (state === "cached" && !inner.every((s) => s.state === "cached")) state = "done";
    if ((state === "skipped" || state === "cached") && has("done")) state = "done";
    return { state, progress: null, items: Math.max(...inner.map((s) => s.items)), ended: Math.min(...inner.map((s) => s.ended)) };
  }

  all(): Map<string, NodeRunState> { return this.states; }

  subscribe = (l: () => void) => { this.listeners.add(l); return () => { this.listeners.delete(l); }; };
  getVersion = () => this.version;
}

export const runStore = new RunStore();

const cache = new Map<string, { version: number; value: NodeRunState | undefined }>();
function snapshot(path: string): NodeRunState | undefined {
  const v = runStore.getVersion();
  const c = cache.get(path);
  if (c && c.version === v) return c.value;
  let value = runStore.get(path);
  if (c && value && c.value && value.state === c.value.state && value.progress === c.value.progress && value.items === c.value.items && value.ended === c.value.ended && value.error === c.value.error) value = c.value;
  cache.set(path, { version: v, value });
  return value;
}

export function useNodeRunState(path: string): NodeRunState | undefined {
  return useSyncExternalStore(runStore.subscribe, () => snapshot(path));
}

// The shared time cursor of all visualisers (seconds), as a tiny pub-sub.
type TimeListener = (t: number, source: string) => void;
const timeListeners = new Set<TimeListener>();
let currentTime = 0;
export const timeCursor = {
  get: () => currentTime,
  set(t: number, source: string) { currentTime = t; for (const l of timeListeners) l(t, source); },
  subscribe(l: TimeListener) { timeListeners.add(l); return () => { timeListeners.delete(l); }; },
};

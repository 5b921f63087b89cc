// Per-node run state, kept outside React so that one event re-renders only its node, and the run's
// overall progress. Counts are honest: an item total is only given once it is known (from the run's
// ``items`` event when the sources know their count, e.g. a sweep; else when the stream has ended; a
// once-only node has one job), cancelled jobs are counted apart from finished ones, and a node that
// finished some items before a cancel says so. The server's plan (which nodes fire per item, which
// once) makes every node's and the run's job totals known as soon as the item total is.
// It is fed either events one by one (``apply``: the notebook widget, tests) or the server's aggregated
// state (``applyState``: the workbench's batched WebSocket), whose per-node counts replace the ones
// the events gave; ``batch`` applies many changes and notifies once.
import { useSyncExternalStore } from "react";
import type { RunEvent, RunPlan, RunState } from "./api";

export type NodeStateName = "queued" | "running" | "cached" | "done" | "failed" | "skipped" | "cancelled";
export interface NodeRunState {
  state: NodeStateName;
  progress: number | null; // 0..1 of the running job, when it reports progress
  error?: string;
  traceback?: string;
  perItem: boolean; // the node fires once per item of a stream
  done: number; // jobs finished or taken from the cache (of the items, for a per-item node)
  cached: number;
  failed: number;
  skipped: number;
  cancelled: number;
  active: number; // queued or running now
  total: number | null; // jobs it will have in all (items, for a per-item node), when known
  warnings: number; // warnings its jobs raised
  warningTexts: string[]; // the first of them (at most MAX_TEXTS)
}

export interface RunProgress {
  status: string; // "", "running", then the final status
  started: number | null; // seconds (epoch) of run-started
  ended: number | null;
  items: number; // items admitted from the sources so far
  itemsTotal: number | null; // items the stream has in all, once known (announced by the sources, or at its end)
  itemsFinal: boolean; // the stream has ended: itemsTotal is its length
  itemsThrough: number; // items every per-item node has ended
  itemsFailed: number; // items a job of which failed (each fails once: the jobs after it are skipped)
  streamed: boolean;
  jobsEnded: number;
  jobsTotal: number | null; // known for a run without a stream, and once the item total is
  fraction: number | null; // 0..1 when the total is known
}

const END = new Set(["finished", "cached", "failed", "skipped", "cancelled"]);
const MAX_TEXTS = 20;
const ENDED = ["finished", "cached", "failed", "skipped", "cancelled"];
type Kind = string;
const ONCE = "-"; // the key of a node's once-only job (a once-only node, or a per-item sink's result)

class RunStore {
  private perItem = new Map<string, Map<string, Kind>>(); // node -> item (or ONCE) -> last kind
  private counts = new Map<string, Map<Kind, number>>(); // node -> kind -> items (not ONCE) whose last kind it is
  private streamed = new Set<string>(); // nodes with per-item jobs (seen, or from the plan)
  private ended = new Map<string, number>(); // node -> its jobs that ended (ONCE included)
  private states = new Map<string, NodeRunState>();
  private progress = new Map<string, number>();
  private errors = new Map<string, { error: string; traceback: string }>();
  private warnings = new Map<string, number>();
  private warningTexts = new Map<string, string[]>();
  private through: number | null = null; // the server's items through, when fed its state
  private listeners = new Set<() => void>();
  private version = 0;
  private holding = 0; // inside batch(): notify once at its end
  private held = false;
  private planned: string[] = [];
  private runPlan: RunPlan | null = null;
  private run: RunProgress = RunStore.idle();

  private static idle(): RunProgress {
    return { status: "", started: null, ended: null, items: 0, itemsTotal: null, itemsFinal: false, itemsThrough: 0, itemsFailed: 0, streamed: false,
      jobsEnded: 0, jobsTotal: null, fraction: null };
  }

  reset() {
    this.perItem.clear(); this.counts.clear(); this.streamed.clear(); this.ended.clear(); this.states.clear(); this.progress.clear(); this.errors.clear();
    this.warnings.clear(); this.warningTexts.clear(); this.through = null;
    this.runPlan = null;
    this.run = RunStore.idle();
    this.bump();
  }

  /** The leaf node paths of the graph being run (for the totals, and those never reached when it ends). */
  plan(paths: string[]) { this.planned = paths; this.run = { ...this.run, status: "running", started: Date.now() / 1000 }; this.overall(); this.bump(); }

  /** The server's plan of the run: which nodes fire per item and which once (all of them, upstream of targets too). */
  setPlan(p: RunPlan | null | undefined) {
    if (!p) return;
    this.runPlan = p;
    this.planned = [...p.per_item, ...p.once];
    for (const n of p.per_item) this.streamed.add(n);
    if (p.per_item.length) this.run = { ...this.run, streamed: true };
    for (const n of this.states.keys()) this.recompute(n);
    this.overall();
    this.bump();
  }

  private bump() {
    if (this.holding) { this.held = true; return; }
    this.version++; for (const l of this.listeners) l();
  }

  /** Run ``fn`` (many applies) and notify the views once. */
  batch(fn: () => void) {
    this.holding++;
    try { fn(); } finally {
      this.holding--;
      if (!this.holding && this.held) { this.held = false; this.bump(); }
    }
  }

  /** The server's aggregated state of the run (GET /api/runs/{id} ``state``, or a batch of the WebSocket):
   * its per-node counts replace those the events gave. */
  applyState(st: RunState) {
    for (const [node, t] of Object.entries(st.nodes ?? {})) {
      const c = new Map<Kind, number>(Object.entries(t.counts));
      this.counts.set(node, c);
      let m = this.perItem.get(node);
      if (!m) this.perItem.set(node, (m = new Map()));
      if (t.once) m.set(ONCE, t.once); else m.delete(ONCE);
      if (t.per_item) this.streamed.add(node);
      let ended = t.once && END.has(t.once) ? 1 : 0;
      for (const k of ENDED) ended += c.get(k) ?? 0;
      this.ended.set(node, ended);
      if (t.progress && t.progress[1] > 0) this.progress.set(node, Math.max(0, Math.min(1, t.progress[0] / t.progress[1])));
      else this.progress.delete(node);
      this.warnings.set(node, t.warnings);
    }
    const total = st.total_final || st.total !== null ? Math.max(st.total ?? 0, st.items) : null;
    this.run = { ...this.run, items: Math.max(this.run.items, st.items), itemsTotal: total, itemsFinal: st.total_final,
      streamed: this.run.streamed || Object.values(st.nodes ?? {}).some((t) => t.per_item) };
    this.through = st.through;
    for (const n of new Set([...this.states.keys(), ...Object.keys(st.nodes ?? {})])) this.recompute(n);
    this.overall();
    this.bump();
  }

  apply(e: RunEvent) {
    if (e.kind === "run-started") { this.run = { ...this.run, status: "running", started: e.time }; this.bump(); return; }
    if (e.kind === "run-finished") return; // settle() ends it
    if (e.kind === "items") {
      const total = e.data?.total, final = e.data?.final === true;
      if (final || (total !== null && total !== undefined)) {
        // an item whose source failed has its events but is not in the engine's count: it is an item too
        const known = typeof total === "number" ? (final ? Math.max(total, this.run.items) : total) : null;
        this.run = { ...this.run, itemsTotal: known, itemsFinal: final,
          ...(final && known !== null ? { items: Math.max(this.run.items, known) } : {}) };
        for (const n of this.states.keys()) this.recompute(n);
        this.overall();
        this.bump();
      }
      return;
    }
    if (!e.node) return;
    if (e.kind === "log") {
      if (String(e.data?.level ?? "").toLowerCase() !== "warning") return;
      this.warnings.set(e.node, (this.warnings.get(e.node) ?? 0) + 1);
      const texts = this.warningTexts.get(e.node) ?? [];
      if (texts.length < MAX_TEXTS) this.warningTexts.set(e.node, [...texts, warningText(e)]);
      this.recompute(e.node);
      this.bump();
      return;
    }
    if (e.kind === "progress") {
      const v = Number(e.data?.value ?? 0), mx = Number(e.data?.max ?? 0);
      if (mx > 0) this.progress.set(e.node, Math.max(0, Math.min(1, v / mx)));
    } else {
      const hasItem = e.item !== null && e.item !== undefined;
      this.setKind(e.node, hasItem ? String(e.item) : ONCE, e.kind);
      if (hasItem) this.streamed.add(e.node);
      if (hasItem && e.item! + 1 > this.run.items) this.run = { ...this.run, items: e.item! + 1, streamed: true };
      if (e.kind === "failed" && !this.errors.has(e.node)) // the first failure's, as the log lists them all
        this.errors.set(e.node, { error: String(e.data?.error ?? "failed"), traceback: String(e.data?.traceback ?? "") });
      if (END.has(e.kind)) this.progress.delete(e.node);
    }
    this.recompute(e.node);
    this.overall();
    this.bump();
  }

  private setKind(node: string, item: string, kind: Kind) {
    let m = this.perItem.get(node), c = this.counts.get(node);
    if (!m) this.perItem.set(node, (m = new Map()));
    if (!c) this.counts.set(node, (c = new Map()));
    const old = m.get(item);
    m.set(item, kind);
    const delta = (END.has(kind) ? 1 : 0) - (old !== undefined && END.has(old) ? 1 : 0);
    if (delta) this.ended.set(node, (this.ended.get(node) ?? 0) + delta);
    if (item === ONCE) return;
    if (old !== undefined) c.set(old, (c.get(old) ?? 1) - 1);
    c.set(kind, (c.get(kind) ?? 0) + 1);
  }

  /** A per-item node's total: the stream's item count once known (or, when it has ended, the items admitted). */
  private itemTotal(ended = false): number | null {
    if (this.run.itemsTotal !== null) return this.run.itemsTotal;
    return ended || this.run.ended !== null ? this.run.items : null;
  }

  private recompute(node: string, ended = false) {
    const c = this.counts.get(node);
    const once = this.perItem.get(node)?.get(ONCE);
    const perItem = this.streamed.has(node);
    // a per-item node counts its items; a once-only node its one job
    const n = (k: Kind) => (perItem ? c?.get(k) ?? 0 : once === k ? 1 : 0);
    const finished = n("finished"), cached = n("cached"), failed = n("failed"), skipped = n("skipped"), cancelled = n("cancelled");
    const running = n("started") + (perItem && once === "started" ? 1 : 0), queued = n("queued") + (perItem && once === "queued" ? 1 : 0);
    const done = finished + cached;
    let state: NodeStateName;
    if (failed || (perItem && once === "failed")) state = "failed";
    else if (running) state = "running";
    else if (queued) state = "queued";
    else if (done && done === cached) state = "cached";
    else if (done) state = "done";
    else if (cancelled || (perItem && once === "cancelled")) state = "cancelled";
    else if (skipped || (perItem && once === "skipped")) state = "skipped";
    else return;
    const total = !perItem ? 1 : this.itemTotal(ended);
    const err = this.errors.get(node);
    this.states.set(node, {
      state, progress: state === "running" ? this.progress.get(node) ?? null : null, perItem,
      done, cached, failed, skipped, cancelled, active: running + queued, total, ...(err ?? {}),
      warnings: this.warnings.get(node) ?? 0, warningTexts: this.warningTexts.get(node) ?? [],
    });
  }

  /** Jobs of ``node`` that ended, its result job included. */
  private endedJobs(node: string): number { return this.ended.get(node) ?? 0; }

  private overall() {
    const r = this.run;
    const finishedRun = r.ended !== null;
    const plan = this.runPlan;
    let ended = 0, total: number | null = null, through = Infinity, perItem = false;
    if (plan) {
      for (const n of [...plan.per_item, ...plan.once]) ended += this.endedJobs(n);
      for (const n of plan.per_item) {
        perItem = true;
        const c = this.counts.get(n);
        let k = 0;
        for (const kind of ENDED) k += c?.get(kind) ?? 0;
        through = Math.min(through, k);
      }
      if (this.through !== null) through = this.through;
      const items = this.itemTotal();
      if (!plan.per_item.length) total = plan.once.length;
      else if (items !== null) total = plan.per_item.length * items + plan.results.length + plan.once.length;
      if (finishedRun && total === null) total = ended;
    } else {
      for (const s of this.states.values()) {
        ended += s.done + s.failed + s.skipped + s.cancelled;
        if (s.perItem) { perItem = true; through = Math.min(through, s.done + s.failed + s.skipped + s.cancelled); }
      }
      if (!r.streamed) total = this.planned.length || null;
      else if (finishedRun) total = ended;
      else if (r.itemsTotal !== null) {
        let nItem = 0, nOnce = 0;
        for (const p of new Set([...this.planned, ...this.states.keys()])) (this.streamed.has(p) ? nItem++ : nOnce++);
        total = nItem * r.itemsTotal + nOnce;
      }
    }
    const fraction = finishedRun ? 1 : total ? Math.min(1, ended / total) : total === 0 ? 1 : null;
    const items = Math.max(r.items, r.itemsTotal ?? 0); // never more items through than there are
    let failed = 0;
    for (const [node, c] of this.counts) if (this.streamed.has(node)) failed += c.get("failed") ?? 0;
    this.run = { ...r, jobsEnded: ended, jobsTotal: total, fraction, itemsThrough: perItem ? Math.min(through, items) : 0,
      itemsFailed: Math.min(failed, items) };
  }

  /** The run ended with ``status``: totals become known; what never ran is cancelled (or skipped after a failure). */
  settle(status: string, time = Date.now() / 1000) {
    this.run = { ...this.run, status, ended: time };
    const never: NodeStateName = status === "failed" ? "skipped" : "cancelled";
    if (status === "cancelled" || status === "failed") {
      for (const p of this.planned) if (!this.states.has(p))
        this.states.set(p, { state: never, progress: null, perItem: this.streamed.has(p), done: 0, cached: 0, failed: 0,
          skipped: never === "skipped" ? 1 : 0, cancelled: never === "cancelled" ? 1 : 0, active: 0,
          total: this.streamed.has(p) ? this.itemTotal(true) : null, warnings: 0, warningTexts: [] });
    }
    for (const node of this.perItem.keys()) {
      const m = this.perItem.get(node)!;
      for (const [k, kind] of m) if (kind === "queued" || kind === "started") this.setKind(node, k, never);
      // counts from the server's state have no items behind them: what was in flight never ended
      const c = this.counts.get(node);
      const open = (c?.get("queued") ?? 0) + (c?.get("started") ?? 0);
      if (c && open) { c.set("queued", 0); c.set("started", 0); c.set(never, (c.get(never) ?? 0) + open); }
      this.recompute(node, true);
    }
    this.overall();
    this.bump();
  }

  /** The state of a node path; for a group path, the summary of its inner nodes. */
  get(path: string): NodeRunState | undefined {
    const s = this.states.get(path);
    if (s) return s;
    const inner = [...this.states.entries()].filter(([k]) => k.startsWith(path + "/")).map(([, v]) => v);
    if (!inner.length) return undefined;
    const order: NodeStateName[] = ["failed", "running", "queued", "done", "cached", "cancelled", "skipped"];
    const has = (n: NodeStateName) => inner.some((x) => x.state === n);
    let state: NodeStateName = order.find(has) ?? "done";
    if (state === "cached" && !inner.every((x) => x.state === "cached")) state = "done";
    const min = (f: (x: NodeRunState) => number) => Math.min(...inner.map(f));
    const totals = inner.map((x) => x.total);
    return { state, progress: null, perItem: inner.some((x) => x.perItem), done: min((x) => x.done), cached: min((x) => x.cached),
      failed: Math.max(...inner.map((x) => x.failed)), skipped: Math.max(...inner.map((x) => x.skipped)),
      cancelled: Math.max(...inner.map((x) => x.cancelled)), active: Math.max(...inner.map((x) => x.active)),
      total: totals.every((t) => t !== null) ? Math.max(...(totals as number[])) : null,
      warnings: inner.reduce((n, x) => n + x.warnings, 0), warningTexts: inner.flatMap((x) => x.warningTexts).slice(0, MAX_TEXTS) };
  }

  overallProgress(): RunProgress { return this.run; }
  all(): Map<string, NodeRunState> { return this.states; }

  subscribe = (l: () => void) => { this.listeners.add(l); return () => { this.listeners.delete(l); }; };
  getVersion = () => this.version;
}

export const runStore = new RunStore();

const same = (a: NodeRunState, b: NodeRunState) =>
  a.state === b.state && a.progress === b.progress && a.done === b.done && a.cancelled === b.cancelled && a.failed === b.failed
  && a.skipped === b.skipped && a.active === b.active && a.total === b.total && a.error === b.error
  && a.warnings === b.warnings && a.warningTexts.length === b.warningTexts.length;

const cache = new Map<string, { version: number; value: NodeRunState | undefined }>();
function snapshot(path: string): NodeRunState | undefined {
  const v = runStore.getVersion();
  const c = cache.get(path);
  if (c && c.version === v) return c.value;
  let value = runStore.get(path);
  if (c && value && c.value && same(value, c.value)) value = c.value;
  cache.set(path, { version: v, value });
  return value;
}

export function useNodeRunState(path: string): NodeRunState | undefined {
  return useSyncExternalStore(runStore.subscribe, () => snapshot(path));
}

export function useRunProgress(): RunProgress {
  return useSyncExternalStore(runStore.subscribe, () => runStore.overallProgress());
}

/** The text of a node's badge: its state and honest counts. */
export function badgeText(s: NodeRunState): string {
  let out: string = s.state;
  if (s.state === "running" && s.progress !== null) out += ` ${Math.round(s.progress * 100)}%`;
  if (s.perItem) {
    out += s.total !== null ? ` ${s.done}/${s.total}` : ` ${s.done} done`;
    if (s.cancelled && s.state !== "cancelled") out += ` · ${s.cancelled} cancelled`;
    if (s.failed) out += ` · ${s.failed} of ${s.total ?? "?"} items failed`;
  }
  return out;
}

/** A warning's line: its category (FormatWarning, UserWarning...) or level, and its message. */
export function warningText(e: RunEvent): string {
  return `${e.data?.category ?? "warning"}: ${e.data?.message ?? ""}`;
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

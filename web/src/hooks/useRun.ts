// Runs: start (all, or up to some nodes), cancel, the run's batched events over the WebSocket (the
// server's aggregated state and its notes, applied once per animation frame) with a polling fallback,
// the log (failures per item, warnings), the results of the last run and the server's recent runs.
import { useCallback, useEffect, useRef, useState } from "react";
import { api, runEvents, type OutputSummary, type Problem, type RunBatch, type RunEvent, type RunPlan, type RunSummary } from "../api";
import type { GraphDoc, Level } from "../doc";
import { runStore, warningText } from "../runStore";

export interface LogLine { kind: "log" | "warning" | "failed" | "run"; node: string | null; item: number | null; text: string; traceback?: string; time: number }
/** What the last run produced: outputs (unconnected pins and sinks' results), its item count, and which pins are per item. */
export interface RunResults { outputs: Record<string, OutputSummary>; items: number; perItem: Record<string, boolean> }
const NO_RESULTS: RunResults = { outputs: {}, items: 0, perItem: {} };

/** The log line of event ``e``, if it has one. */
function lineOf(e: RunEvent): LogLine | null {
  const at = { node: e.node, item: e.item, time: e.time };
  if (e.kind === "log") {
    const warning = String(e.data?.level ?? "").toLowerCase() === "warning";
    return warning ? { ...at, kind: "warning", text: warningText(e) } : { ...at, kind: "log", text: `[${e.data?.level ?? "info"}] ${e.data?.message ?? ""}` };
  }
  if (e.kind === "failed") return { ...at, kind: "failed", text: String(e.data?.error ?? "failed"), traceback: e.data?.traceback };
  if (e.kind === "run-started") return { ...at, kind: "run", text: "run started" };
  if (e.kind === "run-finished") return { ...at, kind: "run", text: `run ${String(e.data?.status ?? "finished")}` };
  return null;
}

/** One line per node some of whose items failed: "2 of 40 items failed". */
function failureSummary(time: number): LogLine[] {
  const out: LogLine[] = [];
  for (const [node, s] of runStore.all()) if (s.perItem && s.failed)
    out.push({ kind: "run", node, item: null, text: `${s.failed} of ${s.total ?? "?"} items failed`, time });
  return out;
}
export interface RunInfo { id: string; status: string; targets: string[] | null }

/** The paths of the nodes (not groups) of ``level``, under ``pre``; only of ``ids`` at its top if given. */
export function leavesOf(level: Level, pre = "", ids?: string[]): string[] {
  const out: string[] = [];
  const walk = (l: Level, p: string, only?: string[]) => {
    for (const [k, e] of Object.entries(l.nodes)) {
      if (only && !only.includes(k)) continue;
      if (e.group) walk(e.group, p + k + "/"); else out.push(p + k);
    }
  };
  walk(level, pre, ids);
  return out;
}

export function useRun(setStatus: (s: string) => void, setProblems: (p: Problem[]) => void) {
  const [run, setRun] = useState<RunInfo | null>(null);
  const [logs, setLogs] = useState<LogLine[]>([]);
  const [results, setResults] = useState<RunResults>(NO_RESULTS);
  const [history, setHistory] = useState<RunSummary[]>([]);
  const closeWs = useRef<(() => void) | null>(null);
  const statusRef = useRef(setStatus);
  statusRef.current = setStatus;

  const refreshHistory = useCallback(() => { api.runs().then((r) => setHistory(r.runs)).catch(() => {}); }, []);

  const ended = useCallback((id: string, status: string, time: number) => {
    setRun((r) => (r && r.id === id ? { ...r, status } : r));
    runStore.settle(status, time);
    const summary = failureSummary(time);
    if (summary.length) setLogs((ls) => [...ls, ...summary]);
    // status words of the run in flight ("run … started", "cancelling…") give way to how it ended
    statusRef.current(`run ${status}`);
    api.results(id).then((r) => setResults({ outputs: r.outputs, items: r.items, perItem: r.per_item ?? {} })).catch(() => {});
    refreshHistory();
  }, [refreshHistory]);

  /** Apply batches of the run's stream (notes, then the state) in one update of the views and the log. */
  const applyBatches = useCallback((batches: RunBatch[]) => {
    const lines: LogLine[] = [];
    let end: RunEvent | null = null;
    runStore.batch(() => {
      for (const b of batches) {
        for (const e of b.events) {
          runStore.apply(e);
          const l = lineOf(e);
          if (l) lines.push(l);
          if (e.kind === "run-finished") end = e;
        }
        if (b.state) runStore.applyState(b.state);
      }
    });
    if (lines.length) setLogs((ls) => [...ls, ...lines]);
    const e = end as RunEvent | null;
    if (e) ended(e.run_id, String(e.data?.status ?? "finished"), e.time);
  }, [ended]);

  /** Run ``doc``; with ``targets`` (node paths) only what they need. */
  const start = useCallback(async (doc: GraphDoc, targets: string[] | null = null) => {
    closeWs.current?.();
    runStore.reset();
    setLogs([]);
    setResults(NO_RESULTS);
    let id: string, plan: RunPlan;
    try {
      ({ run_id: id, plan } = await api.startRun(doc, targets ?? undefined));
    } catch (e) {
      const err = e as Error & { problems?: Problem[] };
      const probs = err.problems ?? [];
      setProblems(probs);
      const now = Date.now() / 1000;
      setLogs([{ kind: "failed", node: null, item: null, text: err.message, time: now },
        ...probs.map((p): LogLine => ({ kind: "failed", node: p.node, item: null, text: `${p.pin ? p.pin + ": " : ""}${p.message}`, time: now }))]);
      setStatus(err.message); // the server's message already says it cannot run
      return;
    }
    runStore.plan(targets ?? leavesOf(doc));
    runStore.setPlan(plan);
    setRun({ id, status: "running", targets });
    setStatus(targets ? `running up to ${targets.join(", ")}` : "running");
    let seen = 0, done = false;
    // batches wait for the next animation frame (or 200 ms, in a hidden tab) and are applied together
    let queue: RunBatch[] = [], frame = 0, timer = 0;
    const flush = () => {
      cancelAnimationFrame(frame); clearTimeout(timer); frame = timer = 0;
      const batches = queue;
      queue = [];
      applyBatches(batches);
    };
    const take = (b: RunBatch) => {
      seen += b.events.length;
      if (b.events.some((e) => e.kind === "run-finished")) done = true;
      queue.push(b);
      if (!frame) { frame = requestAnimationFrame(flush); timer = window.setTimeout(flush, 200); }
    };
    closeWs.current = runEvents(id, take, async () => {
      // the socket closed before the end: poll the run instead
      while (!done) {
        try {
          const r = await api.run(id);
          take({ state: r.state, events: r.notes.slice(seen) });
          if (r.status !== "running" && !done) { done = true; flush(); ended(id, r.status, Date.now() / 1000); }
        } catch { break; }
        if (!done) await new Promise((res) => setTimeout(res, 500));
      }
    });
  }, [applyBatches, ended, setStatus, setProblems]);

  const cancel = useCallback(async () => {
    if (!run || run.status !== "running") return;
    setStatus("cancelling…");
    try { await api.cancel(run.id); } catch (e) { setStatus(`cancel failed: ${(e as Error).message}`); }
  }, [run, setStatus]);

  /** Look at an earlier run of the history (its results and previews, while the server keeps them). */
  const select = useCallback((r: RunSummary) => {
    if (r.status === "running") return;
    closeWs.current?.();
    runStore.reset();
    setRun({ id: r.run_id, status: r.status, targets: null });
    setLogs([]);
    api.run(r.run_id).then((x) => { runStore.setPlan(x.plan); applyBatches([{ state: x.state, events: x.notes }]); })
      .catch((e) => setStatus(`run ${r.run_id}: ${e.message}`));
  }, [applyBatches, setStatus]);

  /** Forget the run on screen (another graph is opened): its state, log and results. A run still going goes
   * on on the server (the Runs tab lists it); the editor no longer follows it. */
  const clear = useCallback(() => {
    closeWs.current?.();
    closeWs.current = null;
    runStore.reset();
    setRun(null);
    setLogs([]);
    setResults(NO_RESULTS);
  }, []);

  useEffect(() => () => closeWs.current?.(), []);

  return { run, logs, results, history, refreshHistory, start, cancel, select, clear, running: run?.status === "running" };
}

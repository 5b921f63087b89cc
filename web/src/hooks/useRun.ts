// Runs: start (all, or up to some nodes), cancel, events over the WebSocket with a polling fallback,
// the log, the results of the last run and the server's recent runs (the run history).
import { useCallback, useEffect, useRef, useState } from "react";
import { api, runEvents, type OutputSummary, type Problem, type RunEvent, type RunPlan, type RunSummary } from "../api";
import type { GraphDoc, Level } from "../doc";
import { runStore } from "../runStore";

export interface LogLine { kind: "log" | "failed" | "run"; node: string | null; item: number | null; text: string; traceback?: string; time: number }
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
  const [results, setResults] = useState<Record<string, OutputSummary>>({});
  const [history, setHistory] = useState<RunSummary[]>([]);
  const closeWs = useRef<(() => void) | null>(null);
  const statusRef = useRef(setStatus);
  statusRef.current = setStatus;

  const refreshHistory = useCallback(() => { api.runs().then((r) => setHistory(r.runs)).catch(() => {}); }, []);

  const ended = useCallback((id: string, status: string, time: number) => {
    setRun((r) => (r && r.id === id ? { ...r, status } : r));
    runStore.settle(status, time);
    // status words of the run in flight ("run … started", "cancelling…") give way to how it ended
    statusRef.current(`run ${status}`);
    api.results(id).then((r) => setResults(r.outputs)).catch(() => {});
    refreshHistory();
  }, [refreshHistory]);

  const onEvent = useCallback((e: RunEvent) => {
    runStore.apply(e);
    const line = (l: Omit<LogLine, "time">) => setLogs((ls) => [...ls, { ...l, time: e.time }]);
    if (e.kind === "log") line({ kind: "log", node: e.node, item: e.item, text: `[${e.data?.level ?? "info"}] ${e.data?.message ?? ""}` });
    else if (e.kind === "failed") line({ kind: "failed", node: e.node, item: e.item, text: String(e.data?.error ?? "failed"), traceback: e.data?.traceback });
    else if (e.kind === "run-started") line({ kind: "run", node: null, item: null, text: "run started" });
    else if (e.kind === "run-finished") {
      const st = String(e.data?.status ?? "finished");
      line({ kind: "run", node: null, item: null, text: `run ${st}` });
      ended(e.run_id, st, e.time);
    }
  }, [ended]);

  /** Run ``doc``; with ``targets`` (node paths) only what they need. */
  const start = useCallback(async (doc: GraphDoc, targets: string[] | null = null) => {
    closeWs.current?.();
    runStore.reset();
    setLogs([]);
    setResults({});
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
    const handle = (e: RunEvent) => { seen++; if (e.kind === "run-finished") done = true; onEvent(e); };
    closeWs.current = runEvents(id, handle, async () => {
      // the socket closed before the end: poll the run instead
      while (!done) {
        try {
          const r = await api.run(id);
          for (const e of r.events.slice(seen)) handle(e);
          if (r.status !== "running" && !done) { done = true; ended(id, r.status, Date.now() / 1000); }
        } catch { break; }
        if (!done) await new Promise((res) => setTimeout(res, 500));
      }
    });
  }, [onEvent, ended, setStatus, setProblems]);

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
    api.run(r.run_id).then((x) => { runStore.setPlan(x.plan); for (const e of x.events) onEvent(e); }).catch((e) => setStatus(`run ${r.run_id}: ${e.message}`));
  }, [onEvent, setStatus]);

  useEffect(() => () => closeWs.current?.(), []);

  return { run, logs, results, history, refreshHistory, start, cancel, select, running: run?.status === "running" };
}

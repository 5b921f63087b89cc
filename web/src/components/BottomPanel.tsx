// The bottom panel: the open views (lazy: uPlot and three.js load on first use), the log and the run history.
import { lazy, Suspense, useState } from "react";
import type { RunSummary, Visualiser } from "../api";
import type { LogLine } from "../hooks/useRun";
import type { ViewKind, ViewSpec } from "../hooks/useViews";
import { Splitter } from "./Layout";
import { fmtSeconds } from "./Toolbar";

const ViewPanel = lazy(() => import("../Views").then((m) => ({ default: m.ViewPanel })));

export interface BottomProps {
  views: ViewSpec[]; activeView: string | null; runId: string | null; runStatus: string; visualisers: Visualiser[];
  items: Record<string, number>; logs: LogLine[]; history: RunSummary[]; logWidth: number;
  onLogWidth: (w: number) => void;
  onActivate: (id: string) => void; onClose: (id: string) => void; onKind: (id: string, k: ViewKind) => void;
  onOpenAs: (v: ViewSpec, k: ViewKind) => void; onItem: (id: string, i: number) => void;
  onHistory: () => void; onSelectRun: (r: RunSummary) => void;
}

function counts(r: RunSummary): string {
  const j = r.jobs;
  const items = r.total === null || r.total === undefined ? (r.items ? `${r.items}${r.ended ? "" : "+"} item(s)` : "")
    : r.items >= r.total ? `${r.total} item(s)` : `${r.items} of ${r.total} item(s)`;
  const parts = [items, `${j.finished ?? 0} finished`, j.cached ? `${j.cached} cached` : "", j.failed ? `${j.failed} failed` : "",
    j.cancelled ? `${j.cancelled} cancelled` : "", j.skipped ? `${j.skipped} skipped` : ""].filter(Boolean);
  return parts.join(", ");
}

export function BottomPanel(p: BottomProps) {
  const [tab, setTab] = useState<"log" | "runs">("log");
  return (
    <div className="mf-bottom" style={{ gridTemplateColumns: `1fr 5px ${p.logWidth}px` }}>
      <div className="views" data-testid="views">
        {p.views.length === 0 && <div className="muted pad">After a run, click an output pin (or double-click a sink) to view it; shift+click adds it to the last plot.</div>}
        <Suspense fallback={<div className="muted pad">loading the visualisers…</div>}>
          {p.views.map((v) => (
            <ViewPanel key={v.id} view={v} runId={p.runId} runStatus={p.runStatus} visualisers={p.visualisers} items={p.items}
              active={v.id === p.activeView} onActivate={() => p.onActivate(v.id)} onClose={() => p.onClose(v.id)}
              onKind={(k) => p.onKind(v.id, k)} onOpenAs={(k) => p.onOpenAs(v, k)} onItem={(i) => p.onItem(v.id, i)} />
          ))}
        </Suspense>
      </div>
      <Splitter dir="col" testid="split-log" start={p.logWidth} sign={-1} onDrag={p.onLogWidth} />
      <div className="log" data-testid="log-panel">
        <div className="log-tabs">
          <a className={tab === "log" ? "current" : ""} data-testid="tab-log" onClick={() => setTab("log")}>Log</a>
          <a className={tab === "runs" ? "current" : ""} data-testid="tab-runs" onClick={() => { setTab("runs"); p.onHistory(); }}>Runs</a>
        </div>
        {tab === "log" && p.logs.map((l, i) => (
          <div key={i} className={`log-line ${l.kind}`} data-testid={l.kind === "failed" ? "log-failure" : l.kind === "warning" ? "log-warning" : "log-line"}>
            <span className="muted">{l.node ?? ""}{l.item !== null && l.item !== undefined ? `[${l.item}]` : ""}</span> {l.text}
            {l.traceback && <details><summary>traceback</summary><pre>{l.traceback}</pre></details>}
          </div>
        ))}
        {tab === "runs" && (
          <div data-testid="run-history">
            {p.history.length === 0 && <div className="muted">no runs yet</div>}
            {p.history.map((r) => (
              <div key={r.run_id} className={"history-row" + (r.run_id === p.runId ? " current" : "")} data-testid={`history-${r.run_id}`}
                onClick={() => p.onSelectRun(r)} title="show this run's results">
                <span className={`run-status st-${r.status}`}>{r.status}</span> {r.name || "untitled"}
                <span className="muted"> {new Date(r.started * 1000).toLocaleTimeString()} · {r.ended ? fmtSeconds(r.ended - r.started) : "…"} · {counts(r)}</span>
              </div>
            ))}
          </div>
        )}
      </div>
    </div>
  );
}

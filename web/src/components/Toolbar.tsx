// The toolbar: file, edit and run commands, the run's overall progress and the status line. One row on a
// laptop's screen, during a run too (the graph's title, the status line and then the progress words give up
// room, each cut with an ellipsis, the whole text in its tooltip); it wraps onto a second row on a narrower
// window instead of pushing controls off screen.
import { useEffect, useState } from "react";
import { useRunProgress } from "../runStore";

export interface ToolbarProps {
  name: string; filePath: string | null; dirty: boolean;
  canUndo: boolean; canRedo: boolean; running: boolean; runStatus: string | null; hasSelection: boolean;
  invalidSettings: number; status: string;
  onNew: () => void; onOpen: () => void; onSave: () => void; onSaveAs: () => void; onRename: () => void;
  onUndo: () => void; onRedo: () => void; onGroup: () => void; onUngroup: () => void; onDelete: () => void;
  onRun: () => void; onRunSelected: () => void; onCancel: () => void; onHelp: () => void;
}

export function fmtSeconds(s: number): string {
  if (!Number.isFinite(s) || s < 0) return "?";
  if (s < 60) return `${s.toFixed(s < 10 ? 1 : 0)} s`;
  const m = Math.floor(s / 60);
  return m < 60 ? `${m} min ${Math.round(s % 60)} s` : `${Math.floor(m / 60)} h ${m % 60} min`;
}

/** The run's progress: a bar (striped while the total is unknown), the share done, elapsed time, and an
 * estimate when one can be made (the item total known: announced by the sources, or the stream ended). */
export function RunProgressBar() {
  const p = useRunProgress();
  const [now, setNow] = useState(Date.now() / 1000);
  const live = p.status === "running";
  useEffect(() => {
    if (!live) return;
    const t = setInterval(() => setNow(Date.now() / 1000), 500);
    return () => clearInterval(t);
  }, [live]);
  if (!p.status || p.started === null) return null;
  const elapsed = Math.max(0, (p.ended ?? now) - p.started);
  let tail = "";
  if (live && p.fraction !== null) {
    tail = ` · ${Math.floor(p.fraction * 100)}%`;
    tail += p.fraction > 0.02 ? ` · about ${fmtSeconds(elapsed * (1 - p.fraction) / p.fraction)} left` : " · estimating…";
  } else if (live) tail = " · no estimate (item count unknown)";
  const counts = p.streamed
    ? p.itemsTotal !== null
      ? `${p.itemsThrough} of ${Math.max(p.itemsTotal, p.items)} item(s) through`
      : `${p.itemsThrough} of ${p.items}${live ? "+" : ""} item(s) through`
    : `${p.jobsEnded}/${p.jobsTotal ?? "?"} nodes`;
  const failed = p.streamed ? p.itemsFailed : 0;
  const title = live && p.fraction === null
    ? "the sources do not say how many items they have: the total, and an estimate, come when the stream ends"
    : `${p.jobsEnded} of ${p.jobsTotal ?? "?"} jobs ended`;
  return (
    <span className="run-progress" data-testid="run-progress" data-fraction={p.fraction ?? ""} data-total={p.itemsTotal ?? ""} title={title}>
      <span className={"bar" + (p.fraction === null ? " unknown" : "")}><span style={{ width: `${Math.round((p.fraction ?? 0) * 100)}%` }} /></span>
      <span className="small-text progress-text" data-testid="run-progress-text" title={`${counts} · ${fmtSeconds(elapsed)}${tail}`}>{counts} · {fmtSeconds(elapsed)}{tail}</span>
      {failed > 0 && <span className="small-text field-error" data-testid="run-failures" title="the log lists each failure with its item and error"> · {failed} failed</span>}
    </span>
  );
}

export function Toolbar(p: ToolbarProps) {
  return (
    <div className="toolbar" data-testid="toolbar">
      <span className="brand">mocapflow</span>
      <span className="graph-title" data-testid="graph-title" title={`${p.name || "untitled"}: ${p.filePath ?? "not saved yet"}`} onDoubleClick={p.onRename}>
        {p.dirty && <span className="dirty" data-testid="dirty-marker">●</span>}
        {p.name || "untitled"} <span className="muted">{p.filePath ?? "(unsaved)"}</span>
      </span>
      <span className="tb-group">
        <button data-testid="btn-new" onClick={p.onNew}>New</button>
        <button data-testid="btn-open" onClick={p.onOpen}>Open</button>
        <button data-testid="btn-save" onClick={p.onSave} title="Ctrl+S">Save</button>
        <button data-testid="btn-saveas" onClick={p.onSaveAs}>Save as</button>
      </span>
      <span className="tb-group">
        <button data-testid="btn-undo" onClick={p.onUndo} disabled={!p.canUndo} title="Ctrl+Z">Undo</button>
        <button data-testid="btn-redo" onClick={p.onRedo} disabled={!p.canRedo} title="Ctrl+Shift+Z">Redo</button>
        <button data-testid="btn-group" onClick={p.onGroup} title="Ctrl+G">Group</button>
        <button data-testid="btn-ungroup" onClick={p.onUngroup} title="Ctrl+Shift+G">Ungroup</button>
        <button data-testid="btn-delete" onClick={p.onDelete} title="Delete">Delete</button>
      </span>
      <span className="tb-group tb-run">
        <button data-testid="btn-run" className="primary" onClick={p.onRun} disabled={p.running} title="Ctrl+Enter">▶ Run</button>
        <button data-testid="btn-run-selected" onClick={p.onRunSelected} disabled={p.running || !p.hasSelection} title="run only what the selected nodes need (Ctrl+Shift+Enter)">▶ to selected</button>
        <button data-testid="btn-cancel" onClick={p.onCancel} disabled={!p.running}>■ Cancel</button>
        {p.runStatus && <span className={`run-status st-${p.runStatus}`} data-testid="run-status" data-status={p.runStatus}>{p.runStatus}</span>}
        <RunProgressBar />
      </span>
      {p.invalidSettings > 0 && <span className="field-error" data-testid="invalid-count">{p.invalidSettings} invalid setting(s)</span>}
      <button data-testid="btn-help" className="help-btn" onClick={p.onHelp} title="shortcuts (?)">?</button>
      <span className="status" data-testid="status" title={p.status}>{p.status}</span>
    </div>
  );
}

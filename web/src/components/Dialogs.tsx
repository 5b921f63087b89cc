// Modal dialogs (each closes on Esc and on a click beside it), the error dialog and the shortcut help.
import { useEffect, type ReactNode } from "react";
import { GESTURES, SHORTCUTS } from "../hooks/useShortcuts";

export function Modal({ testid, title, wide, onClose, children }: { testid: string; title: ReactNode; wide?: boolean; onClose: () => void; children: ReactNode }) {
  useEffect(() => {
    const onKey = (e: KeyboardEvent) => { if (e.key === "Escape") { e.stopPropagation(); onClose(); } };
    window.addEventListener("keydown", onKey, true);
    return () => window.removeEventListener("keydown", onKey, true);
  }, [onClose]);
  return (
    <div className="modal-back" onMouseDown={onClose}>
      <div className={"modal" + (wide ? " wide" : "")} data-testid={testid} role="dialog" onMouseDown={(e) => e.stopPropagation()}>
        <div className="modal-title">{title}</div>
        {children}
      </div>
    </div>
  );
}

/** A node's failure: its first error and traceback, and every failed item's error when several failed. */
export function ErrorDialog({ path, error, traceback, items, onClose }: {
  path: string; error?: string; traceback?: string; items?: { item: number | null; text: string }[]; onClose: () => void;
}) {
  const many = (items?.length ?? 0) > 1;
  return (
    <Modal testid="error-dialog" title={many ? `${path} failed on ${items!.length} items` : `${path} failed`} wide onClose={onClose}>
      {many ? (
        <ul className="failed-items" data-testid="error-items">
          {items!.map((f, i) => <li key={i} className="field-error">item {f.item}: {f.text}</li>)}
        </ul>
      ) : <div className="field-error">{error}</div>}
      {many && <div className="muted small-text">the traceback of the first:</div>}
      <pre className="traceback" data-testid="error-traceback">{traceback}</pre>
      <div className="row"><button onClick={onClose}>Close</button></div>
    </Modal>
  );
}

export function HelpDialog({ onClose }: { onClose: () => void }) {
  return (
    <Modal testid="help-dialog" title="Shortcuts" onClose={onClose}>
      <table className="help-table">
        <tbody>
          {SHORTCUTS.map((s) => <tr key={s.action} data-testid={`shortcut-${s.action}`}><td><kbd>{s.keys}</kbd></td><td>{s.what}</td></tr>)}
          {GESTURES.map(([g, w]) => <tr key={g}><td className="muted">{g}</td><td>{w}</td></tr>)}
        </tbody>
      </table>
      <div className="row"><button onClick={onClose}>Close</button></div>
    </Modal>
  );
}

export interface MenuItem { label: string; testid: string; onClick: () => void; disabled?: boolean; hint?: string }

/** A right-click menu at (x, y) of the window. */
export function ContextMenu({ x, y, items, onClose }: { x: number; y: number; items: MenuItem[]; onClose: () => void }) {
  useEffect(() => {
    const onKey = (e: KeyboardEvent) => { if (e.key === "Escape") { e.stopPropagation(); onClose(); } };
    const onDown = () => onClose();
    window.addEventListener("keydown", onKey, true);
    window.addEventListener("mousedown", onDown);
    return () => { window.removeEventListener("keydown", onKey, true); window.removeEventListener("mousedown", onDown); };
  }, [onClose]);
  const left = Math.min(x, window.innerWidth - 220), top = Math.min(y, window.innerHeight - 28 * items.length - 10);
  return (
    <div className="context-menu" data-testid="context-menu" style={{ left, top }} onMouseDown={(e) => e.stopPropagation()} onContextMenu={(e) => e.preventDefault()}>
      {items.map((it) => (
        <div key={it.testid} className={"context-item" + (it.disabled ? " disabled" : "")} data-testid={`ctx-${it.testid}`}
          onClick={() => { if (!it.disabled) { onClose(); it.onClick(); } }}>
          {it.label}{it.hint && <span className="muted">{it.hint}</span>}
        </div>
      ))}
    </div>
  );
}

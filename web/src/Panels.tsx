import { useEffect, useMemo, useRef, useState } from "react";
import { api, type FileEntry, type GraphEntry, type NodeSpec, type SettingSpec } from "./api";
import type { NodeEntry, Pin } from "./doc";
import { settingError } from "./doc";
import { shortType, typeColor } from "./colors";

export const DND_TYPE = "application/x-mocapflow-node";

function matches(spec: NodeSpec, q: string): boolean {
  if (!q) return true;
  const s = `${spec.title} ${spec.id} ${spec.category} ${spec.doc}`.toLowerCase();
  return q.toLowerCase().split(/\s+/).every((w) => s.includes(w));
}

export function Palette({ specs, onAdd }: { specs: NodeSpec[]; onAdd: (type: string) => void }) {
  const [q, setQ] = useState("");
  const byCat = useMemo(() => {
    const m = new Map<string, NodeSpec[]>();
    for (const s of specs) if (matches(s, q)) {
      if (!m.has(s.category)) m.set(s.category, []);
      m.get(s.category)!.push(s);
    }
    return [...m.entries()].sort((a, b) => a[0].localeCompare(b[0]));
  }, [specs, q]);
  return (
    <div className="palette" data-testid="palette">
      <input className="palette-search" data-testid="palette-search" placeholder="Search nodes…" value={q} onChange={(e) => setQ(e.target.value)} />
      <div className="palette-list">
        {byCat.map(([cat, list]) => (
          <div key={cat} className="palette-cat" data-testid={`palette-cat-${cat}`}>
            <div className="palette-cat-title">{cat}</div>
            {list.map((s) => (
              <div
                key={s.id}
                className="palette-item"
                data-testid={`palette-item-${s.id}`}
                draggable
                title={s.doc}
                onDragStart={(e) => {
                  e.dataTransfer.setData(DND_TYPE, s.id);
                  e.dataTransfer.setData("text/plain", s.id);
                  e.dataTransfer.effectAllowed = "copy";
                }}
                onDoubleClick={() => onAdd(s.id)}
              >
                <span className={`kind-dot kind-${s.kind}`} />
                {s.title}
              </div>
            ))}
          </div>
        ))}
        {byCat.length === 0 && <div className="muted">no node matches</div>}
      </div>
    </div>
  );
}

/** The search popup opened by a double click on the canvas. */
export function QuickAdd({ specs, x, y, onPick, onClose }: { specs: NodeSpec[]; x: number; y: number; onPick: (type: string) => void; onClose: () => void }) {
  const [q, setQ] = useState("");
  const [sel, setSel] = useState(0);
  const list = useMemo(() => specs.filter((s) => matches(s, q)).slice(0, 12), [specs, q]);
  const ref = useRef<HTMLInputElement>(null);
  useEffect(() => { ref.current?.focus(); }, []);
  return (
    <div className="quick-add" style={{ left: x, top: y }} data-testid="quick-add" onMouseDown={(e) => e.stopPropagation()}>
      <input
        ref={ref}
        data-testid="quick-add-search"
        placeholder="Add node…"
        value={q}
        onChange={(e) => { setQ(e.target.value); setSel(0); }}
        onKeyDown={(e) => {
          if (e.key === "Escape") onClose();
          else if (e.key === "ArrowDown") setSel((s) => Math.min(s + 1, list.length - 1));
          else if (e.key === "ArrowUp") setSel((s) => Math.max(s - 1, 0));
          else if (e.key === "Enter" && list[sel]) onPick(list[sel].id);
          e.stopPropagation();
        }}
      />
      {list.map((s, i) => (
        <div key={s.id} className={"quick-add-item" + (i === sel ? " sel" : "")} data-testid={`quick-add-item-${s.id}`} onClick={() => onPick(s.id)}>
          {s.title} <span className="muted">{s.category}</span>
        </div>
      ))}
    </div>
  );
}

function SettingField({ spec, value, onChange, onBrowse }: { spec: SettingSpec; value: unknown; onChange: (v: unknown) => void; onBrowse: () => void }) {
  const [text, setText] = useState(String(value ?? ""));
  useEffect(() => { setText(String(value ?? "")); }, [value]);
  const err = settingError(spec, value);
  const tid = `setting-${spec.name}`;
  let field;
  if (spec.kind === "bool") {
    field = <input type="checkbox" data-testid={tid} checked={!!value} onChange={(e) => onChange(e.target.checked)} />;
  } else if (spec.kind === "enum" || (spec.choices && spec.choices.length)) {
    field = (
      <select data-testid={tid} value={String(value ?? "")} onChange={(e) => onChange(e.target.value)}>
        {(spec.choices || []).map((c) => <option key={c} value={c}>{c}</option>)}
      </select>
    );
  } else if (spec.kind === "int" || spec.kind === "float") {
    field = (
      <input
        type="number"
        data-testid={tid}
        value={text}
        min={spec.min ?? undefined}
        max={spec.max ?? undefined}
        step={spec.kind === "int" ? 1 : "any"}
        onChange={(e) => {
          setText(e.target.value);
          const v = e.target.value.trim() === "" ? NaN : Number(e.target.value);
          onChange(Number.isNaN(v) ? e.target.value : v);
        }}
      />
    );
  } else {
    field = (
      <span className="path-field">
        <input type="text" data-testid={tid} value={text} onChange={(e) => { setText(e.target.value); onChange(e.target.value); }} />
        {spec.kind === "path" && <button data-testid={`browse-${spec.name}`} onClick={onBrowse}>…</button>}
      </span>
    );
  }
  const range = spec.min !== null || spec.max !== null ? ` [${spec.min ?? "−∞"}, ${spec.max ?? "∞"}]` : "";
  return (
    <label className={"setting" + (err ? " invalid" : "")} title={spec.doc}>
      <span className="setting-name">{spec.name}<span className="muted">{range}</span></span>
      {field}
      {err && <span className="field-error" data-testid={`error-${spec.name}`}>{err}</span>}
    </label>
  );
}

export function SettingsPanel(props: {
  id: string; entry: NodeEntry; spec: NodeSpec | undefined; inputs: Pin[]; outputs: Pin[];
  hasRun: boolean;
  onSetting: (name: string, v: unknown) => void; onLabel: (l: string) => void;
  onOpenGroup: () => void; onUngroup: () => void; onView: (pin: string, overlay: boolean) => void;
}) {
  const { id, entry, spec } = props;
  const [browse, setBrowse] = useState<string | null>(null);
  return (
    <div className="settings" data-testid="settings-panel">
      <div className="settings-head">
        <div className="settings-title">{entry.group ? "Group" : spec?.title ?? entry.type}</div>
        <div className="muted mono">{id}{entry.type ? ` · ${entry.type}` : ""}</div>
      </div>
      <label className="setting">
        <span className="setting-name">label</span>
        <input type="text" data-testid="node-label" value={entry.label ?? ""} placeholder={entry.group ? "Group" : spec?.title} onChange={(e) => props.onLabel(e.target.value)} />
      </label>
      {entry.group && (
        <div className="row">
          <button data-testid="open-group" onClick={props.onOpenGroup}>Open</button>
          <button data-testid="ungroup-btn" onClick={props.onUngroup}>Ungroup</button>
        </div>
      )}
      {spec?.doc && <div className="doc">{spec.doc.split("\n")[0]}</div>}
      {!entry.group && !spec && <div className="field-error">unknown node type {entry.type}: kept as a placeholder</div>}
      {spec?.settings.map((s) => (
        <SettingField
          key={s.name}
          spec={s}
          value={(entry.settings ?? {})[s.name] ?? s.default}
          onChange={(v) => props.onSetting(s.name, v)}
          onBrowse={() => setBrowse(s.name)}
        />
      ))}
      <div className="pins-list">
        {props.inputs.length > 0 && <div className="muted">inputs</div>}
        {props.inputs.map((p) => (
          <div key={"i" + p.name} className="pin-row"><span className="dot" style={{ background: typeColor(p.type) }} />{p.name} <span className="muted">{shortType(p.type)}</span></div>
        ))}
        {props.outputs.length > 0 && <div className="muted">outputs</div>}
        {props.outputs.map((p) => (
          <div key={"o" + p.name} className="pin-row">
            <span className="dot" style={{ background: typeColor(p.type) }} />{p.name} <span className="muted">{shortType(p.type)}</span>
            {props.hasRun && <>
              <button className="small" data-testid={`view-${p.name}`} onClick={() => props.onView(p.name, false)}>view</button>
              <button className="small" data-testid={`overlay-${p.name}`} onClick={() => props.onView(p.name, true)} title="add to the last plot">+plot</button>
            </>}
          </div>
        ))}
      </div>
      {browse && (
        <FileBrowser
          initial={String((entry.settings ?? {})[browse] ?? "")}
          onPick={(p) => { props.onSetting(browse, p); setBrowse(null); }}
          onClose={() => setBrowse(null)}
        />
      )}
    </div>
  );
}

function parentDir(p: string): string {
  const i = p.replace(/\/$/, "").lastIndexOf("/");
  return i <= 0 ? "" : p.slice(0, i);
}

export function FileBrowser({ initial, onPick, onClose }: { initial: string; onPick: (p: string) => void; onClose: () => void }) {
  const [dir, setDir] = useState(() => (initial && !initial.startsWith("sample:") && initial !== "." ? parentDir(initial) : ""));
  const [entries, setEntries] = useState<FileEntry[]>([]);
  const [err, setErr] = useState("");
  useEffect(() => {
    api.files(dir).then((r) => { setEntries(r.entries); setErr(""); }).catch((e) => { setErr(String(e.message)); setEntries([]); });
  }, [dir]);
  return (
    <div className="modal-back" onMouseDown={onClose}>
      <div className="modal" data-testid="file-browser" onMouseDown={(e) => e.stopPropagation()}>
        <div className="modal-title">Workspace: /{dir}</div>
        {err && <div className="field-error">{err}</div>}
        <div className="file-list">
          {dir && <div className="file-row dir" onClick={() => setDir(parentDir(dir))}>..</div>}
          {entries.map((f) => (
            <div key={f.path} className={"file-row" + (f.dir ? " dir" : "")} data-testid={`file-${f.path}`}
              onClick={() => (f.dir ? setDir(f.path) : onPick(f.path))}>
              {f.dir ? "📁 " : "📄 "}{f.name}{!f.dir && <span className="muted"> {f.size} B</span>}
            </div>
          ))}
        </div>
        <div className="row">
          <button onClick={() => onPick(dir || ".")}>Choose this folder</button>
          <button onClick={onClose}>Cancel</button>
        </div>
      </div>
    </div>
  );
}

export function OpenDialog({ onOpen, onClose }: { onOpen: (p: string) => void; onClose: () => void }) {
  const [graphs, setGraphs] = useState<GraphEntry[] | null>(null);
  const [err, setErr] = useState("");
  useEffect(() => { api.graphs().then((r) => setGraphs(r.graphs)).catch((e) => setErr(e.message)); }, []);
  return (
    <div className="modal-back" onMouseDown={onClose}>
      <div className="modal" data-testid="open-dialog" onMouseDown={(e) => e.stopPropagation()}>
        <div className="modal-title">Open a graph</div>
        {err && <div className="field-error">{err}</div>}
        {!graphs && !err && <div className="muted">loading…</div>}
        <div className="file-list">
          {graphs?.map((g) => (
            <div key={g.path} className="file-row" data-testid={`graph-${g.path}`} onClick={() => onOpen(g.path)}>
              {g.name || g.path} <span className="muted">{g.path}</span>
            </div>
          ))}
          {graphs && graphs.length === 0 && <div className="muted">no graphs in the workspace</div>}
        </div>
        <div className="row"><button onClick={onClose}>Cancel</button></div>
      </div>
    </div>
  );
}

export function PromptDialog({ title, initial, onOk, onClose }: { title: string; initial: string; onOk: (v: string) => void; onClose: () => void }) {
  const [v, setV] = useState(initial);
  return (
    <div className="modal-back" onMouseDown={onClose}>
      <div className="modal" data-testid="prompt-dialog" onMouseDown={(e) => e.stopPropagation()}>
        <div className="modal-title">{title}</div>
        <input autoFocus data-testid="prompt-input" value={v} onChange={(e) => setV(e.target.value)}
          onKeyDown={(e) => { if (e.key === "Enter") onOk(v); if (e.key === "Escape") onClose(); e.stopPropagation(); }} />
        <div className="row">
          <button data-testid="prompt-ok" onClick={() => onOk(v)}>OK</button>
          <button onClick={onClose}>Cancel</button>
        </div>
      </div>
    </div>
  );
}

import { useEffect, useMemo, useRef, useState } from "react";
import { api, type FileEntry, type GraphEntry, type NodeSpec, type SampleEntry, type SettingSpec } from "./api";
import type { NodeEntry, Pin } from "./doc";
import { settingError } from "./doc";
import { shortType, typeColor } from "./colors";
import { Modal } from "./components/Dialogs";
import { UPLOADS } from "./Upload";

export const DND_TYPE = "application/x-mocapflow-node";

// words people search with that the titles do not use
const SYNONYMS: Record<string, string[]> = {
  filter: ["filter", "low-pass", "lowpass", "butterworth", "smooth", "denois"],
  smooth: ["smooth", "low-pass", "filter", "denois"],
  load: ["load", "read", "open"], open: ["open", "read", "load"], import: ["import", "read"],
  save: ["save", "write", "export"], export: ["export", "write", "save"],
  plot: ["plot", "figure"], angle: ["angle", "euler", "rotation"],
};

/** How well ``spec`` matches the query ``q`` (every word in its title, category, id or doc; synonyms count): 0 = not at all. */
export function matchScore(spec: NodeSpec, q: string): number {
  const words = q.toLowerCase().split(/\s+/).filter(Boolean);
  if (!words.length) return 1;
  const title = `${spec.title} ${spec.category}`.toLowerCase();
  const rest = `${spec.id} ${spec.doc}`.toLowerCase();
  let score = 0;
  for (const w of words) {
    const alts = SYNONYMS[w] ?? [w];
    if (alts.some((a) => title.includes(a))) score += title.startsWith(w) ? 3 : 2;
    else if (alts.some((a) => rest.includes(a))) score += 1;
    else return 0;
  }
  return score;
}

/** The specs matching ``q``, best first (then in catalog order). */
export function searchSpecs(specs: NodeSpec[], q: string): NodeSpec[] {
  return specs.map((s, i) => ({ s, i, k: matchScore(s, q) })).filter((x) => x.k > 0).sort((a, b) => b.k - a.k || a.i - b.i).map((x) => x.s);
}

export function Palette({ specs, onAdd }: { specs: NodeSpec[]; onAdd: (type: string) => void }) {
  const [q, setQ] = useState("");
  const byCat = useMemo(() => {
    const m = new Map<string, NodeSpec[]>();
    for (const s of searchSpecs(specs, q)) {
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

/** The search popup opened by a double click on the canvas (or a wire dropped there: ``title`` says what fits). */
export function QuickAdd({ specs, x, y, title, onPick, onClose }: { specs: NodeSpec[]; x: number; y: number; title?: string; onPick: (type: string) => void; onClose: () => void }) {
  const [q, setQ] = useState("");
  const [sel, setSel] = useState(0);
  const list = useMemo(() => searchSpecs(specs, q).slice(0, 12), [specs, q]);
  const ref = useRef<HTMLInputElement>(null);
  useEffect(() => { ref.current?.focus(); }, []);
  return (
    <div className="quick-add" style={{ left: x, top: y }} data-testid="quick-add" onMouseDown={(e) => e.stopPropagation()}>
      {title && <div className="muted small-text" data-testid="quick-add-title">{title}</div>}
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
      {list.length === 0 && <div className="muted" data-testid="quick-add-none">no node {specs.length ? "matches" : "fits"}</div>}
    </div>
  );
}

/** Settings that name joints, markers or channels of the data: they get the names of the upstream data as choices. */
export const NAMES_SETTING = /^(joints?|markers?|labels?|channels?|segments?)$/;

function SettingField({ spec, value, onChange, onBrowse, names }: { spec: SettingSpec; value: unknown; onChange: (v: unknown) => void; onBrowse: () => void; names?: string[] }) {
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
        <input type="text" data-testid={tid} value={text} list={names?.length ? `names-${spec.name}` : undefined}
          onChange={(e) => { setText(e.target.value); onChange(e.target.value); }} />
        {spec.kind === "path" && <button data-testid={`browse-${spec.name}`} onClick={onBrowse}>…</button>}
        {names && names.length > 0 && (
          <>
            <datalist id={`names-${spec.name}`}>{names.map((n) => <option key={n} value={n} />)}</datalist>
            <select className="name-pick" data-testid={`pick-${spec.name}`} value="" title="names in the data that comes in"
              onChange={(e) => {
                if (!e.target.value) return;
                // a plural setting (comma-separated) adds the name; a singular one takes it
                const next = spec.name.endsWith("s") && text.trim() ? `${text.replace(/,\s*$/, "")},${e.target.value}` : e.target.value;
                setText(next); onChange(next);
              }}>
              <option value="">▾</option>
              {names.map((n) => <option key={n} value={n}>{n}</option>)}
            </select>
          </>
        )}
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

/** The first paragraph of a docstring (up to its first blank line), its wrapped lines joined into one. */
export function firstParagraph(doc: string): string {
  return doc.trim().split(/\n\s*\n/)[0].replace(/\s*\n\s*/g, " ");
}

/** Docstring text with its reST literals (````name````) set as code. */
function DocText({ text }: { text: string }) {
  return <>{text.split(/``(.+?)``/).map((part, i) => (i % 2 ? <code key={i}>{part}</code> : part))}</>;
}

export function SettingsPanel(props: {
  id: string; entry: NodeEntry; spec: NodeSpec | undefined; inputs: Pin[]; outputs: Pin[];
  hasRun: boolean;
  names?: string[]; // joint, marker or channel names of the data coming in (from the last run)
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
      {spec?.doc && <div className="doc" data-testid="node-doc"><DocText text={firstParagraph(spec.doc)} /></div>}
      {!entry.group && !spec && <div className="field-error">unknown node type {entry.type}: kept as a placeholder</div>}
      {spec?.settings.map((s) => (
        <SettingField
          key={s.name}
          spec={s}
          value={(entry.settings ?? {})[s.name] ?? s.default}
          onChange={(v) => props.onSetting(s.name, v)}
          onBrowse={() => setBrowse(s.name)}
          names={s.kind === "str" && NAMES_SETTING.test(s.name) ? props.names : undefined}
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

type Source = "workspace" | "uploaded" | "samples";
const SOURCES: [Source, string, string][] = [["workspace", "Workspace", "the workspace's folders"],
  ["uploaded", "Uploaded", `files uploaded through the workbench (${UPLOADS}/)`], ["samples", "Bundled samples", "recordings bundled with mocapflow (sample:...)"]];

/** Pick a path from the workspace, its uploaded files or the bundled samples; each file says where it comes from. */
export function FileBrowser({ initial, onPick, onClose }: { initial: string; onPick: (p: string) => void; onClose: () => void }) {
  const [dir, setDir] = useState(() => (initial && !initial.startsWith("sample:") && initial !== "." ? parentDir(initial) : ""));
  const [source, setSource] = useState<Source>(initial.startsWith("sample:") ? "samples" : "workspace");
  const [entries, setEntries] = useState<FileEntry[]>([]);
  const [samples, setSamples] = useState<SampleEntry[] | null>(null);
  const [err, setErr] = useState("");
  useEffect(() => {
    if (source === "samples") api.samples().then((r) => { setSamples(r.samples); setErr(""); }).catch((e) => setErr(String(e.message)));
    else api.files(dir).then((r) => { setEntries(r.entries); setErr(""); }).catch((e) => { setErr(e.status === 404 && dir === UPLOADS ? "nothing uploaded yet: use ⇪ files or ⇪ folder, or drop files on the page" : String(e.message)); setEntries([]); });
  }, [dir, source]);
  const go = (s: Source) => { setSource(s); if (s === "uploaded") setDir(UPLOADS); else if (s === "workspace" && dir.startsWith(UPLOADS)) setDir(""); };
  const shown = source === "samples" ? "sample:" : `/${dir}`;
  return (
    <Modal testid="file-browser" title={`${SOURCES.find((x) => x[0] === source)![1]}: ${shown}`} onClose={onClose}>
        <div className="row file-sources">
          {SOURCES.map(([s, label, tip]) => (
            <button key={s} className={"small" + (source === s ? " primary" : "")} data-testid={`files-source-${s}`} title={tip} onClick={() => go(s)}>{label}</button>
          ))}
        </div>
        {err && <div className="field-error" data-testid="file-browser-error">{err}</div>}
        <div className="file-list">
          {source === "samples" ? samples?.map((f) => (
            <div key={f.path} className="file-row" data-testid={`file-${f.path}`} onClick={() => onPick(f.path)}>
              📄 {f.name}<span className="muted"> {f.size} B · bundled sample</span>
            </div>
          )) : <>
            {dir && <div className="file-row dir" onClick={() => setDir(parentDir(dir))}>..</div>}
            {entries.map((f) => (
              <div key={f.path} className={"file-row" + (f.dir ? " dir" : "")} data-testid={`file-${f.path}`} data-origin={f.origin}
                onClick={() => (f.dir ? setDir(f.path) : onPick(f.path))}>
                {f.dir ? "📁 " : "📄 "}{f.name}<span className="muted">{!f.dir && ` ${f.size} B`}{f.origin === "uploaded" && " · uploaded"}</span>
              </div>
            ))}
          </>}
        </div>
        <div className="row">
          {source !== "samples" && <button onClick={() => onPick(dir || ".")}>Choose this folder</button>}
          <button onClick={onClose}>Cancel</button>
        </div>
    </Modal>
  );
}

export function OpenDialog({ onOpen, onClose }: { onOpen: (p: string) => void; onClose: () => void }) {
  const [graphs, setGraphs] = useState<GraphEntry[] | null>(null);
  const [err, setErr] = useState("");
  useEffect(() => { api.graphs().then((r) => setGraphs(r.graphs)).catch((e) => setErr(e.message)); }, []);
  return (
    <Modal testid="open-dialog" title="Open a graph" onClose={onClose}>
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
    </Modal>
  );
}

export function PromptDialog({ title, initial, onOk, onClose }: { title: string; initial: string; onOk: (v: string) => void; onClose: () => void }) {
  const [v, setV] = useState(initial);
  return (
    <Modal testid="prompt-dialog" title={title} onClose={onClose}>
        <input autoFocus data-testid="prompt-input" value={v} onChange={(e) => setV(e.target.value)}
          onKeyDown={(e) => { if (e.key === "Enter") onOk(v); if (e.key !== "Escape") e.stopPropagation(); }} />
        <div className="row">
          <button data-testid="prompt-ok" onClick={() => onOk(v)}>OK</button>
          <button onClick={onClose}>Cancel</button>
        </div>
    </Modal>
  );
}

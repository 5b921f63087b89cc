// Uploading one's own files into the workspace's data/uploads/ (PUT /api/uploads/<path>, docs/web-api.md):
// the buttons, files and folders dropped on the page or on a node, and the progress panel.
import { useCallback, useRef, useState } from "react";
import { token, type NodeSpec } from "./api";
import "./upload.css";

export const UPLOADS = "data/uploads";

/** A file to send and its path below data/uploads/ (a dropped or chosen folder's files keep theirs). */
export interface Picked { file: File; rel: string }

export interface UploadState {
  phase: "idle" | "sending" | "done" | "failed";
  files: number; done: number; bytes: number; sent: number; current: string;
  errors: string[]; paths: string[];
}
const IDLE: UploadState = { phase: "idle", files: 0, done: 0, bytes: 0, sent: 0, current: "", errors: [], paths: [] };

const enc = (p: string) => p.split("/").map(encodeURIComponent).join("/");
const hidden = (rel: string) => rel.split("/").some((p) => p.startsWith("."));

/** Send one file; resolves with its workspace path, rejects with the server's one-line error. */
function sendOne(p: Picked, onProgress: (loaded: number) => void): Promise<string> {
  return new Promise((resolve, reject) => {
    const xhr = new XMLHttpRequest();
    xhr.open("PUT", `/api/uploads/${enc(p.rel)}`);
    xhr.setRequestHeader("Authorization", `Bearer ${token()}`);
    xhr.setRequestHeader("Content-Type", "application/octet-stream");
    xhr.upload.onprogress = (e) => onProgress(e.loaded);
    xhr.onload = () => {
      let body: { path?: string; error?: string } = {};
      try { body = JSON.parse(xhr.responseText); } catch { /* not JSON */ }
      if (xhr.status >= 200 && xhr.status < 300 && body.path) resolve(body.path);
      else reject(new Error(`${p.rel}: ${body.error || `HTTP ${xhr.status}`}`));
    };
    xhr.onerror = () => reject(new Error(`${p.rel}: the connection failed`));
    xhr.send(p.file);
  });
}

/** The files of a file input (a folder input's keep their path inside the folder chosen); hidden ones left out. */
export function pickedFromInput(list: FileList | null): Picked[] {
  return [...(list ?? [])].map((f) => ({ file: f, rel: f.webkitRelativePath || f.name })).filter((p) => !hidden(p.rel));
}

function readAll(dir: FileSystemDirectoryEntry): Promise<FileSystemEntry[]> {
  const reader = dir.createReader(), out: FileSystemEntry[] = [];
  return new Promise((resolve, reject) => {
    const next = () => reader.readEntries((batch) => { if (!batch.length) resolve(out); else { out.push(...batch); next(); } }, reject);
    next();
  });
}

async function walk(entry: FileSystemEntry, out: Picked[]): Promise<void> {
  if (entry.name.startsWith(".")) return;
  if (entry.isDirectory) {
    for (const child of await readAll(entry as FileSystemDirectoryEntry)) await walk(child, out);
  } else if (entry.isFile) {
    const file = await new Promise<File>((res, rej) => (entry as FileSystemFileEntry).file(res, rej));
    out.push({ file, rel: entry.fullPath.replace(/^\/+/, "") });
  }
}

/** The setting of node ``id`` that files dropped on it set: a path setting (Read file) takes the first file,
 * a source's ``pattern`` (Dataset folder, Gait trials) the folder they went to; ``null`` for other nodes. */
export interface DropTarget { id: string; setting: string; folder: boolean }
export function dropTarget(id: string, spec: NodeSpec): DropTarget | null {
  const path = spec.settings.find((s) => s.kind === "path");
  if (path) return { id, setting: path.name, folder: false };
  return spec.kind === "source" && spec.settings.some((s) => s.name === "pattern") ? { id, setting: "pattern", folder: true } : null;
}

/** The deepest folder holding every one of ``paths`` (workspace-relative). */
export function commonFolder(paths: string[]): string {
  const split = paths.map((p) => p.split("/").slice(0, -1));
  const out: string[] = [];
  for (let i = 0; split.every((s) => i < s.length && s[i] === split[0][i]); i++) out.push(split[0][i]);
  return out.join("/");
}

/** Whether a drag carries files from outside the page (not a node from the palette). */
export const isFileDrag = (dt: DataTransfer | null) => !!dt && [...dt.types].includes("Files");

/** The files of a drop: a dropped folder's files with their paths inside it. Must be called during the drop event. */
export function pickedFromDrop(dt: DataTransfer): Promise<Picked[]> {
  const items = [...dt.items].filter((i) => i.kind === "file");
  const taken = items.map((i) => ({ entry: i.webkitGetAsEntry?.() ?? null, file: i.getAsFile() })); // now: they go after the event
  return (async () => {
    const out: Picked[] = [];
    for (const { entry, file } of taken) {
      if (entry?.isDirectory) await walk(entry, out);
      else if (file) out.push({ file, rel: file.name });
    }
    return out;
  })();
}

/** Send files one after the other, by path; ``state`` says how far it got, what went and what was refused. */
export function useUploads(setStatus: (s: string) => void) {
  const [state, setState] = useState<UploadState>(IDLE);
  const busy = useRef(false);
  const upload = useCallback(async (chosen: Picked[]): Promise<string[]> => {
    const picked = [...chosen].sort((a, b) => (a.rel < b.rel ? -1 : a.rel > b.rel ? 1 : 0)); // a folder's entries come in any order
    if (!picked.length) { setStatus("nothing to upload (hidden files are left out)"); return []; }
    if (busy.current) { setStatus("an upload is under way: wait for it to end"); return []; }
    busy.current = true;
    const bytes = picked.reduce((s, p) => s + p.file.size, 0);
    let st: UploadState = { ...IDLE, phase: "sending", files: picked.length, bytes };
    setState(st);
    let before = 0;
    for (const p of picked) {
      st = { ...st, current: p.rel };
      setState(st);
      try {
        const path = await sendOne(p, (loaded) => setState((s) => ({ ...s, sent: before + loaded })));
        st = { ...st, paths: [...st.paths, path] };
      } catch (e) {
        st = { ...st, errors: [...st.errors, String((e as Error).message ?? e)] };
      }
      before += p.file.size;
      st = { ...st, done: st.done + 1, sent: before };
      setState(st);
    }
    st = { ...st, phase: st.errors.length ? "failed" : "done", current: "" };
    setState(st);
    busy.current = false;
    setStatus(st.errors.length ? `upload: ${st.errors.length} of ${st.files} files refused: ${st.errors[0]}`
      : `uploaded ${st.files} file${st.files === 1 ? "" : "s"} to ${commonFolder(st.paths)}/`);
    return st.paths;
  }, [setStatus]);
  const dismiss = useCallback(() => { if (!busy.current) setState(IDLE); }, []);
  return { state, upload, dismiss };
}

const mib = (b: number) => `${(b / 2 ** 20).toFixed(1)} MiB`;

/** The buttons that choose files or a folder to upload. */
export function UploadButtons({ onPicked }: { onPicked: (p: Picked[]) => void }) {
  const files = useRef<HTMLInputElement>(null), folder = useRef<HTMLInputElement>(null);
  const take = (e: React.ChangeEvent<HTMLInputElement>) => { onPicked(pickedFromInput(e.target.files)); e.target.value = ""; };
  return (
    <span className="upload-buttons">
      <button className="small" data-testid="upload-files" title={`upload files into ${UPLOADS}/ (or drop them on the page or on a Read file node)`}
        onClick={() => files.current?.click()}>⇪ files</button>
      <button className="small" data-testid="upload-folder" title={`upload a folder into ${UPLOADS}/, keeping its sub-folders`}
        onClick={() => folder.current?.click()}>⇪ folder</button>
      <input ref={files} type="file" multiple hidden data-testid="upload-files-input" onChange={take} />
      <input ref={folder} type="file" hidden data-testid="upload-folder-input" onChange={take}
        {...({ webkitdirectory: "", directory: "" } as Record<string, string>)} />
    </span>
  );
}

/** Progress of the upload under way (bytes sent of all files), then what arrived and what was refused. */
export function UploadProgress({ state, onClose }: { state: UploadState; onClose: () => void }) {
  if (state.phase === "idle") return null;
  const pct = state.bytes ? Math.round((100 * state.sent) / state.bytes) : 100;
  return (
    <div className="upload-panel" data-testid="upload-progress" data-phase={state.phase} role="status">
      <div className="upload-head">
        <span>{state.phase === "sending" ? `uploading ${state.done + 1} of ${state.files}: ${state.current}`
          : `${state.paths.length} of ${state.files} file${state.files === 1 ? "" : "s"} uploaded to ${(state.paths.length && commonFolder(state.paths)) || UPLOADS}/`}</span>
        {state.phase !== "sending" && <button className="small" data-testid="upload-close" onClick={onClose}>✕</button>}
      </div>
      <progress data-testid="upload-bar" max={100} value={pct} />
      <div className="muted small-text">{mib(state.sent)} of {mib(state.bytes)} ({pct} %)</div>
      {state.errors.map((e) => <div key={e} className="field-error" data-testid="upload-error">{e}</div>)}
    </div>
  );
}

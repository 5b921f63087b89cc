// The HTTP/WebSocket client of the workbench API (docs/web-api.md).
import type { Preview } from "./preview";

export interface PinSpec { name: string; type: string; optional: boolean; doc: string }
export interface SettingSpec {
  name: string;
  kind: "float" | "int" | "bool" | "str" | "enum" | "path";
  default: unknown;
  min: number | null;
  max: number | null;
  choices: string[] | null;
  doc: string;
}
export interface NodeSpec {
  id: string; version: number; title: string; category: string; doc: string;
  kind: "function" | "source" | "sink";
  inputs: PinSpec[]; outputs: PinSpec[]; settings: SettingSpec[]; origin: string;
}
export interface Visualiser { name: string; title: string; types: string[]; origin: string; module: string }
export interface Catalog {
  nodes: NodeSpec[];
  visualisers?: Visualiser[];
  types: { name: string; parent: string | null; description: string }[];
  categories: string[];
}
export interface Problem { node: string | null; pin: string | null; message: string }
/** The ``data`` of a run event, by kind (``mocapflow.flow.events``). */
export interface RunEventData {
  status?: string; // run-finished
  total?: number | null; final?: boolean; // items
  error?: string; traceback?: string; cause?: string; // failed, skipped, cancelled
  value?: number; max?: number; // progress
  level?: string; message?: string; category?: string; // log (a warning's category: FormatWarning, UserWarning...)
}
export interface RunEvent {
  kind: string; run_id: string; node: string | null; item: number | null; time: number;
  data: RunEventData | null;
}
/** One run of the server's recent runs (GET /api/runs). */
export interface RunSummary {
  run_id: string; status: string; name: string; started: number; ended: number | null;
  jobs: Record<string, number>; items: number;
  total: number | null; // the stream's item count once known (before its end when the sources know it)
  total_final: boolean;
}
/** One node's jobs in the server's aggregated run state: per-item jobs by their state now, its once-only job's state. */
export interface NodeTally {
  per_item: boolean; counts: Record<string, number>; once: string | null; progress: [number, number] | null; warnings: number;
}
/** The server's aggregated state of a run (``state`` of GET /api/runs/{id}, and of each batched WebSocket message). */
export interface RunState {
  version: number; through: number; status: string; items: number; total: number | null; total_final: boolean;
  jobs: Record<string, number>; event_count: number; notes_dropped: number;
  nodes: Record<string, NodeTally>; // all of them in GET /api/runs/{id}, those that changed in a batch
}
/** What a run runs: node paths with one job per item, with one job, and per-item sinks (one more job: their result). */
export interface RunPlan { per_item: string[]; once: string[]; results: string[] }
export interface OutputSummary { type: string; summary: string; items: number | null }
export interface GraphEntry { path: string; name: string; modified: number }
/** A workspace file or folder; ``origin``: uploaded (under data/uploads/) or workspace. */
export interface FileEntry { name: string; path: string; dir: boolean; size: number | null; origin?: "workspace" | "uploaded" }
/** A recording bundled with mocapflow, named in graphs as ``path`` ("sample:c3d/..."). */
export interface SampleEntry { name: string; path: string; size: number }

const TOKEN_KEY = "mocapflow.token";

/** Read ``?token=`` once, keep it in sessionStorage and take it out of the address bar. */
export function initToken(): string {
  const url = new URL(window.location.href);
  const fromUrl = url.searchParams.get("token");
  if (fromUrl) {
    sessionStorage.setItem(TOKEN_KEY, fromUrl);
    url.searchParams.delete("token");
    window.history.replaceState(null, "", url.pathname + url.search + url.hash);
  }
  return sessionStorage.getItem(TOKEN_KEY) ?? "";
}

export function token(): string {
  return sessionStorage.getItem(TOKEN_KEY) ?? "";
}

export class ApiError extends Error {
  status: number;
  problems: Problem[];
  constructor(status: number, message: string, problems: Problem[] = []) {
    super(message);
    this.status = status;
    this.problems = problems;
  }
}

async function request<T>(method: string, path: string, body?: unknown): Promise<T> {
  const headers: Record<string, string> = { Authorization: `Bearer ${token()}` };
  if (body !== undefined) headers["Content-Type"] = "application/json";
  const res = await fetch(path, { method, headers, body: body === undefined ? undefined : JSON.stringify(body) });
  const text = await res.text();
  let data: unknown = null;
  try { data = text ? JSON.parse(text) : null; } catch { data = null; }
  if (!res.ok) {
    const body = (data ?? {}) as { error?: string; problems?: Problem[] };
    throw new ApiError(res.status, body.error || `${method} ${path}: HTTP ${res.status}`, body.problems || []);
  }
  return data as T;
}

const enc = (p: string) => p.split("/").map(encodeURIComponent).join("/");

export const api = {
  catalog: () => request<Catalog>("GET", "/api/catalog"),
  assignable: () => request<{ pairs: Record<string, string[]> }>("GET", "/api/types/assignable"),
  graphs: () => request<{ graphs: GraphEntry[] }>("GET", "/api/graphs"),
  graph: (path: string) => request<unknown>("GET", `/api/graphs/${enc(path)}`),
  saveGraph: (path: string, doc: unknown) =>
    request<{ path: string; problems: Problem[] }>("PUT", `/api/graphs/${enc(path)}`, doc),
  validate: (doc: unknown) => request<{ problems: Problem[] }>("POST", "/api/graphs/validate", doc),
  startRun: (doc: unknown, targets?: string[]) =>
    request<{ run_id: string; plan: RunPlan }>("POST", "/api/runs", { graph: doc, executor: "threads", ...(targets ? { targets } : {}) }),
  runs: () => request<{ runs: RunSummary[] }>("GET", "/api/runs"),
  run: (id: string) => request<RunSummary & { plan: RunPlan; state: RunState; notes: RunEvent[] }>("GET", `/api/runs/${id}?events=false`),
  cancel: (id: string) => request<{ ok: boolean }>("POST", `/api/runs/${id}/cancel`),
  results: (id: string) =>
    request<{ status: string; items: number; outputs: Record<string, OutputSummary>; per_item: Record<string, boolean> }>("GET", `/api/runs/${id}/results`),
  preview: (id: string, output: string, item = 0, maxPoints = 2000) =>
    request<Preview>("GET", `/api/runs/${id}/preview?output=${encodeURIComponent(output)}&item=${item}&max_points=${maxPoints}`),
  files: (dir: string) => request<{ path: string; entries: FileEntry[] }>("GET", `/api/files?path=${encodeURIComponent(dir)}`),
  samples: () => request<{ samples: SampleEntry[] }>("GET", "/api/samples"),
};

/** One message of a run's batched event stream: the state that changed and the new notes (failed, log, items, run events). */
export interface RunBatch { state: RunState; events: RunEvent[] }

/** WebSocket messages received by this page (for the benchmarks and tests). */
export const wsStats = { messages: 0 };

/** Subscribe to the batched events of a run (at most one message every ~100 ms); returns a function that closes the socket. */
export function runEvents(runId: string, onBatch: (b: RunBatch) => void, onClose: () => void): () => void {
  const proto = window.location.protocol === "https:" ? "wss" : "ws";
  const ws = new WebSocket(`${proto}://${window.location.host}/api/runs/${runId}/events?batch=1&token=${encodeURIComponent(token())}`);
  let closed = false;
  ws.onmessage = (m) => {
    wsStats.messages++;
    let b: RunBatch;
    try { b = JSON.parse(m.data); } catch { return; /* ignore a malformed frame */ }
    onBatch(b);
  };
  ws.onclose = () => { if (!closed) { closed = true; onClose(); } };
  ws.onerror = () => { /* onclose follows */ };
  return () => { closed = true; ws.close(); };
}

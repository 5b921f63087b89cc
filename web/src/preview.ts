// The preview payloads of GET /api/runs/{id}/preview (docs/web-api.md, "Runs"), one type per kind.
import { api } from "./api";

export type Num = number | null; // NaN and infinities arrive as null
export type Vec3 = [Num, Num, Num];
export type Axis = "x" | "y" | "z";

interface Timed { t: number[] }

export interface MotionPreview extends Timed {
  kind: "motion"; name: string; rate: number; start: number; frames: number; unit: string; up: Axis;
  joints: string[]; parents: (number | null)[]; orders: string[];
  euler_deg: Record<string, Vec3[]>;
  quat: Record<string, ([Num, Num, Num, Num] | null)[]>;
  positions: (Vec3 | null)[][]; // [frame][joint]
  channels?: ChannelsPreview; analogs?: ChannelsPreview; events?: EventRow[]; // a recording's, beside its motion
}
/** A stored event of a recording (a C3D's EVENT group): time (s), side (its context), label. */
export interface EventRow { time_s: number; side: string; event: string }
export interface ChannelsPreview extends Timed {
  kind: "channels"; series: Record<string, Num[]>; unit: string; samples: number;
  units?: Record<string, string>; // per series, when they differ (a recording's channels)
  quat_series?: Record<string, Num[]>;
}
export interface MarkersPreview extends Timed {
  kind: "markers"; rate: number; start: number; frames: number; unit: string; up: Axis;
  labels: string[]; positions: (Vec3 | null)[][]; // [frame][marker]
  // gap-filled samples: per marker (labels order) its runs [first, last] of frames (indices into positions,
  // inclusive); null when never filled (absent from older servers)
  filled?: [number, number][][] | null;
  channels?: ChannelsPreview; // the recording's model outputs (angles, forces, ...), when it has some
  analogs?: ChannelsPreview; // the recording's analog channels (force plates, EMG), on their own time axis
  events?: EventRow[]; // the recording's stored events
}
export type Cell = number | string | boolean | null;
export interface TablePreview { kind: "table"; columns: string[]; rows: Record<string, Cell>[] }
export interface ImagePreview { kind: "image"; mime: string; data: string; path: string; text?: string }
export interface TextPreview { kind: "text"; text: string }

/** What the preview of one item of a per-item output also says: which item, of how many, from which file when known. */
export interface ItemInfo { item?: number; items?: number; source?: string | null }
export type Preview = (MotionPreview | ChannelsPreview | MarkersPreview | TablePreview | ImagePreview | TextPreview) & ItemInfo;
export type TimedPreview = MotionPreview | ChannelsPreview | MarkersPreview;

/** Where a view's data comes from: an output of the last run (``node.pin``, a group's inner path) and an item. */
export interface ViewSource { output: string; label: string; item: number; type?: string }

const previewCache = new Map<string, Promise<Preview>>();

/** The preview of ``s`` in run ``runId``, fetched once per run, output and item. */
export function fetchPreview(runId: string, s: ViewSource): Promise<Preview> {
  const key = `${runId}|${s.output}|${s.item}`;
  let p = previewCache.get(key);
  if (!p) {
    p = api.preview(runId, s.output, s.item, 2000);
    p.catch(() => previewCache.delete(key));
    previewCache.set(key, p);
  }
  return p;
}

export function isTimed(p: Preview | null | undefined): p is TimedPreview {
  return !!p && (p.kind === "motion" || p.kind === "channels" || p.kind === "markers");
}

/** The time of each of ``n`` frames of a (possibly downsampled) preview. */
export function timesOf(pv: TimedPreview, n: number): number[] {
  if (Array.isArray(pv.t) && pv.t.length === n) return pv.t;
  const rate = pv.kind === "channels" ? 1 : Number(pv.rate) || 1;
  const start = pv.kind === "channels" ? 0 : Number(pv.start) || 0;
  const frames = pv.kind === "channels" ? n : Number(pv.frames) || n;
  const step = n > 1 && frames > n ? (frames - 1) / (n - 1) : 1;
  const out = new Array<number>(n);
  for (let i = 0; i < n; i++) out[i] = start + (i * step) / rate;
  return out;
}

// Time plots (uPlot): a motion's Euler angles or stored quaternions per joint, the channels of a
// recording (MOT/STO coordinates, model outputs, analogs) and marker coordinates, chosen with a search.
// A missing sample is a gap in the line; a gap-filled marker sample (the preview's `filled` runs) is drawn
// dashed in a lighter shade of its line's colour, by a companion series; the plot shares the time cursor.
import { useEffect, useMemo, useRef, useState } from "react";
import uPlot from "uplot";
import "uplot/dist/uPlot.min.css";
import { seriesColor } from "../colors";
import { timeCursor } from "../runStore";
import { type ChannelsPreview, type MotionPreview, type Num, type Preview, type ViewSource, timesOf } from "../preview";

/** A signal to plot; ``filled``: its gap-filled samples (the rest null), drawn apart in the filled style. */
export interface Series { label: string; t: number[]; v: (Num | undefined)[]; unit: string; filled?: Num[] }

/** The channel previews in ``p`` (a channels preview, or a marker set's model outputs). */
function channelsIn(p: Preview): ChannelsPreview | null {
  return p.kind === "channels" ? p : p.kind === "markers" ? p.channels ?? null : null;
}

/** What can be picked in ``previews``: channel names, then marker labels (once each). */
export function pickable(previews: (Preview | null)[]): { channels: string[]; markers: string[] } {
  const ch = new Set<string>(), mk = new Set<string>();
  for (const p of previews) {
    if (!p) continue;
    const c = channelsIn(p);
    if (c) for (const k of Object.keys(c.series)) ch.add(k);
    if (p.kind === "markers") for (const l of p.labels) mk.add(l);
  }
  return { channels: [...ch], markers: [...mk] };
}

/** The signals of a preview: Euler angles (or the stored quaternion components) of one joint, the picked
 * channels (a quaternion channel's components in quaternion mode) and the picked markers' coordinates. */
function seriesOf(pv: Preview, label: string, joint: string, quat: boolean, picked: Set<string>): Series[] {
  if (pv.kind === "motion") return motionSeries(pv, label, joint, quat);
  const out: Series[] = [];
  const c = channelsIn(pv);
  if (c) {
    const src = quat && c.quat_series ? c.quat_series : c.series;
    for (const [name, v] of Object.entries(src)) {
      const base = quat && c.quat_series ? name.replace(/\.[wxyz]$/, "") : name;
      const baseSeries = Object.keys(c.series).find((k) => k === base || k.startsWith(base + "."));
      if (!picked.has(name) && !(baseSeries && picked.has(baseSeries)) && !picked.has(base)) continue;
      out.push({ label: `${label} ${name}`, t: c.t, v, unit: quat ? "quaternion" : c.units?.[name] ?? c.unit });
    }
  }
  if (pv.kind === "markers") {
    const t = timesOf(pv, pv.positions.length);
    pv.labels.forEach((m, j) => {
      if (!picked.has(m)) return;
      const runs = pv.filled?.[j];
      for (let k = 0; k < 3; k++) {
        const v = pv.positions.map((f) => f?.[j]?.[k] ?? null);
        out.push({ label: `${label} ${m} ${"xyz"[k]}`, t, unit: pv.unit, ...(runs?.length ? splitFilled(v, runs) : { v }) });
      }
    });
  }
  return out;
}

/** ``v`` split at the filled ``runs`` ([first, last] sample indices): ``v`` measured only, ``filled`` the
 * filled samples and the measured sample on each side (so the two lines join), null elsewhere. */
function splitFilled(v: Num[], runs: [number, number][]): { v: Num[]; filled: Num[] } {
  const measured = v.slice();
  const filled: Num[] = new Array(v.length).fill(null);
  for (const [a, b] of runs) {
    for (let i = Math.max(0, a - 1); i <= Math.min(v.length - 1, b + 1); i++) filled[i] = v[i];
    for (let i = Math.max(0, a); i <= Math.min(v.length - 1, b); i++) measured[i] = null;
  }
  return { v: measured, filled };
}

/** ``series`` and, after them, one companion per series with filled samples; ``filledOf[i]``: for a companion,
 * the index of the series whose filled samples it draws. */
function withFilled(series: Series[]): { all: Series[]; filledOf: (number | undefined)[] } {
  const all: Series[] = [...series];
  const filledOf: (number | undefined)[] = series.map(() => undefined);
  series.forEach((s, i) => {
    if (!s.filled) return;
    all.push({ label: `${s.label} filled`, t: s.t, v: s.filled, unit: s.unit });
    filledOf.push(i);
  });
  return { all, filledOf };
}

/** ``hex`` (#rrggbb) mixed with white: the lighter shade a line's filled samples are drawn in. */
function lighter(hex: string, f = 0.4): string {
  const n = parseInt(hex.slice(1), 16);
  const mix = (c: number) => Math.round(c + (255 - c) * f).toString(16).padStart(2, "0");
  return `#${mix(n >> 16)}${mix((n >> 8) & 255)}${mix(n & 255)}`;
}

function motionSeries(pv: MotionPreview, label: string, joint: string, quat: boolean): Series[] {
  if (quat) {
    const qs = pv.quat?.[joint];
    if (!qs) return [];
    const t = timesOf(pv, qs.length);
    return [0, 1, 2, 3].map((k) => ({ label: `${label} ${joint} q${"wxyz"[k]}`, t, v: qs.map((q) => q?.[k] ?? null), unit: "quaternion" }));
  }
  const rows = pv.euler_deg?.[joint];
  if (!rows) return [];
  const t = timesOf(pv, rows.length);
  const axes = (pv.orders?.[pv.joints.indexOf(joint)] || "ZXY").toLowerCase();
  return [0, 1, 2].map((k) => ({ label: `${label} ${joint} ${axes[k] ?? k}`, t, v: rows.map((r) => r[k]), unit: "deg" }));
}

/** One shared x axis for several series (union of their times). A sample a series lacks there is
 * `undefined` (uPlot joins across it); a missing value (`null`) stays a gap. */
export function align(series: Series[]): uPlot.AlignedData {
  if (!series.length) return [[]];
  const t0 = series[0].t;
  const same = series.every((s) => s.t === t0 || (s.t.length === t0.length && s.t[0] === t0[0] && s.t[s.t.length - 1] === t0[t0.length - 1]));
  if (same) return [t0, ...series.map((s) => s.v)] as uPlot.AlignedData;
  const xs = [...new Set(series.flatMap((s) => s.t))].sort((a, b) => a - b);
  const index = new Map(xs.map((x, i) => [x, i]));
  const ys = series.map((s) => {
    const out: (Num | undefined)[] = new Array(xs.length).fill(undefined);
    s.t.forEach((t, i) => { out[index.get(t)!] = s.v[i]; });
    return out;
  });
  return [xs, ...ys] as uPlot.AlignedData;
}
function wheelZoomPlugin(): uPlot.Plugin {
  return {
    hooks: {
      ready: (u) => {
        const over = u.over;
        over.addEventListener("wheel", (e) => {
          e.preventDefault();
          const x0 = u.scales.x.min!, x1 = u.scales.x.max!;
          const at = u.posToVal(e.offsetX, "x");
          const f = e.deltaY < 0 ? 0.8 : 1.25;
          u.setScale("x", { min: at - (at - x0) * f, max: at + (x1 - at) * f });
        }, { passive: false });
        // shift + drag pans
        over.addEventListener("mousedown", (e) => {
          if (!e.shiftKey) return;
          e.stopPropagation(); e.preventDefault();
          const x0 = u.scales.x.min!, x1 = u.scales.x.max!;
          const start = e.clientX;
          const per = (x1 - x0) / u.bbox.width * devicePixelRatio;
          const move = (m: MouseEvent) => { const d = (m.clientX - start) * per; u.setScale("x", { min: x0 - d, max: x1 - d }); };
          const up = () => { window.removeEventListener("mousemove", move); window.removeEventListener("mouseup", up); };
          window.addEventListener("mousemove", move);
          window.addEventListener("mouseup", up);
        }, true);
      },
    },
  };
}

/** Build a uPlot time plot; exported for the benchmark. ``filledOf[i]`` (when given) makes series ``i`` draw the
 * filled samples of series ``filledOf[i]``: dashed, lighter, shown and hidden with it, one "filled" legend entry. */
export function makePlot(el: HTMLElement, labels: string[], data: uPlot.AlignedData, width: number, height: number, viewId: string, unit = "deg",
  filledOf: (number | undefined)[] = []): uPlot {
  let cursorT = timeCursor.get();
  const line = (l: string, i: number): uPlot.Series => {
    const base = filledOf[i];
    if (base === undefined) return { label: l, stroke: seriesColor(i), width: 1, spanGaps: false };
    return { label: l, stroke: lighter(seriesColor(base)), width: 1.5, dash: [5, 3], spanGaps: false, class: "mf-filled" };
  };
  const companions = filledOf.some((b) => b !== undefined);
  const opts: uPlot.Options = {
    width, height,
    pxAlign: false,
    scales: { x: { time: false } },
    axes: [
      { stroke: "#aaa", grid: { stroke: "#333" }, label: "time (s)" },
      { stroke: "#aaa", grid: { stroke: "#333" }, label: unit },
    ],
    series: [{ label: "t" }, ...labels.map(line)],
    cursor: { drag: { x: true, y: false } },
    legend: { show: true, live: false },
    plugins: [wheelZoomPlugin()],
    hooks: {
      // a companion is shown exactly when its series is (legend clicks, isolating with ctrl)
      setSeries: companions ? [(u, i, o) => {
        if (i === null || o.show === undefined) return;
        const base = filledOf[i - 1];
        if (base !== undefined) { if (u.series[i].show !== u.series[base + 1].show) u.setSeries(i, { show: u.series[base + 1].show }); return; }
        filledOf.forEach((b, c) => { if (b === i - 1 && u.series[c + 1].show !== o.show) u.setSeries(c + 1, { show: o.show }); });
      }] : [],
      setCursor: [(u) => {
        const i = u.cursor.idx;
        if (i !== null && i !== undefined && u.cursor.left !== undefined && u.cursor.left >= 0) {
          const t = u.posToVal(u.cursor.left, "x");
          cursorT = t;
          timeCursor.set(t, viewId);
        }
      }],
      draw: [(u) => {
        const x = u.valToPos(cursorT, "x", true);
        if (x < u.bbox.left || x > u.bbox.left + u.bbox.width) return;
        const ctx = u.ctx;
        ctx.save();
        ctx.strokeStyle = "#ffcc00"; ctx.lineWidth = 1.5 * devicePixelRatio;
        ctx.beginPath(); ctx.moveTo(x, u.bbox.top); ctx.lineTo(x, u.bbox.top + u.bbox.height); ctx.stroke();
        ctx.restore();
      }],
    },
  };
  const u = new uPlot(opts, data, el);
  if (companions) u.root.querySelector(".u-legend tbody")?.appendChild(filledKey());
  const unsub = timeCursor.subscribe((t, src) => { if (src !== viewId) { cursorT = t; u.redraw(false, false); } });
  const destroy = u.destroy.bind(u);
  u.destroy = () => { unsub(); destroy(); };
  return u;
}

/** The legend entry of the filled style (the companions' own entries are hidden by their class). */
function filledKey(): HTMLElement {
  const row = document.createElement("tr");
  row.className = "u-series mf-filled-key";
  row.dataset.testid = "plot-filled-key";
  row.title = "gap-filled samples (Fill gaps): dashed, in a lighter shade of the line's colour; a gap is left blank";
  const th = row.appendChild(document.createElement("th"));
  th.appendChild(document.createElement("div")).className = "u-marker";
  th.appendChild(document.createElement("div")).className = "u-label";
  (th.lastChild as HTMLElement).textContent = "filled";
  return row;
}

/** The uPlot of each time plot on screen, by view id (for the browser tests). */
const plots = new Map<string, uPlot>();
export function plotOf(viewId: string): uPlot | undefined { return plots.get(viewId); }

const DEFAULT_CHANNELS = 6;

/** A searchable list of names with a check box each. */
function Picker({ names, picked, onChange, what }: { names: string[]; picked: Set<string>; onChange: (s: Set<string>) => void; what: string }) {
  const [open, setOpen] = useState(false);
  const [q, setQ] = useState("");
  const shown = names.filter((n) => n.toLowerCase().includes(q.toLowerCase()));
  return (
    <span className="picker">
      <button className="small" data-testid="plot-pick" onClick={() => setOpen((o) => !o)} title={`choose the ${what} to plot`}>
        {what}: {picked.size}/{names.length} ▾
      </button>
      {open && (
        <div className="picker-pop" data-testid="plot-pick-pop">
          <input autoFocus data-testid="plot-pick-search" placeholder={`search ${what}…`} value={q} onChange={(e) => setQ(e.target.value)}
            onKeyDown={(e) => { if (e.key === "Escape") setOpen(false); e.stopPropagation(); }} />
          <div className="row">
            <button className="small" onClick={() => onChange(new Set([...picked, ...shown]))}>all shown</button>
            <button className="small" onClick={() => onChange(new Set([...picked].filter((n) => !shown.includes(n))))}>none</button>
          </div>
          <div className="picker-list">
            {shown.map((n) => (
              <label key={n} className="picker-item" data-testid={`plot-pick-item-${n}`}>
                <input type="checkbox" checked={picked.has(n)} onChange={(e) => { const s = new Set(picked); if (e.target.checked) s.add(n); else s.delete(n); onChange(s); }} /> {n}
              </label>
            ))}
          </div>
        </div>
      )}
    </span>
  );
}

export function TimePlot({ viewId, previews, sources }: { viewId: string; previews: (Preview | null)[]; sources: ViewSource[] }) {
  const joints = useMemo(() => {
    const s = new Set<string>();
    for (const p of previews) if (p?.kind === "motion") for (const j of p.joints ?? []) if (p.euler_deg?.[j]) s.add(j);
    return [...s];
  }, [previews]);
  const names = useMemo(() => pickable(previews), [previews]);
  const allNames = useMemo(() => [...names.channels, ...names.markers], [names]);
  // Euler angles or quaternions: motions, and channels of quaternions
  const modes = joints.length > 0 || previews.some((p) => p?.kind === "channels" && p.quat_series);
  const [joint, setJoint] = useState<string>("");
  const [quat, setQuat] = useState(false);
  const [picked, setPicked] = useState<Set<string>>(new Set());
  useEffect(() => { if (!joints.includes(joint) && joints.length) setJoint(pickJoint(previews, joints)); }, [joints, joint, previews]);
  useEffect(() => {
    // first the channels (a few), else the first marker
    setPicked((old) => {
      const kept = [...old].filter((n) => allNames.includes(n));
      if (kept.length) return new Set(kept);
      return new Set(names.channels.length ? names.channels.slice(0, DEFAULT_CHANNELS) : names.markers.slice(0, 1));
    });
  }, [allNames, names]);
  const el = useRef<HTMLDivElement>(null);
  const series = useMemo(() => previews.flatMap((p, i) => (p ? seriesOf(p, sources[i]?.label ?? `s${i}`, joint, quat, picked) : [])), [previews, sources, joint, quat, picked]);
  useEffect(() => {
    if (!el.current || !series.length) return;
    // the plot takes what the view leaves after its header and the legend (measured once drawn)
    let legend = 17 * Math.ceil(series.length / 2);
    const { all, filledOf } = withFilled(series);
    const height = () => {
      const wrap = el.current?.parentElement;
      const head = wrap?.querySelector(".plot-head") as HTMLElement | null;
      return Math.max(120, (wrap?.clientHeight || 260) - (head?.offsetHeight ?? 20) - legend - 8);
    };
    const units = [...new Set(series.map((s) => s.unit).filter(Boolean))];
    const u = makePlot(el.current, all.map((s) => s.label), align(all), Math.max(300, el.current.clientWidth || 500), height(), viewId, units.join(", "), filledOf);
    plots.set(viewId, u);
    const fit = () => {
      if (!el.current) return;
      legend = (u.root.querySelector(".u-legend") as HTMLElement | null)?.offsetHeight ?? legend;
      u.setSize({ width: Math.max(300, el.current.clientWidth), height: height() });
    };
    const raf = requestAnimationFrame(fit); // once laid out, the legend's height is known
    const ro = new ResizeObserver(fit);
    ro.observe(el.current.parentElement!);
    return () => { cancelAnimationFrame(raf); ro.disconnect(); u.destroy(); if (plots.get(viewId) === u) plots.delete(viewId); };
  }, [series, viewId]);
  return (
    <div className="plot-wrap">
      <div className="plot-head">
        {joints.length > 0 && (
          <select className="small" data-testid="plot-joint" value={joint} onChange={(e) => setJoint(e.target.value)}>
            {joints.map((j) => <option key={j}>{j}</option>)}
          </select>
        )}
        {modes && (
          <select className="small" data-testid="plot-mode" value={quat ? "quat" : "deg"} onChange={(e) => setQuat(e.target.value === "quat")}>
            <option value="deg">Euler angles (°)</option>
            <option value="quat">quaternion</option>
          </select>
        )}
        {allNames.length > 1 && <Picker names={allNames} picked={picked} onChange={setPicked} what={names.channels.length ? "channels" : "markers"} />}
        <span className="muted small-text" title="drag: zoom · wheel: zoom · shift+drag: pan · double-click: reset"> zoom: drag or wheel · pan: shift+drag</span>
      </div>
      <div ref={el} className="plot" data-testid="plot" />
      {!series.length && <div className="muted" data-testid="plot-empty">nothing to plot{allNames.length ? ": pick a channel or marker above" : ""}</div>}
    </div>
  );
}

/** The joint with the most motion, so that the first plot shows something. */
function pickJoint(previews: (Preview | null)[], joints: string[]): string {
  const p = previews.find((x): x is MotionPreview => x?.kind === "motion");
  if (!p) return joints[0];
  let best = joints[0], bestVar = -1;
  for (const j of joints) {
    const rows = p.euler_deg[j];
    if (!rows?.length) continue;
    let v = 0;
    for (let k = 0; k < 3; k++) {
      let lo = Infinity, hi = -Infinity;
      for (const r of rows) { const x = r[k]; if (x === null) continue; if (x < lo) lo = x; if (x > hi) hi = x; }
      v = Math.max(v, hi - lo);
    }
    if (v > bestVar && v < 360) { bestVar = v; best = j; }
  }
  return best;
}

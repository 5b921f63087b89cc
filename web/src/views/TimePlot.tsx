// Time plots (uPlot): a motion's Euler angles or stored quaternions per joint, the channels of a
// recording (MOT/STO coordinates, model outputs, analogs) and marker coordinates, chosen with a search.
// A missing sample is a gap in the line; a gap-filled marker sample (the preview's `filled` runs) is drawn
// dashed in a lighter shade of its line's colour, by a companion series; the plot shares the time cursor.
import { useEffect, useMemo, useRef, useState } from "react";
import { createPortal } from "react-dom";
import uPlot from "uplot";
import "uplot/dist/uPlot.min.css";
import { seriesColor } from "../colors";
import { timeCursor } from "../runStore";
import { type ChannelsPreview, type MotionPreview, type Num, type Preview, type ViewSource, timesOf } from "../preview";

/** A signal to plot; ``filled``: its gap-filled samples (the rest null), drawn apart in the filled style. */
export interface Series { label: string; t: number[]; v: (Num | undefined)[]; unit: string; filled?: Num[] }

/** The channel previews in ``p`` (a channels preview, or a motion's or marker set's model outputs). */
function channelsIn(p: Preview): ChannelsPreview | null {
  return p.kind === "channels" ? p : p.kind === "markers" || p.kind === "motion" ? p.channels ?? null : null;
}

/** What a picker entry is: a recording's channel (model outputs, coordinates), an analog channel (force
 * plates, EMG) or a marker. */
export type Group = "channels" | "analogs" | "markers";
/** One name in the picker: a channel's components (``LKneeAngles`` for ``LKneeAngles.x/y/z``), an analog, a marker. */
export interface Pickable { name: string; group: Group; unit: string }

const COMPONENT = /^(.*)\.(x|y|z|w|\d+)$/;

/** The base name of series ``key`` of ``keys`` (``LKneeAngles`` for ``LKneeAngles.x`` when it has siblings). */
function baseOf(key: string, keys: Set<string>): string {
  const m = key.match(COMPONENT);
  if (!m) return key;
  const siblings = ["x", "y", "z", "w", "0", "1", "2"].filter((c) => keys.has(`${m[1]}.${c}`)).length;
  return siblings > 1 ? m[1] : key;
}

function unitOf(c: ChannelsPreview, key: string): string { return c.units?.[key] ?? c.unit ?? ""; }

/** What can be picked in ``previews``: channels (by base name), then analogs, then markers, each once. */
export function pickable(previews: (Preview | null)[]): Pickable[] {
  const out: Pickable[] = [];
  const seen = new Set<string>();
  const add = (name: string, group: Group, unit: string) => {
    if (seen.has(name)) return;
    seen.add(name);
    out.push({ name, group, unit });
  };
  for (const p of previews) {
    const c = p && channelsIn(p);
    if (!c) continue;
    const keys = new Set(Object.keys(c.series));
    for (const k of keys) add(baseOf(k, keys), "channels", unitOf(c, k));
  }
  for (const p of previews) {
    const a = p && p.kind !== "channels" && "analogs" in p ? p.analogs : undefined;
    if (a) for (const k of Object.keys(a.series)) add(k, "analogs", unitOf(a, k));
  }
  for (const p of previews) if (p?.kind === "markers") for (const l of p.labels) add(l, "markers", p.unit);
  return out;
}

/** The series of channels preview ``c`` whose name or base name is picked. */
function pickedSeries(c: ChannelsPreview, label: string, quat: boolean, picked: Set<string>): Series[] {
  const src = quat && c.quat_series ? c.quat_series : c.series;
  const keys = new Set(Object.keys(c.series));
  const out: Series[] = [];
  for (const [name, v] of Object.entries(src)) {
    const base = quat && c.quat_series ? name.replace(/\.[wxyz]$/, "") : baseOf(name, keys);
    if (!picked.has(name) && !picked.has(base)) continue;
    out.push({ label: `${label} ${name}`, t: c.t, v, unit: quat && c.quat_series ? "quaternion" : unitOf(c, name) });
  }
  return out;
}

/** The signals of a preview: Euler angles (or the stored quaternion components) of one joint, the picked
 * channels (a quaternion channel's components in quaternion mode) and analogs, and the picked markers' coordinates. */
function seriesOf(pv: Preview, label: string, joint: string, quat: boolean, picked: Set<string>): Series[] {
  const out: Series[] = pv.kind === "motion" ? motionSeries(pv, label, joint, quat) : [];
  const c = channelsIn(pv);
  if (c) out.push(...pickedSeries(c, label, quat, picked));
  if ((pv.kind === "markers" || pv.kind === "motion") && pv.analogs) out.push(...pickedSeries(pv.analogs, label, false, picked));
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

/** The y axes of ``units`` (one per distinct unit, in order of first use): the first on the left with the grid,
 * the next on the right, then alternating. */
function unitAxes(units: string[]): uPlot.Axis[] {
  return units.map((u, k) => ({
    scale: u || "value", label: u || "value", stroke: "#aaa", side: k % 2 ? 1 : 3, size: 46, labelSize: 20,
    grid: { show: k === 0, stroke: "#333" },
  }));
}

/** Build a uPlot time plot; exported for the benchmark. ``unit``: one unit for every series, or each series'
 * own; a y axis (and scale) per distinct unit, so signals of different units are never on one axis.
 * ``filledOf[i]`` (when given) makes series ``i`` draw the filled samples of series ``filledOf[i]``: dashed,
 * lighter, shown and hidden with it, one "filled" legend entry. The shared time cursor is a line over the plot
 * (``data-testid=plot-cursor``, its time in ``data-t``), moved without redrawing the plot. */
export function makePlot(el: HTMLElement, labels: string[], data: uPlot.AlignedData, width: number, height: number, viewId: string,
  unit: string | string[] = "deg", filledOf: (number | undefined)[] = []): uPlot {
  let cursorT = timeCursor.get();
  const unitOfSeries = labels.map((_, i) => (Array.isArray(unit) ? unit[i] ?? "" : unit));
  const units = [...new Set(unitOfSeries)];
  const line = (l: string, i: number): uPlot.Series => {
    const base = filledOf[i];
    const scale = unitOfSeries[i] || "value";
    if (base === undefined) return { label: l, scale, stroke: seriesColor(i), width: 1, spanGaps: false };
    return { label: l, scale, stroke: lighter(seriesColor(base)), width: 1.5, dash: [5, 3], spanGaps: false, class: "mf-filled" };
  };
  const companions = filledOf.some((b) => b !== undefined);
  let mark: HTMLDivElement | null = null;
  const place = (u: uPlot) => {
    if (!mark) return;
    const x = u.valToPos(cursorT, "x");
    mark.dataset.t = String(cursorT);
    mark.style.display = Number.isFinite(x) && x >= 0 && x <= u.over.clientWidth ? "" : "none";
    mark.style.left = `${x}px`;
  };
  const opts: uPlot.Options = {
    width, height,
    pxAlign: false,
    scales: { x: { time: false } },
    axes: [{ stroke: "#aaa", grid: { stroke: "#333" }, label: "time (s)", size: 28, labelSize: 16, labelGap: 0 }, ...unitAxes(units)],
    series: [{ label: "t" }, ...labels.map(line)],
    cursor: { drag: { x: true, y: false } },
    legend: { show: true, live: false },
    plugins: [wheelZoomPlugin()],
    hooks: {
      ready: [(u) => {
        mark = document.createElement("div");
        mark.className = "plot-cursor";
        mark.dataset.testid = "plot-cursor";
        u.over.appendChild(mark);
        place(u);
      }],
      setScale: [(u, key) => { if (key === "x") place(u); }],
      setSize: [(u) => place(u)],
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
          cursorT = u.posToVal(u.cursor.left, "x");
          place(u);
          timeCursor.set(cursorT, viewId);
        }
      }],
    },
  };
  const u = new uPlot(opts, data, el);
  if (companions) u.root.querySelector(".u-legend tbody")?.appendChild(filledKey());
  const unsub = timeCursor.subscribe((t, src) => { if (src !== viewId) { cursorT = t; place(u); } });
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

/** About this many series are plotted before anything is picked. */
const DEFAULT_SERIES = 6;

const GROUP_TITLES: Record<Group, string> = { channels: "channels (model outputs)", analogs: "analogs (force plates, EMG)", markers: "markers" };

/** Where the picker's list goes: below its button, or above it when there is more room there; in the window's
 * coordinates (the list is fixed, so that no view's overflow clips it). */
function popPlace(button: HTMLElement): { left: number; top?: number; bottom?: number; maxHeight: number } {
  const r = button.getBoundingClientRect();
  const below = window.innerHeight - r.bottom - 8, above = r.top - 8;
  const left = Math.max(4, Math.min(r.left, window.innerWidth - 284));
  return below >= 220 || below >= above ? { left, top: r.bottom + 2, maxHeight: below } : { left, bottom: window.innerHeight - r.top + 2, maxHeight: above };
}

/** Where the picker's list is put: in the view itself in the workbench (fixed, above everything); for the notebook
 * widget, in a layer of the widget's own class on the page's body, since a notebook's cell may contain what is
 * fixed inside it (JupyterLab's windowed cells are ``contain: layout paint``) and would clip the list. */
function layerFor(button: HTMLElement | null): HTMLElement | null {
  if (!button?.closest(".mocapflow-widget")) return null;
  let layer = document.body.querySelector<HTMLElement>(":scope > .mocapflow-widget.mfw-layer");
  if (!layer) {
    layer = document.body.appendChild(document.createElement("div"));
    layer.className = "mocapflow-widget mfw-layer";
    layer.addEventListener("keydown", (e) => e.stopPropagation()); // typing in the search is not a notebook shortcut
  }
  return layer;
}

/** The channel/marker picker: a button that opens a list over everything; typing filters it, the arrows move
 * through it, Enter (or a click) checks or unchecks the highlighted name, Esc or a click outside closes it.
 * The search keeps the focus while the list is open (a click on a name or a button does not take it); opened
 * again, it shows the last filter selected, so that typing replaces it. */
function Picker({ names, picked, onChange }: { names: Pickable[]; picked: Set<string>; onChange: (s: Set<string>) => void }) {
  const [open, setOpen] = useState(false);
  const [q, setQ] = useState("");
  const [active, setActive] = useState(0);
  const [place, setPlace] = useState<ReturnType<typeof popPlace> | null>(null);
  const button = useRef<HTMLButtonElement>(null);
  const pop = useRef<HTMLDivElement>(null);
  const shown = useMemo(() => names.filter((n) => n.name.toLowerCase().includes(q.toLowerCase())), [names, q]);
  const what = [...new Set(names.map((n) => n.group))].join(", ");
  const close = () => { setOpen(false); button.current?.focus(); };
  const toggle = (name: string) => { const s = new Set(picked); if (s.has(name)) s.delete(name); else s.add(name); onChange(s); };
  useEffect(() => { setActive(0); }, [q]);
  useEffect(() => {
    if (!open) return;
    const reposition = () => button.current && setPlace(popPlace(button.current));
    reposition();
    const outside = (e: MouseEvent) => {
      const t = e.target as Node;
      if (!pop.current?.contains(t) && !button.current?.contains(t)) setOpen(false);
    };
    document.addEventListener("mousedown", outside, true);
    window.addEventListener("resize", reposition);
    window.addEventListener("scroll", reposition, true);
    return () => { document.removeEventListener("mousedown", outside, true); window.removeEventListener("resize", reposition); window.removeEventListener("scroll", reposition, true); };
  }, [open]);
  useEffect(() => {
    pop.current?.querySelector(`[data-index="${active}"]`)?.scrollIntoView({ block: "nearest" });
  }, [active, open]);
  const onKey = (e: React.KeyboardEvent) => {
    e.stopPropagation(); // the editor's shortcuts do not see typing here
    if (e.key === "Escape") { e.preventDefault(); close(); }
    else if (e.key === "ArrowDown") { e.preventDefault(); setActive((a) => Math.min(shown.length - 1, a + 1)); }
    else if (e.key === "ArrowUp") { e.preventDefault(); setActive((a) => Math.max(0, a - 1)); }
    else if (e.key === "Enter") { e.preventDefault(); if (shown[active]) toggle(shown[active].name); }
  };
  let group: Group | null = null;
  const portal = (el: React.ReactElement, layer: HTMLElement | null) => (layer ? createPortal(el, layer) : el);
  return (
    <span className="picker">
      <button ref={button} className="small" data-testid="plot-pick" aria-expanded={open} onClick={() => setOpen((o) => !o)} title={`choose the ${what} to plot`}>
        {names.some((n) => n.group !== "markers") ? "signals" : "markers"}: {picked.size}/{names.length} ▾
      </button>
      {open && place && portal(
        <div ref={pop} className="picker-pop" data-testid="plot-pick-pop" role="dialog" onKeyDown={onKey}
          onMouseDown={(e) => { if (!(e.target as HTMLElement).matches("input:not([type=checkbox])")) e.preventDefault(); }}
          style={{ left: place.left, top: place.top, bottom: place.bottom, maxHeight: place.maxHeight }}>
          <input autoFocus onFocus={(e) => e.target.select()} data-testid="plot-pick-search" placeholder={`type to filter ${what}…`} value={q} onChange={(e) => setQ(e.target.value)}
            role="combobox" aria-controls="plot-pick-list" aria-activedescendant={shown[active] ? `pick-${shown[active].name}` : undefined} />
          <div className="row">
            <button className="small" onClick={() => onChange(new Set([...picked, ...shown.map((n) => n.name)]))}>all shown</button>
            <button className="small" onClick={() => onChange(new Set([...picked].filter((n) => !shown.some((x) => x.name === n))))}>none</button>
            <span className="muted small-text">{shown.length} of {names.length} · ↑↓ Enter · Esc</span>
          </div>
          <div className="picker-list" role="listbox" id="plot-pick-list" data-testid="plot-pick-list">
            {shown.map((n, i) => {
              const head = n.group !== group ? <div key={`h-${n.group}`} className="picker-group muted small-text">{GROUP_TITLES[n.group]}</div> : null;
              group = n.group;
              return [head,
                <label key={n.name} id={`pick-${n.name}`} data-index={i} role="option" aria-selected={i === active}
                  className={"picker-item" + (i === active ? " active" : "")} data-testid={`plot-pick-item-${n.name}`} onMouseEnter={() => setActive(i)}>
                  <input type="checkbox" checked={picked.has(n.name)} onChange={() => toggle(n.name)} /> {n.name}
                  {n.unit && <span className="muted picker-unit">{n.unit}</span>}
                </label>];
            })}
            {!shown.length && <div className="muted small-text">nothing matches “{q}”</div>}
          </div>
        </div>, layerFor(button.current))}
    </span>
  );
}

/** The names picked first: a few channels (whole base names, about DEFAULT_SERIES series), else the first marker. */
function defaults(names: Pickable[], previews: (Preview | null)[]): Set<string> {
  const channels = names.filter((n) => n.group === "channels");
  if (!channels.length) return new Set(names.filter((n) => n.group === "markers").slice(0, 1).map((n) => n.name));
  const keys = previews.flatMap((p) => { const c = p && channelsIn(p); return c ? Object.keys(c.series) : []; });
  const out = new Set<string>();
  let count = 0;
  for (const n of channels) {
    if (count >= DEFAULT_SERIES) break;
    out.add(n.name);
    count += keys.filter((k) => k === n.name || k.startsWith(n.name + ".")).length || 1;
  }
  return out;
}

export function TimePlot({ viewId, previews, sources }: { viewId: string; previews: (Preview | null)[]; sources: ViewSource[] }) {
  const joints = useMemo(() => {
    const s = new Set<string>();
    for (const p of previews) if (p?.kind === "motion") for (const j of p.joints ?? []) if (p.euler_deg?.[j]) s.add(j);
    return [...s];
  }, [previews]);
  const names = useMemo(() => pickable(previews), [previews]);
  // Euler angles or quaternions: motions, and channels of quaternions
  const modes = joints.length > 0 || previews.some((p) => p?.kind === "channels" && p.quat_series);
  const [joint, setJoint] = useState<string>("");
  const [quat, setQuat] = useState(false);
  const [picked, setPicked] = useState<Set<string>>(new Set());
  useEffect(() => { if (!joints.includes(joint) && joints.length) setJoint(pickJoint(previews, joints)); }, [joints, joint, previews]);
  useEffect(() => {
    setPicked((old) => {
      const kept = [...old].filter((n) => names.some((x) => x.name === n));
      return kept.length ? new Set(kept) : defaults(names, previews);
    });
  }, [names, previews]);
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
    const u = makePlot(el.current, all.map((s) => s.label), align(all), Math.max(300, el.current.clientWidth || 500), height(), viewId, all.map((s) => s.unit), filledOf);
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
        {names.length > 1 && <Picker names={names} picked={picked} onChange={setPicked} />}
        <span className="muted small-text" title="drag: zoom · wheel: zoom · shift+drag: pan · double-click: reset"> zoom: drag or wheel · pan: shift+drag</span>
      </div>
      <div ref={el} className="plot" data-testid="plot" data-units={[...new Set(series.map((x) => x.unit))].join("|")} />
      {!series.length && <div className="muted" data-testid="plot-empty">nothing to plot{names.length ? ": pick a channel or marker above" : ""}</div>}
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

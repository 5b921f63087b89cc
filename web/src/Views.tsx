// Visualisers: time plots (uPlot), a 3D player (three.js), tables and text, sharing one time cursor.
import { Component, useEffect, useMemo, useRef, useState, type ReactNode } from "react";
import uPlot from "uplot";
import "uplot/dist/uPlot.min.css";
import * as THREE from "three";
import { OrbitControls } from "three/examples/jsm/controls/OrbitControls.js";
import { api, type Visualiser } from "./api";
import { seriesColor } from "./colors";
import { timeCursor } from "./runStore";

export interface ViewSource { output: string; label: string; item: number; type?: string }
export interface ViewSpec { id: string; kind: "plot" | "player" | "table" | "text" | "auto" | `plugin:${string}`; sources: ViewSource[] }

const previewCache = new Map<string, Promise<any>>();
export function fetchPreview(runId: string, s: ViewSource): Promise<any> {
  const key = `${runId}|${s.output}|${s.item}`;
  let p = previewCache.get(key);
  if (!p) {
    p = api.preview(runId, s.output, s.item, 2000);
    p.catch(() => previewCache.delete(key));
    previewCache.set(key, p);
  }
  return p;
}

/** The time of each of ``n`` frames of a (possibly downsampled) preview. */
export function timesOf(pv: any, n: number): number[] {
  if (Array.isArray(pv.t) && pv.t.length === n) return pv.t;
  const rate = Number(pv.rate) || 1;
  const start = Number(pv.start) || 0;
  const frames = Number(pv.frames) || n;
  const step = n > 1 && frames > n ? (frames - 1) / (n - 1) : 1;
  const out = new Array(n);
  for (let i = 0; i < n; i++) out[i] = start + (i * step) / rate;
  return out;
}

interface Series { label: string; t: number[]; v: (number | null)[] }

/** The signals of a preview: Euler angles (or the stored quaternion components, as the server sent them)
 * of one joint, or channel series (a quaternion channel's components in quaternion mode). */
function seriesOf(pv: any, label: string, joint: string, quat = false): Series[] {
  if (pv.kind === "motion") {
    if (quat) {
      const qs: ((number | null)[] | null)[] | undefined = pv.quat?.[joint];
      if (!qs) return [];
      const t = timesOf(pv, qs.length);
      return [0, 1, 2, 3].map((k) => ({ label: `${label} ${joint} q${"wxyz"[k]}`, t, v: qs.map((q) => q?.[k] ?? null) }));
    }
    const rows: number[][] | undefined = pv.euler_deg?.[joint];
    if (!rows) return [];
    const t = timesOf(pv, rows.length);
    const order = (pv.orders?.[pv.joints.indexOf(joint)] as string | undefined) || "ZXY";
    const axes = order.toLowerCase();
    return [0, 1, 2].map((k) => ({ label: `${label} ${joint} ${axes[k] ?? k}`, t, v: rows.map((r) => r[k]) }));
  }
  if (pv.kind === "channels") {
    return Object.entries((quat && pv.quat_series ? pv.quat_series : pv.series) as Record<string, any[]>).map(([name, v]) => {
      const vals = v.map((x) => (Array.isArray(x) ? x[0] : x));
      return { label: `${label} ${name}`, t: pv.t, v: vals };
    });
  }
  if (pv.kind === "markers") {
    // the first marker's coordinates
    const t = timesOf(pv, pv.positions.length);
    return [0, 1, 2].map((k) => ({ label: `${label} ${pv.labels?.[0] ?? "m0"} ${"xyz"[k]}`, t, v: pv.positions.map((f: any) => f?.[0]?.[k] ?? null) }));
  }
  return [];
}

/** One shared x axis for several series (union of their times; gaps where a series has no sample). */
export function align(series: Series[]): uPlot.AlignedData {
  if (!series.length) return [[]];
  const same = series.every((s) => s.t === series[0].t || (s.t.length === series[0].t.length && s.t[0] === series[0].t[0] && s.t[s.t.length - 1] === series[0].t[series[0].t.length - 1]));
  if (same) return [series[0].t, ...series.map((s) => s.v)] as uPlot.AlignedData;
  const xs = [...new Set(series.flatMap((s) => s.t))].sort((a, b) => a - b);
  const index = new Map(xs.map((x, i) => [x, i]));
  const ys = series.map((s) => {
    const out: (number | null)[] = new Array(xs.length).fill(null);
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

/** Build a uPlot time plot; exported for the benchmark. */
export function makePlot(el: HTMLElement, labels: string[], data: uPlot.AlignedData, width: number, height: number, viewId: string, unit = "deg"): uPlot {
  let cursorT = timeCursor.get();
  const opts: uPlot.Options = {
    width, height,
    pxAlign: false,
    scales: { x: { time: false } },
    axes: [
      { stroke: "#aaa", grid: { stroke: "#333" }, label: "time (s)" },
      { stroke: "#aaa", grid: { stroke: "#333" }, label: unit },
    ],
    series: [{ label: "t" }, ...labels.map((l, i) => ({ label: l, stroke: seriesColor(i), width: 1, spanGaps: true }))],
    cursor: { drag: { x: true, y: false } },
    legend: { show: true, live: false },
    plugins: [wheelZoomPlugin()],
    hooks: {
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
  const unsub = timeCursor.subscribe((t, src) => { if (src !== viewId) { cursorT = t; u.redraw(false, false); } });
  const destroy = u.destroy.bind(u);
  u.destroy = () => { unsub(); destroy(); };
  return u;
}

function usePreviews(runId: string | null, sources: ViewSource[], runStatus: string) {
  const [data, setData] = useState<(any | null)[]>([]);
  const [err, setErr] = useState("");
  const key = sources.map((s) => `${s.output}#${s.item}`).join(",");
  useEffect(() => {
    if (!runId) return;
    if (runStatus === "running") { setErr("waiting for the run to end…"); return; }
    let live = true;
    Promise.all(sources.map((s) => fetchPreview(runId, s)))
      .then((r) => { if (live) { setData(r); setErr(""); } })
      .catch((e) => { if (live) setErr(String(e.message || e)); });
    return () => { live = false; };
    // eslint-disable-next-line react-hooks/exhaustive-deps
  }, [runId, key, runStatus]);
  return { data, err };
}

/** The uPlot of each time plot on screen, by view id (for the browser tests). */
const plots = new Map<string, uPlot>();
export function plotOf(viewId: string): uPlot | undefined { return plots.get(viewId); }

function TimePlot({ viewId, previews, sources }: { viewId: string; previews: any[]; sources: ViewSource[] }) {
  const joints = useMemo(() => {
    const s = new Set<string>();
    for (const p of previews) if (p?.kind === "motion") for (const j of p.joints ?? []) if (p.euler_deg?.[j]) s.add(j);
    return [...s];
  }, [previews]);
  // Euler angles or quaternions: motions, and channels of quaternions
  const modes = joints.length > 0 || previews.some((p) => p?.kind === "channels" && p.quat_series);
  const [joint, setJoint] = useState<string>("");
  const [quat, setQuat] = useState(false);
  useEffect(() => { if (!joints.includes(joint) && joints.length) setJoint(pickJoint(previews, joints)); }, [joints, joint, previews]);
  const el = useRef<HTMLDivElement>(null);
  const series = useMemo(() => previews.flatMap((p, i) => (p ? seriesOf(p, sources[i]?.label ?? `s${i}`, joint, quat) : [])), [previews, sources, joint, quat]);
  useEffect(() => {
    if (!el.current || !series.length) return;
    const w = Math.max(300, el.current.clientWidth || 500);
    const h = Math.max(120, (el.current.parentElement?.clientHeight || 260) - 40 - 17 * Math.ceil(series.length / 2));
    const unit = quat ? "quaternion" : previews.find((p) => p?.kind === "channels")?.unit ?? (previews.some((p) => p?.kind === "markers") ? "" : "deg");
    const u = makePlot(el.current, series.map((s) => s.label), align(series), w, h, viewId, unit);
    plots.set(viewId, u);
    const ro = new ResizeObserver(() => {
      if (!el.current) return;
      u.setSize({ width: Math.max(300, el.current.clientWidth), height: Math.max(120, (el.current.parentElement?.clientHeight || 260) - 40 - 17 * Math.ceil(series.length / 2)) });
    });
    ro.observe(el.current.parentElement!);
    return () => { ro.disconnect(); u.destroy(); if (plots.get(viewId) === u) plots.delete(viewId); };
  }, [series, viewId, previews, quat]);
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
      <span className="muted small-text" title="drag: zoom · wheel: zoom · shift+drag: pan · double-click: reset"> zoom: drag or wheel · pan: shift+drag</span>
      </div>
      <div ref={el} className="plot" data-testid="plot" />
      {!series.length && <div className="muted">nothing to plot</div>}
    </div>
  );
}

/** The joint with the most motion, so that the first plot shows something. */
function pickJoint(previews: any[], joints: string[]): string {
  const p = previews.find((x) => x?.kind === "motion");
  if (!p) return joints[0];
  let best = joints[0], bestVar = -1;
  for (const j of joints) {
    const rows: number[][] = p.euler_deg[j];
    if (!rows?.length) continue;
    let v = 0;
    for (let k = 0; k < 3; k++) {
      let lo = Infinity, hi = -Infinity;
      for (const r of rows) { if (r[k] < lo) lo = r[k]; if (r[k] > hi) hi = r[k]; }
      v = Math.max(v, hi - lo);
    }
    if (v > bestVar && v < 360) { bestVar = v; best = j; }
  }
  return best;
}

/** A skeleton or marker set in the player: positions already turned into the scene's Y-up frame. */
interface Track { times: number[]; frames: (number[] | null)[][]; bones: [number, number][]; color: string; label: string; up: string }

/** The 90-degree turn from a lab frame whose vertical is `up` to the scene's Y-up frame (as
 * `mocapflow.data.axes.reorientation(up, "y")`): Z-up (x, y, z) -> (x, z, -y), X-up -> (-y, x, z). */
function toSceneUp(up: string): (p: number[]) => number[] {
  if (up === "z") return (p) => [p[0], p[2], -p[1]];
  if (up === "x") return (p) => [-p[1], p[0], p[2]];
  return (p) => p;
}

function sceneFrames(frames: (number[] | null)[][], up: string): (number[] | null)[][] {
  if (up === "y") return frames;
  const turn = toSceneUp(up);
  return frames.map((fr) => fr.map((p) => (p && p[0] !== null && p[1] !== null && p[2] !== null ? turn(p) : null)));
}

function tracksOf(previews: any[], sources: ViewSource[]): Track[] {
  const out: Track[] = [];
  previews.forEach((p, i) => {
    if (!p) return;
    const up = p.up === "x" || p.up === "z" ? p.up : "y";
    if (p.kind === "motion" && Array.isArray(p.positions)) {
      const bones: [number, number][] = [];
      (p.parents ?? []).forEach((par: number | null, j: number) => { if (par !== null && par !== undefined && par >= 0) bones.push([par, j]); });
      out.push({ times: timesOf(p, p.positions.length), frames: sceneFrames(p.positions, up), bones, color: seriesColor(i), label: sources[i]?.label ?? "", up });
    } else if (p.kind === "markers" && Array.isArray(p.positions)) {
      out.push({ times: timesOf(p, p.positions.length), frames: sceneFrames(p.positions, up), bones: [], color: seriesColor(i), label: sources[i]?.label ?? "", up });
    }
  });
  return out;
}

function frameAt(times: number[], t: number): number {
  let lo = 0, hi = times.length - 1;
  if (hi <= 0 || t <= times[0]) return 0;
  if (t >= times[hi]) return hi;
  while (hi - lo > 1) { const m = (lo + hi) >> 1; if (times[m] <= t) lo = m; else hi = m; }
  return lo;
}

function bounds(tracks: Track[]) {
  const lo = [Infinity, Infinity, Infinity], hi = [-Infinity, -Infinity, -Infinity];
  for (const tr of tracks) {
    const stepF = Math.max(1, Math.floor(tr.frames.length / 50));
    for (let f = 0; f < tr.frames.length; f += stepF) for (const p of tr.frames[f]) {
      if (!p || p.some((x) => x === null || !Number.isFinite(x))) continue;
      for (let k = 0; k < 3; k++) { lo[k] = Math.min(lo[k], p[k]); hi[k] = Math.max(hi[k], p[k]); }
    }
  }
  if (!Number.isFinite(lo[0])) return { lo: [-1, -1, -1], hi: [1, 1, 1] };
  return { lo, hi };
}

function Player3D({ viewId, previews, sources }: { viewId: string; previews: any[]; sources: ViewSource[] }) {
  const tracks = useMemo(() => tracksOf(previews, sources), [previews, sources]);
  const host = useRef<HTMLDivElement>(null);
  const [playing, setPlaying] = useState(false);
  const [speed, setSpeed] = useState(1);
  const [t, setT] = useState(timeCursor.get());
  const [mode, setMode] = useState("");
  const t0 = tracks.length ? Math.min(...tracks.map((x) => x.times[0] ?? 0)) : 0;
  const t1 = tracks.length ? Math.max(...tracks.map((x) => x.times[x.times.length - 1] ?? 0)) : 1;
  const drawRef = useRef<(t: number) => void>(() => {});

  useEffect(() => {
    const el = host.current;
    if (!el || !tracks.length) return;
    const w = Math.max(300, el.clientWidth || 400), h = Math.max(180, el.clientHeight || 240);
    const { lo, hi } = bounds(tracks);
    const center = new THREE.Vector3((lo[0] + hi[0]) / 2, (lo[1] + hi[1]) / 2, (lo[2] + hi[2]) / 2);
    const extent = Math.max(hi[0] - lo[0], hi[1] - lo[1], hi[2] - lo[2], 1e-3);
    // the figure's own size (first frame), so that a long walk does not shrink it to a dot
    const f0 = bounds(tracks.map((tr) => ({ ...tr, frames: tr.frames.slice(0, 1) })));
    const figure = Math.max(f0.hi[0] - f0.lo[0], f0.hi[1] - f0.lo[1], f0.hi[2] - f0.lo[2], 1e-3);
    const size = Math.min(extent, Math.max(figure * 1.3, extent * 0.15));
    let renderer: THREE.WebGLRenderer | null = null;
    try {
      renderer = new THREE.WebGLRenderer({ antialias: true, preserveDrawingBuffer: true });
    } catch {
      renderer = null;
    }
    if (renderer) {
      setMode("webgl");
      renderer.setPixelRatio(1);
      renderer.setSize(w, h);
      renderer.setClearColor(0x15181d);
      renderer.domElement.setAttribute("data-testid", "player-canvas");
      el.appendChild(renderer.domElement);
      const scene = new THREE.Scene();
      const camera = new THREE.PerspectiveCamera(45, w / h, size / 100, extent * 100);
      camera.position.copy(center).add(new THREE.Vector3(size * 1.2, size * 0.6, size * 1.6));
      const controls = new OrbitControls(camera, renderer.domElement);
      controls.target.copy(center);
      controls.update();
      const grid = new THREE.GridHelper(extent * 1.5, 20, 0x555555, 0x2a2a2a);
      grid.position.set(center.x, lo[1], center.z);
      scene.add(grid);
      const objs = tracks.map((tr) => {
        const nj = tr.frames[0]?.length ?? 0;
        const pts = new THREE.BufferGeometry();
        pts.setAttribute("position", new THREE.BufferAttribute(new Float32Array(nj * 3), 3));
        const points = new THREE.Points(pts, new THREE.PointsMaterial({ color: tr.color, size: figure / 25 }));
        const lines = new THREE.BufferGeometry();
        lines.setAttribute("position", new THREE.BufferAttribute(new Float32Array(tr.bones.length * 6), 3));
        const seg = new THREE.LineSegments(lines, new THREE.LineBasicMaterial({ color: tr.color }));
        scene.add(points, seg);
        return { tr, pts, lines };
      });
      let lastT = timeCursor.get();
      const draw = (time: number) => {
        lastT = time;
        for (const { tr, pts, lines } of objs) {
          const fr = tr.frames[frameAt(tr.times, time)] ?? [];
          const pa = pts.getAttribute("position") as THREE.BufferAttribute;
          fr.forEach((p, j) => { if (p && p[0] !== null) pa.setXYZ(j, p[0], p[1], p[2]); });
          pa.needsUpdate = true;
          const la = lines.getAttribute("position") as THREE.BufferAttribute;
          tr.bones.forEach(([a, b], k) => {
            const pa_ = fr[a], pb = fr[b];
            if (!pa_ || !pb) return;
            la.setXYZ(2 * k, pa_[0], pa_[1], pa_[2]); la.setXYZ(2 * k + 1, pb[0], pb[1], pb[2]);
          });
          la.needsUpdate = true;
          pts.computeBoundingSphere(); lines.computeBoundingSphere();
        }
        renderer!.render(scene, camera);
      };
      drawRef.current = draw;
      controls.addEventListener("change", () => draw(lastT));
      draw(timeCursor.get() < t0 || timeCursor.get() > t1 ? t0 : timeCursor.get());
      const ro = new ResizeObserver(() => {
        const W = Math.max(300, el.clientWidth), H = Math.max(180, el.clientHeight);
        renderer!.setSize(W, H); camera.aspect = W / H; camera.updateProjectionMatrix(); draw(lastT);
      });
      ro.observe(el);
      return () => { ro.disconnect(); controls.dispose(); renderer!.dispose(); renderer!.forceContextLoss?.(); el.innerHTML = ""; };
    }
    // no WebGL here: a 2D front view on a canvas
    setMode("2d");
    const canvas = document.createElement("canvas");
    canvas.width = w; canvas.height = h;
    canvas.setAttribute("data-testid", "player-canvas");
    el.appendChild(canvas);
    const ctx = canvas.getContext("2d")!;
    const ax = 0, ay = 1;
    const sc = Math.min(w, h) * 0.8 / size;
    const px = (p: number[]) => [w / 2 + (p[ax] - center.getComponent(ax)) * sc, h / 2 - (p[ay] - center.getComponent(ay)) * sc];
    const draw = (time: number) => {
      ctx.fillStyle = "#15181d"; ctx.fillRect(0, 0, w, h);
      for (const tr of tracks) {
        const fr = tr.frames[frameAt(tr.times, time)] ?? [];
        ctx.strokeStyle = tr.color; ctx.fillStyle = tr.color; ctx.lineWidth = 2;
        for (const [a, b] of tr.bones) {
          if (!fr[a] || !fr[b]) continue;
          const [x0, y0] = px(fr[a]!), [x1, y1] = px(fr[b]!);
          ctx.beginPath(); ctx.moveTo(x0, y0); ctx.lineTo(x1, y1); ctx.stroke();
        }
        for (const p of fr) { if (!p) continue; const [x, y] = px(p); ctx.fillRect(x - 2, y - 2, 4, 4); }
      }
    };
    drawRef.current = draw;
    draw(t0);
    return () => { el.innerHTML = ""; };
  }, [tracks, t0, t1]);

  useEffect(() => timeCursor.subscribe((time, src) => { setT(time); if (src !== viewId) drawRef.current(time); }), [viewId]);

  useEffect(() => {
    if (!playing) return;
    let raf = 0, last = performance.now();
    let time = timeCursor.get();
    if (time < t0 || time >= t1) time = t0;
    const step = (now: number) => {
      time += ((now - last) / 1000) * speed;
      last = now;
      if (time > t1) time = t0;
      timeCursor.set(time, viewId);
      drawRef.current(time);
      raf = requestAnimationFrame(step);
    };
    raf = requestAnimationFrame(step);
    return () => cancelAnimationFrame(raf);
  }, [playing, speed, t0, t1, viewId]);

  if (!tracks.length) return <div className="muted">no skeleton or markers to show</div>;
  return (
    <div className="player">
      <div className="player-host" ref={host} data-testid="player-host" data-mode={mode} data-up={tracks.map((tr) => tr.up).join(",")}
        title={`vertical axis of each track: ${tracks.map((tr) => `${tr.label || "track"} ${tr.up.toUpperCase()}`).join(", ")}`} />
      <div className="player-controls">
        <button data-testid="player-play" onClick={() => setPlaying((p) => !p)}>{playing ? "❚❚" : "▶"}</button>
        <input type="range" data-testid="player-scrub" min={t0} max={t1} step={(t1 - t0) / 1000 || 0.01} value={Math.min(Math.max(t, t0), t1)}
          onChange={(e) => { const v = Number(e.target.value); timeCursor.set(v, viewId); drawRef.current(v); setT(v); }} />
        <span className="mono small-text">{t.toFixed(2)} s</span>
        <select className="small" data-testid="player-speed" value={speed} onChange={(e) => setSpeed(Number(e.target.value))}>
          {[0.1, 0.25, 0.5, 1, 2, 4].map((s) => <option key={s} value={s}>{s}×</option>)}
        </select>
        {tracks.map((tr) => <span key={tr.label} className="legend-chip" style={{ borderColor: tr.color }}>{tr.label}</span>)}
      </div>
    </div>
  );
}

function TableView({ pv }: { pv: any }) {
  const rows: any[] = pv.rows ?? [];
  return (
    <div className="table-wrap" data-testid="view-table-data">
      <table>
        <thead><tr>{(pv.columns ?? []).map((c: string) => <th key={c}>{c}</th>)}</tr></thead>
        <tbody>
          {rows.slice(0, 1000).map((r, i) => (
            <tr key={i}>{(Array.isArray(r) ? r : (pv.columns ?? Object.keys(r)).map((c: string) => (r as any)[c])).map((v: any, k: number) => <td key={k}>{v === null || v === undefined ? "" : typeof v === "number" ? (Number.isInteger(v) ? v : v.toPrecision(5)) : String(v)}</td>)}</tr>
          ))}
        </tbody>
      </table>
      {rows.length > 1000 && <div className="muted">{rows.length - 1000} more rows</div>}
    </div>
  );
}

/** A plug-in visualiser: an ES module served by the server, exporting render(element, preview, context). */
function PluginView({ vis, preview, viewId }: { vis: Visualiser; preview: any; viewId: string }) {
  const el = useRef<HTMLDivElement>(null);
  const [err, setErr] = useState("");
  useEffect(() => {
    let live = true;
    import(/* @vite-ignore */ vis.module)
      .then((mod) => {
        if (!live || !el.current) return;
        const t = Array.isArray(preview?.t) ? preview.t : null;
        mod.render(el.current, preview, {
          start: t ? t[0] : undefined, end: t ? t[t.length - 1] : undefined,
          time: timeCursor.get(), setTime: (x: number) => timeCursor.set(x, viewId),
        });
      })
      .catch((e) => live && setErr(`visualiser ${vis.name}: ${e?.message ?? e}`));
    return () => { live = false; };
  }, [vis, preview, viewId]);
  return <>{err && <div className="field-error">{err}</div>}<div ref={el} className="plugin-view" data-testid={`plugin-${vis.name}`} /></>;
}

/** A visualiser that throws shows its error instead of taking the editor down. */
class ViewBoundary extends Component<{ children: ReactNode }, { error: string | null }> {
  state = { error: null as string | null };
  static getDerivedStateFromError(e: unknown) { return { error: String((e as Error)?.message ?? e) }; }
  render() { return this.state.error ? <div className="field-error">cannot show this: {this.state.error}</div> : this.props.children; }
}

export function ViewPanel(props: { view: ViewSpec; runId: string | null; runStatus: string; visualisers: Visualiser[]; items: Record<string, number>; onClose: () => void; onKind: (k: ViewSpec["kind"]) => void; onOpenAs: (k: ViewSpec["kind"]) => void; onItem: (i: number) => void; active: boolean; onActivate: () => void }) {
  const { view, runId } = props;
  const { data, err } = usePreviews(runId, view.sources, props.runStatus);
  const first = data[0];
  const srcType = view.sources[0]?.type ?? "";
  const offered = props.visualisers.filter((v) => v.types.includes(srcType));
  let kind = view.kind;
  if (kind === "auto" && offered.length) kind = `plugin:${offered[0].name}`;
  if (kind === "auto" && first) kind = first.kind === "table" ? "table" : first.kind === "text" ? "text" : first.kind === "markers" ? "player" : "plot";
  const plugin = kind.startsWith("plugin:") ? props.visualisers.find((v) => `plugin:${v.name}` === kind) : undefined;
  const spatial = data.some((p) => p?.kind === "motion" || p?.kind === "markers");
  const nItems = Math.max(...view.sources.map((s) => props.items[s.output] ?? 1), 1);
  return (
    <div className={"view" + (props.active ? " active" : "")} data-testid={`view-${kind}`} data-view={view.id} onMouseDown={props.onActivate}>
      <div className="view-head">
        <span className="view-title">{view.sources.map((s) => s.label).join(" vs ")}</span>
        {nItems > 1 && (
          <label className="small-text">item <input className="item-input" type="number" min={0} max={nItems - 1} value={view.sources[0]?.item ?? 0} onChange={(e) => props.onItem(Number(e.target.value))} /> / {nItems}</label>
        )}
        {offered.map((v) => kind !== `plugin:${v.name}` && <button key={v.name} className="small" data-testid={`vis-${v.name}`} onClick={() => props.onKind(`plugin:${v.name}`)}>{v.title || v.name}</button>)}
        {offered.length > 0 && first?.kind === "table" && kind !== "table" && <button className="small" data-testid="as-table" onClick={() => props.onKind("table")}>table</button>}
        {spatial && kind !== "player" && <button className="small" data-testid="open-player" onClick={() => props.onOpenAs("player")}>3D</button>}
        {spatial && kind !== "plot" && <button className="small" data-testid="open-plot" onClick={() => props.onOpenAs("plot")}>plot</button>}
        <button className="small" data-testid="close-view" onClick={props.onClose}>×</button>
      </div>
      <div className="view-body"><ViewBoundary>
        {err && <div className="field-error">{err}</div>}
        {!err && !first && <div className="muted">loading…</div>}
        {first && kind === "plot" && <TimePlot viewId={view.id} previews={data} sources={view.sources} />}
        {first && kind === "player" && <Player3D viewId={view.id} previews={data} sources={view.sources} />}
        {first && kind === "table" && <TableView pv={first} />}
        {first && plugin && <PluginView vis={plugin} preview={first} viewId={view.id} />}
        {first && kind === "text" && <pre className="text-view">{data.map((d) => d?.text ?? JSON.stringify(d).slice(0, 4000)).join("\n\n")}</pre>}
      </ViewBoundary></div>
    </div>
  );
}

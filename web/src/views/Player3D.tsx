// The 3D player (three.js; a 2D front view where WebGL is missing): skeletons and marker sets, each
// turned so that its own up axis points up, on the shared time cursor. Missing markers are not drawn; a
// gap-filled one (the preview's `filled` runs) is drawn as a hollow white ring instead of a dot. A marker (or joint)
// is labelled while the mouse is over it and while it is selected (a click toggles it); the camera follows the
// subject (the centre of its points, across the floor) unless "follow" is unchecked (it is unchecked at first
// for several tracks, which stay as first framed).
import { useEffect, useMemo, useRef, useState } from "react";
import * as THREE from "three";
import { OrbitControls } from "three/examples/jsm/controls/OrbitControls.js";
import { seriesColor } from "../colors";
import { timeCursor } from "../runStore";
import { type Preview, type ViewSource, type Vec3, timesOf } from "../preview";

type P3 = [number, number, number];
/** A skeleton or marker set in the player: positions already turned into the scene's Y-up frame. */
interface Track {
  times: number[]; frames: (P3 | null)[][]; bones: [number, number][]; color: string; label: string; up: string;
  names: string[]; // of the points: marker labels or joint names
  filled: Uint8Array | null; // [frame * points + point]: 1 where the sample was gap-filled; null if none was
}

/** The colour of a filled marker's ring. */
const FILLED = "#ffffff";

/** The 90-degree turn from a lab frame whose vertical is `up` to the scene's Y-up frame (as
 * `mocapflow.data.axes.reorientation(up, "y")`): Z-up (x, y, z) -> (x, z, -y), X-up -> (-y, x, z). */
function toSceneUp(up: string): (p: P3) => P3 {
  if (up === "z") return (p) => [p[0], p[2], -p[1]];
  if (up === "x") return (p) => [-p[1], p[0], p[2]];
  return (p) => p;
}

/** Positions in the scene's frame; a marker with any missing coordinate is null (not drawn). */
function sceneFrames(frames: (Vec3 | null)[][], up: string): (P3 | null)[][] {
  const turn = toSceneUp(up);
  return frames.map((fr) => fr.map((p) => (p && p[0] !== null && p[1] !== null && p[2] !== null ? turn(p as P3) : null)));
}

/** The filled flags of a marker preview's ``runs`` as one flat array (frame-major), null when nothing was filled. */
function filledFlags(runs: [number, number][][] | null | undefined, frames: number): Uint8Array | null {
  if (!runs?.some((r) => r.length)) return null;
  const n = runs.length, out = new Uint8Array(frames * n);
  runs.forEach((rs, j) => { for (const [a, b] of rs) for (let f = Math.max(0, a); f <= Math.min(frames - 1, b); f++) out[f * n + j] = 1; });
  return out;
}

/** The on-screen size (pixels) of a filled marker's ring. */
const RING_PX = 12;

/** A hollow ring on a transparent square, drawn at about its on-screen size (no mipmaps to grey it out):
 * the sprite of a filled marker. */
function ringTexture(): THREE.Texture {
  const c = document.createElement("canvas");
  c.width = c.height = 2 * RING_PX;
  const g = c.getContext("2d")!;
  g.strokeStyle = "#fff"; g.lineWidth = RING_PX / 3;
  g.beginPath(); g.arc(RING_PX, RING_PX, RING_PX * 0.7, 0, 2 * Math.PI); g.stroke();
  const tex = new THREE.CanvasTexture(c);
  tex.generateMipmaps = false;
  tex.minFilter = THREE.LinearFilter;
  return tex;
}

function tracksOf(previews: (Preview | null)[], sources: ViewSource[]): Track[] {
  const out: Track[] = [];
  previews.forEach((p, i) => {
    if (!p || (p.kind !== "motion" && p.kind !== "markers")) return;
    const up = p.up === "x" || p.up === "z" ? p.up : "y";
    if (p.kind === "motion" && p.joints.length < 2) return; // one joint: no skeleton to draw (the note says so)
    if (p.kind === "motion" && Array.isArray(p.positions)) {
      const bones: [number, number][] = [];
      (p.parents ?? []).forEach((par, j) => { if (par !== null && par !== undefined && par >= 0) bones.push([par, j]); });
      out.push({ times: timesOf(p, p.positions.length), frames: sceneFrames(p.positions, up), bones, color: seriesColor(i), label: sources[i]?.label ?? "", up, filled: null,
        names: p.joints });
    } else if (p.kind === "markers" && Array.isArray(p.positions)) {
      out.push({ times: timesOf(p, p.positions.length), frames: sceneFrames(p.positions, up), bones: [], color: seriesColor(i), label: sources[i]?.label ?? "", up,
        filled: filledFlags(p.filled, p.positions.length), names: p.labels });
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

/** The centre of the box around the points of ``tracks`` present at ``time`` (scene frame; several tracks stay in
 * view together, as the first frame framed them), null when none is. */
function centreAt(tracks: Track[], time: number): P3 | null {
  const lo: P3 = [Infinity, Infinity, Infinity], hi: P3 = [-Infinity, -Infinity, -Infinity];
  for (const tr of tracks) for (const p of tr.frames[frameAt(tr.times, time)] ?? []) {
    if (!p) continue;
    for (let k = 0; k < 3; k++) { if (p[k] < lo[k]) lo[k] = p[k]; if (p[k] > hi[k]) hi[k] = p[k]; }
  }
  return Number.isFinite(lo[0]) ? [(lo[0] + hi[0]) / 2, (lo[1] + hi[1]) / 2, (lo[2] + hi[2]) / 2] : null;
}

/** On-screen pixels (CSS, from the canvas's top left) of a scene point; null when behind the camera. */
type Project = (p: P3) => [number, number] | null;

/** What the browser tests ask a player on screen: where a point or the subject is drawn, what is labelled. */
export interface PlayerProbe { screenOf: (name: string) => [number, number] | null; centre: () => [number, number] | null; time: () => number }
const players = new Map<string, PlayerProbe>();
export function playerOf(viewId: string): PlayerProbe | undefined { return players.get(viewId); }

/** The labels over the canvas: the point under the mouse, and the selected points (``track:index`` keys). */
function labeller(host: HTMLElement, tracks: Track[]) {
  const layer = document.createElement("div");
  layer.className = "player-labels";
  host.appendChild(layer);
  const divs = new Map<string, HTMLDivElement>();
  const selected = new Set<string>();
  let hovered: string | null = null;
  const point = (key: string, time: number): P3 | null => {
    const [ti, j] = key.split(":").map(Number);
    const tr = tracks[ti];
    return tr?.frames[frameAt(tr.times, time)]?.[j] ?? null;
  };
  const nameOf = (key: string) => { const [ti, j] = key.split(":").map(Number); return tracks[ti]?.names[j] ?? `#${j}`; };
  /** The point nearest to (x, y) on screen within ``radius`` pixels. */
  const nearest = (x: number, y: number, time: number, project: Project, radius = 10): string | null => {
    let best: string | null = null, bestD = radius * radius + 1e-9;
    tracks.forEach((tr, ti) => (tr.frames[frameAt(tr.times, time)] ?? []).forEach((p, j) => {
      const s = p && project(p);
      if (!s) return;
      const d = (s[0] - x) ** 2 + (s[1] - y) ** 2;
      if (d < bestD) { bestD = d; best = `${ti}:${j}`; } // the first of points drawn at one place
    }));
    return best;
  };
  const update = (time: number, project: Project) => {
    const keys = new Set(selected);
    if (hovered) keys.add(hovered);
    for (const [k, d] of divs) if (!keys.has(k)) { d.remove(); divs.delete(k); }
    for (const k of keys) {
      let d = divs.get(k);
      if (!d) {
        d = layer.appendChild(document.createElement("div"));
        d.textContent = nameOf(k);
        d.dataset.testid = "player-label";
        d.dataset.name = nameOf(k);
        divs.set(k, d);
      }
      d.className = "player-label" + (selected.has(k) ? " selected" : "") + (k === hovered ? " hovered" : "");
      const p = point(k, time), s = p && project(p);
      d.style.display = s ? "" : "none";
      if (s) { d.style.left = `${s[0]}px`; d.style.top = `${s[1]}px`; }
    }
    host.dataset.selected = [...selected].map(nameOf).join(",");
  };
  return {
    nearest, update, nameOf,
    hover: (key: string | null) => { hovered = key; },
    toggle: (key: string) => { if (selected.has(key)) selected.delete(key); else selected.add(key); },
    keyOf: (name: string): string | null => {
      for (let ti = 0; ti < tracks.length; ti++) { const j = tracks[ti].names.indexOf(name); if (j >= 0) return `${ti}:${j}`; }
      return null;
    },
    point,
  };
}

/** Mouse over ``canvas``: the point under it labelled; a click (not a drag) selects or unselects it. */
function pointing(canvas: HTMLElement, labels: ReturnType<typeof labeller>, now: () => number, project: () => Project, redraw: () => void) {
  let down: [number, number] | null = null;
  const at = (e: MouseEvent) => { const r = canvas.getBoundingClientRect(); return [e.clientX - r.left, e.clientY - r.top] as [number, number]; };
  canvas.addEventListener("mousemove", (e) => { const [x, y] = at(e); labels.hover(labels.nearest(x, y, now(), project())); redraw(); });
  canvas.addEventListener("mouseleave", () => { labels.hover(null); redraw(); });
  canvas.addEventListener("mousedown", (e) => { down = at(e); });
  canvas.addEventListener("mouseup", (e) => {
    const [x, y] = at(e);
    if (down && Math.hypot(x - down[0], y - down[1]) < 4) {
      const k = labels.nearest(x, y, now(), project());
      if (k) { labels.toggle(k); redraw(); }
    }
    down = null;
  });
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

export function Player3D({ viewId, previews, sources }: { viewId: string; previews: (Preview | null)[]; sources: ViewSource[] }) {
  const tracks = useMemo(() => tracksOf(previews, sources), [previews, sources]);
  const host = useRef<HTMLDivElement>(null);
  const [playing, setPlaying] = useState(false);
  const [speed, setSpeed] = useState(1);
  const [t, setT] = useState(timeCursor.get());
  const [mode, setMode] = useState("");
  // following is on by itself for one subject; several tracks (recordings compared) are shown as first framed
  const [chosen, setFollow] = useState<boolean | null>(null);
  const follow = chosen ?? tracks.length === 1;
  const followRef = useRef(follow);
  followRef.current = follow;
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
      const ring = tracks.some((tr) => tr.filled) ? ringTexture() : null;
      const objs = tracks.map((tr) => {
        const nj = tr.frames[0]?.length ?? 0;
        const pts = new THREE.BufferGeometry();
        pts.setAttribute("position", new THREE.BufferAttribute(new Float32Array(nj * 3), 3));
        const points = new THREE.Points(pts, new THREE.PointsMaterial({ color: tr.color, size: figure / 25 }));
        // the filled markers of the frame, as rings of a fixed size on screen (visible at any zoom)
        const rings = new THREE.BufferGeometry();
        rings.setAttribute("position", new THREE.BufferAttribute(new Float32Array(tr.filled ? nj * 3 : 0), 3));
        const ringPts = new THREE.Points(rings, new THREE.PointsMaterial({ color: FILLED, size: RING_PX, sizeAttenuation: false, map: ring, alphaTest: 0.5, transparent: true }));
        const lines = new THREE.BufferGeometry();
        lines.setAttribute("position", new THREE.BufferAttribute(new Float32Array(tr.bones.length * 6), 3));
        const seg = new THREE.LineSegments(lines, new THREE.LineBasicMaterial({ color: tr.color }));
        // each frame's present points are written first and only those drawn (draw ranges): bounds change
        // every frame, so nothing is culled by them
        points.frustumCulled = false;
        ringPts.frustumCulled = false;
        seg.frustumCulled = false;
        scene.add(points, ringPts, seg);
        return { tr, pts, rings, lines };
      });
      let lastT = timeCursor.get();
      const v = new THREE.Vector3();
      const project: Project = (p) => {
        v.set(p[0], p[1], p[2]).project(camera);
        if (v.z > 1) return null;
        const c = renderer!.domElement;
        return [((v.x + 1) / 2) * c.clientWidth, ((1 - v.y) / 2) * c.clientHeight];
      };
      const labels = labeller(el, tracks);
      // following: the target keeps the subject's centre across the floor (its height as at the start), the
      // camera keeps its offset from the target (what the user's orbit and zoom made it)
      const height0 = centreAt(tracks, t0)?.[1] ?? center.y;
      const followTo = (time: number) => {
        const c = centreAt(tracks, time);
        if (!followRef.current || !c) return;
        const off = camera.position.clone().sub(controls.target);
        controls.target.set(c[0], height0, c[2]);
        camera.position.copy(controls.target).add(off);
      };
      const draw = (time: number) => {
        lastT = time;
        followTo(time);
        for (const { tr, pts, rings, lines } of objs) {
          const f = frameAt(tr.times, time);
          const fr = tr.frames[f] ?? [];
          const pa = pts.getAttribute("position") as THREE.BufferAttribute;
          const ra = rings.getAttribute("position") as THREE.BufferAttribute;
          // the present markers packed at the front of their buffer (dots, or rings where filled) and only
          // those drawn: a missing one is not drawn at all (no NaN sent to the GPU, nothing left where it was)
          const fl = tr.filled, base = f * pa.count;
          let np = 0, nr = 0;
          for (let j = 0; j < pa.count; j++) {
            const p = fr[j];
            if (!p) continue;
            if (fl && fl[base + j]) ra.setXYZ(nr++, p[0], p[1], p[2]); else pa.setXYZ(np++, p[0], p[1], p[2]);
          }
          pts.setDrawRange(0, np); pa.needsUpdate = true;
          rings.setDrawRange(0, nr); ra.needsUpdate = nr > 0;
          const la = lines.getAttribute("position") as THREE.BufferAttribute;
          let nb = 0;
          for (let k = 0; k < tr.bones.length; k++) {
            const pa_ = fr[tr.bones[k][0]], pb = fr[tr.bones[k][1]];
            if (!pa_ || !pb) continue;
            la.setXYZ(nb++, pa_[0], pa_[1], pa_[2]); la.setXYZ(nb++, pb[0], pb[1], pb[2]);
          }
          lines.setDrawRange(0, nb); la.needsUpdate = true;
        }
        renderer!.render(scene, camera);
        labels.update(time, project);
        showCentre(el, tracks, time, project);
      };
      drawRef.current = draw;
      pointing(renderer.domElement, labels, () => lastT, () => project, () => draw(lastT));
      players.set(viewId, probe(labels, () => lastT, project, tracks));
      controls.addEventListener("change", () => draw(lastT));
      draw(timeCursor.get() < t0 || timeCursor.get() > t1 ? t0 : timeCursor.get());
      const ro = new ResizeObserver(() => {
        const W = Math.max(300, el.clientWidth), H = Math.max(180, el.clientHeight);
        renderer!.setSize(W, H); camera.aspect = W / H; camera.updateProjectionMatrix(); draw(lastT);
      });
      ro.observe(el);
      return () => { players.delete(viewId); ro.disconnect(); controls.dispose(); ring?.dispose(); renderer!.dispose(); renderer!.forceContextLoss?.(); el.innerHTML = ""; };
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
    const mid = [center.x, center.y];
    const px = (p: number[]) => [w / 2 + (p[ax] - mid[0]) * sc, h / 2 - (p[ay] - mid[1]) * sc];
    const labels = labeller(el, tracks);
    let lastT = t0;
    const draw = (time: number) => {
      lastT = time;
      const c = followRef.current ? centreAt(tracks, time) : null;
      if (c) mid[0] = c[ax]; // following across the floor
      ctx.fillStyle = "#15181d"; ctx.fillRect(0, 0, w, h);
      for (const tr of tracks) {
        const fr = tr.frames[frameAt(tr.times, time)] ?? [];
        ctx.strokeStyle = tr.color; ctx.fillStyle = tr.color; ctx.lineWidth = 2;
        for (const [a, b] of tr.bones) {
          if (!fr[a] || !fr[b]) continue;
          const [x0, y0] = px(fr[a]!), [x1, y1] = px(fr[b]!);
          ctx.beginPath(); ctx.moveTo(x0, y0); ctx.lineTo(x1, y1); ctx.stroke();
        }
        const f = frameAt(tr.times, time), fl = tr.filled;
        for (let j = 0; j < fr.length; j++) {
          const p = fr[j];
          if (!p) continue;
          const [x, y] = px(p);
          if (fl && fl[f * fr.length + j]) { ctx.strokeStyle = FILLED; ctx.lineWidth = 1.5; ctx.strokeRect(x - 3, y - 3, 6, 6); ctx.strokeStyle = tr.color; }
          else ctx.fillRect(x - 2, y - 2, 4, 4);
        }
      }
      labels.update(time, project2d);
      showCentre(el, tracks, time, project2d);
    };
    const project2d: Project = (p) => px(p) as [number, number];
    drawRef.current = draw;
    pointing(canvas, labels, () => lastT, () => project2d, () => draw(lastT));
    players.set(viewId, probe(labels, () => lastT, project2d, tracks));
    draw(t0);
    return () => { players.delete(viewId); el.innerHTML = ""; };
  }, [tracks, t0, t1, viewId]);

  useEffect(() => { drawRef.current(timeCursor.get()); }, [follow]);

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

  if (!tracks.length) return <div className="muted" data-testid="player-empty">{emptyReason(previews)}</div>;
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
        <label className="small-text" title="the camera follows the subject across the floor"><input type="checkbox" data-testid="player-follow" checked={follow}
          onChange={(e) => setFollow(e.target.checked)} />follow</label>
        {tracks.map((tr) => <span key={tr.label} className="legend-chip" style={{ borderColor: tr.color }}>{tr.label}</span>)}
        {tracks.some((tr) => tr.filled) && <span className="legend-chip filled-key" data-testid="player-filled-key"
          title="a gap-filled marker sample (Fill gaps) is drawn as a hollow ring; a missing one is not drawn"><i className="ring" />filled</span>}
        {tracks.every((tr) => noPointsAt(tr, frameAt(tr.times, t))) && <span className="muted small-text" data-testid="player-no-points">no marker is present at this frame</span>}
      </div>
    </div>
  );
}

/** Where the subject's centre is drawn (CSS px from the canvas's top left, "x,y"; empty when out of sight), in the
 * host's ``data-centre``: what a test reads where no probe is (the notebook widget). */
function showCentre(host: HTMLElement, tracks: Track[], time: number, project: Project) {
  const c = centreAt(tracks, time), s = c && project(c);
  host.dataset.centre = s ? `${s[0].toFixed(1)},${s[1].toFixed(1)}` : "";
}

/** The test probe of a player: points on screen by name, the subject's centre on screen, the time drawn. */
function probe(labels: ReturnType<typeof labeller>, now: () => number, project: Project, tracks: Track[]): PlayerProbe {
  return {
    screenOf: (name) => { const k = labels.keyOf(name); const p = k && labels.point(k, now()); return p ? project(p) : null; },
    centre: () => { const c = centreAt(tracks, now()); return c ? project(c) : null; },
    time: now,
  };
}

/** Why the player has nothing to draw, in words. */
export function emptyReason(previews: (Preview | null)[]): string {
  const p = previews.find((x) => x);
  if (!p) return "nothing to draw yet";
  if (p.kind === "motion" && p.joints.length < 2) return `nothing to draw: this motion has ${p.joints.length} joint (${p.joints.join(", ")}), no skeleton to show; plot its angles instead`;
  if ((p.kind === "motion" || p.kind === "markers") && !p.positions.length) return "nothing to draw: no frames";
  if (p.kind === "channels") return "nothing to draw in 3D: these are signals over time (plot them instead)";
  return `nothing to draw in 3D: a ${p.kind} has no positions`;
}

/** The frames of ``tracks`` where not a single point is present (drawn as an empty scene, with a note). */
export function noPointsAt(tr: Track, frame: number): boolean { return !(tr.frames[frame] ?? []).some((p) => p); }

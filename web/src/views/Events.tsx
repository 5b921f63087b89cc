// The events view: the instants of one or more sources on a timeline with a time axis (seconds), a lane per
// side, a row per origin inside it (a recording's stored events, a detector's table, a gait trial's stored and
// detected events), a shape per label and a legend; below it the events listed with their times. It redraws at
// its view's width (a narrow view keeps its axis and lanes), and shows and sets the shared time cursor.
import { useEffect, useMemo, useRef, useState } from "react";
import { timeCursor } from "../runStore";
import type { Preview, ViewSource } from "../preview";

/** One event to draw: time (s), side (its context: Left, Right or ""), label, and where it comes from. */
export interface EventMark { time_s: number; side: string; event: string; origin: string }

const SIDE_COLOURS: Record<string, string> = { Left: "#ff6b6b", Right: "#2ecc71", L: "#ff6b6b", R: "#2ecc71" };
const OTHER = "#c8d0da";
const SHAPES = ["circle", "triangle", "square", "diamond"] as const;
const SHAPE_GLYPHS = { circle: "●", triangle: "▲", square: "■", diamond: "◆" };
const ORIGIN_STYLES = ["filled", "hollow", "crossed"] as const;

/** The events in preview ``p`` of source ``s``: a recording's stored ones, a table's rows (``time_s, side,
 * event`` and an ``origin`` column when it has one, else the source's name), a preview's own ``events`` rows. */
export function eventsOf(p: Preview | null, s: ViewSource | undefined): EventMark[] {
  if (!p) return [];
  const name = s?.label ?? "events";
  const rows = p.kind === "table" ? (p.columns.includes("time_s") ? p.rows : [])
    : "events" in p && Array.isArray(p.events) ? (p.events as unknown as Record<string, unknown>[]) : [];
  const fallback = p.kind === "table" ? name : "stored";
  return rows.filter((r) => typeof r.time_s === "number").map((r) => ({
    time_s: r.time_s as number, side: String(r.side ?? ""), event: String(r.event ?? ""),
    origin: r.origin ? String(r.origin) : fallback,
  }));
}

/** Whether ``p`` has events to show. */
export function hasEvents(p: Preview | null): boolean {
  return !!p && (p.kind === "table" ? p.columns.includes("time_s") && p.columns.includes("event")
    : "events" in p && Array.isArray(p.events) && p.events.length > 0);
}

/** About ``n`` round ticks between ``lo`` and ``hi``. */
export function ticks(lo: number, hi: number, n: number): number[] {
  const span = Math.max(hi - lo, 1e-9), raw = span / Math.max(1, n);
  const mag = 10 ** Math.floor(Math.log10(raw));
  const step = [1, 2, 5, 10].map((k) => k * mag).find((x) => x >= raw) ?? 10 * mag;
  const out: number[] = [];
  for (let v = Math.ceil(lo / step) * step; v <= hi + 1e-9 * span; v += step) out.push(Number((Math.round(v / step) * step).toPrecision(12)));
  return out;
}

function mark(g: CanvasRenderingContext2D, shape: typeof SHAPES[number], x: number, y: number, colour: string, style: typeof ORIGIN_STYLES[number]) {
  g.beginPath();
  if (shape === "circle") g.arc(x, y, 4.5, 0, 2 * Math.PI);
  else if (shape === "triangle") { g.moveTo(x, y - 5.5); g.lineTo(x + 5, y + 4); g.lineTo(x - 5, y + 4); g.closePath(); }
  else if (shape === "square") g.rect(x - 4, y - 4, 8, 8);
  else { g.moveTo(x, y - 5.5); g.lineTo(x + 5, y); g.lineTo(x, y + 5.5); g.lineTo(x - 5, y); g.closePath(); }
  g.lineWidth = 1.6; g.strokeStyle = colour; g.fillStyle = style === "filled" ? colour : "#1d2128";
  g.fill(); g.stroke();
  if (style === "crossed") { g.beginPath(); g.moveTo(x - 4, y); g.lineTo(x + 4, y); g.stroke(); }
}

/** Lane geometry of a timeline (CSS pixels). */
const LANE_ROW = 18, TOP = 6, AXIS = 32;

export function EventsView({ viewId, previews, sources }: { viewId: string; previews: (Preview | null)[]; sources: ViewSource[] }) {
  const listed = useMemo(() => previews.flatMap((p, i) => eventsOf(p, sources[i])), [previews, sources]);
  const events = useMemo(() => [...listed].sort((a, b) => a.time_s - b.time_s), [listed]);
  const sides = useMemo(() => [...new Set(events.map((e) => e.side))].sort((a, b) => rank(a) - rank(b) || a.localeCompare(b)), [events]);
  const origins = useMemo(() => [...new Set(listed.map((e) => e.origin))], [listed]); // in the sources' order
  const labels = useMemo(() => [...new Set(events.map((e) => e.event))], [events]);
  const host = useRef<HTMLDivElement>(null);
  const canvas = useRef<HTMLCanvasElement>(null);
  const [tip, setTip] = useState<{ x: number; y: number; text: string } | null>(null);
  // the time range: the timed previews' (the recording's frames) when there are some, else the events' own
  const range = useMemo(() => {
    const ts = previews.flatMap((p) => (p && "t" in p && Array.isArray(p.t) && p.t.length ? [p.t[0], p.t[p.t.length - 1]] : []));
    const all = [...ts, ...events.map((e) => e.time_s)];
    if (!all.length) return [0, 1];
    const lo = Math.min(...all), hi = Math.max(...all), pad = 0.02 * Math.max(hi - lo, 1e-3);
    return [lo - pad, hi + pad];
  }, [previews, events]);
  const geometry = useRef({ left: 0, width: 0 });

  useEffect(() => {
    const el = host.current, c = canvas.current;
    if (!el || !c) return;
    const draw = () => {
      const W = Math.max(120, el.clientWidth), dpr = window.devicePixelRatio || 1;
      const lanes = Math.max(1, sides.length), perLane = Math.max(1, origins.length) * LANE_ROW;
      const H = TOP + lanes * perLane + AXIS;
      c.style.width = `${W}px`; c.style.height = `${H}px`;
      c.width = Math.round(W * dpr); c.height = Math.round(H * dpr);
      const g = c.getContext("2d")!;
      g.setTransform(dpr, 0, 0, dpr, 0, 0);
      g.fillStyle = "#1d2128"; g.fillRect(0, 0, W, H);
      g.font = "11px system-ui, sans-serif";
      const left = Math.min(70, Math.max(34, W * 0.15)), right = 10, w = W - left - right;
      geometry.current = { left, width: w };
      const [lo, hi] = range;
      const x = (t: number) => left + ((t - lo) / (hi - lo)) * w;
      const bottom = H - AXIS;
      // lanes: a side each, a row per origin
      sides.forEach((side, i) => {
        const y0 = TOP + i * perLane;
        g.fillStyle = i % 2 ? "#1d2128" : "#232832"; g.fillRect(left, y0, w, perLane);
        g.fillStyle = SIDE_COLOURS[side] ?? OTHER; g.textAlign = "left"; g.textBaseline = "middle";
        g.fillText(side || "—", 3, y0 + perLane / 2, left - 6);
      });
      // the time axis: ticks, grid, labels, title
      g.strokeStyle = "#8892a0"; g.lineWidth = 1;
      g.beginPath(); g.moveTo(left, bottom + 0.5); g.lineTo(left + w, bottom + 0.5); g.stroke();
      g.textAlign = "center"; g.textBaseline = "alphabetic"; g.fillStyle = "#aab2be";
      for (const v of ticks(lo, hi, Math.max(2, Math.floor(w / 70)))) {
        const px = Math.round(x(v)) + 0.5;
        g.strokeStyle = "#343a46"; g.beginPath(); g.moveTo(px, TOP); g.lineTo(px, bottom); g.stroke();
        g.strokeStyle = "#8892a0"; g.beginPath(); g.moveTo(px, bottom); g.lineTo(px, bottom + 4); g.stroke();
        g.fillText(String(v), px, bottom + 15);
      }
      g.fillText("time (s)", left + w / 2, bottom + 28);
      for (const e of events) {
        const i = sides.indexOf(e.side), k = origins.indexOf(e.origin);
        const y = TOP + i * perLane + k * LANE_ROW + LANE_ROW / 2;
        mark(g, SHAPES[labels.indexOf(e.event) % SHAPES.length], x(e.time_s), y, SIDE_COLOURS[e.side] ?? OTHER, ORIGIN_STYLES[k % ORIGIN_STYLES.length]);
      }
      // the shared time cursor
      const t = timeCursor.get();
      if (t >= lo && t <= hi) { g.strokeStyle = "#ffcc00"; g.lineWidth = 1.5; g.beginPath(); g.moveTo(x(t), TOP); g.lineTo(x(t), bottom); g.stroke(); }
      c.dataset.width = String(W); c.dataset.plotLeft = String(left); c.dataset.plotWidth = String(w);
      c.dataset.lo = String(lo); c.dataset.hi = String(hi);
    };
    draw();
    const ro = new ResizeObserver(draw);
    ro.observe(el);
    const unsub = timeCursor.subscribe(() => draw());
    return () => { ro.disconnect(); unsub(); };
  }, [events, sides, origins, labels, range]);

  /** The event nearest to the mouse (within 8 px), as a tooltip; a click moves the time cursor there. */
  const hit = (e: React.MouseEvent<HTMLCanvasElement>) => {
    const r = e.currentTarget.getBoundingClientRect();
    const mx = e.clientX - r.left, my = e.clientY - r.top;
    const { left, width } = geometry.current, [lo, hi] = range;
    const perLane = Math.max(1, origins.length) * LANE_ROW;
    let best: EventMark | null = null, bestD = 64;
    for (const ev of events) {
      const ex = left + ((ev.time_s - lo) / (hi - lo)) * width;
      const ey = TOP + sides.indexOf(ev.side) * perLane + origins.indexOf(ev.origin) * LANE_ROW + LANE_ROW / 2;
      const d = (ex - mx) ** 2 + (ey - my) ** 2;
      if (d < bestD) { bestD = d; best = ev; }
    }
    return { best, mx, my, t: lo + ((mx - left) / width) * (hi - lo) };
  };

  if (!events.length) return <div className="muted" data-testid="events-empty">no events in {sources.map((s) => s.label).join(", ") || "this output"}</div>;
  return (
    <div className="events-view" data-testid="events-view">
      <div className="events-legend small-text" data-testid="events-legend">
        {sides.map((s) => <span key={`s-${s}`} style={{ color: SIDE_COLOURS[s] ?? OTHER }}>■ {s || "no side"}</span>)}
        {labels.map((l, i) => <span key={`l-${l}`}>{SHAPE_GLYPHS[SHAPES[i % SHAPES.length]]} {l}</span>)}
        {origins.map((o, k) => <span key={`o-${o}`} data-testid="events-origin">{ORIGIN_STYLES[k % ORIGIN_STYLES.length]}: {o}</span>)}
      </div>
      <div ref={host} className="events-host">
        <canvas ref={canvas} data-testid="events-timeline" data-events={events.length} data-sides={sides.join(",")} data-origins={origins.join("|")}
          onMouseMove={(e) => { const { best, mx, my } = hit(e); setTip(best ? { x: mx, y: my, text: `${best.side} ${best.event} at ${best.time_s.toFixed(3)} s (${best.origin})` } : null); }}
          onMouseLeave={() => setTip(null)}
          onClick={(e) => { const { best, t } = hit(e); timeCursor.set(best ? best.time_s : t, viewId); }} />
        {tip && <div className="events-tip" data-testid="events-tip" style={{ left: tip.x, top: tip.y }}>{tip.text}</div>}
      </div>
      <table className="events-table" data-testid="events-table">
        <thead><tr><th>time (s)</th><th>side</th><th>event</th><th>origin</th></tr></thead>
        <tbody>{events.map((e, i) => (
          <tr key={i} onClick={() => timeCursor.set(e.time_s, viewId)}><td>{e.time_s.toFixed(3)}</td><td>{e.side}</td><td>{e.event}</td><td>{e.origin}</td></tr>
        ))}</tbody>
      </table>
    </div>
  );
}

/** Left first, then right, then anything else. */
function rank(side: string): number { return side === "Left" || side === "L" ? 0 : side === "Right" || side === "R" ? 1 : 2; }

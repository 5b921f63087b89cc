// mocapflow-gait: foot events of one or more trials on a time axis (seconds), stored beside detected.
// drawTimeline(element, rows) appends a legend and a canvas to `element`; rows are
// {trial, side: "L" | "R", event: "strike" | "off", time_s, origin: "stored" | "detected"}.
// Each trial has a lane per side; stored events sit in the upper half of a lane (filled),
// detected ones in the lower half (hollow); a strike is a circle, a foot off a triangle. The canvas is as wide as
// `element` and drawn again when that changes; a mark's title names the event and its time.

export const SIDE_COLOURS = { L: "#d62728", R: "#2ca02c" };
const SIDE_NAMES = { L: "Left", R: "Right" };

/** About `n` round tick values between `lo` and `hi`. */
export function ticks(lo, hi, n = 6) {
  const span = Math.max(hi - lo, 1e-9);
  const raw = span / n;
  const mag = Math.pow(10, Math.floor(Math.log10(raw)));
  const step = [1, 2, 5, 10].map((k) => k * mag).find((s) => s >= raw) || 10 * mag;
  const out = [];
  for (let v = Math.ceil(lo / step) * step; v <= hi + 1e-9 * span; v += step) out.push(Math.round(v / step) * step);
  return out;
}

function label(v) {
  return Math.abs(v) >= 100 || Number.isInteger(v) ? String(Math.round(v)) : String(Number(v.toPrecision(3)));
}

function mark(g, kind, x, y, colour, filled) {
  g.beginPath();
  if (kind === "strike") g.arc(x, y, 4, 0, 2 * Math.PI);
  else { g.moveTo(x, y - 5); g.lineTo(x + 4.5, y + 4); g.lineTo(x - 4.5, y + 4); g.closePath(); }
  g.lineWidth = 1.5;
  g.strokeStyle = colour;
  if (filled) { g.fillStyle = colour; g.fill(); } else { g.fillStyle = "#ffffff"; g.fill(); }
  g.stroke();
}

function legend(rows) {
  const div = document.createElement("div");
  div.className = "gait-legend";
  div.dataset.testid = "gait-events-legend";
  div.style.cssText = "font: 11px sans-serif; display: flex; gap: 12px; flex-wrap: wrap; margin: 2px 0";
  const origins = new Set(rows.map((r) => r.origin));
  const entries = [["L", "Left"], ["R", "Right"]].map(([s, n]) => `<span style="color:${SIDE_COLOURS[s]}">■ ${n}</span>`);
  entries.push("<span>● foot strike</span>", "<span>▲ foot off</span>");
  if (origins.has("stored")) entries.push("<span>filled: stored</span>");
  if (origins.has("detected")) entries.push("<span>hollow: detected</span>");
  div.innerHTML = entries.join("");
  return div;
}

const EVENT_NAMES = { strike: "foot strike", off: "foot off" };

/** Appends the legend and the timeline's canvas to `element` and draws it at the element's width, again whenever
 * that changes (a narrow view keeps its lanes and time axis); hovering a mark names it and its time. */
export function drawTimeline(element, rows, opts = {}) {
  const trials = [...new Set(rows.map((r) => r.trial))];
  const canvas = document.createElement("canvas");
  canvas.dataset.testid = "gait-events-timeline";
  canvas.style.display = "block";
  element.append(legend(rows), canvas);
  const marks = [];
  const paint = () => {
    canvas.width = Math.max(element.clientWidth || 600, 160);
    marks.length = 0;
    paintTimeline(canvas, trials, rows, opts, marks);
  };
  paint();
  if (typeof ResizeObserver === "function") {
    let width = canvas.width;
    const ro = new ResizeObserver(() => {
      if (!canvas.isConnected) { ro.disconnect(); return; }
      if (Math.max(element.clientWidth || 600, 160) !== width) { paint(); width = canvas.width; }
    });
    ro.observe(element);
  }
  canvas.addEventListener("mousemove", (e) => {
    const r = canvas.getBoundingClientRect();
    const x = e.clientX - r.left, y = e.clientY - r.top;
    const hit = marks.find((m) => Math.abs(m.x - x) <= 6 && Math.abs(m.y - y) <= 6);
    canvas.title = hit ? `${hit.row.trial}: ${SIDE_NAMES[hit.row.side]} ${EVENT_NAMES[hit.row.event]} at ${hit.row.time_s.toFixed(3)} s (${hit.row.origin || "stored"})` : "";
  });
  return canvas;
}

function paintTimeline(canvas, trials, rows, opts, marks) {
  const lane = 22, top = 6, axis = 28, right = 12;
  const left = Math.min(opts.left ?? 150, Math.round(canvas.width * 0.35));
  canvas.height = top + Math.max(trials.length, 1) * 2 * lane + axis;
  const g = canvas.getContext("2d");
  g.fillStyle = "#ffffff";
  g.fillRect(0, 0, canvas.width, canvas.height);
  g.font = "11px sans-serif";
  if (!rows.length) { g.fillStyle = "#666"; g.fillText("no events", 10, 20); return; }
  const times = rows.map((r) => r.time_s);
  const t0 = opts.start ?? Math.min(...times), t1 = opts.end ?? Math.max(...times);
  const pad = 0.02 * Math.max(t1 - t0, 1e-3);
  const lo = t0 - pad, hi = t1 + pad;
  const w = canvas.width - left - right;
  const x = (t) => left + ((t - lo) / (hi - lo)) * w;
  const bottom = canvas.height - axis;
  // time axis: ticks, labels, grid
  g.strokeStyle = "#333"; g.lineWidth = 1;
  g.beginPath(); g.moveTo(left, bottom + 0.5); g.lineTo(left + w, bottom + 0.5); g.stroke();
  g.fillStyle = "#333"; g.textAlign = "center";
  for (const v of ticks(lo, hi, Math.max(2, Math.floor(w / 80)))) {
    const px = Math.round(x(v)) + 0.5;
    g.strokeStyle = "#eeeeee"; g.beginPath(); g.moveTo(px, top); g.lineTo(px, bottom); g.stroke();
    g.strokeStyle = "#333"; g.beginPath(); g.moveTo(px, bottom); g.lineTo(px, bottom + 4); g.stroke();
    g.fillText(label(v), px, bottom + 15);
  }
  g.fillText("time (s)", left + w / 2, bottom + 26);
  g.textAlign = "left";
  const room = Math.max(4, Math.floor((left - 40) / 6)); // characters of a trial's name that fit its lane's label
  trials.forEach((trial, i) => {
    ["L", "R"].forEach((side, k) => {
      const y0 = top + (2 * i + k) * lane;
      g.fillStyle = k ? "#ffffff" : "#fafafa";
      g.fillRect(left, y0, w, lane);
      g.fillStyle = SIDE_COLOURS[side];
      g.fillText(`${k ? "" : trial.length > room ? trial.slice(0, room - 1) + "…" : trial} ${SIDE_NAMES[side]}`.trim(), 4, y0 + 15, left - 6);
      for (const r of rows) {
        if (r.trial !== trial || r.side !== side) continue;
        const stored = r.origin !== "detected";
        const at = { x: x(r.time_s), y: y0 + (stored ? 0.3 : 0.72) * lane, row: r };
        mark(g, r.event, at.x, at.y, SIDE_COLOURS[side], stored);
        marks.push(at);
      }
    });
  });
}

// mocapflow-gait visualiser: a gait session's curves against % of the gait cycle, and its events.
// The editor calls render(element, preview, context) for outputs of type gait.GaitSession; `preview`
// is mocapflow_gait.preview.cycles_preview's {kind: "gait.cycles", variables: [{name, title, unit,
// sides: {L|R: {mean, sd, n, trials: {trial: curve}}}, reference: {mean, sd} | null}], foot_off, events, ...}
// (101 values a curve, 0..100 %). Left is red, right green, each mean with its ±1 SD band; the
// reference is a grey band; dashed lines mark each side's mean foot off; "one line per trial" adds
// each trial's mean curve. Below, the events of every trial on a time axis, stored beside detected.
import { SIDE_COLOURS, drawTimeline, ticks } from "./timeline.js";

export const REFERENCE_COLOUR = "#b0b0b0";
const BAND_ALPHA = 0.2, REFERENCE_ALPHA = 0.6, TRIAL_ALPHA = 0.55;
const state = new WeakMap(); // element -> {variable, trials}: kept when the view re-renders

function finite(v) { return v !== null && v !== undefined && Number.isFinite(v); }

function yRange(v, showTrials) {
  let lo = Infinity, hi = -Infinity;
  const take = (a, b) => a.forEach((m, i) => {
    if (!finite(m)) return;
    const s = b && finite(b[i]) ? b[i] : 0;
    lo = Math.min(lo, m - s); hi = Math.max(hi, m + s);
  });
  for (const s of Object.values(v.sides)) {
    take(s.mean, s.sd);
    if (showTrials) Object.values(s.trials).forEach((c) => take(c));
  }
  if (v.reference) take(v.reference.mean, v.reference.sd);
  if (!(hi > lo)) { lo = (finite(lo) ? lo : 0) - 1; hi = lo + 2; }
  const pad = 0.05 * (hi - lo);
  return [lo - pad, hi + pad];
}

/** A closed band mean ± sd (runs of finite samples each their own polygon). */
function band(g, X, Y, mean, sd, colour, alpha) {
  g.save();
  g.globalAlpha = alpha;
  g.fillStyle = colour;
  let run = [];
  const flush = () => {
    if (run.length > 1) {
      g.beginPath();
      run.forEach((i, k) => (k ? g.lineTo : g.moveTo).call(g, X(i), Y(mean[i] + sd[i])));
      [...run].reverse().forEach((i) => g.lineTo(X(i), Y(mean[i] - sd[i])));
      g.closePath();
      g.fill();
    }
    run = [];
  };
  mean.forEach((m, i) => (finite(m) && finite(sd[i]) ? run.push(i) : flush()));
  flush();
  g.restore();
}

function line(g, X, Y, values, colour, width, alpha = 1) {
  g.save();
  g.globalAlpha = alpha;
  g.strokeStyle = colour;
  g.lineWidth = width;
  g.beginPath();
  let pen = false;
  values.forEach((v, i) => {
    if (!finite(v)) { pen = false; return; }
    if (pen) g.lineTo(X(i), Y(v)); else g.moveTo(X(i), Y(v));
    pen = true;
  });
  g.stroke();
  g.restore();
}

function draw(canvas, v, pv, showTrials) {
  const g = canvas.getContext("2d");
  const W = canvas.width, H = canvas.height;
  const box = { left: 56, top: 22, right: W - 12, bottom: H - 34 };
  const [lo, hi] = yRange(v, showTrials);
  const X = (i) => box.left + (i / 100) * (box.right - box.left);
  const Y = (y) => box.bottom - ((y - lo) / (hi - lo)) * (box.bottom - box.top);
  g.fillStyle = "#ffffff";
  g.fillRect(0, 0, W, H);
  g.font = "11px sans-serif";
  // grid and axes
  g.lineWidth = 1;
  g.fillStyle = "#333";
  g.textAlign = "center";
  for (const p of [0, 20, 40, 60, 80, 100]) {
    const x = Math.round(X(p)) + 0.5;
    g.strokeStyle = "#eeeeee"; g.beginPath(); g.moveTo(x, box.top); g.lineTo(x, box.bottom); g.stroke();
    g.fillText(String(p), x, box.bottom + 14);
  }
  g.fillText("% gait cycle", (box.left + box.right) / 2, box.bottom + 28);
  g.textAlign = "right";
  for (const t of ticks(lo, hi, 5)) {
    const y = Math.round(Y(t)) + 0.5;
    g.strokeStyle = "#eeeeee"; g.beginPath(); g.moveTo(box.left, y); g.lineTo(box.right, y); g.stroke();
    g.fillText(Math.abs(t) >= 100 || Number.isInteger(t) ? String(Math.round(t)) : String(Number(t.toPrecision(3))), box.left - 4, y + 4);
  }
  g.textAlign = "left";
  g.fillText(`${v.title}${v.unit ? ` (${v.unit})` : ""}`, box.left, box.top - 8);
  g.strokeStyle = "#333";
  g.strokeRect(box.left + 0.5, box.top + 0.5, box.right - box.left, box.bottom - box.top);
  // the reference, the sides' bands, trials, means, foot off
  g.save();
  g.beginPath(); g.rect(box.left, box.top, box.right - box.left, box.bottom - box.top); g.clip();
  if (v.reference) band(g, X, Y, v.reference.mean, v.reference.sd, REFERENCE_COLOUR, REFERENCE_ALPHA);
  const sides = ["L", "R"].filter((s) => v.sides[s]);
  for (const s of sides) band(g, X, Y, v.sides[s].mean, v.sides[s].sd, SIDE_COLOURS[s], BAND_ALPHA);
  let trialLines = 0;
  if (showTrials) {
    for (const s of sides) for (const c of Object.values(v.sides[s].trials)) { line(g, X, Y, c, SIDE_COLOURS[s], 1, TRIAL_ALPHA); trialLines++; }
  }
  for (const s of sides) {
    const fo = pv.foot_off && pv.foot_off[s];
    if (finite(fo)) {
      g.save(); g.setLineDash([5, 4]); g.strokeStyle = SIDE_COLOURS[s]; g.lineWidth = 1.5;
      g.beginPath(); g.moveTo(Math.round(X(fo)) + 0.5, box.top); g.lineTo(Math.round(X(fo)) + 0.5, box.bottom); g.stroke();
      g.restore();
    }
  }
  for (const s of sides) line(g, X, Y, v.sides[s].mean, SIDE_COLOURS[s], 2.5);
  g.restore();
  Object.assign(canvas.dataset, {
    variable: v.name, trialLines: String(trialLines), reference: v.reference ? "1" : "0",
    plotLeft: String(box.left), plotTop: String(box.top), plotWidth: String(box.right - box.left),
    plotHeight: String(box.bottom - box.top),
  });
}

function legendOf(v, pv, showTrials) {
  const sw = (c, a = 1) => `<span style="display:inline-block;width:18px;height:10px;background:${c};opacity:${a};vertical-align:middle;margin-right:3px"></span>`;
  const parts = [];
  for (const [s, name] of [["L", "Left"], ["R", "Right"]]) {
    const side = v.sides[s];
    if (side) parts.push(`<span data-side="${s}">${sw(SIDE_COLOURS[s])}${name} mean ± SD (${side.n} cycles${showTrials ? `, ${Object.keys(side.trials).length} trials` : ""})</span>`);
  }
  if (v.reference) parts.push(`<span data-ref="1">${sw(REFERENCE_COLOUR, REFERENCE_ALPHA)}Reference mean ± SD</span>`);
  if (Object.keys(pv.foot_off || {}).length) parts.push("<span>┆ foot off</span>");
  return parts.join("");
}

export function render(element, preview) {
  const pv = preview || {};
  const variables = pv.variables || [];
  element.replaceChildren();
  if (!variables.length) { element.textContent = "no gait cycles"; return; }
  const st = state.get(element) || { variable: pv.default || variables[0].name, trials: false };
  state.set(element, st);
  if (!variables.some((v) => v.name === st.variable)) st.variable = variables[0].name;

  const head = document.createElement("div");
  head.style.cssText = "display:flex;gap:10px;align-items:center;font:12px sans-serif;margin-bottom:2px";
  const pick = document.createElement("select");
  pick.dataset.testid = "gait-cycles-variable";
  for (const v of variables) pick.add(new Option(`${v.title}${v.title !== v.name ? ` — ${v.name}` : ""}`, v.name));
  pick.value = st.variable;
  const toggle = document.createElement("label");
  toggle.innerHTML = '<input type="checkbox" data-testid="gait-cycles-trials"> one line per trial';
  const box = toggle.querySelector("input");
  box.checked = st.trials;
  const info = document.createElement("span");
  info.className = "muted";
  info.textContent = `${(pv.trials || []).length} trials${pv.reference ? `, reference: ${String(pv.reference).split("/").pop()}` : ""}`;
  head.append(pick, toggle, info);

  const legend = document.createElement("div");
  legend.dataset.testid = "gait-cycles-legend";
  legend.style.cssText = "display:flex;gap:14px;flex-wrap:wrap;font:11px sans-serif;margin:2px 0";
  const canvas = document.createElement("canvas");
  canvas.dataset.testid = "gait-cycles-canvas";
  canvas.width = Math.max(element.clientWidth || 640, 360);
  canvas.height = Math.round(Math.max(180, Math.min(320, (element.clientHeight || 360) - 60)));
  const events = document.createElement("div");
  events.style.marginTop = "6px";
  element.append(head, legend, canvas, events);

  const redraw = () => {
    const v = variables.find((x) => x.name === st.variable);
    draw(canvas, v, pv, st.trials);
    legend.innerHTML = legendOf(v, pv, st.trials);
  };
  pick.addEventListener("change", () => { st.variable = pick.value; redraw(); });
  box.addEventListener("change", () => { st.trials = box.checked; redraw(); });
  redraw();
  drawTimeline(events, pv.events || []);
}

// mocapflow-gait visualiser: draws gait events (foot strikes, foot offs) on a time axis with a legend.
// The editor imports this module and calls render(element, preview, context) for outputs
// whose type is gait.GaitEvents; `preview` is the server's preview of the value
// ({kind: "table", columns: ["time_s", "side", "event"], rows: [...]}); for a gait.GaitTrial, the trial's
// stored and detected events ({kind: "gait.trial", trial, events: [{trial, side, event, time_s, origin}], markers:
// {role: label}}), with the markers the detector took.
import { drawTimeline } from "./timeline.js";

const SIDES = { Left: "L", Right: "R" };
const EVENTS = { "Foot Strike": "strike", "Foot Off": "off" };

export function render(element, preview, context = {}) {
  if (preview && preview.kind === "gait.trial") {
    element.replaceChildren();
    if (preview.failed) element.append(Object.assign(document.createElement("div"), { textContent: `left out: ${preview.failed}` }));
    const roles = Object.entries(preview.markers || {});
    if (roles.length) {
      const used = Object.assign(document.createElement("div"), {
        textContent: `detected from the markers ${roles.map(([role, label]) => `${role.replace("_", " ")} ${label}`).join(", ")}` });
      used.dataset.testid = "gait-events-markers";
      used.style.cssText = "font: 11px sans-serif; margin: 2px 0";
      element.append(used);
    }
    drawTimeline(element, preview.events || [], { left: 90 }).dataset.testid = "gait-events-canvas";
    return;
  }
  const rows = ((preview && preview.rows) || [])
    .filter((r) => SIDES[r.side] && EVENTS[r.event])
    .map((r) => ({ trial: "events", side: SIDES[r.side], event: EVENTS[r.event], time_s: r.time_s, origin: "" }));
  element.replaceChildren();
  const canvas = drawTimeline(element, rows, { start: context.start, end: context.end, left: 90 });
  canvas.dataset.testid = "gait-events-canvas";
}

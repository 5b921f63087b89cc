// mocapflow-gait visualiser: draws gait events (foot strikes, foot offs) on a time axis.
// The editor imports this module and calls render(element, preview, context) for outputs
// whose type is gait.GaitEvents; `preview` is the server's preview of the value
// ({kind: "table", columns: ["time_s", "side", "event"], rows: [...]}).

const COLOURS = { "Foot Strike": "#d62728", "Foot Off": "#1f77b4" };

export function render(element, preview, context = {}) {
  const rows = (preview && preview.rows) || [];
  const canvas = document.createElement("canvas");
  canvas.width = element.clientWidth || 600;
  canvas.height = 90;
  canvas.dataset.testid = "gait-events-canvas";
  element.replaceChildren(canvas);
  const g = canvas.getContext("2d");
  g.fillStyle = "#ffffff";
  g.fillRect(0, 0, canvas.width, canvas.height);
  if (!rows.length) {
    g.fillStyle = "#666";
    g.fillText("no events", 10, 20);
    return;
  }
  const times = rows.map((r) => r.time_s);
  const t0 = context.start ?? Math.min(...times);
  const t1 = context.end ?? Math.max(...times);
  const x = (t) => 10 + ((t - t0) / Math.max(t1 - t0, 1e-9)) * (canvas.width - 20);
  const lane = { Left: 25, Right: 65 };
  g.font = "11px sans-serif";
  for (const side of ["Left", "Right"]) {
    g.fillStyle = "#333";
    g.fillText(side, 2, lane[side] - 12);
  }
  for (const r of rows) {
    g.strokeStyle = COLOURS[r.event] || "#555";
    g.lineWidth = 2;
    g.beginPath();
    const y = lane[r.side] ?? 45;
    g.moveTo(x(r.time_s), y - 10);
    g.lineTo(x(r.time_s), y + 10);
    g.stroke();
  }
}

// A stable colour per pin type name (an optional "T | None" has the colour of T).
const FIXED: Record<string, string> = {
  "mocapflow.Motion": "#4f9dff",
  "mocapflow.Recording": "#b07cff",
  "mocapflow.Markers": "#ff9f43",
  "mocapflow.Table": "#2ecc71",
  "mocapflow.Params": "#f1c40f",
  "mocapflow.QuaternionChannel": "#ff6b9d",
  "mocapflow.VectorChannel": "#1dd1a1",
  "mocapflow.CompressedMotion": "#8395a7",
  "mocapflow.LiftedMotion": "#54a0ff",
  "builtins.int": "#c8d6e5",
  "builtins.float": "#e0e0a0",
  Any: "#dddddd",
};

function hash(s: string): number {
  let h = 2166136261;
  for (let i = 0; i < s.length; i++) { h ^= s.charCodeAt(i); h = Math.imul(h, 16777619); }
  return h >>> 0;
}

export function typeKey(t: string): string {
  const members = t.split("|").map((s) => s.trim()).filter((s) => s && s !== "None" && s !== "builtins.NoneType");
  return members.length ? members.join(" | ") : t;
}

export function typeColor(t: string): string {
  const k = typeKey(t);
  if (FIXED[k]) return FIXED[k];
  return `hsl(${hash(k) % 360}, 65%, 62%)`;
}

export function shortType(t: string): string {
  return t.split("|").map((s) => s.trim().replace(/^mocapflow\./, "").replace(/^builtins\./, "")).join(" | ");
}

const SERIES = ["#4f9dff", "#ff6b6b", "#2ecc71", "#f1c40f", "#b07cff", "#1dd1a1", "#ff9f43", "#ff6b9d", "#c8d6e5"];
export const seriesColor = (i: number) => SERIES[i % SERIES.length];

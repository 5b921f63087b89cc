// Node level of detail. Below LOD_ZOOM a node is drawn simplified (NodeView, lod.css): its title alone,
// as large as the node's box holds it, and never smaller on screen than LEGIBLE_PX; a title that does not
// fit at that size is cut with an ellipsis, and a box too small on screen for one legible line of a few
// characters shows no text.
// The zoom is read in steps (lodStep), so titles re-render a few times over the whole zoom range, not on
// every frame of a zoom, and the rest of a node only when it crosses LOD_ZOOM. Text is measured with a canvas's measureText (the browser's own font metrics):
// no layout pass per node, and the lines are broken here, so that nothing in a node needs an overflow clip.

/** Zoom below which nodes are simplified: a 12 px title is under 6 px on screen there. */
export const LOD_ZOOM = 0.5;
/** Smallest on-screen size (CSS px) of a simplified node's title. */
export const LEGIBLE_PX = 9;
/** Line height of the simplified title, in ems. */
export const LINE_HEIGHT = 1.15;
/** Room (flow px) kept free beside the simplified title: the pins stay drawn (and grabbable) on the node's
 * left and right edges, up to 33 px wide there (App's far-zoom pin size, half of it inside the box). */
export const PAD_X = 17;
/** Room (flow px) kept free above and below the simplified title. */
export const PAD_Y = 3;
/** Fewest characters a cut title shows: "Bu…" says nothing, and a thousand of them cost a pan its frames. */
export const MIN_CHARS = 4;
const STEP = 2 ** 0.25; // zoom ratio of one step: a title at the legible floor is 9 to 10.7 px on screen
const FONT = "700 100px system-ui, sans-serif"; // lod.css .mf-lod-title, at 100 px

/** Zoom below which a simplified node is a box without text: a 220 px node is 27 px wide on screen there, and
 * fewer than MIN_CHARS legible characters fit beside its pins. One step, so that zooming there re-renders nothing. */
export const BOXES_ZOOM = LOD_ZOOM / 4;
const BOXES_STEP = 9; // the first step below BOXES_ZOOM: LOD_ZOOM / STEP^8 = BOXES_ZOOM

/** 0 at ``zoom`` >= LOD_ZOOM (the full node), else k >= 1 with ``zoom`` in [LOD_ZOOM / STEP^k, LOD_ZOOM / STEP^(k-1)),
 * all zooms below BOXES_ZOOM one step. */
export function lodStep(zoom: number): number {
  if (zoom >= LOD_ZOOM) return 0;
  return Math.min(BOXES_STEP, 1 + Math.floor(Math.log(LOD_ZOOM / zoom) / Math.log(STEP) + 1e-9));
}

/** The smallest zoom of step ``k`` >= 1. */
export function stepZoom(k: number): number { return LOD_ZOOM / STEP ** k; }

let ctx: CanvasRenderingContext2D | null = null;
const widths = new Map<string, number>();

/** Width of ``text`` at 100 px in the simplified title's font (px), cached. */
function width100(text: string): number {
  let w = widths.get(text);
  if (w === undefined) {
    if (!ctx) { ctx = document.createElement("canvas").getContext("2d")!; }
    ctx.font = FONT;
    ctx.fontStretch = "condensed";
    w = ctx.measureText(text).width;
    widths.set(text, w);
  }
  return w;
}

/** ``words`` broken greedily into lines no wider than ``max`` (px at 100 px); a word wider than ``max`` gets a line. */
function wrap(words: string[], max: number): string[] {
  const lines: string[] = [];
  for (const w of words) {
    const last = lines.length ? lines[lines.length - 1] + " " + w : "";
    if (last && width100(last) <= max) lines[lines.length - 1] = last;
    else lines.push(w);
  }
  return lines;
}

/** ``line`` cut with an ellipsis to at most ``max`` px at 100 px. */
function cut(line: string, max: number): string {
  let n = line.length;
  while (n > 1 && width100(line.slice(0, n).trimEnd() + "…") > max) n--;
  return line.slice(0, n).trimEnd() + "…";
}

/** A simplified title: its font size (flow px) and lines. */
export interface LodTitle { font: number; lines: string[] }

/**
 * The simplified title of a node whose box is ``width`` x ``height`` flow px, at zoom step ``k`` >= 1.
 *
 * The largest font at which the whole title fits the box (less PAD_X and PAD_Y each side), or, when that is under
 * LEGIBLE_PX on screen at the step's smallest zoom, that legible size with the lines that fit (at least one),
 * the last cut with an ellipsis; null when the box itself is lower than one legible line, when fewer than
 * MIN_CHARS characters of the title would show, and below BOXES_ZOOM.
 */
export function lodTitle(title: string, width: number, height: number, k: number): LodTitle | null {
  const w = width - 2 * PAD_X, h = height - 2 * PAD_Y;
  const floor = LEGIBLE_PX / stepZoom(k);
  if (w <= 0 || floor > height || k >= BOXES_STEP) return null;
  const words = title.split(/\s+/).filter(Boolean);
  if (!words.length) return null;
  const fits = (f: number) => {
    const lines = wrap(words, (w * 100) / f);
    return lines.length * f * LINE_HEIGHT <= h && lines.every((l) => (width100(l) * f) / 100 <= w);
  };
  if (fits(floor)) {
    let lo = floor, hi = h / LINE_HEIGHT; // the font of one line filling the height
    if (fits(hi)) lo = hi;
    for (let i = 0; i < 12 && hi - lo > 0.25; i++) { const mid = (lo + hi) / 2; if (fits(mid)) lo = mid; else hi = mid; }
    return { font: lo, lines: wrap(words, (w * 100) / lo) };
  }
  const max = (w * 100) / floor, room = Math.max(1, Math.floor(h / (floor * LINE_HEIGHT))); // one line may fill the box
  const lines = wrap(words, max);
  const shown = lines.slice(0, room).map((l) => (width100(l) > max ? cut(l, max) : l));
  if (lines.length > room && !shown[room - 1].endsWith("…")) shown[room - 1] = cut(shown[room - 1] + " " + lines[room], max);
  return shown.join("").replace(/…/g, "").length < MIN_CHARS ? null : { font: floor, lines: shown };
}

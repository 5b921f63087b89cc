// The canvas's dot grid, drawn into an opaque <canvas> at whole device pixels whenever the viewport moves.
// It replaces React Flow's <Background>, an SVG <pattern> that costs about 20 ms of software rasterising per
// frame while panning, and then a tiled, scaled PNG that still cost about 6 ms of raster and 2.7 ms of
// compositing a frame (thread times from a Chrome trace of benchmarks/bench_web.py's pan, 300 nodes, at
// 1600x1000): the browser now copies an opaque bitmap, and drawing it takes one row of dots and one copy of
// that row per row of the grid. The spacing doubles or halves with the zoom so that dots stay between 12
// and 24 screen pixels apart; their centres sit on multiples of GAP flow units.
import { useEffect, useRef } from "react";
import { useStoreApi } from "@xyflow/react";

const GAP = 20; // flow units between dots at zoom 1
const DOT = "rgb(106, 114, 128)";

/** The screen spacing of the grid's dots at ``zoom``, in [12, 24) pixels. */
export function gridGap(zoom: number): number {
  let gap = GAP * zoom;
  while (gap < 12) gap *= 2;
  while (gap >= 24) gap /= 2;
  return gap;
}

/** Draw the grid of viewport ``[x, y, zoom]`` (CSS pixels) on ``ctx``, whose canvas has ``dpr`` device
 * pixels per CSS pixel, over ``background``; ``row`` is a scratch canvas as wide as it. */
function draw(ctx: CanvasRenderingContext2D, row: HTMLCanvasElement, [x, y, zoom]: [number, number, number],
  dpr: number, background: string) {
  const { width, height } = ctx.canvas;
  const gap = gridGap(zoom) * dpr;
  const dot = Math.max(1, Math.round(gap / 12)); // device pixels, as the 2-pixel dot of a 24-pixel tile scaled
  const x0 = (((x * dpr) % gap) + gap) % gap, y0 = (((y * dpr) % gap) + gap) % gap;
  if (row.width !== width || row.height !== dot) {
    row.width = width;
    row.height = dot;
  }
  const r = row.getContext("2d")!;
  r.clearRect(0, 0, width, dot);
  r.fillStyle = DOT;
  for (let cx = x0 - gap; cx < width + gap; cx += gap) r.fillRect(Math.round(cx - dot / 2), 0, dot, dot);
  ctx.fillStyle = background;
  ctx.fillRect(0, 0, width, height);
  for (let cy = y0 - gap; cy < height + gap; cy += gap) ctx.drawImage(row, 0, Math.round(cy - dot / 2));
}

export function Grid() {
  const ref = useRef<HTMLCanvasElement>(null);
  const store = useStoreApi();
  useEffect(() => {
    const canvas = ref.current!;
    const ctx = canvas.getContext("2d", { alpha: false })!;
    const row = document.createElement("canvas");
    const background = getComputedStyle(canvas).backgroundColor; // React Flow's pane colour, from its CSS
    canvas.style.backgroundColor = "transparent"; // the opaque bitmap covers it
    let dpr = 1;
    const redraw = () => draw(ctx, row, store.getState().transform, dpr, background);
    const resize = () => {
      dpr = window.devicePixelRatio || 1;
      canvas.width = Math.max(1, Math.round(canvas.clientWidth * dpr));
      canvas.height = Math.max(1, Math.round(canvas.clientHeight * dpr));
      redraw();
    };
    const observer = new ResizeObserver(resize);
    observer.observe(canvas);
    resize();
    const unsubscribe = store.subscribe((s, prev) => { if (s.transform !== prev.transform) redraw(); });
    return () => { observer.disconnect(); unsubscribe(); };
  }, [store]);
  return (
    <canvas ref={ref} className="react-flow__background react-flow__container" data-testid="canvas-grid"
      aria-hidden />
  );
}

// The canvas's dot grid: a 24-pixel PNG with one dot, tiled by the browser and moved with the viewport.
// It replaces React Flow's <Background>, an SVG <pattern> that costs about 20 ms of software rasterising per
// frame while panning; a tiled CSS radial-gradient still costs about 17 ms, the bitmap about 5 ms
// (thread times from a Chrome trace of benchmarks/bench_web.py's pan, 300 nodes). The spacing doubles or
// halves with the zoom so that dots stay between 12 and 24 screen pixels apart.
import { useStore, type ReactFlowState } from "@xyflow/react";

const GAP = 20; // flow units between dots at zoom 1
const DOT = "url(data:image/png;base64,iVBORw0KGgoAAAANSUhEUgAAABgAAAAYCAYAAADgdz34AAAAIklEQVR42mNgGAWjYBSMAuqCrKKG/yA8dC0YBaNgFIxUAADfBAltMWhs5gAAAABJRU5ErkJggg==)";

const transformOf = (s: ReactFlowState) => s.transform;

/** The screen spacing of the grid's dots at ``zoom``, in [12, 24) pixels. */
export function gridGap(zoom: number): number {
  let gap = GAP * zoom;
  while (gap < 12) gap *= 2;
  while (gap >= 24) gap /= 2;
  return gap;
}

export function Grid() {
  const [x, y, zoom] = useStore(transformOf);
  const gap = gridGap(zoom);
  return (
    <div className="react-flow__background react-flow__container mf-grid" data-testid="canvas-grid"
      style={{ backgroundImage: DOT, backgroundSize: `${gap}px ${gap}px`, backgroundPosition: `${x % gap - gap / 2}px ${y % gap - gap / 2}px` }} />
  );
}

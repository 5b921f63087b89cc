// Panel sizes: the palette, side and bottom panels can be resized (drag their edge) and collapsed;
// sizes, collapsed panels and the minimap choice are remembered in localStorage.
import { useCallback, useEffect, useState } from "react";

export const LAYOUT_KEY = "mocapflow.layout";

export interface LayoutState {
  palette: number; side: number; bottom: number; log: number; // pixels
  paletteOpen: boolean; sideOpen: boolean; bottomOpen: boolean; minimap: boolean;
}
const DEFAULTS: LayoutState = { palette: 200, side: 270, bottom: 300, log: 300, paletteOpen: true, sideOpen: true, bottomOpen: true, minimap: false };
const LIMITS: Record<"palette" | "side" | "bottom" | "log", [number, number]> = { palette: [140, 420], side: [200, 560], bottom: [120, 700], log: [160, 700] };

function load(): LayoutState {
  try {
    const raw = JSON.parse(localStorage.getItem(LAYOUT_KEY) ?? "{}") as Partial<LayoutState>;
    // the bottom panel takes a third of the window unless resized
    const bottom = Math.round(Math.max(200, Math.min(DEFAULTS.bottom, window.innerHeight / 3)));
    return { ...DEFAULTS, bottom, ...raw };
  } catch { return DEFAULTS; }
}

export function useLayout() {
  const [layout, setLayout] = useState<LayoutState>(load);
  useEffect(() => { localStorage.setItem(LAYOUT_KEY, JSON.stringify(layout)); }, [layout]);
  const resize = useCallback((k: keyof typeof LIMITS, v: number) => {
    const [lo, hi] = LIMITS[k];
    const max = k === "bottom" ? Math.min(hi, window.innerHeight - 200) : hi;
    setLayout((l) => ({ ...l, [k]: Math.round(Math.max(lo, Math.min(max, v))) }));
  }, []);
  const toggle = useCallback((k: "paletteOpen" | "sideOpen" | "bottomOpen" | "minimap") => setLayout((l) => ({ ...l, [k]: !l[k] })), []);
  return { layout, resize, toggle };
}

/** A drag handle on a panel's edge; ``onDrag`` gets the size the panel should take. */
export function Splitter({ dir, testid, start, sign, onDrag }: { dir: "col" | "row"; testid: string; start: number; sign: 1 | -1; onDrag: (size: number) => void }) {
  const onDown = (e: React.PointerEvent) => {
    e.preventDefault();
    const from = dir === "col" ? e.clientX : e.clientY;
    const move = (m: PointerEvent) => onDrag(start + sign * ((dir === "col" ? m.clientX : m.clientY) - from));
    const up = () => { window.removeEventListener("pointermove", move); window.removeEventListener("pointerup", up); };
    window.addEventListener("pointermove", move);
    window.addEventListener("pointerup", up);
  };
  return <div className={`splitter ${dir}`} data-testid={testid} onPointerDown={onDown} />;
}

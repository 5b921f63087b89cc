// Visualisers: time plots (uPlot), a 3D player (three.js), tables, figures and text, sharing one time cursor.
// This module is loaded on first use (the editor starts without uPlot and three.js).
import { useEffect, useState } from "react";
import type { Visualiser } from "./api";
import type { ViewKind, ViewSpec } from "./hooks/useViews";
import { type Preview, type ViewSource, fetchPreview } from "./preview";
import { TimePlot } from "./views/TimePlot";
import { Player3D } from "./views/Player3D";
import { EventsView, hasEvents } from "./views/Events";
import { ImageView, PluginView, TableView, ViewBoundary } from "./views/misc";

export { align, makePlot, plotOf } from "./views/TimePlot";
export { playerOf } from "./views/Player3D";
export { fetchPreview, timesOf } from "./preview";

function usePreviews(runId: string | null, sources: ViewSource[], runStatus: string) {
  const [data, setData] = useState<(Preview | null)[]>([]);
  const [err, setErr] = useState("");
  const key = sources.map((s) => `${s.output}#${s.item}`).join(",");
  useEffect(() => {
    if (!runId) return;
    if (runStatus === "running") { setErr("waiting for the run to end…"); return; }
    let live = true;
    Promise.all(sources.map((s) => fetchPreview(runId, s)))
      .then((r) => { if (live) { setData(r); setErr(""); } })
      .catch((e: Error) => { if (live) setErr(String(e.message || e)); });
    return () => { live = false; };
    // eslint-disable-next-line react-hooks/exhaustive-deps
  }, [runId, key, runStatus]);
  return { data, err };
}

/** The view a preview opens in by itself. */
function autoKind(p: Preview): ViewKind {
  switch (p.kind) {
    case "table": return "table";
    case "text": return "text";
    case "image": return "image";
    case "markers": return "player";
    default: return "plot";
  }
}

export interface ViewPanelProps {
  view: ViewSpec; runId: string | null; runStatus: string; visualisers: Visualiser[]; items: Record<string, number>;
  onClose: () => void; onKind: (k: ViewKind) => void; onOpenAs: (k: ViewKind) => void; onItem: (i: number) => void;
  active: boolean; onActivate: () => void;
}

export function ViewPanel(props: ViewPanelProps) {
  const { view, runId } = props;
  const { data, err } = usePreviews(runId, view.sources, props.runStatus);
  const first = data[0] ?? null;
  const srcType = view.sources[0]?.type ?? "";
  const offered = props.visualisers.filter((v) => v.types.includes(srcType));
  let kind = view.kind;
  if (kind === "auto" && offered.length) kind = `plugin:${offered[0].name}`;
  if (kind === "auto" && first) kind = autoKind(first);
  const plugin = kind.startsWith("plugin:") ? props.visualisers.find((v) => `plugin:${v.name}` === kind) : undefined;
  const spatial = data.some((p) => p?.kind === "motion" || p?.kind === "markers");
  const timed = spatial || data.some((p) => p?.kind === "channels");
  const events = data.some(hasEvents);
  const nItems = Math.max(...view.sources.map((s) => props.items[s.output] ?? 1), first?.items ?? 1, 1);
  const item = view.sources[0]?.item ?? 0;
  const go = (i: number) => props.onItem(Math.max(0, Math.min(nItems - 1, i)));
  return (
    <div className={"view" + (props.active ? " active" : "")} data-testid={`view-${kind}`} data-view={view.id} onMouseDown={props.onActivate}>
      <div className="view-head">
        <span className="view-title">{view.sources.map((s) => s.label).join(" vs ")}</span>
        {nItems > 1 && (
          <span className="item-chooser small-text" data-testid="item-chooser">
            <button className="small" data-testid="item-prev" disabled={item <= 0} onClick={() => go(item - 1)} title="the item before">‹</button>
            <label>item <input className="item-input" data-testid="item-input" type="number" min={0} max={nItems - 1} value={item}
              onChange={(e) => { const v = Number(e.target.value); if (Number.isInteger(v)) go(v); }} /> of {nItems}</label>
            <button className="small" data-testid="item-next" disabled={item >= nItems - 1} onClick={() => go(item + 1)} title="the item after">›</button>
            {first?.source && first.item === item && <span className="muted item-source" data-testid="item-source" title={first.source}>{first.source.split("/").pop()}</span>}
          </span>
        )}
        {offered.map((v) => kind !== `plugin:${v.name}` && <button key={v.name} className="small" data-testid={`vis-${v.name}`} onClick={() => props.onKind(`plugin:${v.name}`)}>{v.title || v.name}</button>)}
        {offered.length > 0 && first?.kind === "table" && kind !== "table" && <button className="small" data-testid="as-table" onClick={() => props.onKind("table")}>table</button>}
        {spatial && kind !== "player" && <button className="small" data-testid="open-player" onClick={() => props.onOpenAs("player")}>3D</button>}
        {timed && kind !== "plot" && <button className="small" data-testid="open-plot" onClick={() => props.onOpenAs("plot")}>plot</button>}
        {events && kind !== "events" && <button className="small" data-testid="open-events" title="the events on a timeline (stored, detected)" onClick={() => props.onOpenAs("events")}>events</button>}
        <button className="small" data-testid="close-view" onClick={props.onClose}>×</button>
      </div>
      <div className="view-body"><ViewBoundary>
        {err && <div className="field-error">{err}</div>}
        {!err && !first && <div className="muted">loading…</div>}
        {first && kind === "plot" && <TimePlot viewId={view.id} previews={data} sources={view.sources} />}
        {first && kind === "player" && <Player3D viewId={view.id} previews={data} sources={view.sources} />}
        {first && kind === "events" && <EventsView viewId={view.id} previews={data} sources={view.sources} />}
        {first?.kind === "table" && kind === "table" && <TableView pv={first} />}
        {first?.kind === "image" && kind === "image" && <ImageView pv={first} />}
        {first && plugin && <PluginView vis={plugin} preview={first} viewId={view.id} />}
        {first && kind === "text" && <pre className="text-view">{data.map((d) => (d?.kind === "text" ? d.text : JSON.stringify(d).slice(0, 4000))).join("\n\n")}</pre>}
      </ViewBoundary></div>
    </div>
  );
}

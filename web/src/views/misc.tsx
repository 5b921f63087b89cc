// Small visualisers: tables, figures (images), text, plug-in visualisers, and an error boundary.
import { Component, useEffect, useRef, useState, type ReactNode } from "react";
import type { Visualiser } from "../api";
import { timeCursor } from "../runStore";
import type { ImagePreview, Preview, TablePreview } from "../preview";

export function TableView({ pv }: { pv: TablePreview }) {
  const rows = pv.rows ?? [];
  return (
    <div className="table-wrap" data-testid="view-table-data" data-rows={rows.length}>
      <div className="muted small-text" data-testid="table-rows">{rows.length} row(s)</div>
      <table>
        <thead><tr>{pv.columns.map((c) => <th key={c}>{c}</th>)}</tr></thead>
        <tbody>
          {rows.slice(0, 1000).map((r, i) => (
            <tr key={i}>{pv.columns.map((c, k) => { const v = r[c]; return <td key={k}>{v === null || v === undefined ? "" : typeof v === "number" ? (Number.isInteger(v) ? v : v.toPrecision(5)) : String(v)}</td>; })}</tr>
          ))}
        </tbody>
      </table>
      {rows.length > 1000 && <div className="muted">{rows.length - 1000} more rows</div>}
    </div>
  );
}

/** The figure files a sink wrote, shown inline. */
export function ImageView({ pv }: { pv: ImagePreview }) {
  return (
    <div className="image-view" data-testid="image-view">
      <div className="muted small-text">{pv.path}</div>
      <img data-testid="view-image-img" src={`data:${pv.mime};base64,${pv.data}`} alt={pv.path} />
      {pv.text && <div className="muted small-text">{pv.text}</div>}
    </div>
  );
}

/** A plug-in visualiser: an ES module served by the server, exporting render(element, preview, context). */
export function PluginView({ vis, preview, viewId }: { vis: Visualiser; preview: Preview; viewId: string }) {
  const el = useRef<HTMLDivElement>(null);
  const [err, setErr] = useState("");
  useEffect(() => {
    let live = true;
    import(/* @vite-ignore */ vis.module)
      .then((mod: { render: (el: HTMLElement, pv: Preview, ctx: unknown) => void }) => {
        if (!live || !el.current) return;
        const t = "t" in preview && Array.isArray(preview.t) ? preview.t : null;
        mod.render(el.current, preview, {
          start: t ? t[0] : undefined, end: t ? t[t.length - 1] : undefined,
          time: timeCursor.get(), setTime: (x: number) => timeCursor.set(x, viewId),
        });
      })
      .catch((e: Error) => live && setErr(`visualiser ${vis.name}: ${e?.message ?? e}`));
    return () => { live = false; };
  }, [vis, preview, viewId]);
  return <>{err && <div className="field-error">{err}</div>}<div ref={el} className="plugin-view" data-testid={`plugin-${vis.name}`} /></>;
}

/** A visualiser that throws shows its error instead of taking the editor down. */
export class ViewBoundary extends Component<{ children: ReactNode }, { error: string | null }> {
  state = { error: null as string | null };
  static getDerivedStateFromError(e: unknown) { return { error: String((e as Error)?.message ?? e) }; }
  render() { return this.state.error ? <div className="field-error">cannot show this: {this.state.error}</div> : this.props.children; }
}

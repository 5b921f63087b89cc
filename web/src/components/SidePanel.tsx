// The side panel: the settings of the one selected node, or what to do with none or several.
import { useEffect, useState } from "react";
import type { NodeSpec } from "../api";
import { type Preview, type ViewSource, fetchPreview } from "../preview";
import type { Level, SpecMap } from "../doc";
import { pinsOf } from "../doc";
import { SettingsPanel } from "../Panels";

export interface SideProps {
  level: Level; prefix: string; selected: string[]; specs: SpecMap; hasRun: boolean;
  onSetting: (id: string, name: string, v: unknown) => void; onLabel: (id: string, label: string) => void;
  onOpenGroup: (id: string) => void; onUngroup: (id: string) => void;
  onView: (id: string, pin: string, overlay: boolean) => void; onViewSink: (id: string) => void;
  runId: string | null; runStatus: string; sourceFeeding: (node: string, pin: string) => ViewSource | null;
}

/** Joint, marker and channel names of a preview. */
export function namesOf(p: Preview): string[] {
  if (p.kind === "motion") return p.joints;
  if (p.kind === "markers") return [...p.labels, ...Object.keys(p.channels?.series ?? {})];
  if (p.kind === "channels") return Object.keys(p.series);
  return [];
}

/** The names in the data feeding node ``id``'s first wired input, from the last run (none before one). */
function useUpstreamNames(p: SideProps, id: string | null, inputs: string[]): string[] {
  const [names, setNames] = useState<string[]>([]);
  const src = id && p.runId && p.runStatus !== "running"
    ? inputs.map((pin) => p.sourceFeeding(id, pin)).find((x) => x) ?? null : null;
  const key = src ? `${p.runId}|${src.output}` : "";
  useEffect(() => {
    setNames([]);
    if (!src || !p.runId) return;
    let live = true;
    fetchPreview(p.runId, src).then((pv) => { if (live) setNames(namesOf(pv)); }).catch(() => {});
    return () => { live = false; };
    // eslint-disable-next-line react-hooks/exhaustive-deps
  }, [key]);
  return names;
}

export function SidePanel(p: SideProps) {
  const id = p.selected.length === 1 && p.level.nodes[p.selected[0]] ? p.selected[0] : null;
  const entry = id ? p.level.nodes[id] : null;
  const spec0 = entry?.type ? p.specs.get(entry.type) : undefined;
  const names = useUpstreamNames(p, id, spec0?.inputs.map((x) => x.name) ?? []);
  if (!id || !entry) {
    return (
      <div className="side">
        <div className="settings muted" data-testid="settings-empty">
          {p.selected.length > 1 ? `${p.selected.length} nodes selected: Group (Ctrl+G), copy (Ctrl+C) or delete them.`
            : "Select a node to edit its settings. Drag nodes from the palette, double-click the canvas to search, right-click for more; ? lists the shortcuts."}
        </div>
      </div>
    );
  }
  const spec: NodeSpec | undefined = entry.type ? p.specs.get(entry.type) : undefined;
  const pins = pinsOf(entry, p.specs, id, p.level);
  return (
    <div className="side">
      <SettingsPanel key={p.prefix + id} id={id} entry={entry} spec={spec} inputs={pins.inputs} outputs={pins.outputs} hasRun={p.hasRun} names={names}
        onSetting={(name, v) => p.onSetting(id, name, v)} onLabel={(l) => p.onLabel(id, l)}
        onOpenGroup={() => p.onOpenGroup(id)} onUngroup={() => p.onUngroup(id)} onView={(pin, overlay) => p.onView(id, pin, overlay)} />
      {spec?.kind === "sink" && p.hasRun && <button data-testid="view-sink" onClick={() => p.onViewSink(id)}>View this sink</button>}
    </div>
  );
}

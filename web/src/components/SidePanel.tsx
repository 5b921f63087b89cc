// The side panel: the settings of the one selected node, or what to do with none or several.
import type { NodeSpec } from "../api";
import type { Level, SpecMap } from "../doc";
import { pinsOf } from "../doc";
import { SettingsPanel } from "../Panels";

export interface SideProps {
  level: Level; prefix: string; selected: string[]; specs: SpecMap; hasRun: boolean;
  onSetting: (id: string, name: string, v: unknown) => void; onLabel: (id: string, label: string) => void;
  onOpenGroup: (id: string) => void; onUngroup: (id: string) => void;
  onView: (id: string, pin: string, overlay: boolean) => void; onViewSink: (id: string) => void;
}

export function SidePanel(p: SideProps) {
  const id = p.selected.length === 1 && p.level.nodes[p.selected[0]] ? p.selected[0] : null;
  const entry = id ? p.level.nodes[id] : null;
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
      <SettingsPanel key={p.prefix + id} id={id} entry={entry} spec={spec} inputs={pins.inputs} outputs={pins.outputs} hasRun={p.hasRun}
        onSetting={(name, v) => p.onSetting(id, name, v)} onLabel={(l) => p.onLabel(id, l)}
        onOpenGroup={() => p.onOpenGroup(id)} onUngroup={() => p.onUngroup(id)} onView={(pin, overlay) => p.onView(id, pin, overlay)} />
      {spec?.kind === "sink" && p.hasRun && <button data-testid="view-sink" onClick={() => p.onViewSink(id)}>View this sink</button>}
    </div>
  );
}

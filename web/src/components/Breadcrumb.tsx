// Where the canvas is: the graph, then each open group; a click goes back up.
import { type GraphDoc, getLevel } from "../doc";

export function Breadcrumb({ doc, levelPath, onGo }: { doc: GraphDoc; levelPath: string[]; onGo: (path: string[]) => void }) {
  const crumbs = [{ label: doc.name || "graph", path: [] as string[] }];
  levelPath.forEach((id, i) => {
    const l = getLevel(doc, levelPath.slice(0, i));
    crumbs.push({ label: l?.nodes[id]?.label || id, path: levelPath.slice(0, i + 1) });
  });
  return (
    <div className="breadcrumb" data-testid="breadcrumb">
      {crumbs.map((b, i) => (
        <span key={i}>
          {i > 0 && " › "}
          <a data-testid={`crumb-${i}`} className={i === crumbs.length - 1 ? "current" : ""} onClick={() => onGo(b.path)}>{b.label}</a>
        </span>
      ))}
    </div>
  );
}

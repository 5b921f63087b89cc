import { lazy, Suspense, useCallback, useEffect, useMemo, useRef, useState } from "react";
import {
  ReactFlow, ReactFlowProvider, Background, Controls, MiniMap, useReactFlow,
  applyNodeChanges, applyEdgeChanges,
  type Edge, type NodeChange, type EdgeChange, type Connection, type OnConnectStartParams,
} from "@xyflow/react";
import "@xyflow/react/dist/style.css";
import { api, initToken, runEvents, ApiError, type Catalog, type NodeSpec, type Problem, type RunEvent } from "./api";
import {
  type GraphDoc, type Level, type SpecMap, type Assignable, type NodeEntry, type Ref, type GroupBody,
  emptyDoc, getLevel, setLevel, pinsOf, isAssignable, newId, posOf, layoutAll, withPositions,
  removeNodes, removeEdges, edgeKey, groupNodes, ungroup, extract, paste, nodeTitle, settingError,
} from "./doc";
import { NodeView, EditorContext, type FlowNode, type NodeData, type Connecting, type EditorCtx } from "./NodeView";
import { Palette, QuickAdd, SettingsPanel, OpenDialog, PromptDialog, DND_TYPE } from "./Panels";
import type { ViewSpec, ViewSource } from "./Views";

// the visualisers (uPlot, three.js) load on first use, so the editor starts faster
const ViewPanel = lazy(() => import("./Views").then((m) => ({ default: m.ViewPanel })));
import { runStore, timeCursor } from "./runStore";
import { typeColor } from "./colors";

const nodeTypes = { mf: NodeView };
const AUTOSAVE_KEY = "mocapflow.autosave";
const LAST_KEY = "mocapflow.lastPath";
const CLIP_KEY = "mocapflow.clipboard";
const BOUNDARY_IN = "__inputs__", BOUNDARY_OUT = "__outputs__";
const NEW_PIN = "__new__"; // the boundary handle that exposes a new group pin

interface History { past: GraphDoc[]; present: GraphDoc; future: GraphDoc[]; coalesce: string | null; at: number }
interface LogLine { kind: string; node: string | null; item: number | null; text: string; traceback?: string; time: number }
interface RunInfo { id: string; status: string }

function summaryOf(entry: NodeEntry, spec: NodeSpec | undefined): string {
  if (entry.group) return `${Object.keys(entry.group.nodes).length} nodes`;
  if (!spec) return "";
  const s = entry.settings ?? {};
  return spec.settings
    .filter((st) => s[st.name] !== undefined && s[st.name] !== "")
    .slice(0, 3)
    .map((st) => `${st.name}=${String(s[st.name]).slice(0, 18)}`)
    .join(" · ");
}

function Editor() {
  const rf = useReactFlow<FlowNode, Edge>();
  const [catalog, setCatalog] = useState<Catalog | null>(null);
  const [assignable, setAssignable] = useState<Assignable>({});
  const [status, setStatus] = useState("");
  const [hist, setHist] = useState<History>({ past: [], present: emptyDoc(), future: [], coalesce: null, at: 0 });
  const [savedDoc, setSavedDoc] = useState<GraphDoc>(hist.present);
  const [filePath, setFilePath] = useState<string | null>(null);
  const [levelPath, setLevelPath] = useState<string[]>([]);
  const [rfNodes, setRfNodes] = useState<FlowNode[]>([]);
  const [rfEdges, setRfEdges] = useState<Edge[]>([]);
  const [connecting, setConnecting] = useState<Connecting | null>(null);
  const [problems, setProblems] = useState<Problem[]>([]);
  const [run, setRun] = useState<RunInfo | null>(null);
  const [logs, setLogs] = useState<LogLine[]>([]);
  const [results, setResults] = useState<Record<string, { type: string; summary: string; items: number }>>({});
  const [views, setViews] = useState<ViewSpec[]>([]);
  const [activeView, setActiveView] = useState<string | null>(null);
  const [dialog, setDialog] = useState<null | "open" | "saveas" | "rename">(null);
  const [quick, setQuick] = useState<null | { x: number; y: number; fx: number; fy: number }>(null);
  const [errorPath, setErrorPath] = useState<string | null>(null);
  const [restore, setRestore] = useState<null | { path: string | null; doc: GraphDoc; time: number }>(null);
  const [selectedIds, setSelectedIds] = useState<string[]>([]);
  const wrapper = useRef<HTMLDivElement>(null);
  const selectedRef = useRef<Set<string>>(new Set());
  const docRef = useRef(hist.present);
  docRef.current = hist.present;
  const levelPathRef = useRef(levelPath);
  levelPathRef.current = levelPath;
  const pasteCount = useRef(0);
  const closeWs = useRef<(() => void) | null>(null);

  const specs: SpecMap = useMemo(() => new Map((catalog?.nodes ?? []).map((s) => [s.id, s])), [catalog]);
  const specsRef = useRef(specs);
  specsRef.current = specs;
  const doc = hist.present;
  const level: Level = getLevel(doc, levelPath) ?? doc;
  const dirty = doc !== savedDoc;
  const prefix = levelPath.length ? levelPath.join("/") + "/" : "";

  // ---- history -------------------------------------------------------------------------------
  const commit = useCallback((fn: (d: GraphDoc) => GraphDoc, coalesce: string | null = null) => {
    setHist((h) => {
      const next = fn(h.present);
      if (next === h.present) return h;
      const now = Date.now();
      if (coalesce && h.coalesce === coalesce && now - h.at < 1500) return { ...h, present: next, future: [], at: now };
      return { past: [...h.past.slice(-199), h.present], present: next, future: [], coalesce, at: now };
    });
  }, []);
  const editLevel = useCallback((fn: (l: Level) => Level, coalesce: string | null = null) => {
    const path = levelPathRef.current;
    commit((d) => {
      const l = getLevel(d, path);
      if (!l) return d;
      const n = fn(l);
      return n === l ? d : setLevel(d, path, n);
    }, coalesce);
  }, [commit]);
  const undo = useCallback(() => setHist((h) => h.past.length ? { past: h.past.slice(0, -1), present: h.past[h.past.length - 1], future: [h.present, ...h.future], coalesce: null, at: 0 } : h), []);
  const redo = useCallback(() => setHist((h) => h.future.length ? { past: [...h.past, h.present], present: h.future[0], future: h.future.slice(1), coalesce: null, at: 0 } : h), []);

  // a level that no longer exists (after an undo) -> go up
  useEffect(() => {
    if (levelPath.length && !getLevel(doc, levelPath)) {
      let p = levelPath;
      while (p.length && !getLevel(doc, p)) p = p.slice(0, -1);
      setLevelPath(p);
    }
  }, [doc, levelPath]);

  // entering or leaving a group shows all of that level
  const levelKey = levelPath.join("/");
  const firstLevel = useRef(true);
  useEffect(() => {
    if (firstLevel.current) { firstLevel.current = false; return; }
    const t = setTimeout(() => rf.fitView({ padding: 0.2, maxZoom: 1.2 }), 80);
    return () => clearTimeout(t);
  }, [levelKey, rf]);

  // ---- loading ---------------------------------------------------------------------------------
  const openDoc = useCallback((raw: any, path: string | null) => {
    const d = layoutAll(raw as GraphDoc, specsRef.current);
    setHist({ past: [], present: d, future: [], coalesce: null, at: 0 });
    setSavedDoc(d);
    setFilePath(path);
    setLevelPath([]);
    setProblems([]);
    selectedRef.current = new Set();
    if (path) localStorage.setItem(LAST_KEY, path);
    setTimeout(() => (Object.keys(d.nodes).length ? rf.fitView({ padding: 0.15, maxZoom: 1.2 }) : rf.setViewport({ x: 0, y: 0, zoom: 1 })), 60);
  }, [rf]);

  const openPath = useCallback(async (path: string) => {
    try {
      const d = await api.graph(path);
      openDoc(d, path);
      setStatus(`opened ${path}`);
    } catch (e: any) {
      setStatus(`cannot open ${path}: ${e.message}`);
    }
  }, [openDoc]);

  useEffect(() => {
    initToken();
    (async () => {
      try {
        const [cat, asg] = await Promise.all([api.catalog(), api.assignable()]);
        setCatalog(cat);
        setAssignable(asg.pairs);
        specsRef.current = new Map(cat.nodes.map((s) => [s.id, s]));
      } catch (e: any) {
        setStatus(e instanceof ApiError && e.status === 401 ? "not authorised: open the URL with ?token= that 'mocapflow serve' printed" : `cannot reach the server: ${e.message}`);
        return;
      }
      const saved = localStorage.getItem(AUTOSAVE_KEY);
      const params = new URLSearchParams(window.location.search);
      let target = params.get("graph") || localStorage.getItem(LAST_KEY);
      if (saved) {
        try {
          const a = JSON.parse(saved);
          if (a && a.doc && a.doc.format === "mocapflow-graph") {
            setRestore(a);
            if (!params.get("graph")) target = a.path;
          }
        } catch { /* ignore */ }
      }
      if (!target) {
        try {
          const g = (await api.graphs()).graphs;
          target = g.length ? (g.find((x) => /table1/.test(x.path)) ?? g[0]).path : null;
        } catch { target = null; }
      }
      if (target) {
        try { openDoc(await api.graph(target), target); setStatus(`opened ${target}`); }
        catch { localStorage.removeItem(LAST_KEY); }
      }
    })();
  }, [openDoc]);

  // autosave of the open graph (a closed tab loses nothing)
  useEffect(() => {
    if (restore) return; // do not overwrite what is offered for restoring
    const t = setTimeout(() => {
      if (dirty) localStorage.setItem(AUTOSAVE_KEY, JSON.stringify({ path: filePath, doc, time: Date.now() }));
      else localStorage.removeItem(AUTOSAVE_KEY);
    }, 200);
    return () => clearTimeout(t);
  }, [doc, dirty, filePath, restore]);

  // live validation of the open graph (the server's validate(), debounced)
  useEffect(() => {
    if (!catalog || Object.keys(doc.nodes).length === 0) return;
    let live = true;
    const t = setTimeout(() => {
      api.validate(doc).then((r) => { if (live) setProblems(r.problems ?? []); }).catch(() => {});
    }, 600);
    return () => { live = false; clearTimeout(t); };
  }, [doc, catalog]);

  useEffect(() => {
    document.title = `${dirty ? "● " : ""}${doc.name || filePath || "untitled"} — mocapflow`;
  }, [dirty, doc.name, filePath]);

  // ---- the flow view of the current level ----------------------------------------------------------
  const dataCache = useRef(new Map<string, { entry: NodeEntry; probs: string; data: NodeData; specs: SpecMap }>());
  useEffect(() => {
    const probsBy = new Map<string, string[]>();
    for (const p of problems) if (p.node) {
      const k = p.node;
      if (!probsBy.has(k)) probsBy.set(k, []);
      probsBy.get(k)!.push((p.pin ? p.pin + ": " : "") + p.message);
    }
    const nodes: FlowNode[] = [];
    const cache = dataCache.current;
    for (const [id, entry] of Object.entries(level.nodes)) {
      const probs = probsBy.get(prefix + id) ?? [];
      const pkey = probs.join("\n");
      const key = prefix + id;
      let c = cache.get(key);
      if (!c || c.entry !== entry || c.probs !== pkey || c.specs !== specs) {
        const spec = entry.type ? specs.get(entry.type) : undefined;
        const pins = pinsOf(entry, specs, id, level);
        c = {
          entry, probs: pkey, specs,
          data: {
            entry, title: nodeTitle(entry, specs), typeId: entry.group ? "group" : entry.type ?? "",
            kind: entry.group ? "group" : spec?.kind ?? "unknown", inputs: pins.inputs, outputs: pins.outputs,
            summary: summaryOf(entry, spec), problems: probs,
          },
        };
        cache.set(key, c);
      }
      const p = posOf(entry) ?? [0, 0];
      nodes.push({ id, type: "mf", position: { x: p[0], y: p[1] }, data: c.data, selected: selectedRef.current.has(id) });
    }
    const edges: Edge[] = level.edges
      .filter((e) => level.nodes[e.from.node] && level.nodes[e.to.node])
      .map((e) => {
        const src = level.nodes[e.from.node];
        const t = pinsOf(src, specs, e.from.node, level).outputs.find((p) => p.name === e.from.pin)?.type ?? "Any";
        return { id: edgeKey(e), source: e.from.node, sourceHandle: e.from.pin, target: e.to.node, targetHandle: e.to.pin, style: { stroke: typeColor(t), strokeWidth: 2 } };
      });
    if (levelPath.length) {
      // the group's boundary: its exposed pins, read-only
      const g = level as any;
      const xs = nodes.map((n) => n.position.x), ys = nodes.map((n) => n.position.y);
      const minX = xs.length ? Math.min(...xs) : 0, maxX = xs.length ? Math.max(...xs) : 0, minY = ys.length ? Math.min(...ys) : 0;
      const outer = getLevel(doc, levelPath.slice(0, -1));
      const gEntry = outer?.nodes[levelPath[levelPath.length - 1]];
      const gp = gEntry ? pinsOf(gEntry, specs) : { inputs: [], outputs: [] };
      const mk = (id: string, b: "inputs" | "outputs", x: number): FlowNode => ({
        id, type: "mf", position: { x, y: minY }, draggable: false, deletable: false, selectable: false,
        data: { entry: {}, title: b === "inputs" ? "group inputs" : "group outputs", typeId: "boundary", kind: "boundary",
          inputs: b === "outputs" ? [...gp.outputs, { name: NEW_PIN, type: "Any" }] : [],
          outputs: b === "inputs" ? [...gp.inputs, { name: NEW_PIN, type: "Any" }] : [], summary: "", problems: [], boundary: b },
      });
      nodes.push(mk(BOUNDARY_IN, "inputs", minX - 240), mk(BOUNDARY_OUT, "outputs", maxX + 300));
      for (const [name, targets] of Object.entries(g.inputs ?? {}) as [string, Ref[]][])
        for (const t of targets) edges.push({ id: `in:${name}->${t.node}.${t.pin}`, source: BOUNDARY_IN, sourceHandle: name, target: t.node, targetHandle: t.pin, style: { strokeDasharray: "4 3" } });
      for (const [name, s] of Object.entries(g.outputs ?? {}) as [string, Ref][])
        edges.push({ id: `out:${s.node}.${s.pin}->${name}`, source: s.node, sourceHandle: s.pin, target: BOUNDARY_OUT, targetHandle: name, style: { strokeDasharray: "4 3" } });
    }
    setRfNodes((prev) => {
      // keep what React Flow measured, or it hides the node until it measures it again
      const before = new Map(prev.map((n) => [n.id, n]));
      return nodes.map((n) => {
        const o = before.get(n.id);
        if (!o) return n;
        if (o.data === n.data && o.position.x === n.position.x && o.position.y === n.position.y && !!o.selected === !!n.selected && !o.dragging) return o;
        return o.measured ? { ...n, measured: o.measured } : n;
      });
    });
    setRfEdges((old) => {
      const sel = new Set(old.filter((e) => e.selected).map((e) => e.id));
      return edges.map((e) => (sel.has(e.id) ? { ...e, selected: true } : e));
    });
  }, [level, levelPath, prefix, specs, problems, doc]);

  const levelEdges = level.edges;
  const connected = useMemo(() => new Set(levelEdges.map((e) => `${e.to.node}.${e.to.pin}`)), [levelEdges]);

  // ---- flow callbacks ------------------------------------------------------------------------------
  const onNodesChange = useCallback((changes: NodeChange<FlowNode>[]) => {
    const keep = changes.filter((c) => c.type !== "remove");
    setRfNodes((ns) => {
      const next = applyNodeChanges(keep, ns);
      if (keep.some((c) => c.type === "select")) {
        selectedRef.current = new Set(next.filter((n) => n.selected).map((n) => n.id));
        setSelectedIds([...selectedRef.current]);
      }
      return next;
    });
  }, []);
  const onEdgesChange = useCallback((changes: EdgeChange[]) => {
    setRfEdges((es) => applyEdgeChanges(changes.filter((c) => c.type !== "remove"), es));
  }, []);
  const onNodeDragStop = useCallback((_: unknown, __: unknown, dragged: FlowNode[]) => {
    const pos: Record<string, [number, number]> = {};
    for (const n of dragged) if (!n.id.startsWith("__")) pos[n.id] = [n.position.x, n.position.y];
    editLevel((l) => {
      const moved = Object.entries(pos).some(([id, p]) => {
        const o = posOf(l.nodes[id]);
        return !o || Math.round(o[0]) !== Math.round(p[0]) || Math.round(o[1]) !== Math.round(p[1]);
      });
      return moved ? withPositions(l, pos) : l;
    });
  }, [editLevel]);

  const pinType = useCallback((node: string, pin: string, dir: "in" | "out"): string | null => {
    const path = levelPathRef.current;
    if ((node === BOUNDARY_IN && dir === "out") || (node === BOUNDARY_OUT && dir === "in")) {
      if (pin === NEW_PIN) return "Any";
      const parent = getLevel(docRef.current, path.slice(0, -1));
      const g = parent?.nodes[path[path.length - 1]];
      if (!g) return null;
      const pins = pinsOf(g, specs);
      return (node === BOUNDARY_IN ? pins.inputs : pins.outputs).find((p) => p.name === pin)?.type ?? null;
    }
    const l = getLevel(docRef.current, levelPathRef.current);
    const e = l?.nodes[node];
    if (!e || !l) return null;
    const pins = pinsOf(e, specs, node, l);
    return (dir === "in" ? pins.inputs : pins.outputs).find((p) => p.name === pin)?.type ?? null;
  }, [specs]);

  const isValidConnection = useCallback((c: Connection | Edge) => {
    if (!c.source || !c.target || !c.sourceHandle || !c.targetHandle) return false;
    if (c.source === c.target || c.source === BOUNDARY_OUT || c.target === BOUNDARY_IN) return false;
    if (c.source === BOUNDARY_IN && c.target === BOUNDARY_OUT) return false;
    const l = getLevel(docRef.current, levelPathRef.current);
    if (!l) return false;
    const gb = l as Partial<GroupBody>;
    if (c.target === BOUNDARY_OUT) return c.targetHandle === NEW_PIN; // each exposed output has one source
    // one edge per input (an exposed group input feeding it counts)
    if (l.edges.some((e) => e.to.node === c.target && e.to.pin === c.targetHandle)) return false;
    if (Object.values(gb.inputs ?? {}).some((ts) => ts.some((t) => t.node === c.target && t.pin === c.targetHandle))) return false;
    const st = pinType(c.source, c.sourceHandle, "out"), dt = pinType(c.target, c.targetHandle, "in");
    if (!st || !dt || !isAssignable(assignable, st, dt)) return false;
    // no cycles
    const succ = new Map<string, string[]>();
    for (const e of l.edges) { if (!succ.has(e.from.node)) succ.set(e.from.node, []); succ.get(e.from.node)!.push(e.to.node); }
    const stack = [c.target], seen = new Set<string>();
    while (stack.length) {
      const n = stack.pop()!;
      if (n === c.source) return false;
      if (seen.has(n)) continue;
      seen.add(n);
      stack.push(...(succ.get(n) ?? []));
    }
    return true;
  }, [assignable, pinType]);

  const onConnect = useCallback((c: Connection) => {
    if (!isValidConnection(c)) { setStatus("that connection is refused: the types do not match"); return; }
    if (c.source === BOUNDARY_IN || c.target === BOUNDARY_OUT) {
      // expose a pin of the open group
      editLevel((l) => {
        const g = l as GroupBody;
        const inputs = { ...(g.inputs ?? {}) }, outputs = { ...(g.outputs ?? {}) };
        const unique = (base: string, taken: Record<string, unknown>) => { if (!(base in taken)) return base; for (let i = 2; ; i++) if (!(`${base}${i}` in taken)) return `${base}${i}`; };
        if (c.source === BOUNDARY_IN) {
          const name = c.sourceHandle === NEW_PIN ? unique(c.targetHandle!, inputs) : c.sourceHandle!;
          inputs[name] = [...(inputs[name] ?? []), { node: c.target, pin: c.targetHandle! }];
        } else {
          const name = unique(c.sourceHandle!, outputs);
          outputs[name] = { node: c.source, pin: c.sourceHandle! };
        }
        return { ...l, inputs, outputs } as Level;
      });
      return;
    }
    editLevel((l) => ({ ...l, edges: [...l.edges, { from: { node: c.source, pin: c.sourceHandle! }, to: { node: c.target, pin: c.targetHandle! } }] }));
  }, [editLevel, isValidConnection]);

  const onConnectStart = useCallback((_: unknown, p: OnConnectStartParams) => {
    if (!p.nodeId || !p.handleId) return;
    const dir = p.handleType === "source" ? "out" : "in";
    const t = pinType(p.nodeId, p.handleId, dir);
    if (t) setConnecting({ dir, type: t, node: p.nodeId, pin: p.handleId });
  }, [pinType]);
  const onConnectEnd = useCallback((ev: MouseEvent | TouchEvent) => {
    setConnecting((c) => {
      if (c) {
        const el = (ev.target as Element | null)?.closest?.(".react-flow__handle");
        if (el && el.classList.contains("incompatible")) setStatus("that connection is refused: the types do not match");
      }
      return null;
    });
  }, []);

  // ---- adding, deleting, grouping, clipboard -------------------------------------------------------------
  const addNode = useCallback((type: string, x: number, y: number) => {
    const spec = specs.get(type);
    if (!spec) return;
    const l = getLevel(docRef.current, levelPathRef.current);
    if (!l) return;
    const id = newId(type.split(".").pop() || "node", l.nodes);
    const settings: Record<string, unknown> = {};
    for (const s of spec.settings) settings[s.name] = s.default;
    editLevel((lv) => ({ ...lv, nodes: { ...lv.nodes, [id]: { type, type_version: spec.version, origin: spec.origin, settings, ui: { pos: [Math.round(x), Math.round(y)] } } } }));
    selectedRef.current = new Set([id]);
    setSelectedIds([id]);
  }, [specs, editLevel]);

  const selectedNodeIds = useCallback(() => [...selectedRef.current].filter((id) => !id.startsWith("__") && level.nodes[id]), [level]);

  const deleteSelected = useCallback(() => {
    const ids = new Set(selectedNodeIds());
    const sel = rfEdges.filter((e) => e.selected);
    const edges = new Set(sel.filter((e) => !e.id.startsWith("in:") && !e.id.startsWith("out:")).map((e) => e.id));
    const boundary = sel.filter((e) => e.id.startsWith("in:") || e.id.startsWith("out:"));
    if (!ids.size && !edges.size && !boundary.length) return;
    const path = levelPathRef.current;
    commit((d) => {
      const l = getLevel(d, path);
      if (!l) return d;
      let inner = removeEdges(removeNodes(l, ids), edges) as GroupBody;
      if (boundary.length && path.length) {
        const inputs = { ...(inner.inputs ?? {}) }, outputs = { ...(inner.outputs ?? {}) };
        for (const e of boundary) {
          if (e.id.startsWith("in:")) inputs[e.sourceHandle!] = (inputs[e.sourceHandle!] ?? []).filter((t) => !(t.node === e.target && t.pin === e.targetHandle));
          else delete outputs[e.targetHandle!];
        }
        for (const k of Object.keys(inputs)) if (!inputs[k].length) delete inputs[k];
        inner = { ...inner, inputs, outputs };
      }
      let next = setLevel(d, path, inner);
      if (path.length) {
        // a group pin that is gone takes its outside edges with it
        const g = inner as GroupBody;
        const gid = path[path.length - 1];
        const parent = getLevel(next, path.slice(0, -1))!;
        const edgesOut = parent.edges.filter((e) => !(e.to.node === gid && !(e.to.pin in (g.inputs ?? {}))) && !(e.from.node === gid && !(e.from.pin in (g.outputs ?? {}))));
        if (edgesOut.length !== parent.edges.length) next = setLevel(next, path.slice(0, -1), { ...parent, edges: edgesOut });
      }
      return next;
    });
    selectedRef.current = new Set();
    setSelectedIds([]);
  }, [selectedNodeIds, rfEdges, commit]);

  const groupSelected = useCallback(() => {
    const ids = new Set(selectedNodeIds());
    if (!ids.size) { setStatus("select the nodes to group first"); return; }
    let gid = "";
    editLevel((l) => { const r = groupNodes(l, ids); gid = r.id; return r.level; });
    selectedRef.current = new Set([gid]);
    setSelectedIds([gid]);
    setStatus(`grouped ${ids.size} nodes`);
  }, [selectedNodeIds, editLevel]);

  const ungroupSelected = useCallback((only?: string) => {
    const ids = only ? [only] : selectedNodeIds().filter((id) => level.nodes[id]?.group);
    if (!ids.length) { setStatus("select a group to ungroup"); return; }
    const all: string[] = [];
    editLevel((l) => { let cur = l; for (const id of ids) { const r = ungroup(cur, id); cur = r.level; all.push(...r.ids); } return cur; });
    selectedRef.current = new Set(all);
    setSelectedIds(all);
  }, [selectedNodeIds, level, editLevel]);

  const copy = useCallback(() => {
    const ids = new Set(selectedNodeIds());
    if (!ids.size) return;
    localStorage.setItem(CLIP_KEY, JSON.stringify(extract(level, ids)));
    pasteCount.current = 0;
    setStatus(`copied ${ids.size} node(s)`);
  }, [selectedNodeIds, level]);

  const pasteClip = useCallback(() => {
    const raw = localStorage.getItem(CLIP_KEY);
    if (!raw) return;
    let clip: Level;
    try { clip = JSON.parse(raw); } catch { return; }
    pasteCount.current += 1;
    const off = 40 * pasteCount.current;
    let ids: string[] = [];
    editLevel((l) => { const r = paste(l, clip, [off, off]); ids = r.ids; return r.level; });
    selectedRef.current = new Set(ids);
    setSelectedIds(ids);
  }, [editLevel]);

  // ---- save / open -----------------------------------------------------------------------------------
  const saveTo = useCallback(async (path: string) => {
    let d = docRef.current;
    if (!d.name || d.name === "untitled") {
      // a new graph takes its file's name
      const name = (path.split("/").pop() || "graph").replace(/\.json$/, "");
      d = { ...d, name };
      docRef.current = d;
      setHist((h) => ({ ...h, past: [...h.past, h.present], present: d, future: [] }));
    }
    try {
      const r = await api.saveGraph(path, d);
      setSavedDoc(d);
      setFilePath(r.path || path);
      localStorage.setItem(LAST_KEY, r.path || path);
      localStorage.removeItem(AUTOSAVE_KEY);
      setProblems(r.problems || []);
      setStatus(`saved ${r.path || path}${r.problems?.length ? ` (${r.problems.length} problem(s))` : ""}`);
    } catch (e: any) {
      setStatus(`save failed: ${e.message}`);
    }
  }, []);
  const save = useCallback(() => { if (filePath) saveTo(filePath); else setDialog("saveas"); }, [filePath, saveTo]);

  // ---- running -------------------------------------------------------------------------------------
  const onEvent = useCallback((e: RunEvent) => {
    runStore.apply(e);
    if (e.kind === "log") {
      setLogs((l) => [...l, { kind: "log", node: e.node, item: e.item, text: `[${e.data?.level ?? "info"}] ${e.data?.message ?? ""}`, time: e.time }]);
    } else if (e.kind === "failed") {
      setLogs((l) => [...l, { kind: "failed", node: e.node, item: e.item, text: String(e.data?.error ?? "failed"), traceback: e.data?.traceback, time: e.time }]);
    } else if (e.kind === "run-started") {
      setLogs((l) => [...l, { kind: "run", node: null, item: null, text: "run started", time: e.time }]);
    } else if (e.kind === "run-finished") {
      const st = String(e.data?.status ?? "finished");
      setRun((r) => (r && r.id === e.run_id ? { ...r, status: st } : r));
      setLogs((l) => [...l, { kind: "run", node: null, item: null, text: `run ${st}`, time: e.time }]);
      runStore.settle(st);
      api.results(e.run_id).then((r) => setResults(r.outputs)).catch(() => {});
    }
  }, []);

  const startRun = useCallback(async () => {
    closeWs.current?.();
    runStore.reset();
    setLogs([]);
    setResults({});
    setProblems([]);
    let id: string;
    try {
      id = (await api.startRun(docRef.current)).run_id;
    } catch (e: any) {
      const probs: Problem[] = e.problems ?? [];
      setProblems(probs);
      setLogs([{ kind: "failed", node: null, item: null, text: `cannot run: ${e.message}`, time: Date.now() / 1000 },
        ...probs.map((p) => ({ kind: "failed", node: p.node, item: null, text: `${p.pin ? p.pin + ": " : ""}${p.message}`, time: Date.now() / 1000 }))]);
      setStatus(`cannot run: ${e.message}`);
      return;
    }
    const leaves: string[] = [];
    const walk = (l: Level, pre: string) => { for (const [k, e] of Object.entries(l.nodes)) { if (e.group) walk(e.group, pre + k + "/"); else leaves.push(pre + k); } };
    walk(docRef.current, "");
    runStore.plan(leaves);
    setRun({ id, status: "running" });
    setStatus(`run ${id} started`);
    let seen = 0, done = false;
    const handle = (e: RunEvent) => { seen++; if (e.kind === "run-finished") done = true; onEvent(e); };
    closeWs.current = runEvents(id, handle, async () => {
      // the socket closed before the end: poll the run instead
      while (!done) {
        try {
          const r = await api.run(id);
          for (const e of r.events.slice(seen)) handle(e);
          if (r.status !== "running" && !done) { done = true; setRun({ id, status: r.status }); runStore.settle(r.status); api.results(id).then((x) => setResults(x.outputs)).catch(() => {}); }
        } catch { break; }
        if (!done) await new Promise((res) => setTimeout(res, 500));
      }
    });
  }, [onEvent]);

  const cancelRun = useCallback(async () => {
    if (!run) return;
    try { await api.cancel(run.id); setStatus("cancelling…"); } catch (e: any) { setStatus(`cancel failed: ${e.message}`); }
  }, [run]);

  // ---- views ---------------------------------------------------------------------------------------
  /** The output address of a pin at the current level ("group/inner.pin" for a group's output). */
  const outputAddress = useCallback((node: string, pin: string): string => {
    let path = levelPathRef.current.slice();
    let n = node, p = pin;
    for (let guard = 0; guard < 50; guard++) {
      const l = getLevel(docRef.current, path);
      const e = l?.nodes[n];
      if (!e?.group) break;
      const src = e.group.outputs[p];
      if (!src) break;
      path = [...path, n]; n = src.node; p = src.pin;
    }
    return `${path.length ? path.join("/") + "/" : ""}${n}.${p}`;
  }, []);

  const openView = useCallback((sources: ViewSource[], overlay: boolean) => {
    if (!run) { setStatus("run the graph first, then click an output to view it"); return; }
    if (overlay && activeView) {
      setViews((vs) => vs.map((v) => (v.id === activeView ? { ...v, sources: [...v.sources, ...sources.filter((s) => !v.sources.some((x) => x.output === s.output))] } : v)));
      return;
    }
    const id = `v${Date.now().toString(36)}${Math.random().toString(36).slice(2, 5)}`;
    setViews((vs) => [...vs.slice(-3), { id, kind: "auto", sources }]);
    setActiveView(id);
  }, [run, activeView]);

  const labelOf = useCallback((node: string, pin: string) => {
    const e = level.nodes[node];
    return `${e ? (e.label || node) : node}.${pin}`;
  }, [level]);

  const viewSink = useCallback((id: string) => {
    const l = level;
    const e = l.nodes[id];
    const spec = e?.type ? specs.get(e.type) : undefined;
    if (!e || !spec) return;
    const direct = spec.outputs.filter((o) => o.type !== "list" && o.type !== "Any");
    if (direct.length) { openView([{ output: outputAddress(id, direct[0].name), label: labelOf(id, direct[0].name), item: 0, type: direct[0].type }], false); return; }
    const srcs = spec.inputs.map((inp) => l.edges.find((x) => x.to.node === id && x.to.pin === inp.name)).filter(Boolean)
      .map((x) => ({ output: outputAddress(x!.from.node, x!.from.pin), label: labelOf(x!.from.node, x!.from.pin), item: 0, type: pinType(x!.from.node, x!.from.pin, "out") ?? undefined }));
    if (srcs.length) openView(srcs, false);
  }, [level, specs, openView, outputAddress, labelOf, pinType]);

  const pinClick = (node: string, pin: string, dir: "in" | "out", ev: React.MouseEvent) => {
    if (node.startsWith("__")) return;
    ev.stopPropagation();
    if (dir === "out") openView([{ output: outputAddress(node, pin), label: labelOf(node, pin), item: 0, type: pinType(node, pin, "out") ?? undefined }], ev.shiftKey);
    else {
      const e = level.edges.find((x) => x.to.node === node && x.to.pin === pin);
      if (e) openView([{ output: outputAddress(e.from.node, e.from.pin), label: labelOf(e.from.node, e.from.pin), item: 0, type: pinType(e.from.node, e.from.pin, "out") ?? undefined }], ev.shiftKey);
    }
  };
  // stable for the nodes' context (a new function would re-render every node)
  const pinClickRef = useRef(pinClick);
  pinClickRef.current = pinClick;
  const onPinClick = useCallback((node: string, pin: string, dir: "in" | "out", ev: React.MouseEvent) => pinClickRef.current(node, pin, dir, ev), []);

  const onNodeDoubleClick = useCallback((_: unknown, n: FlowNode) => {
    const e = level.nodes[n.id];
    if (!e) return;
    if (e.group) setLevelPath((p) => [...p, n.id]);
    else if (specs.get(e.type ?? "")?.kind === "sink") viewSink(n.id);
  }, [level, specs, viewSink]);

  const items = useMemo(() => Object.fromEntries(Object.entries(results).map(([k, v]) => [k, v.items ?? 1])), [results]);

  // ---- keyboard ----------------------------------------------------------------------------------------
  useEffect(() => {
    const onKey = (e: KeyboardEvent) => {
      const t = e.target as HTMLElement;
      if (t && (t.tagName === "INPUT" || t.tagName === "TEXTAREA" || t.tagName === "SELECT" || t.isContentEditable)) return;
      const mod = e.ctrlKey || e.metaKey;
      const k = e.key.toLowerCase();
      if (mod && k === "z" && !e.shiftKey) { e.preventDefault(); undo(); }
      else if (mod && ((k === "z" && e.shiftKey) || k === "y")) { e.preventDefault(); redo(); }
      else if (mod && k === "c") { e.preventDefault(); copy(); }
      else if (mod && k === "v") { e.preventDefault(); pasteClip(); }
      else if (mod && k === "x") { e.preventDefault(); copy(); deleteSelected(); }
      else if (mod && k === "s") { e.preventDefault(); save(); }
      else if (mod && k === "a") {
        e.preventDefault();
        setRfNodes((ns) => {
          const next = ns.map((n) => ({ ...n, selected: !n.id.startsWith("__") }));
          selectedRef.current = new Set(next.filter((n) => n.selected).map((n) => n.id));
          setSelectedIds([...selectedRef.current]);
          return next;
        });
      }
      else if (mod && k === "g") { e.preventDefault(); if (e.shiftKey) ungroupSelected(); else groupSelected(); }
      else if (k === "delete" || k === "backspace") { e.preventDefault(); deleteSelected(); }
      else if (k === "escape") { setQuick(null); }
    };
    window.addEventListener("keydown", onKey);
    return () => window.removeEventListener("keydown", onKey);
  }, [undo, redo, copy, pasteClip, deleteSelected, save, groupSelected, ungroupSelected]);

  // test and benchmark hooks
  useEffect(() => {
    (window as any).__mocapflow = { getDoc: () => docRef.current, openDoc, rf, views: () => import("./Views"), runStore, timeCursor };
  }, [openDoc, rf]);

  // ---- drop and double click on the canvas ----------------------------------------------------------------
  const onDrop = useCallback((e: React.DragEvent) => {
    e.preventDefault();
    const type = e.dataTransfer.getData(DND_TYPE) || e.dataTransfer.getData("text/plain");
    if (!type || !specs.has(type)) return;
    const p = rf.screenToFlowPosition({ x: e.clientX, y: e.clientY });
    addNode(type, p.x - 60, p.y - 15);
  }, [rf, specs, addNode]);

  const onDoubleClick = useCallback((e: React.MouseEvent) => {
    const t = e.target as Element;
    if (!t.classList.contains("react-flow__pane")) return;
    const box = wrapper.current!.getBoundingClientRect();
    const p = rf.screenToFlowPosition({ x: e.clientX, y: e.clientY });
    setQuick({ x: e.clientX - box.left, y: e.clientY - box.top, fx: p.x, fy: p.y });
  }, [rf]);

  const ctx: EditorCtx = useMemo(() => ({
    connecting, assignable, prefix, connected, onPinClick,
    onShowError: (p: string) => setErrorPath(p),
    onOpenGroup: (id: string) => setLevelPath((lp) => [...lp, id]),
  }), [connecting, assignable, prefix, connected, onPinClick]);

  // ---- the selected node's settings ----------------------------------------------------------------------
  const selId = selectedIds.length === 1 && level.nodes[selectedIds[0]] ? selectedIds[0] : null;
  const selEntry = selId ? level.nodes[selId] : null;
  const selSpec = selEntry?.type ? specs.get(selEntry.type) : undefined;
  const selPins = selEntry && selId ? pinsOf(selEntry, specs, selId, level) : { inputs: [], outputs: [] };
  const invalidSettings = useMemo(() => {
    let n = 0;
    const rec = (l: Level) => { for (const e of Object.values(l.nodes)) {
      if (e.group) rec(e.group);
      const s = e.type ? specs.get(e.type) : undefined;
      if (s) for (const st of s.settings) if (settingError(st, (e.settings ?? {})[st.name] ?? st.default)) n++;
    } };
    rec(doc);
    return n;
  }, [doc, specs]);

  const breadcrumb = [{ label: doc.name || "graph", path: [] as string[] }];
  levelPath.forEach((id, i) => {
    const l = getLevel(doc, levelPath.slice(0, i));
    breadcrumb.push({ label: l?.nodes[id]?.label || id, path: levelPath.slice(0, i + 1) });
  });

  const running = run?.status === "running";
  const discardOk = () => !dirty || window.confirm("Discard the unsaved changes to this graph?");
  const errState = errorPath ? runStore.get(errorPath) : undefined;

  return (
    <EditorContext.Provider value={ctx}>
      <div className="app">
        <div className="toolbar" data-testid="toolbar">
          <span className="brand">mocapflow</span>
          <span className="graph-title" data-testid="graph-title" title={filePath ?? "not saved yet"} onDoubleClick={() => setDialog("rename")}>
            {dirty && <span className="dirty" data-testid="dirty-marker">●</span>}
            {doc.name || "untitled"} <span className="muted">{filePath ?? "(unsaved)"}</span>
          </span>
          <button data-testid="btn-new" onClick={() => { if (discardOk()) { openDoc(emptyDoc(), null); localStorage.removeItem(LAST_KEY); } }}>New</button>
          <button data-testid="btn-open" onClick={() => { if (discardOk()) setDialog("open"); }}>Open</button>
          <button data-testid="btn-save" onClick={save}>Save</button>
          <button data-testid="btn-saveas" onClick={() => setDialog("saveas")}>Save as</button>
          <span className="sep" />
          <button data-testid="btn-undo" onClick={undo} disabled={!hist.past.length} title="Ctrl+Z">Undo</button>
          <button data-testid="btn-redo" onClick={redo} disabled={!hist.future.length} title="Ctrl+Shift+Z">Redo</button>
          <button data-testid="btn-group" onClick={groupSelected} title="Ctrl+G">Group</button>
          <button data-testid="btn-ungroup" onClick={() => ungroupSelected()} title="Ctrl+Shift+G">Ungroup</button>
          <button data-testid="btn-delete" onClick={deleteSelected} title="Delete">Delete</button>
          <span className="sep" />
          <button data-testid="btn-run" className="primary" onClick={startRun} disabled={running}>▶ Run</button>
          <button data-testid="btn-cancel" onClick={cancelRun} disabled={!running}>■ Cancel</button>
          {run && <span className={`run-status st-${run.status}`} data-testid="run-status" data-status={run.status}>{run.status}</span>}
          {invalidSettings > 0 && <span className="field-error" data-testid="invalid-count">{invalidSettings} invalid setting(s)</span>}
          <span className="status" data-testid="status">{status}</span>
        </div>
        {restore && (
          <div className="banner" data-testid="restore-banner">
            Unsaved changes to {restore.path ?? "an untitled graph"} from {new Date(restore.time).toLocaleString()} were kept.
            <button data-testid="restore-yes" onClick={() => {
              const r = restore;
              setRestore(null);
              const put = () => commit(() => layoutAll(r.doc, specsRef.current));
              const untitled = () => { openDoc(emptyDoc(), null); put(); };
              if (r.path && r.path !== filePath) api.graph(r.path).then((d) => { openDoc(d, r.path); put(); }).catch(untitled);
              else if (!r.path) untitled(); // never on top of another file
              else put();
            }}>Restore</button>
            <button data-testid="restore-no" onClick={() => { setRestore(null); localStorage.removeItem(AUTOSAVE_KEY); }}>Discard</button>
          </div>
        )}
        <div className="main">
          <Palette specs={catalog?.nodes ?? []} onAdd={(t) => { const c = rf.screenToFlowPosition({ x: (wrapper.current?.getBoundingClientRect().left ?? 0) + 200, y: (wrapper.current?.getBoundingClientRect().top ?? 0) + 150 }); addNode(t, c.x, c.y); }} />
          <div className="canvas-col">
            <div className="breadcrumb" data-testid="breadcrumb">
              {breadcrumb.map((b, i) => (
                <span key={i}>
                  {i > 0 && " › "}
                  <a data-testid={`crumb-${i}`} className={i === breadcrumb.length - 1 ? "current" : ""} onClick={() => setLevelPath(b.path)}>{b.label}</a>
                </span>
              ))}
            </div>
            <div className="canvas" ref={wrapper} data-testid="canvas" onDragOver={(e) => { e.preventDefault(); e.dataTransfer.dropEffect = "copy"; }} onDrop={onDrop} onDoubleClick={onDoubleClick}>
              <ReactFlow<FlowNode, Edge>
                nodes={rfNodes}
                edges={rfEdges}
                nodeTypes={nodeTypes}
                onNodesChange={onNodesChange}
                onEdgesChange={onEdgesChange}
                onNodeDragStop={onNodeDragStop}
                onConnect={onConnect}
                onConnectStart={onConnectStart}
                onConnectEnd={onConnectEnd}
                isValidConnection={isValidConnection}
                onNodeDoubleClick={onNodeDoubleClick}
                onMove={(_, vp) => {
                  // far out, pin names and summaries are unreadable: drop them (cheaper panning)
                  const far = vp.zoom < 0.45;
                  const el = wrapper.current;
                  if (el && el.classList.contains("far") !== far) el.classList.toggle("far", far);
                }}
                deleteKeyCode={null}
                selectionKeyCode="Shift"
                multiSelectionKeyCode={["Meta", "Control"]}
                zoomOnDoubleClick={false}
                connectOnClick={false}
                minZoom={0.05}
                maxZoom={3}
                proOptions={{ hideAttribution: true }}
                colorMode="dark"
              >
                <Background gap={20} />
                <Controls />
                <MiniMap pannable zoomable />
              </ReactFlow>
              {quick && catalog && (
                <QuickAdd specs={catalog.nodes} x={quick.x} y={quick.y} onClose={() => setQuick(null)} onPick={(t) => { addNode(t, quick.fx, quick.fy); setQuick(null); }} />
              )}
            </div>
          </div>
          <div className="side">
            {selEntry && selId ? (
              <SettingsPanel
                key={prefix + selId}
                id={selId}
                entry={selEntry}
                spec={selSpec}
                inputs={selPins.inputs}
                outputs={selPins.outputs}
                hasRun={!!run}
                onSetting={(name, v) => editLevel((l) => ({ ...l, nodes: { ...l.nodes, [selId]: { ...l.nodes[selId], settings: { ...(l.nodes[selId].settings ?? {}), [name]: v } } } }), `set:${prefix}${selId}:${name}`)}
                onLabel={(lab) => editLevel((l) => {
                  const n = { ...l.nodes[selId] };
                  if (lab) n.label = lab; else delete n.label;
                  return { ...l, nodes: { ...l.nodes, [selId]: n } };
                }, `label:${prefix}${selId}`)}
                onOpenGroup={() => setLevelPath((p) => [...p, selId])}
                onUngroup={() => ungroupSelected(selId)}
                onView={(pin, overlay) => openView([{ output: outputAddress(selId, pin), label: labelOf(selId, pin), item: 0, type: selPins.outputs.find((p) => p.name === pin)?.type }], overlay)}
              />
            ) : (
              <div className="settings muted" data-testid="settings-empty">
                {selectedIds.length > 1 ? `${selectedIds.length} nodes selected: Group (Ctrl+G), copy (Ctrl+C) or delete them.` : "Select a node to edit its settings. Drag nodes from the palette, or double-click the canvas to search."}
              </div>
            )}
            {selEntry && selSpec?.kind === "sink" && run && <button data-testid="view-sink" onClick={() => viewSink(selId!)}>View this sink</button>}
          </div>
        </div>
        <div className="mf-bottom">
          <div className="views" data-testid="views">
            {views.length === 0 && <div className="muted pad">After a run, click an output pin (or double-click a sink) to view it; shift+click adds it to the last plot.</div>}
            <Suspense fallback={<div className="muted pad">loading the visualisers…</div>}>
            {views.map((v) => (
              <ViewPanel
                key={v.id}
                view={v}
                runId={run?.id ?? null}
                runStatus={run?.status ?? ""}
                visualisers={catalog?.visualisers ?? []}
                items={items}
                active={v.id === activeView}
                onActivate={() => setActiveView(v.id)}
                onClose={() => setViews((vs) => vs.filter((x) => x.id !== v.id))}
                onKind={(k) => setViews((vs) => vs.map((x) => (x.id === v.id ? { ...x, kind: k } : x)))}
                onOpenAs={(k) => { const id = `v${Date.now().toString(36)}`; setViews((vs) => [...vs.slice(-3), { id, kind: k, sources: v.sources }]); setActiveView(id); }}
                onItem={(i) => setViews((vs) => vs.map((x) => (x.id === v.id ? { ...x, sources: x.sources.map((s) => ({ ...s, item: i })) } : x)))}
              />
            ))}
            </Suspense>
          </div>
          <div className="log" data-testid="log-panel">
            <div className="log-title">Log</div>
            {logs.map((l, i) => (
              <div key={i} className={`log-line ${l.kind}`} data-testid={l.kind === "failed" ? "log-failure" : "log-line"}>
                <span className="muted">{l.node ?? ""}{l.item !== null && l.item !== undefined ? `[${l.item}]` : ""}</span> {l.text}
                {l.traceback && <details><summary>traceback</summary><pre>{l.traceback}</pre></details>}
              </div>
            ))}
          </div>
        </div>
        {dialog === "open" && <OpenDialog onClose={() => setDialog(null)} onOpen={(p) => { setDialog(null); openPath(p); }} />}
        {dialog === "saveas" && (
          <PromptDialog
            title="Save as (workspace path)"
            initial={filePath ?? `graphs/${(doc.name || "untitled").replace(/[^A-Za-z0-9_-]+/g, "_")}.json`}
            onClose={() => setDialog(null)}
            onOk={(p) => { setDialog(null); saveTo(p.endsWith(".json") ? p : p + ".json"); }}
          />
        )}
        {dialog === "rename" && (
          <PromptDialog
            title="Graph name"
            initial={doc.name}
            onClose={() => setDialog(null)}
            onOk={(v) => { setDialog(null); if (v && v !== doc.name) commit((d) => ({ ...d, name: v })); }}
          />
        )}
        {errorPath && (
          <div className="modal-back" onMouseDown={() => setErrorPath(null)}>
            <div className="modal wide" data-testid="error-dialog" onMouseDown={(e) => e.stopPropagation()}>
              <div className="modal-title">{errorPath} failed</div>
              <div className="field-error">{errState?.error}</div>
              <pre className="traceback" data-testid="error-traceback">{errState?.traceback}</pre>
              <div className="row"><button onClick={() => setErrorPath(null)}>Close</button></div>
            </div>
          </div>
        )}
      </div>
    </EditorContext.Provider>
  );
}

export default function App() {
  return (
    <ReactFlowProvider>
      <Editor />
    </ReactFlowProvider>
  );
}

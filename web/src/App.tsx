// The editor: wires the hooks (document, history, validation, projection, editing, runs, views, shortcuts)
// to the canvas and the panels. Each concern lives in its own hook or component.
import { useCallback, useEffect, useMemo, useRef, useState } from "react";
import {
  ReactFlow, ReactFlowProvider, Controls, MiniMap, useReactFlow, applyNodeChanges, applyEdgeChanges,
  type NodeChange, type EdgeChange,
} from "@xyflow/react";
import "@xyflow/react/dist/style.css";
import { type GraphDoc, getLevel, posOf, setLevel, withPositions } from "./doc";
import { toggleBypass, toggleMute, unmutedTargets, withoutBypassed } from "./bypass";
import type { FlowEdgeData } from "./connect";
import { LodSteps, NodeView, NoteView, EditorContext, type CanvasNode, type EditorCtx } from "./NodeView";
import { Palette, QuickAdd, OpenDialog, PromptDialog, DND_TYPE } from "./Panels";
import { runStore, timeCursor } from "./runStore";
import { wsStats } from "./api";
import { useHistory } from "./hooks/useHistory";
import { useDocumentIO } from "./hooks/useDocumentIO";
import { useValidation } from "./hooks/useValidation";
import { type FlowEdge, annotationsOf, useFlowProjection } from "./hooks/useFlowProjection";
import { type Box, NOTE_SIZE, noteSpot, useEditing } from "./hooks/useEditing";
import { leavesOf, useRun } from "./hooks/useRun";
import { useViews } from "./hooks/useViews";
import { useShortcuts } from "./hooks/useShortcuts";
import { useWiring } from "./hooks/useWiring";
import { Toolbar } from "./components/Toolbar";
import { Grid } from "./components/Grid";
import { EDGES_ZOOM, FarEdges, useFarEdges } from "./edges";
import { Breadcrumb } from "./components/Breadcrumb";
import { SidePanel } from "./components/SidePanel";
import { BottomPanel } from "./components/BottomPanel";
import { ErrorDialog, HelpDialog, ContextMenu, type MenuItem } from "./components/Dialogs";
import { Splitter, useLayout } from "./components/Layout";
import { canvasMenu, edgeMenu, nodeMenu } from "./components/menus";
import { UploadButtons, UploadProgress, commonFolder, dropTarget, isFileDrag, pickedFromDrop, useUploads, type DropTarget, type Picked } from "./Upload";

const nodeTypes = { mf: NodeView, note: NoteView };

type Dialog = null | "open" | "saveas" | "rename" | "help";

function Editor() {
  const rf = useReactFlow<CanvasNode, FlowEdge>();
  const [status, setStatus] = useState("");
  const [levelPath, setLevelPath] = useState<string[]>([]);
  const [selectedIds, setSelectedIds] = useState<string[]>([]);
  const selectedRef = useRef<Set<string>>(new Set());
  const [dialog, setDialog] = useState<Dialog>(null);
  const [menu, setMenu] = useState<null | { x: number; y: number; items: MenuItem[] }>(null);
  const [errorPath, setErrorPath] = useState<string | null>(null);
  const wrapper = useRef<HTMLDivElement>(null);
  const { layout, resize, toggle } = useLayout();

  const select = useCallback((ids: string[]) => { selectedRef.current = new Set(ids); setSelectedIds(ids); }, []);
  const hist = useHistory();
  const { doc, docRef } = hist;
  // another graph on screen: the previous one's views, log and run state go (set once the hooks below exist)
  const forgetRun = useRef<() => void>(() => {});
  const onOpened = useCallback((d: GraphDoc) => {
    setLevelPath([]);
    select([]);
    forgetRun.current();
    setTimeout(() => (Object.keys(d.nodes).length ? rf.fitView({ padding: 0.15, maxZoom: 1.2 }) : rf.setViewport({ x: 0, y: 0, zoom: 1 })), 60);
  }, [rf, select]);
  const io = useDocumentIO(hist, setStatus, onOpened);
  const { catalog, specs, assignable } = io;
  const { problems, setProblems, invalidSettings } = useValidation(doc, specs, !!catalog);
  const proj = useFlowProjection(doc, levelPath, specs, problems, selectedRef);
  const { rfNodes, setRfNodes, rfEdges, setRfEdges, level, prefix, endpointOf } = proj;
  const [flowEdges, farEdges] = useFarEdges(rfEdges); // far out, the wires are drawn by FarEdges
  const edit = useEditing(hist, levelPath, specs, setStatus, select);
  const runs = useRun(setStatus, setProblems);
  const { run } = runs;
  const views = useViews(docRef, levelPath, specs, !!run, setStatus, runs.results.outputs);
  const { clear: clearRun } = runs, { closeAll: closeViews } = views;
  forgetRun.current = () => { clearRun(); closeViews(); setProblems([]); setErrorPath(null); };

  // a level that no longer exists (after an undo) -> go up; entering or leaving a group shows all of it
  useEffect(() => {
    if (levelPath.length && !getLevel(doc, levelPath)) {
      let p = levelPath;
      while (p.length && !getLevel(doc, p)) p = p.slice(0, -1);
      setLevelPath(p);
    }
  }, [doc, levelPath]);
  const levelKey = levelPath.join("/");
  const firstLevel = useRef(true);
  useEffect(() => {
    if (firstLevel.current) { firstLevel.current = false; return; }
    const t = setTimeout(() => rf.fitView({ padding: 0.2, maxZoom: 1.2 }), 80);
    return () => clearTimeout(t);
  }, [levelKey, rf]);

  // ---- selection ---------------------------------------------------------------------------------
  const nodesRef = useRef(rfNodes);
  nodesRef.current = rfNodes;
  const edgesRef = useRef(rfEdges);
  edgesRef.current = rfEdges;
  const selection = useCallback(() => {
    const l = getLevel(docRef.current, levelPath);
    const sel = nodesRef.current.filter((n) => selectedRef.current.has(n.id));
    return {
      // nodes from the selection itself, not the canvas: nodes just pasted reach the canvas a render later
      nodes: [...selectedRef.current].filter((id) => l?.nodes[id]),
      notes: sel.flatMap((n) => (n.type === "note" ? [n.data.index] : [])),
      wires: edgesRef.current.filter((e) => e.selected && e.data).map((e) => e.data as FlowEdgeData),
    };
  }, [docRef, levelPath]);
  const deleteSelected = useCallback(() => edit.remove(selection()), [edit, selection]);
  const selectAll = useCallback(() => {
    setRfNodes((ns) => {
      const next = ns.map((n) => ({ ...n, selected: n.type === "note" || endpointOf(n.id)?.kind === "node" })) as CanvasNode[];
      select(next.filter((n) => n.selected).map((n) => n.id));
      return next;
    });
  }, [setRfNodes, endpointOf, select]);

  const onNodesChange = useCallback((changes: NodeChange<CanvasNode>[]) => {
    const keep = changes.filter((c) => c.type !== "remove");
    setRfNodes((ns) => {
      const next = applyNodeChanges(keep, ns);
      if (keep.some((c) => c.type === "select")) select(next.filter((n) => n.selected).map((n) => n.id));
      return next;
    });
  }, [setRfNodes, select]);
  const onEdgesChange = useCallback((changes: EdgeChange<FlowEdge>[]) => {
    setRfEdges((es) => applyEdgeChanges(changes.filter((c) => c.type !== "remove"), es));
  }, [setRfEdges]);
  const onNodeDragStop = useCallback((_: unknown, __: unknown, dragged: CanvasNode[]) => {
    const pos: Record<string, [number, number]> = {};
    for (const n of dragged) {
      if (n.type === "note") edit.editNote(n.data.index, { ui: { pos: [Math.round(n.position.x), Math.round(n.position.y)] } });
      else if (endpointOf(n.id)?.kind === "node") pos[n.id] = [n.position.x, n.position.y];
    }
    if (!Object.keys(pos).length) return;
    hist.editLevel(levelPath, (l) => {
      const moved = Object.entries(pos).some(([id, p]) => {
        const o = posOf(l.nodes[id]);
        return !o || Math.round(o[0]) !== Math.round(p[0]) || Math.round(o[1]) !== Math.round(p[1]);
      });
      return moved ? withPositions(l, pos) : l;
    });
  }, [edit, endpointOf, hist, levelPath]);

  const { quick, setQuick, connecting, isValidConnection, onConnect, onConnectStart, onConnectEnd, quickSpecs, pickQuick } = useWiring({
    hist, docRef, levelPath, assignable, specs, catalog, nodesRef, endpointOf, wrapper, rf, setStatus, addNode: edit.addNode });

  // ---- running and viewing ----------------------------------------------------------------------
  /** Run the document as it runs (bypassed nodes taken out), all of it or up to the node paths ``targets``. */
  const runDoc = useCallback((targets: string[] | null) => {
    const { doc: d, error } = withoutBypassed(docRef.current, specs, assignable);
    if (error) { setStatus(error); return; }
    const live = unmutedTargets(d, leavesOf);
    if (live && !live.length) { setStatus("every node is muted or depends on a muted one: nothing to run"); return; }
    const keep = live && targets ? targets.filter((t) => live.includes(t)) : live ?? targets;
    if (keep && !keep.length) { setStatus("the selected nodes are muted or depend on a muted one"); return; }
    runs.start(d, keep);
  }, [docRef, specs, assignable, runs]);
  const startRun = useCallback(() => runDoc(null), [runDoc]);
  const runTo = useCallback((ids: string[]) => runDoc(leavesOf(level, prefix, ids)), [runDoc, level, prefix]);
  const runSelected = useCallback(() => {
    const ids = selection().nodes;
    if (!ids.length) { setStatus("select the nodes to run up to first"); return; }
    runTo(ids);
  }, [selection, runTo]);
  const bypass = useCallback((ids: string[]) => {
    if (!ids.length) { setStatus("select the nodes to bypass first"); return; }
    hist.commit((d) => {
      let next = d;
      for (const id of ids) { const l = toggleBypass(next, levelPath, id); if (l) next = setLevel(next, levelPath, l); }
      return next;
    });
  }, [hist, levelPath]);
  const mute = useCallback((ids: string[]) => {
    if (levelPath.length) { setStatus("muting works on the top level of the graph"); return; }
    if (!ids.length) { setStatus("select the nodes to mute first"); return; }
    hist.commit((d) => ids.reduce((cur, id) => toggleMute(cur, id) ?? cur, d));
  }, [hist, levelPath]);
  const pinClick = useCallback((node: string, pin: string, dir: "in" | "out", ev: React.MouseEvent) => {
    if (endpointOf(node)?.kind !== "node") return;
    ev.stopPropagation();
    const src = dir === "out" ? views.sourceOf(node, pin) : views.sourceFeeding(node, pin);
    if (src) views.open([src], ev.shiftKey);
  }, [endpointOf, views]);
  const pinClickRef = useRef(pinClick);
  pinClickRef.current = pinClick;
  const onPinClick = useCallback((node: string, pin: string, dir: "in" | "out", ev: React.MouseEvent) => pinClickRef.current(node, pin, dir, ev), []);
  const editNote = edit.editNote;
  const onNoteText = useCallback((i: number, text: string) => editNote(i, { text }), [editNote]);
  const onNoteResize = useCallback((i: number, x: number, y: number, w: number, h: number) =>
    editNote(i, { ui: { pos: [Math.round(x), Math.round(y)], size: [Math.round(w), Math.round(h)] } }), [editNote]);
  const onNodeDoubleClick = useCallback((_: unknown, n: CanvasNode) => {
    const e = level.nodes[n.id];
    if (!e || n.type !== "mf") return;
    if (e.group) setLevelPath((p) => [...p, n.id]);
    else if (specs.get(e.type ?? "")?.kind === "sink") views.viewSink(n.id);
  }, [level, specs, views]);
  // how many items each output of the last run has: the run's item count for every per-item pin, consumed or not
  const items = useMemo(() => {
    const r = runs.results;
    const out: Record<string, number> = Object.fromEntries(Object.entries(r.perItem).map(([k, p]) => [k, p ? r.items : 1]));
    for (const [k, v] of Object.entries(r.outputs)) out[k] = v.items ?? 1;
    return out;
  }, [runs.results]);

  // ---- canvas gestures --------------------------------------------------------------------------
  const canvasPoint = useCallback((clientX: number, clientY: number) => {
    const box = wrapper.current!.getBoundingClientRect();
    const p = rf.screenToFlowPosition({ x: clientX, y: clientY });
    return { x: clientX - box.left, y: clientY - box.top, fx: p.x, fy: p.y };
  }, [rf]);
  const middle = useCallback(() => {
    const box = wrapper.current?.getBoundingClientRect();
    return canvasPoint((box?.left ?? 0) + (box?.width ?? 400) / 2, (box?.top ?? 0) + (box?.height ?? 300) / 2);
  }, [canvasPoint]);
  const onDrop = useCallback((e: React.DragEvent) => {
    e.preventDefault();
    const type = e.dataTransfer.getData(DND_TYPE) || e.dataTransfer.getData("text/plain");
    if (!type || !specs.has(type)) return;
    const p = rf.screenToFlowPosition({ x: e.clientX, y: e.clientY });
    edit.addNode(type, p.x - 60, p.y - 15);
  }, [rf, specs, edit]);
  // files dropped on the page go to data/uploads/; dropped on a node they set its path (Read file: the first
  // file) or its folder pattern (Dataset folder, Gait trials: the folder they went to)
  const uploads = useUploads(setStatus);
  const [fileDrag, setFileDrag] = useState(false);
  const uploadInto = useCallback(async (picked: Picked[], target: DropTarget | null) => {
    const paths = await uploads.upload(picked);
    if (!target || !paths.length) return;
    const { id, setting } = target, value = target.folder ? commonFolder(paths) : paths[0];
    hist.editLevel(levelPath, (l) => (l.nodes[id] ? { ...l, nodes: { ...l.nodes, [id]: { ...l.nodes[id],
      settings: { ...(l.nodes[id].settings ?? {}), [setting]: value } } } } : l), `set:${prefix}${id}:${setting}`);
  }, [uploads, hist, levelPath, prefix]);
  const onFileDrop = useCallback((e: React.DragEvent) => {
    if (!isFileDrag(e.dataTransfer)) return;
    e.preventDefault();
    setFileDrag(false);
    const id = (e.target as Element).closest?.(".react-flow__node")?.getAttribute("data-id") ?? null;
    const entry = id ? level.nodes[id] : undefined;
    const spec = entry && !entry.group ? specs.get(entry.type ?? "") : undefined;
    void pickedFromDrop(e.dataTransfer).then((p) => uploadInto(p, id && spec ? dropTarget(id, spec) : null));
  }, [level, specs, uploadInto]);
  const onDoubleClick = useCallback((e: React.MouseEvent) => {
    if (!(e.target as Element).classList.contains("react-flow__pane")) return;
    setQuick({ ...canvasPoint(e.clientX, e.clientY), wire: null });
  }, [canvasPoint]);
  /** A new comment at (fx, fy) (its top-left, flow units), or beside the selected nodes: where it covers no node. */
  const addComment = useCallback((fx: number, fy: number, beside = false) => {
    const boxes = (ns: CanvasNode[]): Box[] => ns.filter((n) => n.type === "mf" || !n.data.frame)
      .map((n) => ({ x: n.position.x, y: n.position.y, w: n.measured?.width ?? 180, h: n.measured?.height ?? 80 }));
    const ns = nodesRef.current, box = wrapper.current?.getBoundingClientRect();
    const tl = box && rf.screenToFlowPosition({ x: box.left, y: box.top }), br = box && rf.screenToFlowPosition({ x: box.right, y: box.bottom });
    const view = tl && br ? { x: tl.x, y: tl.y, w: br.x - tl.x, h: br.y - tl.y } : null;
    const p = noteSpot(boxes(ns), beside ? boxes(ns.filter((n) => n.type === "mf" && selectedRef.current.has(n.id))) : [], { x: fx, y: fy }, view);
    const index = annotationsOf(docRef.current).length;
    edit.addNote(p.x, p.y);
    // ready to be written in: its text field takes the focus once it is drawn (the canvas shows a node once measured)
    let frames = 0;
    const focus = () => {
      const area = document.querySelector<HTMLTextAreaElement>(`[data-testid="note-text-${index}"]`);
      if (area && area.closest<HTMLElement>(".react-flow__node")?.style.visibility !== "hidden") area.focus();
      else if (++frames < 120) requestAnimationFrame(focus);
    };
    requestAnimationFrame(focus);
  }, [edit, rf, docRef]);
  const menuCtx = {
    level, specs, selection, hasRun: !!run, running: runs.running, setQuick, addComment, canvasPoint, edit, views, select,
    setLevelPath, runTo, bypass, mute, fit: () => rf.fitView({ padding: 0.15, maxZoom: 1.2 }),
    toggleMinimap: () => toggle("minimap"), minimap: layout.minimap, deleteSelected,
  };
  const menuRef = useRef(menuCtx);
  menuRef.current = menuCtx;
  const onPaneContextMenu = useCallback((e: MouseEvent | React.MouseEvent) => {
    e.preventDefault();
    setMenu({ x: e.clientX, y: e.clientY, items: canvasMenu(menuRef.current, e.clientX, e.clientY) });
  }, []);
  const onNodeContextMenu = useCallback((e: React.MouseEvent, n: CanvasNode) => {
    e.preventDefault();
    if (!selectedRef.current.has(n.id)) setRfNodes((ns) => { const next = ns.map((x) => ({ ...x, selected: x.id === n.id })) as CanvasNode[]; select([n.id]); return next; });
    setMenu({ x: e.clientX, y: e.clientY, items: nodeMenu(menuRef.current, n) });
  }, [setRfNodes, select]);
  const onEdgeContextMenu = useCallback((e: React.MouseEvent, edge: FlowEdge) => {
    e.preventDefault();
    setMenu({ x: e.clientX, y: e.clientY, items: edgeMenu(menuRef.current, edge) });
  }, []);

  // ---- keyboard -----------------------------------------------------------------------------------
  /** Save the graph to its file (or ask for one). A comment being written takes its text when it loses the
   * focus: it is let go first, and the graph saved once that text is in it (the next frame). */
  const save = () => {
    const write = () => (io.filePath ? void io.saveTo(io.filePath).then((p) => p && setProblems(p)) : setDialog("saveas"));
    const a = document.activeElement;
    if (a instanceof HTMLTextAreaElement && a.closest(".mf-note")) { a.blur(); requestAnimationFrame(write); } else write();
  };
  const closeAll = useCallback(() => { setQuick(null); setMenu(null); setDialog(null); setErrorPath(null); }, []);
  useShortcuts({
    undo: hist.undo, redo: hist.redo, copy: () => edit.copy(selection().nodes), paste: edit.pasteClip,
    cut: () => { edit.copy(selection().nodes); deleteSelected(); }, save: () => save(),
    selectAll, group: () => edit.group(selection().nodes), ungroup: () => edit.ungroupIds(selection().nodes), delete: deleteSelected,
    escape: closeAll, help: () => setDialog("help"), run: () => { if (!runs.running) startRun(); }, runSelected: () => { if (!runs.running) runSelected(); },
    bypass: () => bypass(selection().nodes), mute: () => mute(selection().nodes),
    comment: () => { const m = middle(); addComment(m.fx - NOTE_SIZE.w / 2, m.fy - NOTE_SIZE.h / 2, true); }, fit: menuCtx.fit, search: () => setQuick({ ...middle(), wire: null }),
  });

  // test and benchmark hooks
  useEffect(() => {
    (window as unknown as { __mocapflow: unknown }).__mocapflow = { getDoc: () => docRef.current, openDoc: io.openDoc, rf, views: () => import("./Views"), runStore, timeCursor, wsStats };
  }, [io.openDoc, rf, docRef]);

  const ctx: EditorCtx = useMemo(() => ({
    connecting, assignable, prefix, connected: new Set(level.edges.map((e) => `${e.to.node}.${e.to.pin}`)), onPinClick,
    onShowError: (p: string) => setErrorPath(p), onOpenGroup: (id: string) => setLevelPath((lp) => [...lp, id]), onNoteText, onNoteResize,
  }), [connecting, assignable, prefix, level.edges, onPinClick, onNoteText, onNoteResize]);

  const errState = errorPath ? runStore.get(errorPath) : undefined;
  const L = layout;
  const cols = `${L.paletteOpen ? `${L.palette}px 5px` : "0px 0px"} minmax(0, 1fr) ${L.sideOpen ? `5px ${L.side}px` : "0px 0px"}`;
  return (
    <EditorContext.Provider value={ctx}>
      <div className={"app" + (fileDrag ? " file-drag" : "")} onDrop={onFileDrop}
        onDragOver={(e) => { if (isFileDrag(e.dataTransfer)) { e.preventDefault(); e.dataTransfer.dropEffect = "copy"; setFileDrag(true); } }}
        onDragLeave={(e) => { if (e.relatedTarget === null) setFileDrag(false); }}>
        <Toolbar name={doc.name} filePath={io.filePath} dirty={io.dirty} canUndo={hist.canUndo} canRedo={hist.canRedo}
          running={runs.running} runStatus={run?.status ?? null} hasSelection={selectedIds.length > 0} invalidSettings={invalidSettings} status={status}
          onNew={() => { if (io.discardOk()) io.newDoc(); }} onOpen={() => { if (io.discardOk()) setDialog("open"); }} onSave={save}
          onSaveAs={() => setDialog("saveas")} onRename={() => setDialog("rename")} onUndo={hist.undo} onRedo={hist.redo}
          onGroup={() => edit.group(selection().nodes)} onUngroup={() => edit.ungroupIds(selection().nodes)} onDelete={deleteSelected}
          onRun={startRun} onRunSelected={runSelected} onCancel={runs.cancel} onHelp={() => setDialog("help")} />
        {io.restore && (
          <div className="banner" data-testid="restore-banner">
            Unsaved changes to {io.restore.path ?? "an untitled graph"} from {new Date(io.restore.time).toLocaleString()} were kept.
            <button data-testid="restore-yes" onClick={io.acceptRestore}>Restore</button>
            <button data-testid="restore-no" onClick={io.discardRestore}>Discard</button>
          </div>
        )}
        <div className="main" style={{ gridTemplateColumns: cols }}>
          <div className="palette-col">{L.paletteOpen && <Palette specs={catalog?.nodes ?? []} onAdd={(t) => { const m = middle(); edit.addNode(t, m.fx, m.fy); }} />}</div>
          {L.paletteOpen ? <Splitter dir="col" testid="split-palette" start={L.palette} sign={1} onDrag={(v) => resize("palette", v)} /> : <span />}
          <div className="canvas-col">
            <div className="canvas-head">
              <button className="small" data-testid="toggle-palette" onClick={() => toggle("paletteOpen")} title="show or hide the palette">{L.paletteOpen ? "◀" : "▶"} nodes</button>
              <UploadButtons onPicked={(p) => void uploads.upload(p)} />
              <Breadcrumb doc={doc} levelPath={levelPath} onGo={setLevelPath} />
              <button className="small" data-testid="toggle-minimap" onClick={() => toggle("minimap")}>{L.minimap ? "hide" : "show"} map</button>
              <button className="small" data-testid="toggle-bottom" onClick={() => toggle("bottomOpen")}>{L.bottomOpen ? "▼" : "▲"} views</button>
              <button className="small" data-testid="toggle-side" onClick={() => toggle("sideOpen")} title="show or hide the settings">settings {L.sideOpen ? "▶" : "◀"}</button>
            </div>
            <div className="canvas" ref={wrapper} data-testid="canvas" onDragOver={(e) => { e.preventDefault(); e.dataTransfer.dropEffect = "copy"; }} onDrop={onDrop} onDoubleClick={onDoubleClick}>
              <LodSteps>
                <ReactFlow<CanvasNode, FlowEdge>
                  nodes={rfNodes} edges={flowEdges} nodeTypes={nodeTypes}
                  onNodesChange={onNodesChange} onEdgesChange={onEdgesChange} onNodeDragStop={onNodeDragStop}
                  onConnect={onConnect} onConnectStart={onConnectStart} onConnectEnd={onConnectEnd} isValidConnection={isValidConnection}
                  onNodeDoubleClick={onNodeDoubleClick} onPaneContextMenu={onPaneContextMenu} onNodeContextMenu={onNodeContextMenu} onEdgeContextMenu={onEdgeContextMenu}
                  onMove={(_, vp) => {
                    // far out, pin names and summaries are unreadable: drop them (cheaper panning), and pins grow to stay grabbable
                    const el = wrapper.current;
                    if (!el) return;
                    const far = vp.zoom < 0.45, vfar = vp.zoom < EDGES_ZOOM; // at 0.25, 12 px text is 3 px: not drawn either (and pins and wires by edges.tsx)
                    if (el.classList.contains("far") !== far) el.classList.toggle("far", far);
                    if (el.classList.contains("vfar") !== vfar) el.classList.toggle("vfar", vfar);
                    const hs = Math.min(3, Math.max(1, 0.8 / vp.zoom)).toFixed(1);
                    if (el.style.getPropertyValue("--hs") !== hs) el.style.setProperty("--hs", hs); // restyles every pin: only on a change
                  }}
                  deleteKeyCode={null} selectionKeyCode="Shift" multiSelectionKeyCode={["Meta", "Control"]} zoomOnDoubleClick={false}
                  connectOnClick={false} minZoom={0.05} maxZoom={3} proOptions={{ hideAttribution: true }} colorMode="dark"
                >
                  <Grid />
                  {farEdges && <FarEdges edges={rfEdges} />}
                  <Controls />
                  {L.minimap && <MiniMap pannable zoomable />}
                </ReactFlow>
              </LodSteps>
              {quick && catalog && (
                <QuickAdd specs={quickSpecs} x={Math.min(quick.x, (wrapper.current?.clientWidth ?? 600) - 290)} y={Math.min(quick.y, Math.max(0, (wrapper.current?.clientHeight ?? 400) - 300))}
                  title={quick.wire ? `nodes that take ${quick.wire.type.replace(/mocapflow\./g, "")}` : undefined}
                  onClose={() => setQuick(null)} onPick={pickQuick} />
              )}
            </div>
          </div>
          {L.sideOpen ? <Splitter dir="col" testid="split-side" start={L.side} sign={-1} onDrag={(v) => resize("side", v)} /> : <span />}
          <div className="side-col">{L.sideOpen && (
            <SidePanel level={level} prefix={prefix} selected={selectedIds} specs={specs} hasRun={!!run}
              onSetting={(id, name, v) => hist.editLevel(levelPath, (l) => ({ ...l, nodes: { ...l.nodes, [id]: { ...l.nodes[id], settings: { ...(l.nodes[id].settings ?? {}), [name]: v } } } }), `set:${prefix}${id}:${name}`)}
              onLabel={(id, lab) => hist.editLevel(levelPath, (l) => {
                const n = { ...l.nodes[id] };
                if (lab) n.label = lab; else delete n.label;
                return { ...l, nodes: { ...l.nodes, [id]: n } };
              }, `label:${prefix}${id}`)}
              onOpenGroup={(id) => setLevelPath((p) => [...p, id])} onUngroup={(id) => edit.ungroupIds([id])}
              onView={(id, pin, overlay) => views.open([views.sourceOf(id, pin)], overlay)} onViewSink={views.viewSink}
              runId={run?.id ?? null} runStatus={run?.status ?? ""} sourceFeeding={views.sourceFeeding} />
          )}</div>
        </div>
        {L.bottomOpen && <Splitter dir="row" testid="split-bottom" start={L.bottom} sign={-1} onDrag={(v) => resize("bottom", v)} />}
        {L.bottomOpen && (
          <div className="bottom-wrap" style={{ height: L.bottom }}>
            <BottomPanel views={views.views} activeView={views.activeView} runId={run?.id ?? null} runStatus={run?.status ?? ""}
              visualisers={catalog?.visualisers ?? []} items={items} logs={runs.logs} history={runs.history} logWidth={L.log}
              onLogWidth={(w) => resize("log", w)} onActivate={views.setActiveView} onClose={views.close} onKind={views.setKind}
              onOpenAs={views.openAs} onItem={views.setItem} onHistory={runs.refreshHistory} onSelectRun={runs.select} />
          </div>
        )}
        {dialog === "open" && <OpenDialog onClose={() => setDialog(null)} onOpen={(p) => { setDialog(null); io.openPath(p); }} />}
        {dialog === "saveas" && (
          <PromptDialog title="Save as (workspace path)" initial={io.filePath ?? `graphs/${(doc.name || "untitled").replace(/[^A-Za-z0-9_-]+/g, "_")}.json`}
            onClose={() => setDialog(null)} onOk={(p) => { setDialog(null); io.saveTo(p.endsWith(".json") ? p : p + ".json").then((x) => x && setProblems(x)); }} />
        )}
        {dialog === "rename" && (
          <PromptDialog title="Graph name" initial={doc.name} onClose={() => setDialog(null)}
            onOk={(v) => { setDialog(null); if (v && v !== doc.name) hist.commit((d) => ({ ...d, name: v })); }} />
        )}
        {dialog === "help" && <HelpDialog onClose={() => setDialog(null)} />}
        {errorPath && <ErrorDialog path={errorPath} error={errState?.error} traceback={errState?.traceback}
          items={runs.logs.filter((l) => l.kind === "failed" && l.node === errorPath && l.item !== null)} onClose={() => setErrorPath(null)} />}
        {menu && <ContextMenu x={menu.x} y={menu.y} items={menu.items} onClose={() => setMenu(null)} />}
        <UploadProgress state={uploads.state} onClose={uploads.dismiss} />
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

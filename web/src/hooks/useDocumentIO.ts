// The catalog, and the open document's file: first load, open, save, autosave/restore, unsaved-edit guards.
import { useCallback, useEffect, useMemo, useRef, useState } from "react";
import { api, ApiError, initToken, type Catalog } from "../api";
import { type Assignable, type GraphDoc, type SpecMap, emptyDoc, layoutAll } from "../doc";
import type { DocHistory } from "./useHistory";

export const AUTOSAVE_KEY = "mocapflow.autosave";
export const LAST_KEY = "mocapflow.lastPath";

export interface Restorable { path: string | null; doc: GraphDoc; time: number }

function isGraphDoc(x: unknown): x is GraphDoc {
  return !!x && typeof x === "object" && (x as { format?: unknown }).format === "mocapflow-graph";
}

export function useDocumentIO(hist: DocHistory, setStatus: (s: string) => void, onOpened: (d: GraphDoc) => void) {
  const [catalog, setCatalog] = useState<Catalog | null>(null);
  const [assignable, setAssignable] = useState<Assignable>({});
  const [savedDoc, setSavedDoc] = useState<GraphDoc>(hist.doc);
  const [filePath, setFilePath] = useState<string | null>(null);
  const [restore, setRestore] = useState<Restorable | null>(null);
  const [loaded, setLoaded] = useState(false); // the first load has finished: the autosave may be written
  const specs: SpecMap = useMemo(() => new Map((catalog?.nodes ?? []).map((s) => [s.id, s])), [catalog]);
  const specsRef = useRef(specs);
  specsRef.current = specs;
  const onOpenedRef = useRef(onOpened);
  onOpenedRef.current = onOpened;
  const { doc, reset, commit, docRef } = hist;
  const dirty = doc !== savedDoc;

  const openDoc = useCallback((raw: unknown, path: string | null) => {
    const d = layoutAll((isGraphDoc(raw) ? raw : emptyDoc()), specsRef.current);
    reset(d);
    setSavedDoc(d);
    setFilePath(path);
    if (path) localStorage.setItem(LAST_KEY, path);
    onOpenedRef.current(d);
  }, [reset]);

  const openPath = useCallback(async (path: string) => {
    try {
      openDoc(await api.graph(path), path);
      setStatus(`opened ${path}`);
    } catch (e) {
      setStatus(`cannot open ${path}: ${(e as Error).message}`);
    }
  }, [openDoc, setStatus]);

  // the first load: catalog and type table once, then the graph of ?graph=, the autosave's, the last or an example
  const started = useRef(false);
  useEffect(() => {
    if (started.current) return;
    started.current = true;
    initToken();
    (async () => {
      try {
        const [cat, asg] = await Promise.all([api.catalog(), api.assignable()]);
        specsRef.current = new Map(cat.nodes.map((s) => [s.id, s]));
        setCatalog(cat);
        setAssignable(asg.pairs);
      } catch (e) {
        setStatus(e instanceof ApiError && e.status === 401
          ? "not authorised: open the URL with ?token= that 'mocapflow serve' printed"
          : `cannot reach the server: ${(e as Error).message}`);
        return;
      }
      const saved = localStorage.getItem(AUTOSAVE_KEY);
      const params = new URLSearchParams(window.location.search);
      let target = params.get("graph") || localStorage.getItem(LAST_KEY);
      let offer: Restorable | null = null;
      if (saved) {
        try {
          const a = JSON.parse(saved) as Restorable;
          if (a && isGraphDoc(a.doc)) {
            offer = a;
            if (!params.get("graph")) target = a.path;
          }
        } catch { /* a broken autosave is ignored */ }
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
      // offered once the graph it belongs to is open, so that restoring never races the first load
      if (offer) setRestore(offer);
      setLoaded(true);
    })();
  }, [openDoc, setStatus]);

  // autosave of the open graph (a closed tab loses nothing)
  useEffect(() => {
    if (restore || !loaded) return; // do not overwrite what is offered for restoring, or read at the first load
    const t = setTimeout(() => {
      if (dirty) localStorage.setItem(AUTOSAVE_KEY, JSON.stringify({ path: filePath, doc, time: Date.now() }));
      else localStorage.removeItem(AUTOSAVE_KEY);
    }, 200);
    return () => clearTimeout(t);
  }, [doc, dirty, filePath, restore, loaded]);

  // closing the tab with unsaved edits asks first
  useEffect(() => {
    if (!dirty) return;
    const warn = (e: BeforeUnloadEvent) => { e.preventDefault(); e.returnValue = ""; };
    window.addEventListener("beforeunload", warn);
    return () => window.removeEventListener("beforeunload", warn);
  }, [dirty]);

  useEffect(() => {
    document.title = `${dirty ? "● " : ""}${doc.name || filePath || "untitled"} — mocapflow`;
  }, [dirty, doc.name, filePath]);

  const saveTo = useCallback(async (path: string) => {
    let d = docRef.current;
    if (!d.name || d.name === "untitled") {
      // a new graph takes its file's name
      const name = (path.split("/").pop() || "graph").replace(/\.json$/, "");
      d = { ...d, name };
      docRef.current = d;
      commit(() => d);
    }
    try {
      const r = await api.saveGraph(path, d);
      setSavedDoc(d);
      setFilePath(r.path || path);
      localStorage.setItem(LAST_KEY, r.path || path);
      localStorage.removeItem(AUTOSAVE_KEY);
      setStatus(`saved ${r.path || path}${r.problems?.length ? ` (${r.problems.length} problem(s))` : ""}`);
      return r.problems ?? [];
    } catch (e) {
      setStatus(`save failed: ${(e as Error).message}`);
      return null;
    }
  }, [commit, docRef, setStatus]);

  const acceptRestore = useCallback(() => {
    const r = restore;
    if (!r) return;
    setRestore(null);
    const put = () => commit(() => layoutAll(r.doc, specsRef.current));
    const untitled = () => { openDoc(emptyDoc(), null); put(); };
    if (r.path && r.path !== filePath) api.graph(r.path).then((d) => { openDoc(d, r.path); put(); }).catch(untitled);
    else if (!r.path) untitled(); // never on top of another file
    else put();
  }, [restore, filePath, openDoc, commit]);
  const discardRestore = useCallback(() => { setRestore(null); localStorage.removeItem(AUTOSAVE_KEY); }, []);

  /** True when there is nothing unsaved, or the user agrees to lose it. */
  const discardOk = useCallback(() => !dirty || window.confirm("Discard the unsaved changes to this graph?"), [dirty]);
  const newDoc = useCallback(() => { openDoc(emptyDoc(), null); localStorage.removeItem(LAST_KEY); }, [openDoc]);

  return { catalog, assignable, specs, specsRef, filePath, dirty, restore, openDoc, openPath, saveTo, newDoc,
    acceptRestore, discardRestore, discardOk };
}

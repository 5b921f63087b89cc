// Undo/redo over whole document snapshots (documents are immutable, so unchanged parts are shared).
import { useCallback, useRef, useState } from "react";
import { type GraphDoc, type Level, emptyDoc, getLevel, setLevel } from "../doc";

interface History { past: GraphDoc[]; present: GraphDoc; future: GraphDoc[]; coalesce: string | null; at: number }

const LIMIT = 200;
const COALESCE_MS = 1500;

export interface DocHistory {
  doc: GraphDoc;
  /** The current document, also between renders (for callbacks that must not go stale). */
  docRef: React.MutableRefObject<GraphDoc>;
  canUndo: boolean;
  canRedo: boolean;
  /** Apply ``fn``; edits with the same ``coalesce`` key within 1.5 s are one undo step. */
  commit: (fn: (d: GraphDoc) => GraphDoc, coalesce?: string | null) => void;
  /** Apply ``fn`` to the level at ``path``. */
  editLevel: (path: string[], fn: (l: Level) => Level, coalesce?: string | null) => void;
  /** Start over with ``d`` (no undo past it). */
  reset: (d: GraphDoc) => void;
  undo: () => void;
  redo: () => void;
}

export function useHistory(): DocHistory {
  const [h, setH] = useState<History>(() => ({ past: [], present: emptyDoc(), future: [], coalesce: null, at: 0 }));
  const docRef = useRef(h.present);
  docRef.current = h.present;
  const commit = useCallback((fn: (d: GraphDoc) => GraphDoc, coalesce: string | null = null) => {
    setH((old) => {
      const next = fn(old.present);
      if (next === old.present) return old;
      const now = Date.now();
      if (coalesce && old.coalesce === coalesce && now - old.at < COALESCE_MS) return { ...old, present: next, future: [], at: now };
      return { past: [...old.past.slice(1 - LIMIT), old.present], present: next, future: [], coalesce, at: now };
    });
  }, []);
  const editLevel = useCallback((path: string[], fn: (l: Level) => Level, coalesce: string | null = null) => {
    commit((d) => {
      const l = getLevel(d, path);
      if (!l) return d;
      const n = fn(l);
      return n === l ? d : setLevel(d, path, n);
    }, coalesce);
  }, [commit]);
  const reset = useCallback((d: GraphDoc) => { docRef.current = d; setH({ past: [], present: d, future: [], coalesce: null, at: 0 }); }, []);
  const undo = useCallback(() => setH((o) => (o.past.length
    ? { past: o.past.slice(0, -1), present: o.past[o.past.length - 1], future: [o.present, ...o.future], coalesce: null, at: 0 } : o)), []);
  const redo = useCallback(() => setH((o) => (o.future.length
    ? { past: [...o.past, o.present], present: o.future[0], future: o.future.slice(1), coalesce: null, at: 0 } : o)), []);
  return { doc: h.present, docRef, canUndo: h.past.length > 0, canRedo: h.future.length > 0, commit, editLevel, reset, undo, redo };
}

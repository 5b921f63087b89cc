// The editor's keyboard shortcuts: one table, used by the key handler and by the help (?) dialog.
import { useEffect, useRef } from "react";

export type Action =
  | "undo" | "redo" | "copy" | "paste" | "cut" | "save" | "selectAll" | "group" | "ungroup" | "delete"
  | "escape" | "help" | "run" | "runSelected" | "comment" | "fit" | "search" | "bypass" | "mute";

/** A key and its action; ``typing``: it acts in a text field too (a field has no use for it). */
export interface Shortcut { keys: string; action: Action; what: string; match: (e: KeyboardEvent) => boolean; typing?: boolean }

const mod = (e: KeyboardEvent) => e.ctrlKey || e.metaKey;
const key = (e: KeyboardEvent) => e.key.toLowerCase();

export const SHORTCUTS: Shortcut[] = [
  { keys: "Ctrl+Z", action: "undo", what: "undo", match: (e) => mod(e) && key(e) === "z" && !e.shiftKey },
  { keys: "Ctrl+Shift+Z / Ctrl+Y", action: "redo", what: "redo", match: (e) => mod(e) && ((key(e) === "z" && e.shiftKey) || key(e) === "y") },
  { keys: "Ctrl+C", action: "copy", what: "copy the selected nodes", match: (e) => mod(e) && key(e) === "c" },
  { keys: "Ctrl+V", action: "paste", what: "paste", match: (e) => mod(e) && key(e) === "v" },
  { keys: "Ctrl+X", action: "cut", what: "cut the selected nodes", match: (e) => mod(e) && key(e) === "x" },
  { keys: "Ctrl+S", action: "save", what: "save the graph (in a settings field too, with what was typed)", match: (e) => mod(e) && key(e) === "s", typing: true },
  { keys: "Ctrl+A", action: "selectAll", what: "select every node of this level", match: (e) => mod(e) && key(e) === "a" },
  { keys: "Ctrl+G", action: "group", what: "group the selected nodes", match: (e) => mod(e) && key(e) === "g" && !e.shiftKey },
  { keys: "Ctrl+Shift+G", action: "ungroup", what: "ungroup the selected groups", match: (e) => mod(e) && key(e) === "g" && e.shiftKey },
  { keys: "Delete / Backspace", action: "delete", what: "delete the selected nodes, wires and comments", match: (e) => !mod(e) && (key(e) === "delete" || key(e) === "backspace") },
  { keys: "Ctrl+B", action: "bypass", what: "bypass the selected nodes (their input passes through), or no longer", match: (e) => mod(e) && key(e) === "b" },
  { keys: "Ctrl+M", action: "mute", what: "mute the selected nodes (they and what needs them do not run), or no longer", match: (e) => mod(e) && key(e) === "m" },
  { keys: "Ctrl+Enter", action: "run", what: "run the graph", match: (e) => mod(e) && key(e) === "enter" && !e.shiftKey },
  { keys: "Ctrl+Shift+Enter", action: "runSelected", what: "run up to the selected nodes", match: (e) => mod(e) && key(e) === "enter" && e.shiftKey },
  { keys: "C", action: "comment", what: "add a comment beside the selected nodes, or at a free place in the middle of the canvas", match: (e) => !mod(e) && !e.altKey && e.key === "c" },
  { keys: "F", action: "fit", what: "fit the graph on screen", match: (e) => !mod(e) && !e.altKey && e.key === "f" },
  { keys: "Shift+A", action: "search", what: "search for a node to add", match: (e) => !mod(e) && e.shiftKey && key(e) === "a" },
  { keys: "?", action: "help", what: "show this list", match: (e) => e.key === "?" },
  { keys: "Esc", action: "escape", what: "close the open dialog, menu or search", match: (e) => key(e) === "escape", typing: true },
];

/** Pointer habits that are not keys, listed in the help as well. */
export const GESTURES: [string, string][] = [
  ["double-click the canvas", "search for a node to add there"],
  ["drop a wire on empty canvas", "search for a node that fits the wire, connected"],
  ["drop a wire on an input that has one", "the new wire replaces it (the input glows yellow)"],
  ["right-click", "the menu of the canvas, a node or a wire"],
  ["click an output pin (after a run)", "view it; Shift+click adds it to the last plot"],
  ["double-click a group / a sink", "open the group / view the sink"],
  ["Shift+drag", "select with a box; Ctrl+click adds to the selection"],
];

/** Call ``handlers[action]`` on its shortcut (while typing in a field, only those marked ``typing``).
 *
 * Ctrl (or Cmd) shortcuts are the editor's before any element's: they are taken as the key goes down (the
 * capture phase), so that a focused node does not also take Ctrl+Enter as a click that unselects it. Keys
 * without Ctrl are handled last (as the key comes back up the page), so that a focused list or menu that
 * handles them itself keeps them. */
export function useShortcuts(handlers: Partial<Record<Action, () => void>>) {
  const ref = useRef(handlers);
  ref.current = handlers;
  useEffect(() => {
    const handler = (withMod: boolean) => (e: KeyboardEvent) => {
      if (mod(e) !== withMod) return;
      const s = SHORTCUTS.find((x) => x.match(e));
      const t = e.target as HTMLElement | null;
      const typing = !!t && (t.tagName === "INPUT" || t.tagName === "TEXTAREA" || t.tagName === "SELECT" || t.isContentEditable);
      if (!s || (typing && !s.typing)) return;
      const h = ref.current[s.action];
      if (!h) return;
      if (s.action !== "escape") e.preventDefault();
      if (withMod) e.stopPropagation();
      h();
    };
    const early = handler(true), late = handler(false);
    window.addEventListener("keydown", early, true);
    window.addEventListener("keydown", late);
    return () => { window.removeEventListener("keydown", early, true); window.removeEventListener("keydown", late); };
  }, []);
}

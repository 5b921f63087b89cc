// Live validation of the open graph: the server's validate(), debounced; invalid settings counted here.
import { useEffect, useMemo, useState } from "react";
import { api, type Problem } from "../api";
import { type GraphDoc, type Level, type SpecMap, settingError } from "../doc";

export function useValidation(doc: GraphDoc, specs: SpecMap, ready: boolean) {
  const [problems, setProblems] = useState<Problem[]>([]);
  useEffect(() => {
    if (!ready || Object.keys(doc.nodes).length === 0) { setProblems([]); return; }
    let live = true;
    const t = setTimeout(() => {
      api.validate(doc).then((r) => { if (live) setProblems(r.problems ?? []); }).catch(() => {});
    }, 600);
    return () => { live = false; clearTimeout(t); };
  }, [doc, ready]);
  const invalidSettings = useMemo(() => {
    let n = 0;
    const rec = (l: Level) => {
      for (const e of Object.values(l.nodes)) {
        if (e.group) rec(e.group);
        const s = e.type ? specs.get(e.type) : undefined;
        if (s) for (const st of s.settings) if (settingError(st, (e.settings ?? {})[st.name] ?? st.default)) n++;
      }
    };
    rec(doc);
    return n;
  }, [doc, specs]);
  return { problems, setProblems, invalidSettings };
}

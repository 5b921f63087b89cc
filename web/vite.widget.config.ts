import { defineConfig, type Plugin } from "vite";
import { fileURLToPath } from "node:url";

// The notebook widget (mocapflow.show, src/mocapflow/display/widget.py): one ES module (anywidget's
// front-end module: `export default { render }`) and one CSS file, built from web/src/widget/index.tsx into
// the Python package beside widget.py (built by `make widget`, not committed, like the editor's build).
// Everything is bundled into that one file: anywidget imports it from a blob URL, where chunks could
// not be found. The editor's own CSS (styles.css, uPlot's, React Flow's) is scoped to the widget's
// element, so that it styles the views as in the workbench without restyling the notebook around them.

const SCOPE = ".mocapflow-widget";

/** A PostCSS plug-in: every rule's selectors under SCOPE; the page-wide ones (:root, html, body, #root)
 * become SCOPE itself. Keyframe steps are left as they are. */
function scopeCss(): { postcssPlugin: string; Rule: (rule: { selectors: string[]; parent?: { type: string; name?: string } }) => void } {
  const page = /^(:root|html|body|#root)$/;
  return {
    postcssPlugin: "mocapflow-scope",
    Rule(rule) {
      const p = rule.parent;
      if (p && p.type === "atrule" && /keyframes$/.test(p.name ?? "")) return;
      rule.selectors = rule.selectors.map((s) => {
        if (s.startsWith(SCOPE)) return s;
        if (page.test(s.trim())) return SCOPE;
        const m = s.trim().match(/^(:root|html|body)\s+(.*)$/);
        return `${SCOPE} ${m ? m[2] : s.trim()}`;
      });
    },
  };
}

/** React checks process.env.NODE_ENV, which a library build leaves alone: the production build. */
const nodeEnv: Plugin = { name: "mocapflow-node-env", config: () => ({ define: { "process.env.NODE_ENV": JSON.stringify("production") } }) };

export default defineConfig({
  esbuild: { jsx: "automatic" },
  plugins: [nodeEnv],
  css: { postcss: { plugins: [scopeCss()] } },
  build: {
    outDir: fileURLToPath(new URL("../src/mocapflow/display/static", import.meta.url)),
    emptyOutDir: true,
    minify: "esbuild",
    sourcemap: false,
    chunkSizeWarningLimit: 3000,
    cssCodeSplit: false,
    lib: {
      entry: fileURLToPath(new URL("./src/widget/index.tsx", import.meta.url)),
      formats: ["es"],
      fileName: () => "widget.js",
      cssFileName: "widget",
    },
    rollupOptions: { output: { inlineDynamicImports: true } },
  },
});

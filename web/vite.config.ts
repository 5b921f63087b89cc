import { defineConfig } from "vite";
import { fileURLToPath } from "node:url";

// The editor is built into the Python package, which serves it at "/".
export default defineConfig({
  base: "./",
  esbuild: { jsx: "automatic" },
  build: {
    outDir: fileURLToPath(new URL("../src/mocapflow/server/static", import.meta.url)),
    emptyOutDir: true,
    chunkSizeWarningLimit: 2000,
    sourcemap: false,
  },
});

// The front-end module anywidget stores in every mocapflow.show widget (its `_esm`): 2 KB that ask
// the running kernel for the real one (static/widget.js, 1.5 MB, and widget.css) by an
// anywidget command, so that a saved notebook does not hold a copy of the bundle per output
// (src/mocapflow/display/widget.py says why). The code is fetched once per page and bundle version;
// each widget imports it from its own blob URL, so each has its own module state (time cursor, run
// store) as before. Until the kernel answers, the view says what it waits for; without a kernel object
// behind the view the request is never answered, and the pages that have none (static viewers, and
// JupyterLab for a reopened notebook) show the output's image/png instead of this view.
const CACHE = Symbol.for("mocapflow.widget.code");

function code(version, invoke, signal) {
  const cache = (globalThis[CACHE] ??= new Map());
  if (!cache.has(version)) {
    const got = invoke("_code", {}, { signal }).then(([, buffers]) => {
      const [js, css] = buffers.map((b) => new TextDecoder().decode(b));
      if (!document.querySelector(`style[data-mocapflow-widget="${version}"]`)) {
        const style = document.createElement("style");
        style.dataset.mocapflowWidget = version;
        style.textContent = css;
        document.head.appendChild(style);
      }
      return js;
    });
    got.catch(() => cache.delete(version));   // asked again by the next view (the kernel may be back)
    cache.set(version, got);
  }
  return cache.get(version);
}

async function render({ model, el, experimental, signal }) {
  const alive = signal ?? new AbortController().signal;   // the view's life: no time limit on a busy kernel
  el.textContent = "mocapflow: waiting for the kernel, which sends this view's code and data…";
  let js;
  try {
    js = await code(model.get("_bundle"), experimental.invoke, alive);
  } catch (err) {
    if (!alive.aborted) el.textContent = `mocapflow: no answer from the kernel (${err}); run the cell again.`;
    return;
  }
  const url = URL.createObjectURL(new Blob([js], { type: "text/javascript" }));
  let mod;
  try {
    mod = await import(/* @vite-ignore */ url);
  } finally {
    URL.revokeObjectURL(url);
  }
  el.textContent = "";
  return mod.default.render({ model, el, experimental, signal: alive });
}

export default { render };

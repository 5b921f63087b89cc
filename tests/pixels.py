"""Pixel checks run in the page by the browser tests (canvases drawn by three.js, uPlot, the editor)."""

CANVAS_INK = """(sel) => {
    let best = 0;
    for (const c of document.querySelectorAll(sel)) {
        if (!c.width || !c.height) continue;
        const off = document.createElement('canvas');
        off.width = c.width; off.height = c.height;
        const ctx = off.getContext('2d');
        ctx.drawImage(c, 0, 0);
        const d = ctx.getImageData(0, 0, c.width, c.height).data;
        const counts = new Map();
        for (let i = 0; i < d.length; i += 16) {
            const k = (d[i] << 16) | (d[i + 1] << 8) | d[i + 2] | (d[i + 3] === 0 ? 1 << 24 : 0);
            counts.set(k, (counts.get(k) || 0) + 1);
        }
        const n = d.length / 16;
        const top = Math.max(...counts.values());
        best = Math.max(best, 1 - top / n);
    }
    return best;
}"""
"""JavaScript: the share of pixels of the canvases under a selector that differ from their most common
colour (the largest share among them)."""


def wait_ink(page, selector: str, above: float, timeout: float = 30000) -> float:
    """Wait until the canvases under ``selector`` have drawn more than ``above`` ink; the share reached.

    A canvas is drawn on an animation frame some time after it is shown (later on a loaded machine):
    waiting for the ink, not for a fixed time, is what makes the checks hold there.
    """
    page.wait_for_function(f"(sel) => ({CANVAS_INK})(sel) > {above!r}", arg=selector, polling=100, timeout=timeout)
    return page.evaluate(CANVAS_INK, selector)

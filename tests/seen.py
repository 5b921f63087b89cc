"""Clicks as a person makes them: at an element's visible centre, once the element is what is drawn there.

:func:`seen_centre` waits (up to ``timeout_ms``) until ``document.elementFromPoint`` at the centre of the
element's box is the element or inside it, then returns that point; a dialog still opening, a toast or a
panel fading out over it is waited for, an element that stays covered fails the test with what covers it.
"""

from __future__ import annotations

HIT = """(el) => {
    const r = el.getBoundingClientRect();
    const x = r.left + r.width / 2, y = r.top + r.height / 2;
    const hit = document.elementFromPoint(x, y);
    return {x, y, w: r.width, h: r.height, ok: r.width > 0 && r.height > 0 && !!hit && (hit === el || el.contains(hit)),
            hit: hit ? hit.outerHTML.slice(0, 160) : null};
}"""


def seen_centre(locator, timeout_ms: float = 30000) -> tuple[float, float]:
    """The visible centre of ``locator``'s element, once the element is what is drawn there."""
    locator.scroll_into_view_if_needed()
    handle = locator.element_handle()
    try:
        handle.wait_for_element_state("stable", timeout=timeout_ms)
        locator.page.wait_for_function(f"(el) => ({HIT})(el).ok", arg=handle, timeout=timeout_ms)
    except Exception:  # noqa: BLE001 - say what covers it
        got = handle.evaluate(HIT)
        raise AssertionError(f"{locator} is covered at its centre: {got}") from None
    got = handle.evaluate(HIT)
    return got["x"], got["y"]


def click_seen(page, locator, timeout_ms: float = 30000) -> None:
    """Click ``locator`` as a person does: at its visible centre, once it is the element drawn there."""
    x, y = seen_centre(locator, timeout_ms)
    page.mouse.click(x, y)

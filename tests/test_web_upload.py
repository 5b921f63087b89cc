"""Uploading one's own recordings in the workbench (issue 30, item 2), at 1280x720 in real Chromium against a
real ``mocapflow serve``: a folder of two C3D walks through the folder button and by drag-and-drop, files
dropped on a Read file node set its path and the graph reads them, a refused file says why, and the file
browser says where each file comes from. Every click lands at the element's visible centre, where
``document.elementFromPoint`` must be that element."""

from __future__ import annotations

import base64
import shutil

import httpx
import pytest
from seen import click_seen
from test_web_e2e import center, doc
from test_web_workbench import module_page, node_, open_graph, run_and_wait, server  # noqa: F401 (server: a fixture)

pytestmark = [pytest.mark.timeout(300), pytest.mark.shared_data]
W, H = 1280, 720
WALKS = ("motion_analysis_Gait.c3d", "vicon_PiG_Motion3_FF.c3d")
READ = {"format": "mocapflow-graph", "version": 1, "name": "read an upload", "annotations": [], "edges": [],
        "nodes": {"read": node_("mocapflow.io.read", 0, 0, path=".")}}


@pytest.fixture(scope="module")
def page(server):
    with module_page(server, (W, H), 30000) as pg:
        yield pg


@pytest.fixture(scope="module")
def walks(tmp_path_factory, shared_data):
    """A folder ``walks/`` of two C3D walks, outside the workspace, as a lab's disk holds them."""
    folder = tmp_path_factory.mktemp("lab") / "walks"
    folder.mkdir()
    for name in WALKS:
        shutil.copyfile(shared_data / "c3d" / name, folder / name)
    return folder


def click(page, locator) -> None:
    """Click ``locator`` at its visible centre, once it is what a person would hit there."""
    click_seen(page, locator)


def watch_bar(page) -> None:
    """Record every value the upload progress bar shows, from its first drawing on (``window.__bar``)."""
    page.evaluate("""() => { window.__bar = []; const seen = () => { const b = document.querySelector('[data-testid=upload-bar]');
        if (b && window.__bar.at(-1) !== b.value) window.__bar.push(b.value); };
        new MutationObserver(seen).observe(document.body, {subtree: true, childList: true, attributes: true}); }""")


def finished_upload(page, phase: str = "done") -> str:
    page.wait_for_selector(f"[data-testid=upload-progress][data-phase={phase}]")
    return page.get_by_test_id("upload-progress").inner_text()


def close_upload(page) -> None:
    click(page, page.get_by_test_id("upload-close"))
    page.wait_for_selector("[data-testid=upload-progress]", state="detached")


def drop_files(page, target, files: dict[str, bytes]) -> None:
    """Drop ``files`` (name → bytes) at the visible centre of ``target`` as a drop event carrying a DataTransfer."""
    x, y = center(target)
    assert target.evaluate("(el, [x, y]) => { const h = document.elementFromPoint(x, y); return !!h && (h === el || el.contains(h)); }", [x, y])
    page.evaluate("""([x, y, files]) => {
        const dt = new DataTransfer();
        for (const [name, b64] of files) dt.items.add(new File([Uint8Array.from(atob(b64), (c) => c.charCodeAt(0))], name));
        const at = document.elementFromPoint(x, y);
        for (const type of ['dragenter', 'dragover', 'drop'])
            at.dispatchEvent(new DragEvent(type, {dataTransfer: dt, clientX: x, clientY: y, bubbles: true, cancelable: true}));
    }""", [x, y, [[n, base64.b64encode(b).decode()] for n, b in files.items()]])


def test_a_folder_of_walks_uploads_through_the_folder_button_with_its_progress(page, server, walks):
    workspace = server[2]
    watch_bar(page)
    with page.expect_file_chooser() as chooser:
        click(page, page.get_by_test_id("upload-folder"))
    chooser.value.set_files(str(walks))
    text = finished_upload(page)
    assert "2 of 2 files uploaded to data/uploads/" in text
    for name in WALKS:
        assert (workspace / "data" / "uploads" / "walks" / name).read_bytes() == (walks / name).read_bytes()
    bar = page.evaluate("() => window.__bar")
    assert bar[0] < 100 and bar[-1] == 100 and bar == sorted(bar), bar  # 0 % ... 100 %, never back
    assert "1.2 MiB of 1.2 MiB (100 %)" in text  # 406 528 + 862 432 bytes
    close_upload(page)


def drag_folder(page, folder, x: float, y: float) -> None:
    """A real drag of ``folder`` from the desktop to ``(x, y)`` (Chromium's ``Input.dispatchDragEvent``)."""
    cdp = page.context.new_cdp_session(page)
    data = {"items": [], "files": [str(folder)], "dragOperationsMask": 1}
    for kind in ("dragEnter", "dragOver", "drop"):
        cdp.send("Input.dispatchDragEvent", {"type": kind, "x": x, "y": y, "data": data})
    cdp.detach()


def test_a_folder_dropped_on_the_page_keeps_its_sub_folder(page, server, walks):
    workspace = server[2]
    target = workspace / "data" / "uploads" / "walks"
    shutil.rmtree(target, ignore_errors=True)
    box = page.get_by_test_id("canvas").bounding_box()
    x, y = box["x"] + box["width"] - 60, box["y"] + box["height"] - 60
    assert page.evaluate("([x, y]) => !!document.elementFromPoint(x, y).closest('[data-testid=canvas]')", [x, y])
    drag_folder(page, walks, x, y)
    assert "2 of 2 files uploaded" in finished_upload(page)
    assert sorted(p.name for p in target.iterdir()) == sorted(WALKS)
    close_upload(page)


def test_a_folder_dropped_on_a_dataset_folder_node_becomes_its_folder(page, server, walks):
    open_graph(page, {**READ, "nodes": {"walks": node_("mocapflow.io.folder", 0, 0, pattern="")}})
    node = page.get_by_test_id("node-walks")
    x, y = center(node)
    assert node.evaluate("(el, [x, y]) => el.contains(document.elementFromPoint(x, y))", [x, y])
    drag_folder(page, walks, x, y)
    assert "2 of 2 files uploaded" in finished_upload(page)
    page.wait_for_function("() => window.__mocapflow.getDoc().nodes.walks.settings.pattern === 'data/uploads/walks'")
    close_upload(page)


def test_walks_dropped_on_a_read_file_node_set_its_path_and_the_graph_reads_one(page, server, walks):
    open_graph(page, READ)
    node = page.get_by_test_id("node-read")
    drop_files(page, node, {name: (walks / name).read_bytes() for name in WALKS})
    assert "2 of 2 files uploaded" in finished_upload(page)
    page.wait_for_function("() => window.__mocapflow.getDoc().nodes.read.settings.path === 'data/uploads/motion_analysis_Gait.c3d'")
    assert (server[2] / "data" / "uploads" / "vicon_PiG_Motion3_FF.c3d").read_bytes() == (walks / WALKS[1]).read_bytes()
    close_upload(page)
    run_and_wait(page)
    assert page.get_by_test_id("run-status").get_attribute("data-status") == "finished"
    assert page.get_by_test_id("state-read").get_attribute("data-state") == "done"
    out = page.evaluate("""async () => { const h = {headers: {Authorization: 'Bearer ' + sessionStorage.getItem('mocapflow.token')}};
        const run = (await (await fetch('/api/runs', h)).json()).runs.sort((a, b) => a.started - b.started).at(-1);
        const get = async (u) => (await fetch(`/api/runs/${run.run_id}/${u}`, h)).json();
        return [(await get('results')).outputs['read.out'], await get('preview?output=read.out&max_points=100000')]; }""")
    summary, preview = out
    assert summary["summary"] == "Recording(format='c3d', path='data/uploads/motion_analysis_Gait.c3d', markers, analogs)"
    # the Motion Analysis walk as MANIFEST.md lists it: 33 points, 487 frames at 100 Hz
    assert (preview["frames"], preview["rate"], len(preview["labels"]), preview["unit"]) == (487, 100, 33, "mm")


def test_a_refused_file_says_why(page, server):
    drop_files(page, page.get_by_test_id("canvas"), {"x" * 300 + ".c3d": b"C3D"})
    finished_upload(page, "failed")
    assert "longer than 255 bytes" in page.get_by_test_id("upload-error").inner_text()
    assert "0 of 1 file uploaded" in page.get_by_test_id("upload-progress").inner_text()
    close_upload(page)


def test_the_file_browser_says_where_files_come_from(page, server, walks):
    base, token, workspace = server
    for name in WALKS:  # uploaded as the tests above do, for this test to stand on its own
        if not (workspace / "data" / "uploads" / "walks" / name).is_file():
            r = httpx.put(f"{base}/api/uploads/walks/{name}", content=(walks / name).read_bytes(),
                          headers={"Authorization": f"Bearer {token}"})
            assert r.status_code == 200, r.text
    open_graph(page, READ)
    click(page, page.get_by_test_id("node-title-read"))
    click(page, page.get_by_test_id("browse-path"))
    click(page, page.get_by_test_id("files-source-uploaded"))
    row = page.get_by_test_id("file-data/uploads/walks")
    assert row.get_attribute("data-origin") == "uploaded" and "uploaded" in row.inner_text()
    click(page, row)
    click(page, page.get_by_test_id("file-data/uploads/walks/vicon_PiG_Motion3_FF.c3d"))
    page.wait_for_function("() => window.__mocapflow.getDoc().nodes.read.settings.path === 'data/uploads/walks/vicon_PiG_Motion3_FF.c3d'")
    click(page, page.get_by_test_id("browse-path"))
    click(page, page.get_by_test_id("files-source-samples"))
    sample = page.get_by_test_id("file-sample:c3d/c3dorg_Eb015pi.c3d")
    assert "bundled sample" in sample.inner_text()
    click(page, page.get_by_test_id("files-source-workspace"))
    assert page.get_by_test_id("file-graphs").get_attribute("data-origin") == "workspace"
    click(page, page.get_by_test_id("file-data"))
    assert page.get_by_test_id("file-data/uploads").get_attribute("data-origin") == "uploaded"
    page.keyboard.press("Escape")
    assert doc(page)["nodes"]["read"]["settings"]["path"] == "data/uploads/walks/vicon_PiG_Motion3_FF.c3d"

"""The plug-in asset race in real Chromium (issue 30, item 6): a plug-in's visualiser is imported by the page
after the plug-in's files moved on disk (a re-install, a move of its checkout) while the server ran, as the
editor imports it (``import(module URL)``, the module importing a sibling). Before, the server looked the
folder up per request and Chromium said "Failed to fetch dynamically imported module" over a 404."""

from __future__ import annotations

import json
import textwrap

import pytest
from test_web_e2e import STATIC_INDEX
from test_web_workbench import module_page
from serving import served

pytestmark = pytest.mark.timeout(300)

VIEW = """import { ANSWER } from "./shared.js";
export function render(el, preview, ctx) { el.textContent = `answer ${ANSWER}`; }
export const answer = () => ANSWER;
"""


@pytest.fixture(scope="module")
def server(tmp_path_factory):
    """A real ``mocapflow serve`` with a plug-in ``lab-view`` installed on ``PYTHONPATH`` (no pip needed)."""
    if not STATIC_INDEX.is_file():
        pytest.fail(f"the editor is not built ({STATIC_INDEX} missing): run 'make web'")
    root = tmp_path_factory.mktemp("plugin")
    site, package = root / "site", root / "site" / "lab_view_mod"
    (package / "web").mkdir(parents=True)
    info = site / "lab_view-0.1.dist-info"
    info.mkdir()
    (info / "METADATA").write_text("Metadata-Version: 2.1\nName: lab-view\nVersion: 0.1\n")
    (info / "entry_points.txt").write_text("[mocapflow.plugins]\nlab_view = lab_view_mod:register\n")
    (package / "__init__.py").write_text(textwrap.dedent("""
        from pathlib import Path

        def register(registry):
            registry.add_visualiser("lab.view", ["mocapflow.Table"], Path(__file__).parent / "web" / "view.js",
                                    title="Lab view")
        """))
    (package / "web" / "view.js").write_text(VIEW)
    (package / "web" / "shared.js").write_text("export const ANSWER = 42;\n")
    with served(root / "ws", env={"PYTHONPATH": str(site)}) as (_, base, token):
        yield base, token, package


@pytest.fixture(scope="module")
def page(server):
    with module_page(server, (1280, 720), 30000) as pg:
        yield pg


def test_the_page_imports_a_visualiser_whose_files_moved_after_the_server_started(page, server):
    _, _, package = server
    catalog = page.evaluate("""async () => (await (await fetch('/api/catalog', {headers: {Authorization:
        'Bearer ' + sessionStorage.getItem('mocapflow.token')}})).json()).visualisers""")
    module = {v["name"]: v for v in catalog}["lab.view"]["module"]
    assert module == "/plugins/lab-view/view.js"
    (package / "web").rename(package / "web-old")  # the plug-in moves away while the server runs
    (package / "web").mkdir()
    (package / "web" / "view.js").write_text("export const answer = () =>")  # and a writer is half-way through
    drawn = page.evaluate("""async (url) => { const m = await import(url); const el = document.createElement('div');
        m.render(el, {}, {}); return [m.answer(), el.textContent]; }""", module)
    assert drawn == [42, "answer 42"]
    statuses = page.evaluate("""async () => Promise.all(['view.js', 'shared.js', 'nope.js'].map(async (f) =>
        (await fetch('/plugins/lab-view/' + f)).status))""")
    assert statuses == [200, 200, 404], json.dumps(statuses)

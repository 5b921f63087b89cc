"""The example notebooks (examples/notebooks) run top to bottom without an error, show rich output, and
are stored without outputs; executed and saved as nbclient saves them (with the widgets' state), each is
under 1 MB, and every widget output carries its still image for pages without a kernel."""

from __future__ import annotations

from pathlib import Path

import pytest

nbformat = pytest.importorskip("nbformat")
nbclient = pytest.importorskip("nbclient")

NOTEBOOKS = sorted((Path(__file__).resolve().parents[1] / "examples" / "notebooks").glob("*.ipynb"))


def _outputs(nb, mime: str) -> list[str]:
    return [o["data"][mime] for c in nb.cells if c.cell_type == "code" for o in c.outputs
            if mime in o.get("data", {})]


def test_the_three_notebooks_are_there():
    assert [p.name for p in NOTEBOOKS] == ["01_read_look_filter.ipynb", "02_compression_denoising.ipynb",
                                           "03_graph_from_python.ipynb"]


@pytest.mark.parametrize("path", NOTEBOOKS, ids=lambda p: p.stem)
def test_stored_without_outputs(path):
    nb = nbformat.read(path, as_version=4)
    nbformat.validate(nb)
    code = [c for c in nb.cells if c.cell_type == "code"]
    assert code and all(c.outputs == [] and c.execution_count is None for c in code)


@pytest.fixture(scope="module")
def executed(tmp_path_factory) -> dict[str, object]:
    """Each notebook run by nbclient in a fresh kernel, from an empty folder (so that nothing is written
    into the repository); a cell that raises fails the run (CellExecutionError)."""
    out = {}
    for path in NOTEBOOKS:
        nb = nbformat.read(path, as_version=4)
        cwd = tmp_path_factory.mktemp(path.stem)
        # per cell and for the kernel's start: deadlines for a loaded machine, not expected times
        nbclient.NotebookClient(nb, timeout=300, startup_timeout=180, kernel_name="python3",
                                resources={"metadata": {"path": str(cwd)}}).execute()
        assert not list(cwd.iterdir()), "a notebook wrote into its working folder"
        out[path.stem] = nb
    return out


def test_read_look_filter(executed):
    nb = executed["01_read_look_filter"]
    html = _outputs(nb, "text/html")
    assert any("Recording · c3d · c3dorg_Eb015pi.c3d" in h for h in html)
    assert any("Motion · cmu_12_01_walk · 31 joints × 524 frames" in h for h in html)
    assert sum("data:image/png;base64," in h for h in html) >= 5          # the inline plots
    assert len(_outputs(nb, "image/png")) == 1 + 2          # the comparison figure, the widgets' still images
    assert any("lifting, automatic" in h for h in html)


WIDGET_VIEW = "application/vnd.jupyter.widget-view+json"


@pytest.mark.parametrize("name", ["01_read_look_filter", "03_graph_from_python"])
def test_saved_executed_notebook_is_small_and_its_widgets_have_still_images(executed, name, tmp_path):
    nb = executed[name]
    saved = tmp_path / f"{name}.ipynb"
    nbformat.write(nb, saved)
    assert saved.stat().st_size < 1_000_000, f"{saved.stat().st_size} bytes"
    views = [o for c in nb.cells if c.cell_type == "code" for o in c.outputs if WIDGET_VIEW in o.get("data", {})]
    assert len(views) == {"01_read_look_filter": 2, "03_graph_from_python": 1}[name]
    assert all(o["data"]["image/png"].startswith("iVBORw0KGgo") for o in views)     # a PNG, base64
    # nbclient saved the widgets' state (the notebook reopens with them); it holds the loader, not the bundle
    state = nb.metadata["widgets"]["application/vnd.jupyter.widget-state+json"]["state"]
    models = [m["state"] for m in state.values() if m["model_name"] == "AnyModel"]
    assert len(models) == len(views)
    assert all(len(m["_esm"]) < 4000 and "previews" not in m and "graph" not in m for m in models)


def test_compression_denoising(executed):
    nb = executed["02_compression_denoising"]
    assert len(_outputs(nb, "image/png")) == 4
    stdout = "".join(o.get("text", "") for c in nb.cells if c.cell_type == "code" for o in c.outputs)
    assert "perfect reconstruction: " in stdout
    error = float(stdout.split("perfect reconstruction: ")[1].split()[0])
    assert error < 1e-12
    assert any("Table · 3 rows" in h for h in _outputs(nb, "text/html"))


def test_graph_from_python(executed):
    nb = executed["03_graph_from_python"]
    html = _outputs(nb, "text/html")
    assert any("Graph · knee denoising · 10 nodes, 12 edges" in h and "<svg" in h for h in html)
    assert any("· finished" in h for h in html)
    assert any("lifting soft" in h and "butterworth 6 Hz" in h for h in html)
    stdout = "".join(o.get("text", "") for c in nb.cells if c.cell_type == "code" for o in c.outputs)
    assert "knee_denoising.json 10 nodes, 12 edges" in stdout and "mocapflow serve --workspace" in stdout


def test_the_docs_show_widget_outputs_as_their_still_images(executed, tmp_path):
    """An executed notebook through the docs' Sphinx configuration (docs/conf.py, as `make docs` builds it):
    each widget output is its PNG on the page, no widget view nor a widget manager from a CDN (myst-nb still
    copies the notebook's small widget state into the page, which nothing reads)."""
    import importlib.util
    import os
    import subprocess

    build = Path(__file__).resolve().parents[1] / "docs" / "api" / "build.py"
    spec = importlib.util.spec_from_file_location("mocapflow_docs_build", build)
    module = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(module)
    src = tmp_path / "src"
    src.mkdir()
    nbformat.write(executed["01_read_look_filter"], src / "index.ipynb")
    env = dict(os.environ, MOCAPFLOW_DOCS_EXECUTE="0")      # as executed above, with its outputs
    done = subprocess.run(module.sphinx_command(src, tmp_path / "out"), env=env, capture_output=True, text=True,
                          timeout=600)
    assert done.returncode == 0, done.stdout[-3000:] + done.stderr[-3000:]
    html = tmp_path / "out" / "html"
    page = (html / "index.html").read_text(encoding="utf-8")
    assert "widget-view" not in page and "embed-amd" not in page and "require.min.js" not in page
    stills = {p.name: p for p in (html / "_images").glob("*.png")}
    shown = [name for name in stills if f'src="_images/{name}"' in page]
    assert len(shown) == 3                                   # the comparison figure and the two widgets' stills
    sizes = sorted(stills[name].stat().st_size for name in shown)
    assert all(size > 10_000 for size in sizes)
    assert (html / "index.html").stat().st_size < 1_000_000

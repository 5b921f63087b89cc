"""A saved, executed notebook reopened in JupyterLab: each ``mocapflow.show`` output shows its still image
(the output's ``image/png``, src/mocapflow/display/still.py), since the new kernel holds no widget to draw
its live view; running the cell again draws the live view. The JupyterLab and the page are those of
tests/test_widget.py (its ``lab`` and ``lab_page`` fixtures: a temporary root, config and settings, Debian's
chromium).
"""

from __future__ import annotations

import pytest
from test_widget import lab, lab_page  # noqa: F401 (fixtures)

nbformat = pytest.importorskip("nbformat")
nbclient = pytest.importorskip("nbclient")

CELLS = ["import mocapflow\nfrom mocapflow import io, samples",
         "mocapflow.show(io.read(samples.path('bvh/cmu_12_01_walk.bvh')).motion)"]
OUTPUT = ".jp-Notebook .jp-Cell:nth-child(2) .jp-OutputArea-output"


@pytest.mark.timeout(240)
def test_a_reopened_notebook_shows_the_still_then_the_live_view(lab, lab_page, tmp_path):  # noqa: F811
    _, root = lab
    nb = nbformat.v4.new_notebook(cells=[nbformat.v4.new_code_cell(c) for c in CELLS])
    nb.metadata["kernelspec"] = {"name": "python3", "display_name": "Python 3", "language": "python"}
    nbclient.NotebookClient(nb, timeout=300, startup_timeout=180, kernel_name="python3",
                            resources={"metadata": {"path": str(tmp_path)}}).execute()
    nbformat.write(nb, root / "saved.ipynb")                   # as nbclient saves it: outputs and widget state
    page = lab_page("saved.ipynb")
    page.wait_for_selector(f"{OUTPUT}[data-mime-type='image/png'] img")
    page.wait_for_function("(sel) => document.querySelector(sel)?.complete", arg=f"{OUTPUT} img")
    size = page.evaluate("(sel) => [document.querySelector(sel).naturalWidth, document.querySelector(sel).naturalHeight]",
                         f"{OUTPUT} img")
    assert size == [720, 240]                                  # the still drawn by display.still
    assert page.query_selector(".mocapflow-widget") is None
    page.run_cell(0)
    page.run_cell(1)
    page.wait_for_selector(".mocapflow-widget [data-testid=player-canvas]")
    assert page.query_selector(f"{OUTPUT}[data-mime-type='image/png']") is None
    assert not page.errors, page.errors

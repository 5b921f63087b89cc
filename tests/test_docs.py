"""`make docs`: the Sphinx site builds from docs/, the docstrings and the notebooks, warnings as errors."""

from __future__ import annotations

import importlib.util
import os
import subprocess
import sys
from pathlib import Path

import pytest

pytest.importorskip("sphinx")
pytest.importorskip("numpydoc")
pytest.importorskip("myst_nb")

REPO = Path(__file__).resolve().parents[1]
BUILD = REPO / "docs" / "api" / "build.py"


def _build(out: Path) -> subprocess.CompletedProcess:
    # the notebooks are rendered as stored (tests/test_notebooks.py executes them); `make docs` runs them too
    env = dict(os.environ, MOCAPFLOW_DOCS_EXECUTE="0")
    return subprocess.run([sys.executable, str(BUILD), str(out)], env=env, capture_output=True, text=True,
                          timeout=900)


def test_docs_build_without_warnings(tmp_path):
    done = _build(tmp_path)
    assert done.returncode == 0, done.stdout[-4000:] + done.stderr[-4000:]
    html = tmp_path / "html"
    index = (html / "index.html").read_text(encoding="utf-8")
    for page in ("architecture", "plugins", "security", "web-api", "gait", "notebooks/01_read_look_filter",
                 "notebooks/03_graph_from_python", "api/data", "api/display", "api/gait"):
        assert f'href="{page}.html"' in index, page
    data = (html / "api" / "data.html").read_text(encoding="utf-8")
    assert 'id="mocapflow.data.motion.Motion.to_dataframe"' in data
    assert 'id="mocapflow.data.markers.Markers.to_xarray"' in data
    assert "Parameters" in data                                         # numpydoc sections rendered
    gait = (html / "api" / "gait.html").read_text(encoding="utf-8")  # the plug-in's reference, autodoc
    for name in ("register", "session.analyse", "report.write_report", "reference.Reference", "reference.gait_scores",
                 "model.GaitSession", "session_nodes.run_trials", "detect.detect_from_markers"):
        assert f'id="mocapflow_gait.{name}"' in gait, name
    assert 'href="../gait.html"' in gait and "Gait Profile Score" in (html / "gait.html").read_text(encoding="utf-8")
    notebook = (html / "notebooks" / "02_compression_denoising.html").read_text(encoding="utf-8")
    assert "ten cells" in notebook and "drop_levels" in notebook and "highlight-python" in notebook


def test_a_warning_fails_the_build(tmp_path):
    spec = importlib.util.spec_from_file_location("mocapflow_docs_build", BUILD)
    module = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(module)
    sphinx_command = module.sphinx_command
    src = tmp_path / "src"
    src.mkdir()
    (src / "index.md").write_text("# Broken\n\n```{toctree}\nno-such-page\n```\n", encoding="utf-8")
    done = subprocess.run(sphinx_command(src, tmp_path / "out"), capture_output=True, text=True, timeout=300)
    assert done.returncode != 0
    assert "no-such-page" in done.stderr and "nonexisting document" in done.stderr

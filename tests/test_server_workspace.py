"""The workbench workspace: the default folder, the example graphs, and never overwriting user files."""

from __future__ import annotations

from pathlib import Path

from mocapflow.experiments.graphs import EXAMPLES
from mocapflow.flow import dumps, load
from mocapflow.server.workspace import default_root, populate, prepare


def test_default_root_follows_the_environment(monkeypatch, tmp_path):
    monkeypatch.setenv("MOCAPFLOW_WORKSPACE", str(tmp_path / "mine"))
    assert default_root() == tmp_path / "mine"
    monkeypatch.delenv("MOCAPFLOW_WORKSPACE")
    monkeypatch.setenv("HOME", str(tmp_path))
    assert default_root() == tmp_path / ".local" / "share" / "mocapflow" / "workspace"


def test_a_new_workspace_gets_the_examples(monkeypatch, tmp_path):
    monkeypatch.setenv("MOCAPFLOW_WORKSPACE", str(tmp_path / "new"))
    root = prepare(None)
    assert root == (tmp_path / "new").resolve()
    for name, graph in EXAMPLES().items():
        assert (root / "graphs" / name).read_text() == dumps(graph)
        load(root / "graphs" / name)  # valid
    assert "sample:" in (root / "data" / "README.md").read_text()


def test_user_files_are_never_overwritten(tmp_path):
    root = tmp_path / "ws"
    (root / "graphs").mkdir(parents=True)
    mine = root / "graphs" / "table1_denoising.json"
    mine.write_text("my own file")
    assert prepare(root) == root.resolve()
    assert mine.read_text() == "my own file" and not (root / "data").exists()  # not empty: left alone
    written = populate(root)
    assert mine not in written and mine.read_text() == "my own file"
    assert (root / "graphs" / "table2_compression.json") in written and populate(root) == []


def test_an_empty_folder_is_filled(tmp_path):
    root = tmp_path / "empty"
    root.mkdir()
    prepare(Path(root))
    assert sorted(p.name for p in root.iterdir()) == ["data", "graphs"]

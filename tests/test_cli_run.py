"""``mocapflow run``: the CLI runs saved graphs like the Python API, and refuses bad ones with exit 2."""

from __future__ import annotations

import contextlib
import json
import os
import signal
import subprocess
import sys
import time
from pathlib import Path

import pytest

import flow_nodes as fn
from mocapflow.flow import Graph, run, save

NODES = str(Path(fn.__file__).resolve())


def mocapflow(*args: str, cwd: Path) -> subprocess.CompletedProcess:
    env = dict(os.environ, PYTHONPATH=os.pathsep.join(p for p in sys.path if p))
    return subprocess.run([sys.executable, "-m", "mocapflow.cli", "run", *args, "--import", NODES],
                          capture_output=True, text=True, cwd=cwd, env=env, timeout=120)


def pipeline() -> Graph:
    g = Graph("cli")
    g.add(fn.count, "src", {"n": 4})
    g.add(fn.ramp, "r", {"length": 3})
    g.add(fn.scale, "s", {"factor": 2.5})
    g.add(fn.stats, "st")
    g.add(fn.Total, "tot")
    g.connect("src", "r.k")
    g.connect("r", "s.x")
    g.connect("s", "st.x")
    g.connect("st.mean", "tot.x")
    return g


def test_saved_graph_runs_the_same_in_the_cli(tmp_path):
    g = pipeline()
    expected = run(g, "inline", cache=False)
    path = tmp_path / "g.json"
    save(g, path)
    before = path.read_bytes()
    proc = mocapflow(str(path), "--output", str(tmp_path / "out.json"), "--executor", "threads", cwd=tmp_path)
    assert proc.returncode == 0, proc.stderr
    assert "finished: 4 items" in proc.stdout
    results = json.loads((tmp_path / "out.json").read_text())
    assert results["status"] == "finished" and results["items"] == 4
    assert results["outputs"] == {"st.peak": expected["st.peak"], "tot.result": expected["tot.result"]}
    assert path.read_bytes() == before


def test_group_saved_and_reloaded_runs_like_the_flat_graph(tmp_path):
    flat = run(pipeline(), "inline", cache=False)
    g = pipeline()
    g.group(["r", "s"], "prep")
    save(g, tmp_path / "grouped.json")
    proc = mocapflow("grouped.json", "--output", "out.json", "--executor", "processes", "--workers", "2",
                     cwd=tmp_path)
    assert proc.returncode == 0, proc.stderr
    assert json.loads((tmp_path / "out.json").read_text())["outputs"]["tot.result"] == flat["tot.result"]


def test_set_changes_a_setting_for_the_run_only(tmp_path):
    save(pipeline(), tmp_path / "g.json")
    before = (tmp_path / "g.json").read_bytes()
    proc = mocapflow("g.json", "--set", "s.factor=1", "--set", "src.n=2", "--output", "o.json", cwd=tmp_path)
    assert proc.returncode == 0, proc.stderr
    assert json.loads((tmp_path / "o.json").read_text())["outputs"]["tot.result"] == [1.0, 2.0]
    assert (tmp_path / "g.json").read_bytes() == before
    bad = mocapflow("g.json", "--set", "s.factor=big", "--set", "s.nope=1", "--set", "ghost.x=1", cwd=tmp_path)
    assert bad.returncode == 2
    assert "node 's' pin 'factor'" in bad.stderr and "node 's' pin 'nope'" in bad.stderr
    assert "no node 'ghost'" in bad.stderr


def test_a_failing_node_exits_1_and_names_node_and_item(tmp_path):
    g = Graph()
    g.add(fn.count, "src", {"n": 3})
    g.add(fn.fail_on, "f", {"bad": 1})
    g.connect("src", "f.k")
    save(g, tmp_path / "g.json")
    proc = mocapflow("g.json", "--output", "o.json", "--executor", "inline", cwd=tmp_path)
    assert proc.returncode == 1
    assert "failed: f item 1: ValueError: bad item 1" in proc.stdout
    out = json.loads((tmp_path / "o.json").read_text())
    assert out["outputs"]["f.out"][0] == 0 and out["outputs"]["f.out"][1]["failed"].startswith("ValueError")


def _bad_documents() -> dict[str, tuple[str, list[str]]]:
    good = json.loads(_text(pipeline()))
    wrong_pin = json.loads(json.dumps(good))
    wrong_pin["edges"][0]["to"]["pin"] = "kk"
    cycle = json.loads(json.dumps(good))
    cycle["nodes"]["a"] = {"type": "test.add", "settings": {}}
    cycle["edges"] += [{"from": {"node": "s", "pin": "out"}, "to": {"node": "a", "pin": "a"}},
                       {"from": {"node": "a", "pin": "out"}, "to": {"node": "a", "pin": "b"}}]
    mismatch = json.loads(json.dumps(good))
    mismatch["edges"].append({"from": {"node": "st", "pin": "peak"}, "to": {"node": "s", "pin": "x"}})
    mismatch["edges"] = [e for e in mismatch["edges"] if e["from"]["node"] != "r"]
    settings = json.loads(json.dumps(good))
    settings["nodes"]["s"]["settings"]["factor"] = "two"
    settings["nodes"]["r"]["settings"]["length"] = 5000
    return {
        "malformed": ('{"format": "mocapflow-graph",', ["malformed JSON"]),
        "future": (json.dumps(good | {"version": 7}), ["format version 7"]),
        "wrong_pin": (json.dumps(wrong_pin), ["node 'r' pin 'kk': no such input pin",
                                              "node 'r' pin 'k': required input is not connected"]),
        "cycle": (json.dumps(cycle), ["cycle through nodes ['a']"]),
        "mismatch": (json.dumps(mismatch), ["node 's' pin 'x': type mismatch: st.peak gives builtins.float"]),
        "settings": (json.dumps(settings), ["node 's' pin 'factor'", "expected float",
                                            "node 'r' pin 'length'", "above the maximum 1000"]),
    }


def _text(g: Graph) -> str:
    from mocapflow.flow import dumps
    return dumps(g)


@pytest.mark.parametrize("case", sorted(_bad_documents()))
def test_bad_graph_files_exit_2_and_stay_untouched(tmp_path, case):
    text, expected = _bad_documents()[case]
    path = tmp_path / "bad.json"
    path.write_text(text)
    stat = path.stat()
    proc = mocapflow(str(path), cwd=tmp_path)
    assert proc.returncode == 2, proc.stdout + proc.stderr
    for fragment in expected:
        assert fragment in proc.stderr
    assert path.read_text() == text and path.stat().st_mtime_ns == stat.st_mtime_ns
    assert sorted(p.name for p in tmp_path.iterdir()) == ["bad.json"]


def test_bad_arguments_exit_2(tmp_path):
    save(pipeline(), tmp_path / "g.json")
    assert mocapflow("g.json", "--scheduler", "tcp://x:1", cwd=tmp_path).returncode == 2
    assert mocapflow("missing.json", cwd=tmp_path).returncode == 2


def test_progress_counts_against_the_announced_total():
    from mocapflow.cli.run import Progress

    g = Graph()
    g.add(fn.count, "src", {"n": 6})
    g.add(fn.ramp, "r")
    g.add(fn.Total, "tot")
    g.add(fn.stats, "st")
    g.connect("src", "r.k")
    g.connect("r", "st.x")
    g.connect("st.mean", "tot.x")
    plain = Progress.of(g, False)
    seen = []
    run(g, "inline", cache=False, on_event=lambda e: (plain(e), seen.append(plain.total)))
    assert seen[1] is None and plain.total == 25  # a generator says how many only once it has ended
    assert plain.line().startswith("25/25 jobs: 25 jobs done")
    swept = Graph()
    swept.add("mocapflow.sweep", "s", {"values": "seed=0:6"})
    swept.add("mocapflow.sink.collect", "c")
    swept.connect("s", "c.value")
    counted = Progress.of(swept, False)
    run(swept, "inline", cache=False, on_event=counted)
    assert counted.total == 13 and counted.line().startswith("13/13 jobs: 13 jobs done")


@pytest.mark.parametrize("executor", ["inline", "threads", "processes"])
def test_a_dataset_with_a_bad_file_exits_1_but_writes_the_rows_and_lists_the_failure(tmp_path, executor):
    from mocapflow.data.table import Table
    from test_flow_batch import GOOD, _cut, batch_graph, expected_rows, mutated_folder, rows_by_source

    folder = mutated_folder(tmp_path)
    _, message = _cut(folder, "c_cut.c3d")  # read with a warning: items a, b, c_cut, x (bad), z
    save(batch_graph(folder, tmp_path / "rows.csv"), tmp_path / "g.json")
    proc = mocapflow("g.json", "--executor", executor, "--workers", "2", "--output", "o.json", cwd=tmp_path)
    assert proc.returncode == 1, proc.stderr
    lines = proc.stdout.splitlines()
    end = lines.index(next(line for line in lines if line.startswith("failed: 5 items")))
    bad = f"  ds item 3 ({folder / 'x.c3d'}): FormatError: {folder / 'x.c3d'}, byte 0:"
    assert lines[end - 2] == "1 failed:" and lines[end - 1].startswith(bad)  # the failed item, then the counts
    assert lines[end] == ("failed: 5 items (4 done, 1 failed, 0 skipped, 0 cancelled); 21 jobs done, 0 cached, "
                          "1 failed, 4 skipped, 0 cancelled; 1 warning")
    assert "  tab collected 4 of 5 items" in lines
    # the warning is printed once, on its node and item, and not again by Python
    assert (proc.stdout + proc.stderr).count(message) == 1
    assert f"warning: mk item 2: {message}" in lines
    rows = rows_by_source(Table.read(tmp_path / "rows.csv"))
    assert set(rows) == {str(folder / name) for name in [*GOOD, "c_cut.c3d"]}
    assert {k: rows[k] for k in expected_rows(folder)} == expected_rows(folder)
    out = json.loads((tmp_path / "o.json").read_text())
    assert out["item_counts"] == {"done": 4, "failed": 1, "skipped": 0, "cancelled": 0} and out["items"] == 5
    assert out["collected"] == {"tab": 4} and out["warnings"] == 1
    assert [(f["node"], f["item"], f["source"]) for f in out["failures"]] == [("ds", 3, str(folder / "x.c3d"))]


@pytest.mark.parametrize("executor", ["processes", "dask"])
def test_ctrl_c_cancels_and_the_table_keeps_the_finished_trials(tmp_path, executor):
    """A Ctrl-C reaches the whole process group (the workers too): the run is cancelled, not failed, and
    the table written holds the trials done before it."""
    from mocapflow.data.table import Table
    from test_flow_batch import __file__ as batch_nodes, batch_graph, expected_rows, mutated_folder, rows_by_source

    folder, flag = mutated_folder(tmp_path, bad=False), tmp_path / "holding"
    g = batch_graph(folder, tmp_path / "rows.csv", gate=True)  # the third trial waits for the cancel
    g.set("gate", flag=str(flag))
    save(g, tmp_path / "g.json")
    env = dict(os.environ, PYTHONPATH=os.pathsep.join(p for p in sys.path if p))
    proc = subprocess.Popen([sys.executable, "-m", "mocapflow.cli", "run", "g.json", "--executor", executor,
                             "--workers", "1", "--import", batch_nodes], cwd=tmp_path, env=env, text=True,
                            stdout=subprocess.PIPE, stderr=subprocess.PIPE, start_new_session=True)
    try:
        deadline = time.monotonic() + 120
        while not flag.exists() and proc.poll() is None and time.monotonic() < deadline:
            time.sleep(0.02)
        assert flag.exists(), proc.communicate()
        os.killpg(proc.pid, signal.SIGINT)
        out, err = proc.communicate(timeout=120)
    finally:  # a failed wait leaves no run behind (its workers are in its process group)
        with contextlib.suppress(ProcessLookupError):
            os.killpg(proc.pid, signal.SIGKILL)
    assert proc.returncode == 1, err
    assert "cancelled: 3 items (2 done, 0 failed, 0 skipped, 1 cancelled)" in out, out + err
    assert "  tab collected 2 of 3 items" in out.splitlines()
    expected = expected_rows(folder)
    assert rows_by_source(Table.read(tmp_path / "rows.csv")) == {
        str(folder / name): expected[str(folder / name)] for name in ("a_coda.c3d", "b_gait.c3d")}

"""A run's ``output``: the results tables' rows as a partitioned Parquet dataset, written where they are computed.

Read back, the dataset holds the very rows the in-memory table holds, in item order, on every executor; on
Dask each task's worker writes its own part (the rows do not come back to the driver); the CLI's
``--output results.parquet`` writes the same. The parts are whole files (written atomically) named by
the items they cover."""

from __future__ import annotations

import pickle
import subprocess
import sys
from pathlib import Path

import pytest

from mocapflow.data.recording import Recording
from mocapflow.data.table import Table
from mocapflow.errors import ParameterError
from mocapflow.flow import Graph, JobContext, node, run, save
from mocapflow.io import partitioned

ROWS = 50


@node("test.parquet.rows")
def many_rows(recording: Recording, ctx: JobContext, rows: int = ROWS) -> Table:
    """``rows`` rows naming the item and its file (a result heavier than its outcome's bookkeeping)."""
    name = recording.metadata.get("name", "")
    return Table({"item": ctx.item, "k": k, "name": name, "value": ctx.item * 1000 + k / 7} for k in range(rows))


@pytest.fixture
def folder(tmp_path):
    """24 BVH files (the bundled clips, linked under new names)."""
    from mocapflow import samples

    clips = sorted(Path(samples.path("bvh/cmu_12_01_walk.bvh")).parent.glob("*.bvh"))
    data = tmp_path / "data"
    data.mkdir()
    for i in range(24):
        (data / f"{i:03d}_{clips[i % len(clips)].name}").symlink_to(clips[i % len(clips)])
    return data


def rows_graph(folder: Path, table: str = "") -> Graph:
    g = Graph("rows")
    g.add("mocapflow.io.folder", "ds", {"pattern": str(folder)})
    g.add(many_rows, "r")
    g.add("mocapflow.sink.table", "t", {"path": table})
    g.connect("ds", "r.recording")
    g.connect("r", "t.rows")
    return g


def _rows(table: Table) -> list[dict]:
    return [dict(r) for r in table]


@pytest.mark.parametrize("executor", ["inline", "threads"])
def test_the_dataset_read_back_holds_the_in_memory_rows(folder, tmp_path, executor):
    memory = run(rows_graph(folder), executor, cache=False, workers=2)
    written = tmp_path / "out.parquet"
    result = run(rows_graph(folder, str(tmp_path / "not-written.csv")), executor, cache=False, workers=2,
                 output=written, keep_items=False)
    assert result.ok and result.collected == {"t": 24}
    back = partitioned.read(written)
    assert len(back) == 24 * ROWS and _rows(back) == _rows(memory["t.result"])
    assert Path(back.rows[0]["source"]).name.startswith("000_") and back.rows[-1]["item"] == 23
    listed = result["t.result"]  # the sink's result: its parts, not its rows
    assert sum(listed.column("rows")) == 24 * ROWS
    assert [Path(f).name for f in listed.column("file")] == ["part-00000000-00000023.parquet"]
    assert not (tmp_path / "not-written.csv").exists()  # the sink's own file is the dataset now
    assert sorted(p.name for p in (written / "t").iterdir()) == ["part-00000000-00000023.parquet"]  # no temp file


def test_dask_workers_write_the_parts_and_the_rows_stay_off_the_driver(folder, tmp_path):
    distributed = pytest.importorskip("distributed")
    from mocapflow.flow import DaskExecutor

    memory = run(rows_graph(folder), "inline", cache=False)
    with distributed.LocalCluster(n_workers=2, threads_per_worker=1, processes=True, dashboard_address=":0") as local, \
            distributed.Client(local) as client:
        kept, written = DaskExecutor(client), DaskExecutor(client)
        through = run(rows_graph(folder), kept, cache=False, keep_items=False)
        result = run(rows_graph(folder), written, cache=False, keep_items=False, output=tmp_path / "out.parquet")
    assert result.ok and result.collected == {"t": 24} and result.item_counts["done"] == 24
    assert _rows(through["t.result"]) == _rows(memory["t.result"])
    back = partitioned.read(tmp_path / "out.parquet", "t")
    assert _rows(back) == _rows(memory["t.result"])
    parts = partitioned.parts(tmp_path / "out.parquet")
    assert len(parts) > 1  # one per task: several tasks of items
    firsts = [int(p.name.split("-")[1]) for p in parts]
    assert firsts == sorted(firsts) and firsts[0] == 0
    # the rows came back without output (the driver received more than they pickle to alone, in one message);
    # with it only the outcomes' bookkeeping does
    rows_bytes = len(pickle.dumps(memory["t.result"].rows))
    assert kept.traffic["received"] > rows_bytes / 2
    assert written.traffic["received"] * 3 < kept.traffic["received"], (written.traffic, kept.traffic)


def test_an_output_needs_a_results_table_fed_per_item(folder, tmp_path):
    g = Graph("collect")
    g.add("mocapflow.io.folder", "ds", {"pattern": str(folder)})
    g.add(many_rows, "r")
    g.add("mocapflow.sink.collect", "c")
    g.connect("ds", "r.recording")
    g.connect("r", "c.value")
    with pytest.raises(ParameterError, match="no results sink"):
        run(g, "inline", cache=False, output=tmp_path / "out.parquet")
    assert not (tmp_path / "out.parquet").exists()


def test_a_failing_item_is_missing_from_its_part_and_counted_failed(folder, tmp_path):
    (folder / "zz_broken.bvh").write_text("not a BVH file\n")  # fails on the source: no rows, the rest go on
    result = run(rows_graph(folder), "threads", cache=False, workers=2, output=tmp_path / "out.parquet")
    assert result.status == "failed" and result.item_counts["failed"] == 1 and result.collected == {"t": 24}
    assert len(partitioned.read(tmp_path / "out.parquet")) == 24 * ROWS


def test_the_cli_writes_a_parquet_dataset(folder, tmp_path):
    save(rows_graph(folder, "rows.csv"), tmp_path / "g.json")
    proc = subprocess.run([sys.executable, "-m", "mocapflow", "run", "g.json", "--executor", "inline",
                           "--import", __file__, "--sinks-only", "--output", "rows.parquet"], cwd=tmp_path,
                          capture_output=True, text=True, timeout=300)
    assert proc.returncode == 0, proc.stderr
    assert "rows written to rows.parquet" in proc.stdout
    back = partitioned.read(tmp_path / "rows.parquet")
    assert len(back) == 24 * ROWS and back.rows[-1]["k"] == ROWS - 1
    assert not (tmp_path / "rows.csv").exists()
    (tmp_path / "file.parquet").write_text("x")
    proc = subprocess.run([sys.executable, "-m", "mocapflow", "run", "g.json", "--import", __file__, "--output",
                           "file.parquet"], cwd=tmp_path, capture_output=True, text=True, timeout=300)
    assert proc.returncode == 2 and "a file is there" in proc.stderr and len(proc.stderr.strip().splitlines()) == 1


def test_a_run_does_not_start_on_an_earlier_runs_parts(folder, tmp_path):
    out = tmp_path / "out.parquet"
    run(rows_graph(folder), "inline", cache=False, output=out)
    before = {p.name: p.stat().st_mtime_ns for p in (out / "t").iterdir()}
    with pytest.raises(ParameterError, match=r"already holds 1 part of sink 't' \(an earlier run's\): remove it"):
        run(rows_graph(folder), "inline", cache=False, output=out)
    assert {p.name: p.stat().st_mtime_ns for p in (out / "t").iterdir()} == before  # untouched
    assert len(partitioned.read(out)) == 24 * ROWS


def test_a_part_of_no_outcome_taken_is_removed_at_the_end(tmp_path):
    """A worker that died after writing its task's part: the task ran again split, its two parts came back
    with their outcomes, and the first one's part (items 0-39, rows twice over) must not stay."""
    from mocapflow.flow.parts import DriverParts
    from mocapflow.nodes.sinks import ResultsTable

    def rows(first, last):
        return Table({"item": i} for i in range(first, last + 1))

    for first, last in [(0, 39), (0, 19), (20, 39)]:
        partitioned.write_part(rows(first, last), tmp_path, "t", first, last)
    sink = DriverParts(ResultsTable, {"path": ""}, str(tmp_path), "t")
    sink.accept(partitioned.part_name(0, 19))
    sink.accept(partitioned.part_name(20, 39))
    listed = sink.result()
    assert [Path(f).name for f in listed.column("file")] == [partitioned.part_name(0, 19), partitioned.part_name(20, 39)]
    assert [r["item"] for r in partitioned.read(tmp_path, "t")] == list(range(40))  # each item once

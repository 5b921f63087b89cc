"""A batch loses nothing: a dataset run goes on past a file that is not a C3D, every row says which trial
it came from, the item counts add up, a cancel keeps the finished rows, and the warnings a reader raises
reach the run's events (issue 29, items 7-9), on every executor."""

from __future__ import annotations

import shutil
import threading
import time
import warnings
from pathlib import Path
from typing import Iterator

import pytest

import flow_nodes as fn
from mocapflow import io
from mocapflow.data.markers import Markers
from mocapflow.data.table import Table
from mocapflow.io import FormatWarning
from mocapflow.flow import DaskExecutor, Graph, JobContext, node, run, start

C3D = Path("/work/shared/data/c3d")
GOOD = {"a_coda.c3d": "coda_ADemo1_pc_integer.c3d", "b_gait.c3d": "motion_analysis_Gait.c3d",
        "z_pig.c3d": "vicon_PiG_Motion3_FF.c3d"}
"""Three real gait trials, named so that the bad file ``x.c3d`` is the third of four items."""

EXECUTORS = ["inline", "threads", "processes"]


def mutated_folder(root: Path, bad: bool = True) -> Path:
    """``root/data``: the three trials of :data:`GOOD` and (``bad``) a text file renamed ``x.c3d``."""
    folder = root / "data"
    folder.mkdir()
    for name, original in GOOD.items():
        shutil.copy(C3D / original, folder / name)
    if bad:
        shutil.copy(C3D.parent / "MANIFEST.md", folder / "x.c3d")
    return folder


def batch_graph(folder: Path, table: Path | str = "", gate: bool = False) -> Graph:
    """Dataset folder -> markers -> gait events (plug-in) -> gait parameters -> results table; ``gate``
    puts :func:`gate` after the markers."""
    g = Graph("batch")
    g.add("mocapflow.io.folder", "ds", {"pattern": str(folder / "*.c3d")})
    g.add("mocapflow.select.markers", "mk")
    g.add("gait.detect_events_markers", "ev")
    g.add("gait.parameters", "gp")
    g.add("mocapflow.sink.table", "tab", {"path": str(table)})
    g.connect("ds", "mk.recording")
    if gate:
        g.add(held_from, "gate", {"item": 2})
        g.connect("mk", "gate.markers")
    g.connect("gate" if gate else "mk", "ev.markers")
    g.connect("ev", "gp.events")
    g.connect("gp", "tab.rows")
    return g


@node("test.batch.held_from")
def held_from(markers: Markers, ctx: JobContext, item: int = 2, flag: str = "") -> Markers:
    """The markers, at once for the items before ``item``; the others wait for the run's cancel (having
    created the file ``flag``, if given)."""
    if ctx.item >= item and flag:
        Path(flag).touch()
    while ctx.item >= item and not ctx.cancelled:
        time.sleep(0.01)
    return markers


def expected_rows(folder: Path) -> dict[str, list[dict]]:
    """The gait parameters of each good trial, computed here without the flow engine."""
    from mocapflow_gait.detect import detect_from_markers, gait_parameters

    return {str(folder / name): gait_parameters(detect_from_markers(io.read(folder / name).markers)).rows
            for name in GOOD}


def rows_by_source(table: Table) -> dict[str, list[dict]]:
    out: dict[str, list[dict]] = {}
    for row in table.rows:
        out.setdefault(row["source"], []).append({k: v for k, v in row.items() if k != "source"})
    return out


def assert_counts_add_up(result) -> None:
    finished = result.events.of("run-finished")[0].data
    final = [e.data for e in result.events.of("items") if e.data["final"]]
    assert sum(result.item_counts.values()) == result.items == finished["items"]["total"]
    assert finished["items"] == {"total": result.items, **result.item_counts}
    assert not final or final[-1]["total"] == result.items


@pytest.fixture(scope="module")
def cluster():
    distributed = pytest.importorskip("distributed")
    with distributed.LocalCluster(n_workers=2, threads_per_worker=1, processes=True,
                                  dashboard_address=":0") as local, distributed.Client(local) as client:
        yield client


def _executor(name: str, request):
    return DaskExecutor(request.getfixturevalue("cluster")) if name == "dask" else name


@pytest.mark.parametrize("executor", EXECUTORS + ["dask"])
def test_a_dataset_run_goes_past_a_file_that_is_not_c3d(tmp_path, executor, request):
    folder = mutated_folder(tmp_path)
    written = tmp_path / "rows.csv"
    result = run(batch_graph(folder, written), _executor(executor, request), cache=False, workers=2)
    assert result.status == "failed" and result.items == 4
    assert result.item_counts == {"done": 3, "failed": 1, "skipped": 0, "cancelled": 0}
    assert_counts_add_up(result)
    (failure,) = result.failures
    assert (failure.node, failure.item, failure.source) == ("ds", 2, str(folder / "x.c3d"))
    assert "FormatError" in failure.error and "not C3D" in failure.error
    (event,) = result.events.of("failed")
    assert (event.node, event.item, event.data["source"]) == ("ds", 2, str(folder / "x.c3d"))
    # the trial after the bad one was read, and every row names its trial
    expected = expected_rows(folder)
    assert rows_by_source(result["tab.result"]) == expected
    assert result["tab.result"].columns[0] == "source"
    assert rows_by_source(Table.read(written)) == expected
    assert result.collected == {"tab": 3}


@pytest.mark.parametrize("executor", EXECUTORS + ["dask"])
def test_a_cancel_keeps_the_rows_that_were_finished(tmp_path, executor, request):
    folder = mutated_folder(tmp_path, bad=False)
    written = tmp_path / "rows.csv"
    collected, held = set(), threading.Event()

    def watch(event):
        if event.kind == "finished" and event.node == "tab" and event.item is not None:
            collected.add(event.item)
        if collected == {0, 1} and event.item == 2 and event.kind in ("queued", "started"):
            held.set()

    handle = start(batch_graph(folder, written, gate=True), _executor(executor, request), cache=False,
                   workers=2, window=1, on_event=watch)
    assert held.wait(60), "items 0 and 1 never reached the table"
    handle.cancel()
    result = handle.wait(60)
    assert result is not None and result.status == "cancelled"
    expected = expected_rows(folder)
    first_two = {str(folder / name): expected[str(folder / name)] for name in ("a_coda.c3d", "b_gait.c3d")}
    assert rows_by_source(result["tab.result"]) == first_two
    assert rows_by_source(Table.read(written)) == first_two  # the sink wrote what it had
    assert result.collected == {"tab": 2}
    assert result.item_counts["done"] == 2 and result.item_counts["cancelled"] == result.items - 2
    assert_counts_add_up(result)


def _cut(tmp_path: Path, name: str = "cut.c3d") -> tuple[Path, str]:
    """A real C3D cut to half its bytes, and the warning :func:`mocapflow.io.read` gives for it."""
    original = (C3D / "motion_analysis_Gait.c3d").read_bytes()
    path = tmp_path / name
    path.write_bytes(original[: len(original) // 2])
    with warnings.catch_warnings(record=True) as caught:
        warnings.simplefilter("always")
        io.read(path)
    (warning,) = [w for w in caught if issubclass(w.category, FormatWarning)]
    return path, str(warning.message)


@pytest.mark.parametrize("executor", EXECUTORS + ["dask"])
def test_a_truncated_c3d_warns_on_the_read_node(tmp_path, executor, request):
    path, message = _cut(tmp_path)
    g = Graph()
    g.add("mocapflow.io.read", "read", {"path": str(path)})
    g.add("mocapflow.select.markers", "mk")
    g.connect("read", "mk.recording")
    with warnings.catch_warnings():
        warnings.simplefilter("error")  # captured as an event, never shown
        result = run(g, _executor(executor, request), cache=False, workers=2)
    assert result.ok
    logs = [(e.node, e.item, e.data) for e in result.events.of("log")]
    assert logs == [("read", None, {"level": "warning", "message": message, "category": "FormatWarning"})]


@pytest.mark.parametrize("executor", EXECUTORS + ["dask"])
def test_a_truncated_trial_of_a_dataset_warns_on_its_item(tmp_path, executor, request):
    folder = mutated_folder(tmp_path, bad=False)
    path, message = _cut(folder, "c_cut.c3d")  # item 2 of 4, its samples read by the markers node
    result = run(batch_graph(folder), _executor(executor, request), cache=False, workers=2)
    warned = [(e.node, e.item, e.data["category"], e.data["message"]) for e in result.events.of("log")
              if e.data["level"] == "warning"]
    assert ("mk", 2, "FormatWarning", message) in warned
    assert {item for _, item, _, text in warned if str(path) in text} == {2}
    assert_counts_add_up(result)


@node("test.batch.warns")
def warns(k: int, seconds: float = 0.01) -> int:
    """Warn with the item's value in the message, halfway through a short sleep."""
    time.sleep(seconds)
    warnings.warn(f"item {k}", UserWarning, stacklevel=1)
    time.sleep(seconds)
    return k


def test_each_thread_s_warnings_go_to_its_own_job():
    g = Graph()
    g.add(fn.count, "src", {"n": 40})
    g.add(warns, "w")
    g.connect("src", "w.k")
    result = run(g, "threads", cache=False, workers=4)
    logs = sorted((e.item, e.data["message"], e.data["category"]) for e in result.events.of("log"))
    assert logs == [(k, f"item {k}", "UserWarning") for k in range(40)]


@node("test.batch.noisy_source", category="sources")
def noisy_source(n: int = 3) -> Iterator[int]:
    """0, 1, ... n-1, warning when opened and when reading item 1 (as a dataset reads a header)."""
    warnings.warn("opened", UserWarning, stacklevel=1)
    return _noisy(n)


def _noisy(n: int) -> Iterator[int]:
    for k in range(n):
        if k == 1:
            warnings.warn("reading item 1", FormatWarning, stacklevel=1)
        yield k


def test_a_source_s_warnings_are_on_the_source_node():
    g = Graph()
    g.add(noisy_source, "src")
    g.add(fn.fail_on, "f", {"bad": 99})
    g.connect("src", "f.k")
    result = run(g, "threads", cache=False)
    assert [(e.node, e.item, e.data["message"], e.data["category"]) for e in result.events.of("log")] == [
        ("src", None, "opened", "UserWarning"), ("src", 1, "reading item 1", "FormatWarning")]


def test_a_capture_wins_over_an_error_filter_set_since_the_last_one():
    """The capture's filter goes first again at every capture: an ``error`` filter put in front of it since
    (a test's ``simplefilter("error")`` after an earlier run installed it) does not turn a job's warning into
    its failure."""
    from mocapflow.flow.context import warnings_as_events

    got = []
    with warnings.catch_warnings():
        with warnings_as_events(lambda *a: got.append(a), "first", None):
            warnings.warn("installs the capture", FormatWarning)
        warnings.simplefilter("error")
        with warnings_as_events(lambda *a: got.append(a), "read", None):
            warnings.warn("a truncated file", FormatWarning)
    assert [(a[1], a[3]["message"]) for a in got] == [("first", "installs the capture"), ("read", "a truncated file")]

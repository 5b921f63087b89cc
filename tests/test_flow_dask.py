"""The Dask executor maps a graph over a folder of files on a LocalCluster, like the thread executor."""

from __future__ import annotations

import json
import os
import subprocess
import sys
import time
from pathlib import Path

import numpy as np
import pytest

import flow_nodes as fn
from mocapflow import samples
from mocapflow.flow import DaskExecutor, Graph, run, save

distributed = pytest.importorskip("distributed")


@pytest.fixture(scope="module")
def cluster():
    with distributed.LocalCluster(n_workers=2, threads_per_worker=1, processes=True,
                                  dashboard_address=":0") as local, distributed.Client(local) as client:
        yield local, client


@pytest.fixture
def folder(tmp_path):
    rng = np.random.default_rng(7)
    for i in range(6):
        np.save(tmp_path / f"trial{i:02d}.npy", rng.normal(i, 1.0, size=100))
    return tmp_path


def folder_graph(folder: Path) -> Graph:
    g = Graph()
    g.add(fn.Files, "files", {"folder": str(folder), "pattern": "*.npy"})
    g.add(fn.load_npy, "load")
    g.add(fn.scale, "s", {"factor": 2.0})
    g.add(fn.stats, "st")
    g.add(fn.fail_on, "f", {"bad": 3})
    g.add(fn.Total, "tot")
    g.connect("files", "load.path")
    g.connect("load", "s.x")
    g.connect("s", "st.x")
    g.connect("st.mean", "tot.x")
    g.add(fn.count, "idx", {"n": 6})
    g.connect("idx", "f.k")
    return g


def test_dask_collects_the_same_results_as_threads(cluster, folder):
    _, client = cluster
    g = folder_graph(folder)
    threads = run(g, "threads", cache=False)
    dask = run(g, DaskExecutor(client), cache=False)
    assert dask.items == threads.items == 6
    assert dask["tot.result"] == threads["tot.result"]
    assert dask["st.peak"] == threads["st.peak"]
    assert [str(f) for f in dask.failures] == [str(f) for f in threads.failures] == [
        f"node 'f' item 3 ({folder / 'trial03.npy'}): ValueError: bad item 3"]  # with the item's file
    assert "Traceback" in dask.failures[0].traceback
    expected = [2 * float(np.mean(np.load(p))) for p in sorted(folder.glob("*.npy"))]
    assert np.allclose(dask["tot.result"], expected)


def test_cli_runs_on_a_dask_scheduler(cluster, folder, tmp_path_factory):
    local, _ = cluster
    out = tmp_path_factory.mktemp("cli")
    save(folder_graph(folder), out / "g.json")
    env = dict(os.environ, PYTHONPATH=os.pathsep.join(p for p in sys.path if p))
    proc = subprocess.run([sys.executable, "-m", "mocapflow.cli", "run", "g.json", "--executor", "dask",
                           "--scheduler", local.scheduler_address, "--import", fn.__file__,
                           "--output", "o.json"], cwd=out, env=env, capture_output=True, text=True, timeout=120)
    assert proc.returncode == 1, proc.stderr          # item 3 of 'f' fails on purpose
    result = json.loads((out / "o.json").read_text())
    threads = run(folder_graph(folder), "threads", cache=False)
    assert result["outputs"]["tot.result"] == threads["tot.result"]


def test_dask_executor_starts_its_own_local_cluster():
    g = Graph()
    g.add(fn.count, "src", {"n": 3})
    g.add(fn.chatty, "talk")
    g.connect("src", "talk.k")
    result = run(g, "dask", workers=2, cache=False)
    assert result["talk.out"] == [0, 1, 2]
    assert sorted(e.data["message"] for e in result.events.of("log")) == [f"working on {k}" for k in range(3)]


def test_lazy_recordings_of_a_dataset_load_on_the_workers(cluster):
    # the readers travel with each lazy recording: a worker's empty format table is not asked (it was:
    # KeyError 'bvh' on every item)
    _, client = cluster
    g = Graph()
    g.add("mocapflow.io.folder", "ds", {"pattern": "sample:bvh/*.bvh", "lazy": True})
    g.add("mocapflow.select.motion", "m")
    g.add("mocapflow.kinematics.positions", "fk")
    g.add("mocapflow.sink.collect", "c")
    g.connect("ds", "m.recording")
    g.connect("m", "fk.motion")
    g.connect("fk", "c.value")
    inline = run(g, "inline", cache=False)
    dask = run(g, DaskExecutor(client), cache=False)
    assert dask.failures == inline.failures == []
    assert [(m.n_frames, m.up_axis) for m in dask["c.result"]] == [(524, "y"), (1247, "y")]
    for a, b in zip(dask["c.result"], inline["c.result"]):
        np.testing.assert_array_equal(a.positions, b.positions)


LAB_MODULE = '''
from mocapflow.data import Motion
from mocapflow.flow import node


@node("lab.frames", register=False)
def frames(motion: Motion, plus: float = 0.0) -> float:
    """The motion's frame count + plus (a module on no worker's path: the run's recipe imports it)."""
    return motion.n_frames + plus
'''


@pytest.fixture(scope="module")
def real_cluster(tmp_path_factory):
    """``dask scheduler`` and one ``dask worker`` started as their own processes on loopback, in a folder
    of their own (nothing of the tests' path on theirs)."""
    where = tmp_path_factory.mktemp("cluster")
    address_file = where / "scheduler.json"
    env = {k: v for k, v in os.environ.items() if k != "PYTHONPATH"}
    dask = [sys.executable, "-m", "distributed.cli.dask_scheduler"]
    scheduler = subprocess.Popen([*dask, "--host", "127.0.0.1", "--port", "0", "--no-dashboard",
                                  "--scheduler-file", str(address_file)], cwd=where, env=env,
                                 stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL)
    worker = None
    try:
        deadline = time.monotonic() + 120  # the scheduler writes its address once it listens (slow on a loaded machine)
        while not (address_file.exists() and address_file.stat().st_size):
            if scheduler.poll() is not None or time.monotonic() > deadline:
                pytest.fail(f"dask scheduler wrote no address (exit {scheduler.poll()})")
            time.sleep(0.1)
        address = json.loads(address_file.read_text())["address"]
        worker = subprocess.Popen([sys.executable, "-m", "distributed.cli.dask_worker", address, "--nthreads", "1",
                                   "--nworkers", "1", "--no-dashboard", "--host", "127.0.0.1"], cwd=where, env=env,
                                  stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL)
        with distributed.Client(address, timeout=60) as client:
            client.wait_for_workers(1, timeout=120)
        yield address
    finally:
        for proc in (worker, scheduler):
            if proc is not None:
                proc.terminate()
                proc.wait(30)


def test_the_cli_runs_a_plugin_node_and_an_imported_module_on_a_separate_cluster(real_cluster, tmp_path):
    lab = tmp_path / "lab"
    lab.mkdir()
    (lab / "lab_frames_nodes.py").write_text(LAB_MODULE)
    from mocapflow import open_registry
    from mocapflow.flow import Catalog

    registry = open_registry()
    Catalog(registry).load_module(str(lab / "lab_frames_nodes.py"))
    g = Graph("cluster", registry)
    g.add("mocapflow.io.folder", "ds", {"pattern": "sample:bvh/cmu_12_*.bvh", "lazy": True})
    g.add("mocapflow.select.motion", "m")
    g.add("lab.frames", "n", {"plus": 0.5})
    g.add("gait.detect_events", "ev")    # a plug-in node, on the worker too
    g.add("mocapflow.sink.collect", "c")
    g.add("mocapflow.sink.collect", "ce")
    g.connect("ds", "m.recording")
    g.connect("m", "n.motion")
    g.connect("n", "c.value")
    g.connect("m", "ev.motion")
    g.connect("ev", "ce.value")
    save(g, tmp_path / "g.json")
    proc = subprocess.run([sys.executable, "-m", "mocapflow", "run", "g.json", "--executor", "dask",
                           "--scheduler", real_cluster, "--import", str(lab / "lab_frames_nodes.py"),
                           "--output", "o.json"], cwd=tmp_path, capture_output=True, text=True, timeout=300)
    assert proc.returncode == 0, proc.stderr
    outputs = json.loads((tmp_path / "o.json").read_text())["outputs"]
    assert outputs["c.result"] == [524.5]
    assert len(outputs["ce.result"]) == 1 and outputs["ce.result"][0].startswith("GaitEvents(")


def test_the_dataset_graph_gives_the_same_rows_on_a_separately_started_cluster(real_cluster, tmp_path):
    """The scale issue's graph through ``mocapflow run --executor dask --scheduler``, against inline."""
    from test_flow_scale import dataset_graph

    data = tmp_path / "data"
    data.mkdir()
    for clip in sorted(Path(samples.path("bvh/cmu_12_01_walk.bvh")).parent.glob("*.bvh")):
        (data / clip.name).symlink_to(clip)
    run(dataset_graph(str(data), tmp_path / "inline.csv"), "inline", cache=False)
    save(dataset_graph(str(data), tmp_path / "cluster.csv"), tmp_path / "g.json")
    proc = subprocess.run([sys.executable, "-m", "mocapflow", "run", "g.json", "--executor", "dask",
                           "--scheduler", real_cluster, "--sinks-only"], cwd=tmp_path,
                          capture_output=True, text=True, timeout=300)
    assert proc.returncode == 0, proc.stderr
    assert "finished: 2 items" in proc.stdout
    inline, cluster = (tmp_path / "inline.csv").read_text(), (tmp_path / "cluster.csv").read_text()
    assert cluster == inline and len(inline.splitlines()) > 10


def _started_on_the_cluster(client, handle, count=1, timeout=30.0):
    deadline = time.monotonic() + timeout
    while time.monotonic() < deadline:
        if sum(len(keys) for keys in client.processing().values()) >= count:
            return True
        time.sleep(0.05)
    return False


def test_cancelling_a_run_stops_its_tasks_on_the_cluster(cluster):
    from mocapflow.flow import start

    _, client = cluster
    g = Graph()
    g.add(fn.count, "src", {"n": 6})
    g.add(fn.slow, "slow", {"seconds": 60.0})     # cooperative: looks at ctx.cancelled
    g.connect("src", "slow.k")
    handle = start(g, DaskExecutor(client), cache=False)
    assert _started_on_the_cluster(client, handle, 2)
    t0 = time.monotonic()
    handle.cancel()
    result = handle.wait(10)
    assert result is not None and result.status == "cancelled" and time.monotonic() - t0 < 3
    deadline = time.monotonic() + 5
    while any(client.processing().values()) and time.monotonic() < deadline:
        time.sleep(0.05)
    assert not any(client.processing().values())     # nothing of the run is left running or queued


def test_a_cancelled_task_that_does_not_listen_has_its_worker_ended(tmp_path):
    from mocapflow.flow import start

    with distributed.LocalCluster(n_workers=1, threads_per_worker=1, processes=True, dashboard_address=":0") as lc, \
            distributed.Client(lc) as client:
        g = Graph()
        g.add(fn.count, "src", {"n": 2, "start": 1})
        g.add(fn.hang, "h", {"bad": 1, "seconds": 120.0})   # sleeps, never looks at ctx.cancelled
        g.connect("src", "h.k")
        handle = start(g, DaskExecutor(client), cache=False)
        assert _started_on_the_cluster(client, handle)
        before = set(client.scheduler_info()["workers"])
        handle.cancel()
        assert handle.wait(15).status == "cancelled"
        deadline = time.monotonic() + 30
        while time.monotonic() < deadline and (any(client.processing().values()) or
                                               set(client.scheduler_info()["workers"]) == before):
            time.sleep(0.1)
        assert not any(client.processing().values())
        assert set(client.scheduler_info()["workers"]) != before   # the nanny started a new worker process

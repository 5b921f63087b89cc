"""The engine under faults: a node that raises, hangs, returns the wrong type; a worker process killed.

Each fault is injected on one item; the run must finish, report that item's job
``failed`` with the reason (or retry it and succeed), skip only that item's
downstream, and give every other item's results complete and correct, with no
file written half. Timeouts are ~0.5 s against nodes that sleep 30 s.
"""

from __future__ import annotations

import json
import os
import subprocess
import sys
import threading
import time
from pathlib import Path

import numpy as np
import pytest

import flow_nodes as fn
from mocapflow.errors import GraphError
from mocapflow.flow import Graph, ProcessExecutor, ThreadExecutor, dumps, loads, run
from mocapflow.flow.context import CancelToken
from mocapflow.flow.executors import LOCAL_CLUSTER_CONFIG, JobCall, OutcomeKind

NODES = str(Path(fn.__file__).resolve())
EXECUTORS = ["inline", "threads", "processes"]


def _events(result, kind, node):
    return [(e.item, e.data) for e in result.events.of(kind) if e.node == node]


# ---- a node that raises ----------------------------------------------------------------------
@pytest.mark.parametrize("executor", EXECUTORS)
def test_a_raising_node_marks_its_node_and_item(executor):
    g = Graph()
    g.add(fn.count, "src", {"n": 4})
    g.add(fn.fail_on, "f", {"bad": 2})
    g.add(fn.Total, "tot")
    g.connect("src", "f.k")
    g.connect("f", "tot.x")
    result = run(g, executor, cache=False, workers=2)
    assert result.status == "failed"
    assert [str(f) for f in result.failures] == ["node 'f' item 2: ValueError: bad item 2"]
    assert "Traceback" in result.failures[0].traceback
    assert result["tot.result"] == [0, 10, 30]
    assert [i for i, _ in _events(result, "skipped", "tot")] == [2]


# ---- a node that hangs -----------------------------------------------------------------------
def hang_graph(n: int = 4, timeout: float | None = 0.5) -> Graph:
    g = Graph()
    g.add(fn.count, "src", {"n": n})
    g.add(fn.hang, "h", {"bad": 1, "seconds": 30.0}, timeout_s=timeout)
    g.add(fn.Total, "tot")
    g.add(fn.chatty, "side")
    g.connect("src", "h.k")
    g.connect("h", "tot.x")
    g.connect("src", "side.k")
    return g


def _check_timed_out(result, elapsed):
    assert result.status == "failed"
    assert [str(f) for f in result.failures] == ["node 'h' item 1: timed out after 0.5 s"]
    assert _events(result, "failed", "h")[0][1]["error"] == "timed out after 0.5 s"
    assert [i for i, _ in _events(result, "skipped", "tot")] == [1]
    assert result["tot.result"] == [0, 2, 3]            # the other items went on
    assert result["side.out"] == [0, 1, 2, 3]           # and so did the other branch
    assert elapsed < 10, elapsed                        # nothing waited for the 30 s sleep


@pytest.mark.parametrize("executor", ["inline", "threads"])
def test_a_hung_node_times_out_in_this_process(executor):
    t0 = time.monotonic()
    result = run(hang_graph(), executor, cache=False, workers=2)
    _check_timed_out(result, time.monotonic() - t0)


def test_threads_abandon_a_hung_thread_and_replace_it():
    pool = ThreadExecutor(2)
    g = hang_graph(8)
    g.set("h", bad=0)
    t0 = time.monotonic()
    result = run(g, pool, cache=False)
    assert time.monotonic() - t0 < 10
    assert [str(f) for f in result.failures] == ["node 'h' item 0: timed out after 0.5 s"]
    assert result["tot.result"] == list(range(1, 8))
    assert len(pool._threads) == 2 and pool._spawned == 3      # one thread abandoned, one new


def test_processes_kill_and_replace_the_worker_of_a_hung_job():
    pool = ProcessExecutor(2)
    t0 = time.monotonic()
    result = run(hang_graph(), pool, cache=False)
    _check_timed_out(result, time.monotonic() - t0)
    assert pool.replaced == 1


def test_jobs_within_their_timeout_are_untouched():
    g = hang_graph(timeout=20.0)
    g.set("h", bad=-1)
    result = run(g, "processes", cache=False, workers=2)
    assert result.status == "finished" and result["tot.result"] == [0, 1, 2, 3]


def test_timeout_is_saved_with_the_graph_and_checked():
    g = hang_graph()
    text = dumps(g)
    assert json.loads(text)["nodes"]["h"]["timeout_s"] == 0.5
    assert "timeout_s" not in json.loads(text)["nodes"]["tot"]
    again = loads(text)
    assert again.nodes["h"].timeout_s == 0.5 and again.nodes["tot"].timeout_s is None
    assert dumps(again) == text
    doc = json.loads(text)
    doc["nodes"]["h"]["timeout_s"] = -1
    with pytest.raises(GraphError, match="timeout_s must be a positive number of seconds, got -1"):
        loads(json.dumps(doc))
    with pytest.raises(GraphError, match="timeout_s must be a positive number"):
        Graph().add(fn.hang, "h", timeout_s="soon")
    g.nodes["h"].timeout_s = 0
    assert any("timeout_s" in p.message for p in g.validate())


def mocapflow(*args: str, cwd: Path) -> subprocess.CompletedProcess:
    env = dict(os.environ, PYTHONPATH=os.pathsep.join(p for p in sys.path if p))
    return subprocess.run([sys.executable, "-m", "mocapflow.cli", "run", *args, "--import", NODES],
                          capture_output=True, text=True, cwd=cwd, env=env, timeout=120)


def test_cli_timeout_option(tmp_path):
    from mocapflow.flow import save

    save(hang_graph(timeout=None), tmp_path / "g.json")
    before = (tmp_path / "g.json").read_bytes()
    proc = mocapflow("g.json", "--timeout", "h=0.5", "--executor", "processes", "--workers", "2",
                     "--output", "o.json", cwd=tmp_path)
    assert proc.returncode == 1, proc.stderr
    assert "failed: h item 1: timed out after 0.5 s" in proc.stdout
    out = json.loads((tmp_path / "o.json").read_text())
    assert out["outputs"]["tot.result"] == [0, 2, 3]
    assert (tmp_path / "g.json").read_bytes() == before
    bad = mocapflow("g.json", "--timeout", "h=soon", "--timeout", "ghost=1", "--timeout", "h=-2",
                    "--retries", "1", cwd=tmp_path)
    assert bad.returncode == 2
    assert "expected NODE=SECONDS" in bad.stderr and "no node 'ghost'" in bad.stderr
    assert "must be a positive number" in bad.stderr


# ---- a node that returns the wrong type ------------------------------------------------------
@pytest.mark.parametrize("executor", EXECUTORS)
def test_a_wrong_output_type_fails_its_item(executor):
    g = Graph()
    g.add(fn.count, "src", {"n": 3})
    g.add(fn.wrong_type, "w", {"bad": 1})
    g.add(fn.Total, "tot")
    g.connect("src", "w.k")
    g.connect("w", "tot.x")
    result = run(g, executor, cache=False, workers=2)
    assert [str(f) for f in result.failures] == [
        "node 'w' item 1: TypeError: returned builtins.str, expected builtins.int for pin 'out'"]
    assert result["tot.result"] == [0, 2]
    assert [i for i, _ in _events(result, "skipped", "tot")] == [1]


def test_output_checks_accept_subclasses_numpy_scalars_and_generics():
    from typing import Any

    from mocapflow.flow import value_fits

    assert value_fits(fn.Angle, fn.Signal) and not value_fits(fn.Signal, fn.Angle)
    assert value_fits(np.float32, float) and value_fits(np.int64, int) and value_fits(bool, int)
    assert not value_fits(np.float64, int) and not value_fits(str, float)
    assert value_fits(list, list[float]) and not value_fits(tuple, list[float])
    assert value_fits(type(None), np.ndarray | None) and not value_fits(type(None), np.ndarray)
    assert value_fits(object, Any)
    g = Graph()
    g.add(fn.count, "src", {"n": 2})
    g.add(fn.make_signal, "m", {"mode": "angle"})      # an Angle through a Signal pin is fine
    g.connect("src", "m.k")
    assert run(g, "inline", cache=False).status == "finished"


# ---- a worker process killed mid-run ---------------------------------------------------------
def kill_graph(folder: Path, die_on: int = 2, always: bool = False, n: int = 5) -> Graph:
    g = Graph()
    g.add(fn.count, "src", {"n": n})
    g.add(fn.save_item, "save", {"folder": str(folder), "die_on": die_on, "always": always})
    g.add(fn.load_raw, "load")
    g.add(fn.Total, "tot")
    g.connect("src", "save.k")
    g.connect("save", "load.path")
    g.connect("load", "tot.x")
    return g


def _check_files(folder: Path, items) -> None:
    """Every target file is whole and right; nothing else but hidden temporaries and markers."""
    assert sorted(p.name for p in folder.glob("item*")) == sorted(f"item{k}.npy" for k in items)
    for k in items:
        assert np.array_equal(np.fromfile(folder / f"item{k}.npy"), np.arange(1000, dtype=float) + k)
    assert all(p.name.startswith(".") for p in folder.iterdir() if not p.name.startswith("item"))


def _mean(k: int) -> float:
    return float(np.mean(np.arange(1000, dtype=float) + k))


def test_a_killed_process_worker_is_replaced_and_its_job_retried(tmp_path):
    pool = ProcessExecutor(2)
    result = run(kill_graph(tmp_path), pool, cache=False)
    assert result.status == "finished", result.failures
    assert result["tot.result"] == [_mean(k) for k in range(5)]
    _check_files(tmp_path, range(5))
    (warning,) = [d for i, d in _events(result, "log", "save") if i == 2]
    assert warning["level"] == "warning" and "worker process died (signal 9)" in warning["message"]
    assert pool.replaced == 1


def test_a_job_whose_worker_always_dies_fails_after_the_retry(tmp_path):
    result = run(kill_graph(tmp_path, always=True), "processes", cache=False, workers=2)
    assert result.status == "failed"
    assert [str(f) for f in result.failures] == [
        "node 'save' item 2: worker process died (signal 9) on each of 2 attempts"]
    assert result["tot.result"] == [_mean(k) for k in (0, 1, 3, 4)]
    assert [i for i, _ in _events(result, "skipped", "load")] == [2]
    _check_files(tmp_path, (0, 1, 3, 4))                  # item2.npy never appears half written


def test_retries_zero_fails_at_the_first_death(tmp_path):
    result = run(kill_graph(tmp_path), "processes", cache=False, workers=2, retries=0)
    assert [str(f) for f in result.failures] == ["node 'save' item 2: worker process died (signal 9)"]
    assert result["tot.result"] == [_mean(k) for k in (0, 1, 3, 4)]
    with pytest.raises(Exception, match="retries must be"):
        run(kill_graph(tmp_path), "processes", retries=-1)


# ---- Dask: a LocalCluster of two worker processes --------------------------------------------
#: The clusters of these tests: the executor's settings, one retry, and a nanny given 5 minutes to bring a
#: killed worker back (Dask's LocalCluster closes a nanny whose worker is gone for 15 s: on a loaded machine
#: a restart takes longer, and the cluster was left with one worker, or none).
FAULT_CLUSTER_CONFIG = {**LOCAL_CLUSTER_CONFIG, "distributed.scheduler.allowed-failures": 1,
                        "distributed.deploy.lost-worker-timeout": "300s"}


@pytest.fixture(scope="module")
def dask_client():
    distributed = pytest.importorskip("distributed")
    import dask

    with dask.config.set(FAULT_CLUSTER_CONFIG):
        with distributed.LocalCluster(n_workers=2, threads_per_worker=1, processes=True,
                                      dashboard_address=":0") as local, distributed.Client(local) as client:
            yield client


def test_dask_faults(dask_client, tmp_path):
    """On one cluster, in turn: a raising node, a wrong type, a worker killed once, one always killed,
    and last (it keeps one worker thread busy) a hung node."""
    from mocapflow.flow import DaskExecutor

    dask = DaskExecutor(dask_client)
    raising = Graph()
    raising.add(fn.count, "src", {"n": 4})
    raising.add(fn.fail_on, "f", {"bad": 2})
    raising.add(fn.wrong_type, "w", {"bad": 3})
    raising.connect("src", "f.k")
    raising.connect("src", "w.k")
    result = run(raising, dask, cache=False)
    assert sorted(str(f) for f in result.failures) == [
        "node 'f' item 2: ValueError: bad item 2",
        "node 'w' item 3: TypeError: returned builtins.str, expected builtins.int for pin 'out'"]
    assert result["f.out"][:2] == [0, 10] and result["w.out"][:3] == [0, 1, 2]

    once = tmp_path / "once"
    once.mkdir()
    result = run(kill_graph(once, n=4), dask, cache=False)
    assert result.status == "finished", result.failures
    assert result["tot.result"] == [_mean(k) for k in range(4)]
    _check_files(once, range(4))

    always = tmp_path / "always"
    always.mkdir()
    result = run(kill_graph(always, always=True, n=4), dask, cache=False)
    assert result.status == "failed"
    (failure,) = result.failures
    assert (failure.node, failure.item) == ("save", 2)
    assert failure.error.startswith("worker process died (KilledWorker")
    assert result["tot.result"] == [_mean(k) for k in (0, 1, 3)]
    _check_files(always, (0, 1, 3))

    dask_client.wait_for_workers(2, timeout=180)  # restarts after the kills above: slow on a loaded machine
    t0 = time.monotonic()
    result = run(hang_graph(), dask, cache=False)
    _check_timed_out(result, time.monotonic() - t0)


def test_dask_a_task_of_several_jobs_that_kills_its_worker_fails_only_the_guilty_job(tmp_path):
    """Item 6 in a task of several: only it fails, the others go again alone (on a cluster of its own: a
    nanny whose worker was killed many times in a row, on a loaded machine, may not bring it back)."""
    distributed = pytest.importorskip("distributed")
    import dask

    from mocapflow.flow import DaskExecutor

    batched = tmp_path / "batched"
    batched.mkdir()
    with dask.config.set(FAULT_CLUSTER_CONFIG):
        with distributed.LocalCluster(n_workers=2, threads_per_worker=1, processes=True,
                                      dashboard_address=":0") as local, distributed.Client(local) as client:
            result = run(kill_graph(batched, die_on=6, always=True, n=12), DaskExecutor(client), cache=False)
    (failure,) = result.failures
    assert (failure.node, failure.item) == ("save", 6)
    assert failure.error.startswith("worker process died (KilledWorker")
    assert result["tot.result"] == [_mean(k) for k in range(12) if k != 6]
    _check_files(batched, [k for k in range(12) if k != 6])
    alone = {i for i, d in _events(result, "log", "save") if d["message"].endswith("in a task of its own")}
    assert 6 in alone and len(alone) > 1, alone


# ---- a process worker's queue: the job sent ahead behind a fault -------------------------------
def test_the_job_queued_behind_a_hung_one_is_sent_again_and_says_started_once():
    pool = ProcessExecutor(1)  # one worker: each job after the first is sent while another runs there
    t0 = time.monotonic()
    result = run(hang_graph(), pool, cache=False)
    _check_timed_out(result, time.monotonic() - t0)
    assert pool.replaced == 1
    assert sorted(i for i, _ in _events(result, "started", "h")) == [0, 1, 2, 3]


def test_the_job_queued_behind_a_killed_one_costs_no_attempt(tmp_path):
    pool = ProcessExecutor(1)
    result = run(kill_graph(tmp_path), pool, cache=False, retries=0)
    assert [str(f) for f in result.failures] == ["node 'save' item 2: worker process died (signal 9)"]
    assert result["tot.result"] == [_mean(k) for k in (0, 1, 3, 4)]   # item 3, queued there, was run again
    assert sorted(i for i, _ in _events(result, "started", "save")) == [0, 1, 2, 3, 4]
    _check_files(tmp_path, (0, 1, 3, 4))


def test_a_job_queued_on_a_worker_when_the_run_is_cancelled_does_not_run():
    pool, token, outcomes = ProcessExecutor(1), CancelToken(), []
    pool.start(outcomes.append, lambda *a: None, token)
    try:
        pool.submit(JobCall(0, "h", 0, fn.hang, {"k": 0, "bad": 0, "seconds": 3.0}, 1))
        pool.submit(JobCall(1, "h", 1, fn.hang, {"k": 1, "bad": 0, "seconds": 3.0}, 1))
        while not pool._pool[0].ready:  # both sent at once; the first runs once the worker is ready
            pool.wait(0.05)
        assert len(pool._pool[0].jobs) == 2
        token.cancel()
        pool.cancel()
    finally:
        pool.shutdown()
    ends = {o.job_id: o.kind for o in outcomes}
    assert len(outcomes) == 2 and ends[1] is OutcomeKind.CANCELLED       # it would have returned at once
    assert ends[0] in (OutcomeKind.DONE, OutcomeKind.CANCELLED)          # (cancelled if it had not begun)


def test_a_pool_stopping_with_a_job_out_still_runs_it_again_when_its_worker_dies(tmp_path):
    """``shutdown`` waits for the jobs still out (a run that ended on an error); a worker dying then still
    gets its job run again, on a new worker, and the pool ends."""
    pool, outcomes = ProcessExecutor(1), []
    pool.start(outcomes.append, lambda *a: None, CancelToken())
    pool.submit(JobCall(0, "save", 2, fn.save_item, {"k": 2, "folder": tmp_path, "die_on": 2}, 1))
    stopping = threading.Thread(target=pool.shutdown, daemon=True)
    stopping.start()
    stopping.join(120)
    assert not stopping.is_alive(), "the pool did not end"
    assert [o.kind for o in outcomes] == [OutcomeKind.DONE] and pool.replaced == 1
    _check_files(tmp_path, [2])

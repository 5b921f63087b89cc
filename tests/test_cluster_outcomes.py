"""A Dask task's outcomes that the driver cannot read (a value of a class only the workers can rebuild) fail
their jobs with the reason instead of leaving the run waiting for them for ever."""

from __future__ import annotations

import pytest

import flow_nodes as fn
from mocapflow.flow import Graph, node, run


class OnlyOnWorkers:
    """A value that unpickles only inside a Dask worker (``distributed.get_worker`` raises elsewhere)."""

    def __reduce__(self):
        return (_rebuild, ())


def _rebuild() -> OnlyOnWorkers:
    from distributed import get_worker

    get_worker()
    return OnlyOnWorkers()


@node("test.cluster.only_on_workers")
def only_on_workers(k: int) -> object:
    """An :class:`OnlyOnWorkers` for item ``k``."""
    return OnlyOnWorkers()


def test_an_outcome_the_driver_cannot_read_fails_its_jobs():
    distributed = pytest.importorskip("distributed")
    from mocapflow.flow import DaskExecutor

    g = Graph("unreadable")
    g.add(fn.count, "src", {"n": 6})
    g.add(only_on_workers, "w")
    g.add("mocapflow.sink.collect", "c")
    g.connect("src", "w.k")
    g.connect("w", "c.value")
    with distributed.LocalCluster(n_workers=1, threads_per_worker=1, processes=True, dashboard_address=":0") as local, \
            distributed.Client(local) as client:
        result = run(g, DaskExecutor(client), cache=False)
    assert result.status == "failed" and result.item_counts["failed"] == 6
    assert {f.node for f in result.failures} == {"w"}
    assert all("could not be read here" in f.error and "No worker found" in f.error for f in result.failures)

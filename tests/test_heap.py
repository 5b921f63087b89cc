"""The heap of the processes that run jobs (:mod:`mocapflow.flow.executors.heap`): what a job frees stays for
the next, counted in page faults, in a fresh process, in a process worker and by ``mocapflow run``'s rule."""

from __future__ import annotations

import os
import resource
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest

from mocapflow.flow.context import CancelToken
from mocapflow.flow.executors import JobCall, OutcomeKind, ProcessExecutor


def _glibc() -> bool:
    try:
        os.confstr("CS_GNU_LIBC_VERSION")
        return True
    except (ValueError, OSError, AttributeError):
        return False


pytestmark = pytest.mark.skipif(not _glibc(), reason="the heap is tuned on glibc only")


def churn(rounds: int = 30) -> int:
    """Page faults of making twenty 1 MiB arrays and freeing them, ``rounds`` times (a job's temporaries)."""
    before = resource.getrusage(resource.RUSAGE_SELF).ru_minflt
    for _ in range(rounds):
        arrays = [np.ones(2**17) for _ in range(20)]
        del arrays
    return resource.getrusage(resource.RUSAGE_SELF).ru_minflt - before


_FRESH = """
from mocapflow.flow.executors import heap
heap.dask_setup(None)  # as `dask worker --preload mocapflow.flow.executors.heap` calls it
tuned = heap.reuse_freed_memory()  # (again: idempotent)
from test_heap import churn
print(tuned, churn())
"""


def _fresh(**env: str) -> tuple[bool, int]:
    here = os.pathsep.join([str(Path(__file__).parent), os.environ.get("PYTHONPATH", "")])
    out = subprocess.run([sys.executable, "-c", _FRESH], capture_output=True, text=True, check=True,
                         env={k: v for k, v in os.environ.items() if k != "MOCAPFLOW_HEAP"} | {"PYTHONPATH": here} | env,
                         timeout=120)
    tuned, faults = out.stdout.split()
    return tuned == "True", int(faults)


def test_a_tuned_heap_keeps_what_is_freed_and_system_leaves_it_alone():
    tuned, kept = _fresh()
    untuned, given_back = _fresh(MOCAPFLOW_HEAP="system")
    assert tuned and not untuned
    # 20 MiB is 5 120 pages: glibc's own heap gives the top back each round and faults it in again
    assert given_back > 20 * 5120, given_back
    assert kept < 2 * 5120, kept


def test_each_process_worker_has_a_tuned_heap():
    pool, outcomes = ProcessExecutor(1), []
    pool.start(outcomes.append, lambda *a: None, CancelToken())
    try:
        pool.submit(JobCall(0, "churn", 0, churn, {"rounds": 30}, 1))
        while not outcomes:
            pool.wait(0.05)
    finally:
        pool.shutdown()
    (outcome,) = outcomes
    assert outcome.kind is OutcomeKind.DONE
    assert outcome.values[0] < 2 * 5120, outcome.values

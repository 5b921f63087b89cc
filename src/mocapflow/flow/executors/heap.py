"""The heap of a process that runs jobs: glibc's malloc told to keep the memory a job frees for the next.

A node's numpy temporaries are megabytes each (one clip's 31 joints × 4 096 frames of quaternions is
4 MiB). glibc serves a block above its mmap threshold (128 KiB at first, raised as such blocks are freed)
with fresh pages from the kernel and gives them back when it is freed, and returns the free top of its
heap beyond the trim threshold, so each job faults its working set in again: on the dataset benchmark
(``benchmarks/bench_dataset.py``) a worker took 1 800–2 200 page faults an item, and spent about 15 % of
its CPU time in the kernel. :func:`reuse_freed_memory` fixes the mmap threshold at :data:`MMAP_THRESHOLD`
and the trim threshold at :data:`TRIM_THRESHOLD` (``mallopt``): blocks up to 32 MiB come from the heap, and
what a job frees stays mapped for the next one (a process's memory stays near its peak, no higher).

It is called in the processes the engine owns: each process worker, each worker of a ``LocalCluster`` a
:class:`~mocapflow.flow.executors.DaskExecutor` starts, a Dask worker started with ``--preload
mocapflow.flow.executors.heap`` (``docs/cluster.md``; :func:`dask_setup`), and ``mocapflow run`` and
``mocapflow serve``. Not by :func:`mocapflow.flow.run` itself: a user's process (a notebook's kernel) keeps
its allocator as it is. It does nothing but on glibc (Linux), or where ``MOCAPFLOW_HEAP=system`` is set.

Written here, with :mod:`ctypes`, because no library sets these: glibc reads its ``MALLOC_*`` variables
only when a process starts, which a forked worker never does.
"""

from __future__ import annotations

import ctypes
import os
from typing import Any

__all__ = ["MMAP_THRESHOLD", "TRIM_THRESHOLD", "reuse_freed_memory", "dask_setup"]

MMAP_THRESHOLD = 32 * 2**20
"""Bytes: blocks at least this large are mapped from the kernel on their own (glibc's largest threshold)."""

TRIM_THRESHOLD = 256 * 2**20
"""Bytes: free memory at the top of the heap beyond this is given back to the kernel."""

_M_TRIM_THRESHOLD = -1
_M_MMAP_THRESHOLD = -3  # (glibc's malloc.h)


def reuse_freed_memory() -> bool:
    """Set this process's malloc thresholds to :data:`MMAP_THRESHOLD` and :data:`TRIM_THRESHOLD` (module
    docstring); idempotent.

    Returns
    -------
    bool
        Whether they are set: false off glibc, or with ``MOCAPFLOW_HEAP=system``.
    """
    if os.environ.get("MOCAPFLOW_HEAP") == "system":
        return False
    try:
        os.confstr("CS_GNU_LIBC_VERSION")
    except (ValueError, OSError, AttributeError):  # not glibc: its mallopt (if any) means other things
        return False
    mallopt = ctypes.CDLL(None).mallopt
    return bool(mallopt(_M_MMAP_THRESHOLD, MMAP_THRESHOLD)) and bool(mallopt(_M_TRIM_THRESHOLD, TRIM_THRESHOLD))


def dask_setup(worker: Any) -> None:
    """Dask's preload hook (``dask worker --preload mocapflow.flow.executors.heap``): :func:`reuse_freed_memory`
    in the worker's process.

    Parameters
    ----------
    worker : distributed.Worker
        The worker being started (unused).
    """
    reuse_freed_memory()

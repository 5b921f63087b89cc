"""How the Dask executor cuts a dataset's items into tasks (``DaskExecutor._take``), without a cluster: full
tasks of about ``task_s`` seconds of the worker's time (at most ``batch``), the last items spread over all
the workers but never in tasks shorter than half of ``task_s``, one item alone until a task has returned,
and fewer than a full task only once the queue has stopped growing for ``linger`` seconds."""

from __future__ import annotations

import collections

from hypothesis import given, settings, strategies as st

from mocapflow.flow.executors import DaskExecutor, JobCall


def _executor(capacity: int, per_call: float | None, pending: int, outstanding: int = 0) -> DaskExecutor:
    pool = DaskExecutor()
    pool.capacity, pool._per_call, pool._outstanding, pool._moved = capacity, per_call, outstanding, 0.0
    pool._pending = collections.deque((JobCall(k, "n", k, print, {}, 1, here=True), None) for k in range(pending))
    return pool


def test_a_full_task_holds_task_s_of_work_and_at_most_batch():
    assert len(_executor(32, 0.07, 4000)._take(1.0)) == round(DaskExecutor.task_s / 0.07)
    assert len(_executor(32, 0.001, 4000)._take(1.0)) == DaskExecutor.batch


def test_one_item_goes_alone_until_a_task_has_returned():
    assert len(_executor(32, None, 4000)._take(1.0)) == 1


def test_the_last_items_spread_over_every_worker_down_to_half_a_task():
    per_call = DaskExecutor.task_s / 40  # a full task: 40 items
    assert len(_executor(4, per_call, 120)._take(1.0)) == 30  # 120 over 4 workers
    assert len(_executor(4, per_call, 40)._take(1.0)) == 20  # not 10: half a full task at least
    assert len(_executor(4, per_call, 7)._take(1.0)) == 7  # what is left


def test_fewer_than_a_full_task_wait_for_the_queue_to_stop_growing():
    pool = _executor(4, DaskExecutor.task_s / 40, 7)
    pool._moved = 1.0
    assert pool._take(1.0 + DaskExecutor.linger / 2) == []
    assert len(pool._take(1.0 + 2 * DaskExecutor.linger)) == 7


@settings(max_examples=200, deadline=None)
@given(capacity=st.integers(1, 64), per_call=st.floats(1e-4, 5.0), pending=st.integers(1, 5000),
       busy=st.integers(0, 63))
def test_every_item_goes_once_in_order_and_no_task_is_empty_or_over_batch(capacity, per_call, pending, busy):
    pool = _executor(capacity, per_call, pending, outstanding=min(busy, capacity - 1))
    sent, now = [], 10.0
    while pool._pending:
        taken = pool._take(now)
        assert 1 <= len(taken) <= DaskExecutor.batch
        sent += [call.item for call, _ in taken]
        now += 1.0
    assert sent == list(range(pending))

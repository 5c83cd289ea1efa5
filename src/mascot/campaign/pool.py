"""Running cases on this machine: in the sweep's own process, or a pool of processes.

The pool keeps at most one case per worker in flight, so that when a worker dies (killed,
out of memory) the cases it may have been running are known: the pool is rebuilt and
those cases run again, once; a case in flight at two deaths is recorded as ``lost``.
"""

from __future__ import annotations

import logging
import multiprocessing
import os
from collections import deque
from collections.abc import Callable, Sequence
from concurrent.futures import FIRST_COMPLETED, Future, ProcessPoolExecutor, wait
from concurrent.futures.process import BrokenProcessPool
from typing import Any

from .execute import Task, failed_row, run_case

__all__ = ["default_workers", "run_serial", "run_pool", "MAX_STARTS"]

log = logging.getLogger(__name__)

MAX_STARTS = 2
"""How often a case is started before a dying worker makes it ``lost`` (retried once)."""

OnRecord = Callable[[dict[str, Any]], None]


def default_workers() -> int:
    """Every core this process may use."""
    try:
        return len(os.sched_getaffinity(0))
    except AttributeError:  # not on Linux
        return os.cpu_count() or 1


def run_serial(tasks: Sequence[Task], on_record: OnRecord) -> None:
    """Run the cases one after the other in this process (``--workers 1``).

    Parameters
    ----------
    tasks
        The cases to run.
    on_record
        Called with each case's record as it finishes.
    """
    for task in tasks:
        record = run_case(task)
        record["row"]["attempts"] = 1
        on_record(record)


def _context() -> Any:
    # forkserver: workers are forked from a clean server process, not from the sweep,
    # whose progress bar runs a thread (forking a threaded process can deadlock)
    methods = multiprocessing.get_all_start_methods()
    return multiprocessing.get_context("forkserver" if "forkserver" in methods else "spawn")


def run_pool(tasks: Sequence[Task], workers: int, on_record: OnRecord) -> None:
    """Run the cases on a pool of ``workers`` processes.

    Parameters
    ----------
    tasks
        The cases to run.
    workers
        How many processes.
    on_record
        Called (in this process) with each case's record as it finishes, in the order
        they finish.
    """
    pending: deque[Task] = deque(tasks)
    starts: dict[str, int] = {}
    while pending:
        pool = ProcessPoolExecutor(max_workers=workers, mp_context=_context())
        try:
            broken = _drain(pool, workers, pending, starts, on_record)
        except BaseException:  # Ctrl-C, or a fault here: do not wait for the cases in flight
            _stop(pool)
            raise
        pool.shutdown(wait=True)
        if broken:
            log.warning("a worker died; %d case(s) left, pool started again", len(pending))


def _stop(pool: ProcessPoolExecutor) -> None:
    """End the pool's workers now (the journal holds every case that finished)."""
    # the executor has no public way to stop a running task: its processes are killed
    procs = getattr(pool, "_processes", None) or {}
    for proc in list(procs.values()):
        proc.kill()
    pool.shutdown(wait=False, cancel_futures=True)


def _drain(
    pool: ProcessPoolExecutor,
    workers: int,
    pending: deque[Task],
    starts: dict[str, int],
    on_record: OnRecord,
) -> bool:
    """Feed ``pool`` until ``pending`` is empty (False) or a worker died (True; the cases
    in flight are back in ``pending``, or recorded as lost)."""
    inflight: dict[Future[dict[str, Any]], Task] = {}
    broken = False
    while (pending or inflight) and not broken:
        while pending and len(inflight) < workers:
            task = pending.popleft()
            starts[task.case.id] = starts.get(task.case.id, 0) + 1
            try:
                inflight[pool.submit(run_case, task)] = task
            except BrokenProcessPool:
                pending.appendleft(task)
                starts[task.case.id] -= 1
                broken = True
                break
        if not inflight:
            break
        done, _ = wait(inflight, return_when=FIRST_COMPLETED)
        for fut in done:
            task = inflight.pop(fut)
            try:
                record = fut.result()
            except BrokenProcessPool:
                broken = True
                _retry(task, pending, starts, on_record)
                continue
            except Exception as err:  # noqa: BLE001 - e.g. a result that did not pickle
                record = failed_row(task.case, "error", f"{type(err).__name__}: {err}")
            record["row"]["attempts"] = starts[task.case.id]
            on_record(record)
    if broken:
        for fut, task in inflight.items():
            if fut.done() and not fut.cancelled() and fut.exception() is None:
                record = fut.result()
                record["row"]["attempts"] = starts[task.case.id]
                on_record(record)
            else:
                _retry(task, pending, starts, on_record)
    return broken


def _retry(task: Task, pending: deque[Task], starts: dict[str, int], on_record: OnRecord) -> None:
    n = starts[task.case.id]
    if n >= MAX_STARTS:
        record = failed_row(
            task.case, "lost", f"its worker died {n} times (killed, or out of memory?)"
        )
        record["row"]["attempts"] = n
        on_record(record)
    else:
        pending.appendleft(task)

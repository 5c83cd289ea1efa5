"""Running cases on a Dask cluster (``--scheduler tcp://HOST:8786``) or a
``distributed.LocalCluster`` of this machine (``--dask``).

The tasks are those of the local pool (:func:`mascot.campaign.execute.run_case`), so the
rows are the same. When a worker dies, Dask's scheduler runs its cases again on another
worker; a case whose workers died more often than the scheduler allows
(``distributed.scheduler.allowed-failures``; the local cluster allows one retry) is
recorded as ``lost``. Dask is optional: ``pip install 'mascot[cluster]'``.
"""

from __future__ import annotations

import logging
import uuid
from collections.abc import Callable, Sequence
from typing import Any

from ..errors import MascotError
from .execute import Task, failed_row, run_case

__all__ = ["DaskUnavailableError", "run_dask", "INSTALL_HINT"]

log = logging.getLogger(__name__)

INSTALL_HINT = "Dask is not installed: pip install 'mascot[cluster]'"


class DaskUnavailableError(MascotError, ImportError):
    """``--dask`` or ``--scheduler`` without Dask's ``distributed`` installed."""


def run_dask(
    tasks: Sequence[Task],
    on_record: Callable[[dict[str, Any]], None],
    *,
    scheduler: str | None = None,
    workers: int = 1,
    option: str = "--dask",
) -> None:
    """Run the cases on Dask.

    Parameters
    ----------
    tasks
        The cases to run.
    on_record
        Called (in this process) with each case's record as it finishes.
    scheduler
        The address of a running scheduler (``tcp://HOST:8786``); ``None`` starts a
        ``LocalCluster`` of ``workers`` single-threaded worker processes.
    workers
        The local cluster's worker processes.
    option
        The option that asked for Dask (for the message when it is missing).

    Raises
    ------
    DaskUnavailableError
        ``distributed`` cannot be imported.
    """
    try:
        import dask
        from distributed import Client, LocalCluster, as_completed
    except ImportError:
        raise DaskUnavailableError(f"{option}: {INSTALL_HINT}") from None
    # distributed sets its own loggers to INFO; mascot's -v decides, as for other libraries
    quiet = logging.getLogger("mascot").getEffectiveLevel() > logging.DEBUG
    for name in ("distributed", "dask"):
        logging.getLogger(name).setLevel(logging.WARNING if quiet else logging.DEBUG)
    if scheduler is not None:
        try:
            client = Client(scheduler, timeout="30s")
        except OSError as err:
            raise MascotError(f"--scheduler {scheduler}: cannot connect: {err}") from None
        cluster = None
    else:
        with dask.config.set({"distributed.scheduler.allowed-failures": 1}):
            cluster = LocalCluster(
                n_workers=workers,
                threads_per_worker=1,
                processes=True,
                dashboard_address=":0",  # a free port: sweeps side by side
                silence_logs=logging.ERROR,
            )
        client = Client(cluster)
    token = uuid.uuid4().hex[:8]  # keys of this sweep only, never a result cached before
    try:
        futures = {
            client.submit(run_case, t, key=f"mascot-case-{t.case.id}-{token}", pure=False): t
            for t in tasks
        }
        for fut in as_completed(futures):
            task = futures[fut]
            try:
                record = fut.result()
            except Exception as err:  # noqa: BLE001 - KilledWorker, or a worker-side fault
                name = type(err).__name__
                if name == "KilledWorker":
                    record = failed_row(task.case, "lost", "its Dask workers died (killed?)")
                else:
                    record = failed_row(task.case, "error", f"{name}: {err}")
            record["row"]["attempts"] = None  # the scheduler's reruns are not seen here
            on_record(record)
            fut.release()
    finally:
        client.close()
        if cluster is not None:
            cluster.close()

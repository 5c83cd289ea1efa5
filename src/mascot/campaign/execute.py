"""Running one case: build its scenario, simulate, verify, and make its results row.

:func:`run_case` is the task that a process pool or a Dask worker runs; it never raises
(a case that fails is a row with its reason) and depends only on the case, so the same
case gives the same row wherever it runs. :func:`row_of` is the one place a run becomes
a row.
"""

from __future__ import annotations

import contextlib
import json
import logging
import pickle
import signal
import subprocess
import sys
import threading
import time
from collections.abc import Iterator
from dataclasses import dataclass, replace
from pathlib import Path
from typing import Any

from ..errors import MascotError
from .cases import Case, base_data, case_data
from .schema import Campaign

__all__ = ["Task", "CaseTimeout", "run_case", "row_of", "failed_row", "MEASURES"]

log = logging.getLogger(__name__)

MEASURES = (
    "scenario",
    "agents",
    "status",
    "clean",
    "requests",
    "sent",
    "confirmed",
    "finished",
    "finish_mean_s",
    "finish_max_s",
    "finish_s",
    "mu_rho_max",
    "mu_rho",
    "violations",
    "pending",
    "verdict",
    "error",
)
"""The columns a case measures, after its id and parameters (docs/campaigns.md)."""


@dataclass(frozen=True)
class Task:
    """Everything a worker needs to run one case (picklable).

    Attributes
    ----------
    campaign
        The campaign.
    case
        The case.
    runs_dir
        Where to write the case's run files (``runs_dir/CASE``), or ``None``.
    timeout
        Seconds the case may take, or ``None``.
    base
        The base scenario file's text (read once by the sweep and sent with each case,
        so that a worker on another machine needs no copy of the file).
    """

    campaign: Campaign
    case: Case
    runs_dir: str | None = None
    timeout: float | None = None
    base: str | None = None


class CaseTimeout(BaseException):
    """A case ran past its ``--case-timeout``.

    A ``BaseException``, as ``KeyboardInterrupt`` is: raised by the alarm wherever the case
    happens to be, it must not be taken for that code's own failure by an ``except
    Exception`` on the way (e.g. one that turns any error of Spot's into a formula error).
    """


def run_case(task: Task) -> dict[str, Any]:
    """Run one case and return its record: ``{"row": ..., "summary": ..., "verdict":
    ...}`` (summary and verdict ``None`` when the case failed).

    Parameters
    ----------
    task
        The case and its campaign.
    """
    t0 = time.perf_counter()
    case = task.case
    if task.timeout is not None and threading.current_thread() is not threading.main_thread():
        record = _run_in_child(task)  # no SIGALRM off the main thread (a Dask worker's task)
        record["row"]["wall_s"] = round(time.perf_counter() - t0, 3)
        return record
    fired: list[bool] = []
    try:
        with _deadline(task.timeout, fired):
            record = _run(task)
    except CaseTimeout:
        record = failed_row(case, "timeout", f"ran past the case timeout of {task.timeout:g} s")
    except Exception as err:  # noqa: BLE001 - a crashing case is a finding, not the end
        if fired:
            # the alarm went off inside code that turned it into an error of its own (an
            # extension module's import, say): the case still ran past its timeout
            record = failed_row(case, "timeout", f"ran past the case timeout of {task.timeout:g} s")
        elif isinstance(err, MascotError):
            record = failed_row(case, "error", str(err))
        else:
            log.debug("case %s raised", case.id, exc_info=True)
            record = failed_row(case, "error", f"{type(err).__name__}: {err}")
    record["row"]["wall_s"] = round(time.perf_counter() - t0, 3)
    return record


def _run(task: Task) -> dict[str, Any]:
    from ..scenario import parse_scenario
    from ..sim.run import write_outputs
    from ..sim.world import simulate
    from ..verify import verify_record

    campaign, case = task.campaign, task.case
    data = case_data(campaign, case.params, base_data(campaign, case.params, text=task.base))
    scenario = parse_scenario(data, source=f"{campaign.source}: case {case.id}")
    record = simulate(scenario)
    report = verify_record(record)
    summary = record.summary.to_json()
    if task.runs_dir is not None:
        write_outputs(record, Path(task.runs_dir) / case.id, figures=False)
    row = {"case": case.id, **case.params, **row_of(summary, report.verdict(), scenario)}
    return {"row": row, "summary": summary, "verdict": report.verdict()}


def row_of(summary: dict[str, Any], verdict: dict[str, Any], scenario: Any) -> dict[str, Any]:
    """The measured columns (:data:`MEASURES`) of one run.

    The one place a run becomes a row: ``summary`` is the run's ``summary.json`` object
    (``requests`` timeline, ``max_normalised_error``: the largest mu/rho of each formation,
    Eq. (5)), ``verdict`` that of :meth:`mascot.Report.verdict`, ``scenario`` the validated
    scenario.

    Parameters
    ----------
    summary
        The run's summary.
    verdict
        The verifier's verdict (Eqs. (7)-(9)).
    scenario
        The scenario run.

    Returns
    -------
    dict
        Counts of request rounds sent, confirmed and finished; per finished round the time
        from sent to finished (``finish_s``, JSON); the largest mu/rho per formation
        (``mu_rho``, JSON) and over all; violations and pending obligations; ``clean``:
        every round finished, no violation, every funnel held (mu/rho < 1).
    """
    rounds = summary["requests"]
    times = {
        q["round"]: round(q["finished_at"] - q["sent_at"], 6)
        for q in rounds
        if q["finished_at"] is not None and q["sent_at"] is not None
    }
    mu = {k: round(v, 6) for k, v in sorted(summary["max_normalised_error"].items())}
    worst = max(mu.values(), default=0.0)
    finished = sum(q["finished_at"] is not None for q in rounds)
    return {
        "scenario": scenario.name,
        "agents": len(scenario.agents),
        "status": "ok",
        "clean": finished == len(rounds) and verdict["violations"] == 0 and worst < 1.0,
        "requests": len(rounds),
        "sent": sum(q["sent_at"] is not None for q in rounds),
        "confirmed": sum(q["confirmed_at"] is not None for q in rounds),
        "finished": finished,
        "finish_mean_s": round(sum(times.values()) / len(times), 6) if times else None,
        "finish_max_s": max(times.values()) if times else None,
        "finish_s": json.dumps(times, sort_keys=True),
        "mu_rho_max": worst if mu else None,
        "mu_rho": json.dumps(mu),
        "violations": verdict["violations"],
        "pending": verdict["pending"],
        "verdict": verdict["status"],
        "error": "",
    }


def failed_row(case: Case, status: str, reason: str) -> dict[str, Any]:
    """The record of a case that did not run to the end.

    Parameters
    ----------
    case
        The case.
    status
        ``error`` (it raised), ``timeout`` or ``lost`` (its worker died, twice).
    reason
        Why, on one line.
    """
    row: dict[str, Any] = {"case": case.id, **case.params}
    row.update({k: None for k in MEASURES})
    row.update(status=status, clean=False, error=" ".join(reason.splitlines())[:500])
    return {"row": row, "summary": None, "verdict": None}


_CHILD = (
    "import pickle, sys; from mascot.campaign.execute import run_case; "
    "t = pickle.load(sys.stdin.buffer); "
    "sys.stdout.buffer.write(pickle.dumps(run_case(t)))"
)


def _run_in_child(task: Task) -> dict[str, Any]:
    """Run the case in a new interpreter, killed at the timeout (a thread cannot be
    stopped, and a Dask worker's daemon process may not fork children)."""
    inner = replace(task, timeout=None)
    try:
        done = subprocess.run(
            [sys.executable, "-c", _CHILD],
            input=pickle.dumps(inner),
            capture_output=True,
            timeout=task.timeout,
            check=False,
        )
    except subprocess.TimeoutExpired:
        return failed_row(task.case, "timeout", f"ran past the case timeout of {task.timeout:g} s")
    if done.returncode != 0:
        tail = done.stderr.decode("utf-8", "replace").strip().splitlines()[-1:] or [""]
        why = f"the case's process exited with status {done.returncode}: {tail[0]}"
        return failed_row(task.case, "error", why)
    record: dict[str, Any] = pickle.loads(done.stdout)
    return record


@contextlib.contextmanager
def _deadline(seconds: float | None, fired: list[bool]) -> Iterator[None]:
    """Raise :class:`CaseTimeout` in the block after ``seconds`` (SIGALRM; only in a
    process's main thread, as in a pool worker: elsewhere the caller enforces it), and
    note in ``fired`` that it did."""
    usable = (
        seconds is not None
        and hasattr(signal, "setitimer")
        and threading.current_thread() is threading.main_thread()
    )
    if not usable:
        yield
        return

    def _alarm(signum: int, frame: object) -> None:
        fired.append(True)
        raise CaseTimeout

    old = signal.signal(signal.SIGALRM, _alarm)
    signal.setitimer(signal.ITIMER_REAL, float(seconds))  # type: ignore[arg-type]
    try:
        yield
    finally:
        signal.setitimer(signal.ITIMER_REAL, 0.0)
        signal.signal(signal.SIGALRM, old)

"""A whole sweep: the campaign's cases run into one folder, resumable, one results table.

The folder holds ``campaign.json`` (what the rows come from), the journal ``rows.jsonl``
(:mod:`mascot.campaign.table`), ``results.csv`` and ``results.parquet``, and under
``runs/`` each case's run files when the campaign keeps them.
"""

from __future__ import annotations

import json
import logging
from collections.abc import Callable
from dataclasses import dataclass
from pathlib import Path
from typing import Any

from ..safe_input import parse_json, read_text
from .cases import Case, base_text, check_axes, expand, fingerprint
from .execute import Task
from .schema import Campaign, CampaignError
from .table import (
    CSV,
    JOURNAL,
    META,
    META_BYTES,
    Journal,
    atomic_write_bytes,
    columns,
    read_journal,
    write_table,
)

__all__ = ["Engine", "SweepResult", "run_campaign", "plan_sweep"]

log = logging.getLogger(__name__)


@dataclass(frozen=True)
class Engine:
    """Where the cases run.

    Attributes
    ----------
    workers
        Processes of the local pool (1: the sweep's own process), or of the local Dask
        cluster.
    dask
        Run on Dask: a ``LocalCluster`` unless ``scheduler`` is given.
    scheduler
        A Dask scheduler's address (``tcp://HOST:8786``).
    """

    workers: int = 1
    dask: bool = False
    scheduler: str | None = None


@dataclass(frozen=True)
class SweepResult:
    """What a sweep did.

    Attributes
    ----------
    rows
        One row per case, sorted by case id.
    ran
        Cases run by this call (the others were in the journal already).
    files
        The table's files.
    """

    rows: list[dict[str, Any]]
    ran: int
    files: list[Path]


def plan_sweep(
    campaign: Campaign, out: Path, *, resume: bool
) -> tuple[list[Case], dict[str, dict[str, Any]]]:
    """The cases and the records already written; checks and writes ``campaign.json``.

    Parameters
    ----------
    campaign
        The campaign.
    out
        The sweep's folder.
    resume
        Keep the journal's records (else a folder with a journal is refused).

    Raises
    ------
    CampaignError
        A value of an axis that the scenario's validator refuses
        (:func:`~mascot.campaign.cases.check_axes`); ``out`` holds another campaign's rows,
        or rows without ``resume``.
    """
    check_axes(campaign)
    cases = expand(campaign)
    meta = {
        "campaign": campaign.name,
        "source": campaign.source,
        "fingerprint": fingerprint(campaign),
        "cases": len(cases),
        "axes": list(cases[0].params) if cases else [],
    }
    if out.exists() and not out.is_dir():
        raise CampaignError(str(out), "", "--out: exists and is not a folder")
    if out.is_dir() and any(out.iterdir()) and not (out / META).exists():
        raise CampaignError(str(out), "", "--out: a folder that is neither empty nor a sweep's")
    try:
        out.mkdir(parents=True, exist_ok=True)
    except OSError as err:
        raise CampaignError(str(out), "", f"--out: cannot be made: {err.strerror}") from None
    held = read_journal(out / JOURNAL)
    if held and not resume:
        raise CampaignError(
            str(out), JOURNAL, f"holds {len(held)} rows already: pass --resume, or another --out"
        )
    if (out / META).exists():
        try:
            old = parse_json(read_text(out / META, META_BYTES))
        except (OSError, ValueError):
            old = {}
        if held and old.get("fingerprint") != meta["fingerprint"]:
            raise CampaignError(
                str(out),
                META,
                "its rows come from another campaign (or an edited one): use another --out",
            )
    atomic_write_bytes(out / META, (json.dumps(meta, indent=1) + "\n").encode())
    ids = {c.id for c in cases}
    return cases, {k: v for k, v in held.items() if k in ids}


def run_campaign(
    campaign: Campaign,
    out: str | Path,
    *,
    engine: Engine = Engine(),
    resume: bool = False,
    retry_failed: bool = False,
    timeout: float | None = None,
    on_record: Callable[[dict[str, Any], int, int], None] | None = None,
    on_start: Callable[[int, int], None] | None = None,
) -> SweepResult:
    """Run every case of ``campaign`` not yet in ``out``'s journal; write the table.

    Parameters
    ----------
    campaign
        The campaign.
    out
        The sweep's folder.
    engine
        Where to run the cases.
    resume
        Skip the cases whose rows the journal holds.
    retry_failed
        With ``resume``, run again the cases whose rows say they failed (``error``,
        ``timeout``, ``lost``); their new rows replace the old.
    timeout
        Seconds a case may take (default: the campaign's ``case_timeout``).
    on_record
        Called with each finished case's record, the number done and the total.
    on_start
        Called once before the first case runs, with the number of cases already done
        (in the journal) and the total.

    Returns
    -------
    SweepResult
    """
    out = Path(out)
    cases, held = plan_sweep(campaign, out, resume=resume)
    if retry_failed:
        held = {k: v for k, v in held.items() if v["row"]["status"] == "ok"}
    todo = [c for c in cases if c.id not in held]
    runs = str(out / "runs") if campaign.keep_runs else None
    limit = timeout if timeout is not None else campaign.case_timeout
    text = base_text(campaign) if campaign.base.scenario is not None else None
    tasks = [Task(campaign, c, runs, limit, text) for c in todo]
    journal = Journal(out / JOURNAL)
    done = [len(held)]
    if on_start is not None:
        on_start(len(held), len(cases))

    def record(rec: dict[str, Any]) -> None:
        journal.add(rec)
        held[rec["row"]["case"]] = rec
        done[0] += 1
        if on_record is not None:
            on_record(rec, done[0], len(cases))

    try:
        if engine.dask or engine.scheduler is not None:
            from .cluster import run_dask

            option = "--scheduler" if engine.scheduler is not None else "--dask"
            run_dask(
                tasks, record, scheduler=engine.scheduler, workers=engine.workers, option=option
            )
        elif engine.workers <= 1 or len(tasks) <= 1:
            from .pool import run_serial

            run_serial(tasks, record)
        else:
            from .pool import run_pool

            run_pool(tasks, min(engine.workers, len(tasks)), record)
    finally:
        journal.close()
    rows = [held[c.id]["row"] for c in cases]
    cols = columns(list(cases[0].params) if cases else [])
    files = write_table(out, rows, cols)
    log.info("%s: %d rows", out / CSV, len(rows))
    return SweepResult(rows=rows, ran=len(todo), files=files)

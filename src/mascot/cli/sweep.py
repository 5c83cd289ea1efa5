"""``mascot sweep``: run an experiment campaign (docs/campaigns.md) into one results table,
on every core, or on a Dask cluster; ``--report DIR`` draws its figures."""

from __future__ import annotations

import argparse
import sys
from pathlib import Path
from typing import Any

from .argtypes import positive_seconds

__all__ = ["configure", "run"]

DESCRIPTION = (
    "Run every case of a campaign file (a base scenario or the generator, the axes to "
    "vary, repetitions; docs/campaigns.md) as an independent task, on a process pool over "
    "every core (default), in this process (--workers 1) or on Dask (--dask, --scheduler), "
    "into DIR: one row per case in results.csv and results.parquet, appended to "
    "rows.jsonl as each case ends (--resume skips the cases written). A case that raises, "
    "runs past --case-timeout or whose worker dies is a failed row with its reason. "
    "--report DIR draws success rates and times against each axis. Exit status 1 when a "
    "case failed."
)


def _workers(text: str) -> int:
    try:
        value = int(text)
    except ValueError:
        raise argparse.ArgumentTypeError(f"{text!r} is not an integer") from None
    if not 1 <= value <= 4096:
        raise argparse.ArgumentTypeError(f"{text!r} is not a number of workers in [1, 4096]")
    return value


def configure(p: argparse.ArgumentParser) -> None:
    """Arguments of ``mascot sweep``.

    Parameters
    ----------
    p
        The subcommand's parser, to which its arguments are added.
    """
    p.description = DESCRIPTION
    p.add_argument("campaign", type=Path, nargs="?", help="campaign file (TOML)")
    p.add_argument("--out", type=Path, default=None, help="folder of the sweep's results")
    p.add_argument(
        "--workers",
        type=_workers,
        default=None,
        help="processes (default: every core; 1 runs the cases in this process)",
    )
    p.add_argument("--resume", action="store_true", help="skip the cases whose rows are written")
    p.add_argument(
        "--retry-failed",
        action="store_true",
        help="with --resume, run again the cases that failed (error, timeout, lost)",
    )
    p.add_argument(
        "--case-timeout",
        type=positive_seconds,
        default=None,
        metavar="S",
        help="seconds a case may take before it is recorded as failed (default: the campaign's)",
    )
    g = p.add_mutually_exclusive_group()
    g.add_argument(
        "--dask",
        action="store_true",
        help="run on a Dask LocalCluster of --workers processes (pip install 'mascot[cluster]')",
    )
    g.add_argument(
        "--scheduler",
        metavar="ADDRESS",
        default=None,
        help="run on the Dask cluster of this scheduler, e.g. tcp://HOST:8786",
    )
    p.add_argument(
        "--json",
        action="store_true",
        help="print one JSON object: cases, ran now, clean, failed, the table's files",
    )
    p.add_argument(
        "--dry-run",
        action="store_true",
        help="check the campaign and list its cases; run nothing",
    )
    p.add_argument(
        "--report",
        type=Path,
        default=None,
        metavar="DIR",
        help="draw the figures of the sweep in DIR into DIR/report (after running, if a "
        "campaign is given)",
    )


def run(args: argparse.Namespace) -> int:
    """``mascot sweep``: run the campaign, then print where the table is.

    Parameters
    ----------
    args
        The parsed command line.
    """
    from ..campaign.cases import check_axes, expand
    from ..campaign.schema import load_campaign
    from ..campaign.sweep import Engine, run_campaign

    if args.campaign is None:
        if args.report is None:
            print("mascot sweep: error: give a CAMPAIGN file, or --report DIR", file=sys.stderr)
            return 2
        return _report(args.report, args.quiet)
    if args.out is None and not args.dry_run:
        print("mascot sweep: error: --out DIR is required to run a campaign", file=sys.stderr)
        return 2
    campaign = load_campaign(args.campaign)
    if args.dry_run:
        check_axes(campaign)
        cases = expand(campaign)
        for c in cases:
            print(c.id, " ".join(f"{k}={v!r}" for k, v in c.params.items()))
        print(f"{len(cases)} cases", file=sys.stderr)
        return 0
    from ..campaign.pool import default_workers

    workers = args.workers or default_workers()
    engine = Engine(workers=workers, dask=args.dask, scheduler=args.scheduler)
    with _Progress(quiet=bool(args.quiet)) as progress:
        result = run_campaign(
            campaign,
            args.out,
            engine=engine,
            resume=args.resume or args.retry_failed,
            retry_failed=args.retry_failed,
            timeout=args.case_timeout,
            on_record=progress.update,
            on_start=progress.start,
        )
    failed = [r for r in result.rows if r["status"] != "ok"]
    clean = sum(bool(r["clean"]) for r in result.rows)
    if args.json:
        import json

        doc = {
            "cases": len(result.rows),
            "ran_now": result.ran,
            "clean": clean,
            "failed": len(failed),
            "files": [str(f) for f in result.files],
        }
        print(json.dumps(doc))
    elif not args.quiet:
        print(
            f"mascot: sweep: {len(result.rows)} cases ({result.ran} run now): "
            f"{len(result.rows) - len(failed)} ran, {clean} clean, {len(failed)} failed",
            file=sys.stderr,
        )
        for f in result.files:
            print(f)
    if args.report is not None:
        status = _report(args.report, args.quiet or args.json)
        if status:
            return status
    return 1 if failed else 0


def _report(folder: Path, quiet: int) -> int:
    from ..campaign.report import draw_report

    for f in draw_report(folder):
        if not quiet:
            print(f)
    return 0


class _Progress:
    """A rich progress bar on a terminal; a plain line per finished case otherwise."""

    def __init__(self, *, quiet: bool) -> None:
        self.quiet = quiet
        self.bar: Any = None
        self.task: Any = None

    def __enter__(self) -> _Progress:
        if not self.quiet and sys.stderr.isatty():
            from rich.progress import BarColumn, MofNCompleteColumn, Progress, TimeRemainingColumn

            self.bar = Progress(
                "[progress.description]{task.description}",
                BarColumn(),
                MofNCompleteColumn(),
                TimeRemainingColumn(),
                transient=True,
            )
            self.bar.start()
        return self

    def start(self, done: int, total: int) -> None:
        """Show the bar before the first case ends.

        Parameters
        ----------
        done, total
            Cases in the journal already, and in all.
        """
        if self.bar is not None:
            self.task = self.bar.add_task("sweep", total=total, completed=done)

    def update(self, record: dict[str, Any], done: int, total: int) -> None:
        """Show one finished case.

        Parameters
        ----------
        record
            The case's record.
        done, total
            Cases done (including those of the journal) and in all.
        """
        row = record["row"]
        if self.bar is not None:
            if self.task is None:
                self.task = self.bar.add_task("sweep", total=total, completed=done - 1)
            self.bar.update(self.task, completed=done, description=f"case {row['case']}")
            return
        if self.quiet:
            return
        what = row["status"]
        if what == "ok":
            what = f"ok {row['verdict']}{' clean' if row['clean'] else ''}"
        else:
            what = f"{what}: {row['error']}"
        wall = row.get("wall_s")
        took = "" if wall is None else f" ({wall:.1f} s)"
        print(
            f"mascot: sweep: case {row['case']} {what}{took} [{done}/{total}]",
            file=sys.stderr,
            flush=True,
        )

    def __exit__(self, *exc: object) -> None:
        if self.bar is not None:
            self.bar.stop()

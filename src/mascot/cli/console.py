"""What the commands print: tables, the verdict line, progress and status lines.

Shared by the in-process commands and the distributed runtime's (:mod:`mascot.cli.launch`).
Tables go to standard output; progress (a rich bar on a terminal) and plain status lines
(one per stage, when standard error is not a terminal) go to standard error, so that
``--json`` output stays one JSON object.
"""

from __future__ import annotations

import sys
import time
from collections.abc import Iterator
from contextlib import contextmanager
from typing import Any

__all__ = [
    "console",
    "print_requests",
    "print_verdict",
    "verdict_of",
    "Status",
    "seconds",
]


def console(quiet: bool = False) -> Any:
    """A rich console on standard output (``quiet``: prints nothing).

    Parameters
    ----------
    quiet
        Print nothing.
    """
    from rich.console import Console

    return Console(quiet=quiet)


def seconds(v: float | None) -> str:
    """``1.23 s``, or ``-`` for ``None``.

    Parameters
    ----------
    v
        A duration (s), or ``None``.
    """
    return "-" if v is None else f"{v:.2f} s"


def print_requests(summary: dict[str, Any], out: Any, title: str = "contingent requests") -> None:
    """The summary's request rounds as a table: sent, confirmed, finished.

    Parameters
    ----------
    summary
        summary.json's object (its ``requests``).
    out
        A rich console.
    title
        The table's title.
    """
    from rich.table import Table

    table = Table(title=title)
    for col in ("request", "from", "to", "kind", "sent", "confirmed", "finished"):
        table.add_column(col)
    for r in summary["requests"]:
        table.add_row(
            r["name"],
            r["from"],
            r["to"],
            r["kind"],
            *(seconds(r[k]) for k in ("sent_at", "confirmed_at", "finished_at")),
        )
    out.print(table)


def _undecided(report: Any) -> list[str]:
    """The checks no finite run decides (status ``pending``: a recurrence ``GF psi``, or an
    obligation open at the horizon), ``agent I NAME``."""
    return [
        f"agent {a.agent} {c.name}"
        for a in report.agents
        for c in a.checks
        if c.status == "pending"
    ]


def verdict_of(report: Any) -> dict[str, Any]:
    """The verdict of a :class:`~mascot.verify.report.Report` as JSON data: ``ok``, the
    number of violations, each violation's line, ``pending`` (the line of each obligation
    open at the horizon, as ``Report.pending`` and summary.json's ``pending`` count them)
    and ``undecided`` (the checks the finite run does not decide).

    Parameters
    ----------
    report
        A :class:`~mascot.verify.report.Report`.
    """
    return {
        "ok": report.ok,
        "violations": len(report.violations),
        "violation_lines": [v.format_line() for v in report.violations],
        "pending": [v.format_line() for v in report.pending],
        "undecided": _undecided(report),
    }


def print_verdict(report: Any, out: Any) -> None:
    """The verdict: violations listed, else the obligations pending at the horizon and the
    checks a finite run does not decide.

    Parameters
    ----------
    report
        What :func:`mascot.verify.verify_run` found.
    out
        A rich console.
    """
    undecided = _undecided(report)
    if report.ok:
        if not undecided and not report.pending:
            out.print("verify: every local task, service, formation and protocol rule holds")
            return
        n = len(report.pending)
        out.print(
            f"verify: no violation; {n} obligation(s) pending at the horizon:"
            if n
            else "verify: no violation; no obligation pending at the horizon"
        )
        for v in report.pending:
            out.print("  " + v.format_line(), markup=False)
        if undecided:
            out.print(
                f"{len(undecided)} check(s) undecided (a finite run cannot decide a "
                "recurrence or an open obligation; mascot verify shows which):",
            )
            out.print("  " + ", ".join(undecided), markup=False)
        return
    out.print(f"verify: {len(report.violations)} violation(s):")
    for v in report.violations:
        out.print("  " + v.format_line(), markup=False)


class Status:
    """Progress of a command's stages on standard error.

    On a terminal: a rich progress bar for the simulation (:meth:`simulation`) and a
    spinner per stage. Elsewhere (a pipe, a log file, CI): one plain line when a stage
    starts, ``mascot: <stage> ...``, and one when it ends with its wall time. Nothing when
    ``quiet``.

    Parameters
    ----------
    quiet
        Print nothing.
    tty
        Force terminal (``True``) or plain (``False``) output; default: ask standard error.
    """

    def __init__(self, quiet: bool = False, tty: bool | None = None) -> None:
        self.quiet = quiet
        self.tty = sys.stderr.isatty() if tty is None else tty

    def line(self, text: str) -> None:
        """One plain status line (also on a terminal).

        Parameters
        ----------
        text
            The line.
        """
        if not self.quiet:
            print(f"mascot: {text}", file=sys.stderr, flush=True)

    @contextmanager
    def stage(self, text: str, *, spinner: bool = True) -> Iterator[None]:
        """A stage: a spinner on a terminal, a start and an end line elsewhere.

        Parameters
        ----------
        text
            What the stage does.
        spinner
            Show a spinner on a terminal; ``False`` when the stage draws its own progress
            bar (rich allows one live display at a time): then the plain lines are printed.
        """
        if self.quiet:
            yield
            return
        t0 = time.perf_counter()
        if self.tty and spinner:
            from rich.console import Console

            with Console(stderr=True).status(text):
                yield
            return
        self.line(f"{text} ...")
        yield
        self.line(f"{text}: done in {time.perf_counter() - t0:.2f} s")

    @contextmanager
    def simulation(self, horizon: float, label: str) -> Iterator[Any]:
        """A stage with a ``callback(t)`` for the simulated time ``t`` (seconds).

        On a terminal a rich bar (simulated seconds of ``horizon``, time remaining);
        elsewhere a start and an end line.

        Parameters
        ----------
        horizon
            The simulated horizon (s).
        label
            The stage's name.
        """
        if self.quiet:
            yield lambda t: None
            return
        if not self.tty:
            # The start line waits for the first tick: an error while the agents plan
            # (before the first step) stays the only line on standard error.
            t0 = time.perf_counter()
            started: list[float] = []

            def first(t: float) -> None:
                if not started:
                    started.append(t)
                    self.line(f"{label} ({horizon:g} s simulated) ...")

            yield first
            self.line(f"{label}: done in {time.perf_counter() - t0:.2f} s")
            return
        from rich.console import Console
        from rich.progress import BarColumn, Progress, TextColumn, TimeRemainingColumn

        bar = Progress(
            TextColumn("{task.description}"),
            BarColumn(),
            TextColumn("{task.completed:.1f}/{task.total:.1f} s"),
            TimeRemainingColumn(),
            transient=True,
            console=Console(stderr=True),
        )
        task = bar.add_task(label, total=horizon)
        with bar:
            yield lambda t: bar.update(task, completed=min(t, horizon))

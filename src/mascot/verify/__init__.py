"""Trajectory-level verification of a run against the specification (7)-(9) of the paper.

``verify_run(run_dir)`` reads only the files of docs/outputs.md and judges, per agent, the
local task ``phi_i^1`` on the region trace (dwell-time rule, three-valued finite-trace
semantics by Spot), every confirmed service (8), every formation (9) with ``h_ij``
recomputed from the trajectories, and the protocol of Section IV-C. docs/verification.md
is the user's guide.

Modules, one job each: :mod:`~mascot.verify.context` (the run with the scenario's
parameters, and the tolerances), :mod:`~mascot.verify.scenario_fields` (the fields the
checks read), :mod:`~mascot.verify.rounds` (request rounds), :mod:`~mascot.verify.delays`
(a distributed run's claimed message delay), :mod:`~mascot.verify.trace` (samples to
region trace), :mod:`~mascot.verify.progress` (when a task was met),
:mod:`~mascot.verify.local`, :mod:`~mascot.verify.services`,
:mod:`~mascot.verify.formations` (checks 1-3), :mod:`~mascot.verify.protocol` (check 4,
over :mod:`~mascot.verify.protocol_state`, with :mod:`~mascot.verify.messages`,
:mod:`~mascot.verify.requests_sent`, :mod:`~mascot.verify.replies`),
:mod:`~mascot.verify.kinematics` (the trajectory against the scenario),
:mod:`~mascot.verify.consistency` (files against each other),
:mod:`~mascot.verify.precision` (the rounding the files carry),
:mod:`~mascot.verify.field` (a field run's clock assumption),
:mod:`~mascot.verify.specification` (summary.json's scenario against the original file),
:mod:`~mascot.verify.report` (the result values), :mod:`~mascot.verify.run` (the driver).
"""

from __future__ import annotations

import json
import sys
from pathlib import Path

from .context import Tolerances
from .report import AgentResult, CheckResult, Report, Violation
from .run import verify_record, verify_run

__all__ = [
    "verify_run",
    "verify_record",
    "main_verify",
    "Report",
    "AgentResult",
    "CheckResult",
    "Violation",
    "Tolerances",
    "EXIT_OK",
    "EXIT_VIOLATED",
    "EXIT_UNREADABLE",
]

EXIT_OK = 0
"""Nothing violated (obligations open at the horizon are pending, not violated)."""
EXIT_VIOLATED = 1
"""At least one violation (the report lists them); with ``--strict`` also a pending one."""
EXIT_UNREADABLE = 2
"""Unreadable input: the CLI's status for a :class:`~mascot.errors.RunDirError`."""


def main_verify(
    run_dir: Path,
    as_json: bool,
    *,
    scenario: Path | None = None,
    strict: bool = False,
    tolerances: Tolerances | None = None,
) -> int:
    """Verify ``run_dir``, print the report (text, or one JSON object) and return the status.

    Parameters
    ----------
    run_dir
        The run directory.
    as_json
        Print :meth:`Report.to_dict` as one JSON object instead of the text report.
    scenario
        The original scenario file (``mascot verify --scenario``): differences from
        summary.json's scenario are findings, and the run is judged against the original.
    strict
        Treat obligations pending at the horizon as failures (``--strict``).
    tolerances
        The slack of the comparisons (``--tolerance NAME=VALUE``); default
        :class:`Tolerances`.

    Returns
    -------
    int
        :data:`EXIT_OK` (0) when nothing is violated (obligations may be pending),
        :data:`EXIT_VIOLATED` (1) otherwise, or with ``strict`` when one is pending.

    Raises
    ------
    RunDirError
        Unreadable input; the CLI turns it into one line and exit status 2.
    """
    report = verify_run(run_dir, scenario=scenario, tolerances=tolerances)
    if as_json:
        sys.stdout.write(json.dumps(report.to_dict(), allow_nan=False) + "\n")
    else:
        sys.stdout.write(report.format_text() + "\n")
    if not report.ok or (strict and report.pending):
        return EXIT_VIOLATED
    return EXIT_OK

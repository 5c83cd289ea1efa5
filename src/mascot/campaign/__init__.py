"""Experiment campaigns (``mascot sweep``, docs/campaigns.md): one method over many cases.

A campaign file names a base (a scenario file or the generator), the axes to vary (any
scenario field by its dotted path, the generator's arguments) and repetitions;
:func:`expand` turns it into independent cases, :func:`run_case` runs one (deterministic:
the same case gives the same row wherever it runs), :func:`run_campaign` runs them all
on a process pool or a Dask cluster into one results table, and :func:`draw_report`
plots success rates and times against each axis.

Modules: ``schema`` (the file), ``cases`` (expansion, the scenario of a case),
``execute`` (one case, its row), ``pool`` and ``cluster`` (where cases run), ``table``
(journal and table), ``sweep`` (a whole sweep), ``report`` (figures).
"""

from __future__ import annotations

from .cases import Case, expand
from .execute import Task, row_of, run_case
from .schema import Campaign, CampaignError, load_campaign, parse_campaign
from .sweep import Engine, SweepResult, run_campaign

__all__ = [
    "Campaign",
    "CampaignError",
    "load_campaign",
    "parse_campaign",
    "Case",
    "expand",
    "Task",
    "run_case",
    "row_of",
    "Engine",
    "SweepResult",
    "run_campaign",
    "draw_report",
]


def __getattr__(name: str) -> object:
    """:func:`draw_report` on first use (it imports matplotlib)."""
    if name == "draw_report":
        from .report import draw_report

        return draw_report
    raise AttributeError(f"module {__name__!r} has no attribute {name!r}")

"""``mascot sweep --report DIR``: per axis, the success rate and the times with their spread.

For each axis the cases are grouped by its value (over every value of the other axes):
the share of clean cases with its Wilson 95 % interval, and the median and quartiles of
the time to finish a request (per case, the mean over its finished rounds), of the largest
``mu/rho`` and of the wall time. The numbers go to ``report/AXIS.csv``, the figures
(:mod:`mascot.viz.campaign`) to ``report/AXIS.png``, and every axis's table in Markdown
to ``report/summary.md``.
"""

from __future__ import annotations

import math
import re
import statistics
from collections.abc import Sequence
from pathlib import Path
from typing import Any

from ..safe_input import parse_json, read_text
from .schema import CampaignError
from .table import JOURNAL, META, META_BYTES, atomic_write_bytes, csv_text, read_journal

__all__ = [
    "REPORT_DIR",
    "STAT_COLUMNS",
    "axis_stats",
    "wilson",
    "quartiles",
    "markdown",
    "draw_report",
]

REPORT_DIR = "report"

STAT_COLUMNS = (
    "value",
    "cases",
    "ran",
    "clean",
    "rate",
    "rate_low",
    "rate_high",
    "finish_median_s",
    "finish_q1_s",
    "finish_q3_s",
    "mu_rho_median",
    "mu_rho_q1",
    "mu_rho_q3",
    "wall_median_s",
)
"""The columns of ``report/AXIS.csv``, one row per value of the axis."""


def wilson(successes: int, n: int, z: float = 1.959964) -> tuple[float, float]:
    """The Wilson score interval of a proportion (95 % by default).

    Parameters
    ----------
    successes
        Cases that succeeded.
    n
        Cases in all (0 gives ``(nan, nan)``).
    z
        The normal quantile.
    """
    if n == 0:
        return (math.nan, math.nan)
    p = successes / n
    d = 1 + z * z / n
    mid = (p + z * z / (2 * n)) / d
    half = z * math.sqrt(p * (1 - p) / n + z * z / (4 * n * n)) / d
    return (max(0.0, mid - half), min(1.0, mid + half))


def quartiles(values: Sequence[float]) -> tuple[float | None, float | None, float | None]:
    """Median, first and third quartile (``None`` for no values).

    Parameters
    ----------
    values
        The sample.
    """
    xs = sorted(values)
    if not xs:
        return (None, None, None)
    if len(xs) == 1:
        return (xs[0], xs[0], xs[0])
    q1, med, q3 = statistics.quantiles(xs, n=4, method="inclusive")
    return (med, q1, q3)


def _order(values: list[Any]) -> list[Any]:
    if all(isinstance(v, int | float) and not isinstance(v, bool) for v in values):
        return sorted(values)
    return values  # as they first appear


def axis_stats(rows: Sequence[dict[str, Any]], axis: str) -> list[dict[str, Any]]:
    """The statistics of :data:`STAT_COLUMNS` for each value of ``axis``.

    Parameters
    ----------
    rows
        The sweep's rows.
    axis
        The axis (a column of the rows).
    """
    seen: list[Any] = []
    for r in rows:
        if r.get(axis) not in seen:
            seen.append(r.get(axis))
    out = []
    for v in _order(seen):
        mine = [r for r in rows if r.get(axis) == v]
        ran = [r for r in mine if r["status"] == "ok"]
        clean = sum(bool(r["clean"]) for r in mine)
        low, high = wilson(clean, len(mine))
        fin = quartiles([r["finish_mean_s"] for r in ran if r["finish_mean_s"] is not None])
        mu = quartiles([r["mu_rho_max"] for r in ran if r["mu_rho_max"] is not None])
        wall = quartiles([r["wall_s"] for r in mine if r.get("wall_s") is not None])
        out.append(
            {
                "value": v,
                "cases": len(mine),
                "ran": len(ran),
                "clean": clean,
                "rate": clean / len(mine),
                "rate_low": low,
                "rate_high": high,
                "finish_median_s": fin[0],
                "finish_q1_s": fin[1],
                "finish_q3_s": fin[2],
                "mu_rho_median": mu[0],
                "mu_rho_q1": mu[1],
                "mu_rho_q3": mu[2],
                "wall_median_s": wall[0],
            }
        )
    return out


def _file_name(axis: str) -> str:
    return re.sub(r"[^A-Za-z0-9_.-]", "_", axis)


def draw_report(folder: str | Path) -> list[Path]:
    """Write ``report/AXIS.csv`` and ``report/AXIS.png`` for each axis of the sweep in
    ``folder``.

    Parameters
    ----------
    folder
        A sweep's folder (``campaign.json``, ``rows.jsonl``).

    Returns
    -------
    list of Path
        The files written.

    Raises
    ------
    CampaignError
        ``folder`` holds no sweep.
    """
    from ..viz.campaign import axis_figure

    out = Path(folder)
    try:
        meta = parse_json(read_text(out / META, META_BYTES))
        axes = list(meta["axes"])
    except (OSError, ValueError, KeyError, TypeError):
        raise CampaignError(str(out), META, "no sweep here (missing or unreadable)") from None
    rows = [rec["row"] for _, rec in sorted(read_journal(out / JOURNAL).items())]
    if not rows:
        raise CampaignError(str(out), JOURNAL, "no finished case yet")
    (out / REPORT_DIR).mkdir(exist_ok=True)
    written = []
    md = [f"# {meta.get('campaign', '')}: {len(rows)} cases", ""]
    for axis in axes:
        stats = axis_stats(rows, axis)
        md += [f"## {axis}", "", markdown(stats, axis), ""]
        base = out / REPORT_DIR / _file_name(axis)
        csv_path = base.with_name(base.name + ".csv")
        atomic_write_bytes(csv_path, csv_text(stats, STAT_COLUMNS).encode())
        written.append(csv_path)
        title = f"{meta.get('campaign', '')}: {len(rows)} cases"
        written.append(axis_figure(stats, axis, base.with_name(base.name + ".png"), title=title))
    summary = out / REPORT_DIR / "summary.md"
    atomic_write_bytes(summary, "\n".join(md).encode())
    written.append(summary)
    return written


def _num(v: float | None, digits: int = 2) -> str:
    return "-" if v is None or v != v else f"{v:.{digits}f}"


def markdown(stats: Sequence[dict[str, Any]], axis: str) -> str:
    """The statistics of one axis as a Markdown table (for a paper's or the docs' tables).

    Parameters
    ----------
    stats
        :func:`axis_stats` of the axis.
    axis
        Its name (the first column's header).
    """
    lines = [
        f"| {axis} | cases | ran | clean | clean rate (95 % interval) "
        "| time to finish (s), median [quartiles] | largest mu/rho, median [quartiles] |",
        "| --- | --- | --- | --- | --- | --- | --- |",
    ]
    for s in stats:
        fin = f"{_num(s['finish_median_s'])} [{_num(s['finish_q1_s'])}, {_num(s['finish_q3_s'])}]"
        mu = f"{_num(s['mu_rho_median'], 3)} [{_num(s['mu_rho_q1'], 3)}, {_num(s['mu_rho_q3'], 3)}]"
        rate = f"{_num(s['rate'])} [{_num(s['rate_low'])}, {_num(s['rate_high'])}]"
        cells = [s["value"], s["cases"], s["ran"], s["clean"], rate, fin, mu]
        lines.append("| " + " | ".join(str(c) for c in cells) + " |")
    return "\n".join(lines)

"""The figures of a campaign (``mascot sweep --report``): against one axis, the success rate
with its 95 % interval, and the time to finish a request and the largest ``mu/rho`` as
median with the interquartile range."""

from __future__ import annotations

from collections.abc import Sequence
from pathlib import Path
from typing import Any

from .common import new_figure, save_figure

__all__ = ["axis_figure"]


def axis_figure(
    stats: Sequence[dict[str, Any]], axis: str, path: str | Path, *, title: str = ""
) -> Path:
    """Draw three panels against ``axis`` and write them to ``path``.

    Parameters
    ----------
    stats
        One entry per value of the axis, as :func:`mascot.campaign.report.axis_stats`
        gives them.
    axis
        The axis's name (the x label).
    path
        The image file (its extension picks the format).
    title
        The figure's title.

    Returns
    -------
    Path
        The file written.
    """
    values = [s["value"] for s in stats]
    numeric = all(isinstance(v, int | float) and not isinstance(v, bool) for v in values)
    xs: list[float] = [float(v) for v in values] if numeric else list(range(len(values)))
    fig = new_figure((11.0, 3.4), layout="constrained")
    panels = fig.subplots(1, 3)
    rate, low, high = (
        [s["rate"] for s in stats],
        [s["rate_low"] for s in stats],
        [s["rate_high"] for s in stats],
    )
    ax = panels[0]
    ax.errorbar(
        xs,
        rate,
        yerr=[
            [r - lo for r, lo in zip(rate, low, strict=True)],
            [hi - r for r, hi in zip(rate, high, strict=True)],
        ],
        fmt="o-",
        capsize=3,
    )
    ax.set_ylim(-0.05, 1.05)
    ax.set_ylabel("clean cases (95 % interval)")
    _band(panels[1], xs, stats, "finish", "time to finish a request (s)")
    _band(panels[2], xs, stats, "mu_rho", "largest mu/rho")
    panels[2].axhline(1.0, color="0.5", lw=0.8, ls="--")
    for ax in panels:
        ax.set_xlabel(axis)
        ax.grid(alpha=0.3)
        if not numeric:
            ax.set_xticks(xs, [str(v) for v in values])
    if title:
        fig.suptitle(title)
    return save_figure(fig, path)


def _band(
    ax: Any, xs: Sequence[float], stats: Sequence[dict[str, Any]], key: str, label: str
) -> None:
    suffix = "_s" if key == "finish" else ""
    pts = [
        (x, s[f"{key}_median{suffix}"], s[f"{key}_q1{suffix}"], s[f"{key}_q3{suffix}"])
        for x, s in zip(xs, stats, strict=True)
        if s[f"{key}_median{suffix}"] is not None
    ]
    if pts:
        x, med, q1, q3 = zip(*pts, strict=True)
        ax.fill_between(x, q1, q3, alpha=0.25, label="quartiles")
        ax.plot(x, med, "o-", label="median")
        ax.legend(fontsize="small")
    ax.set_ylabel(label)

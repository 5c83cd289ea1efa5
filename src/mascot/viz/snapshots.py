"""Snapshot panels of a run, like the paper's Figure 3.

Each panel shows the workspace circle, the regions as labelled disks, every agent's
trajectory from the start up to the panel's time, the agents at that time with their ids,
and a dashed line from leader to follower of each formation active at that time.

Artists carry ``gid`` tags so tests and scripts can find them without reading pixels:
``trajectory:<agent>``, ``agent:<agent>``, ``start:<agent>``, ``formation:<request>:<round>``.
"""

from __future__ import annotations

import logging
import math
from collections.abc import Sequence
from pathlib import Path

from matplotlib.artist import Artist
from matplotlib.axes import Axes
from matplotlib.figure import Figure
from matplotlib.lines import Line2D
from matplotlib.text import Text

from ..runfiles import RunRecord
from .common import agent_colors, draw_workspace, format_time, new_figure, save_figure
from .intervals import Engagement, engagements

__all__ = ["SNAPSHOT_TIMES", "Scene", "snapshot_panels", "clamp_time"]

log = logging.getLogger(__name__)

SNAPSHOT_TIMES: tuple[float, ...] = (4.2, 10.5, 17.0, 20.0)
"""The times of the paper's Figure 3 (s)."""


def clamp_time(run: RunRecord, t: float) -> float:
    """``t`` clamped to the logged interval ``[run.t_start, run.t_end]``."""
    c = min(max(float(t), run.t_start), run.t_end)
    if c != t:
        log.info(
            "snapshot time %g s lies outside the run [%g, %g] s: using %g s",
            t,
            run.t_start,
            run.t_end,
            c,
        )
    return c


class Scene:
    """The drawable state of a run on one axes; :meth:`update` moves it to a time.

    Parameters
    ----------
    ax
        The axes to draw on.
    run
        The run.
    items
        The run's :func:`~mascot.viz.intervals.engagements` (computed when omitted).
    fontsize
        Base font size.
    """

    def __init__(
        self,
        ax: Axes,
        run: RunRecord,
        items: list[Engagement] | None = None,
        *,
        fontsize: float = 8,
    ) -> None:
        self.ax = ax
        self.run = run
        self.items = engagements(run) if items is None else items
        colors = agent_colors(run.agents)
        draw_workspace(ax, run, fontsize=fontsize)
        self.trails: dict[str, Line2D] = {}
        self.markers: dict[str, Line2D] = {}
        self.labels: dict[str, Text] = {}
        self.headings: dict[str, Line2D] = {}
        for a, tr in run.trajectories.items():
            if tr.theta is not None:  # a unicycle: a short line along its heading
                (self.headings[a],) = ax.plot(
                    [], [], "-", color="k", lw=1.4, gid=f"heading:{a}", zorder=6
                )
            c = colors[a]
            ax.plot([tr.x[0]], [tr.y[0]], "x", color=c, ms=4, gid=f"start:{a}")
            (self.trails[a],) = ax.plot(
                [], [], "-", color=c, lw=1.2, gid=f"trajectory:{a}", label=f"agent {a}"
            )
            (self.markers[a],) = ax.plot(
                [], [], "o", color=c, ms=7, mec="k", mew=0.6, gid=f"agent:{a}", zorder=5
            )
            self.labels[a] = ax.text(
                0, 0, a, fontsize=fontsize + 1, fontweight="bold", color=c, zorder=6
            )
        self.links: dict[Engagement, Line2D] = {}
        for e in self.items:
            if e.kind == "formation":
                (self.links[e],) = ax.plot(
                    [],
                    [],
                    "--",
                    color="k",
                    lw=1.0,
                    visible=False,
                    gid=f"formation:{e.name}:{e.round}",
                    zorder=4,
                )
        self.title = ax.set_title("", fontsize=fontsize + 2)

    def moving_artists(self) -> list[Artist]:
        """The artists :meth:`update` changes (trails, agents, labels, links, title)."""
        return [
            *self.trails.values(),
            *self.links.values(),
            *self.markers.values(),
            *self.labels.values(),
            *self.headings.values(),
            self.title,
        ]

    def update(self, t: float) -> None:
        """Show the run at time ``t``: trails up to ``t``, agents and formations at ``t``."""
        pos = {}
        for a, tr in self.run.trajectories.items():
            k = tr.index_at(t) if tr.t[0] <= t + 1e-9 else -1
            self.trails[a].set_data(tr.x[: k + 1], tr.y[: k + 1])
            kk = max(k, 0)
            pos[a] = (float(tr.x[kk]), float(tr.y[kk]))
            self.markers[a].set_data([pos[a][0]], [pos[a][1]])
            self.markers[a].set_marker("s" if tr.mode[kk] == "form" else "o")
            self.labels[a].set_position((pos[a][0] + 0.07, pos[a][1] + 0.07))
            if a in self.headings and tr.theta is not None:
                th = float(tr.theta[kk])
                if th == th:  # not NaN
                    x0, y0 = pos[a]
                    self.headings[a].set_data(
                        [x0, x0 + 0.15 * math.cos(th)], [y0, y0 + 0.15 * math.sin(th)]
                    )
        for e, line in self.links.items():
            on = e.start <= t + 1e-9 and t <= e.end + 1e-9
            on = on and e.requester in pos and e.server in pos
            line.set_visible(on)
            if on:
                (xl, yl), (xf, yf) = pos[e.requester], pos[e.server]
                line.set_data([xl, xf], [yl, yf])
        self.title.set_text(format_time(t))


def _grid(n: int) -> tuple[int, int]:
    cols = n if n <= 2 else (2 if n == 4 else 3)
    return math.ceil(n / cols), cols


def snapshot_panels(
    run: RunRecord,
    times: Sequence[float] = SNAPSHOT_TIMES,
    path: str | Path | None = None,
    *,
    dpi: float = 150,
) -> Figure:
    """Panels of the run at the given times (the paper's Figure 3).

    Parameters
    ----------
    run
        A run read by :func:`mascot.runfiles.load_run`.
    times
        Panel times (s). Times beyond the run's end (or before its start) are clamped to it.
    path
        When given, the figure is written there (atomically; format from the extension).
    dpi
        Resolution of the written file.

    Returns
    -------
    Figure
        One axes per time, in order; see the module docstring for the artists' ``gid``.
    """
    if not times:
        raise ValueError("snapshot_panels: `times` is empty")
    rows, cols = _grid(len(times))
    fig = new_figure((3.6 * cols, 3.6 * rows + 0.5), layout="constrained")
    axes = fig.subplots(rows, cols, squeeze=False).ravel()
    items = engagements(run)
    scene = None
    for ax, t in zip(axes, times, strict=False):
        scene = Scene(ax, run, items)
        scene.update(clamp_time(run, t))
    for ax in axes[len(times) :]:
        ax.set_visible(False)
    if scene is not None:
        handles = list(scene.trails.values())
        fig.legend(
            handles,
            [h.get_label() for h in handles],
            loc="outside lower center",
            ncols=min(len(handles), 6),
            fontsize=8,
            frameon=False,
        )
    if path is not None:
        save_figure(fig, path, dpi=dpi)
    return fig

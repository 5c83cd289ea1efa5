"""Snapshot panels of a run, like the paper's Figure 3.

Each panel shows the workspace circle, the regions as labelled disks, every agent's
trajectory from the start up to the panel's time (the last ``trail_window`` seconds solid,
what came before faded), the agents at that time with their ids, a dashed line from leader
to follower of each formation active at that time, and in the upper left corner the list of
requests being carried out at that time. A legend explains the markers.

Artists carry ``gid`` tags so tests and scripts can find them without reading pixels:
``trajectory:<agent>`` (the whole trail so far), ``trail:<agent>`` (its recent window),
``agent:<agent>``, ``label:<agent>``, ``start:<agent>``, ``formation:<request>:<round>``
and ``active`` (the list of active requests).
"""

from __future__ import annotations

import logging
import math
from collections.abc import Sequence
from pathlib import Path

import numpy as np
from matplotlib import patheffects
from matplotlib.artist import Artist
from matplotlib.axes import Axes
from matplotlib.figure import Figure
from matplotlib.lines import Line2D
from matplotlib.text import Annotation, Text

from ..epsilons import TIME_EPS
from ..errors import ScenarioError
from ..run.record import RunRecord
from .common import (
    REGION_LABEL_GAP,
    agent_colors,
    draw_workspace,
    format_time,
    new_figure,
    save_figure,
    workspace_of,
)
from .intervals import Engagement, engagements
from .labels import Box, Candidate, around_disk, around_point, place

__all__ = [
    "SNAPSHOT_TIMES",
    "CASE_STUDY_NAME",
    "Scene",
    "snapshot_panels",
    "snapshot_times",
    "parse_snapshot_times",
    "trail_window",
    "legend_handles",
    "clamp_time",
]

log = logging.getLogger(__name__)

SNAPSHOT_TIMES: tuple[float, ...] = (4.2, 10.5, 17.0, 20.0)
"""The times of the paper's Figure 3 (s)."""

CASE_STUDY_NAME = "paper_case_study"
"""The scenario name of the case study (Section V), whose snapshots keep the paper's times."""

MAX_SNAPSHOTS = 12
"""At most this many panels in one snapshot figure."""

_TRAIL_ALPHA = 0.25  # opacity of the part of a trail older than the window
_LABEL_GAP = 7.0  # points from an agent's centre to the nearest place of its label
_MARKER_PT = 7.0  # marker size (points): the disk or square drawn for an agent
_ACTIVE_PER_ROW, _ACTIVE_ROWS = 5, 2  # the list of active requests: at most 2 rows of 5


def snapshot_times(run: RunRecord, n: int = 4) -> tuple[float, ...]:
    """The default snapshot times of a run.

    The case study (scenario ``paper_case_study`` with its 20 s horizon) keeps the paper's
    :data:`SNAPSHOT_TIMES`; any other run gets ``n`` times spread evenly over its logged
    interval, the last one at its end, rounded to 0.1 s.

    Parameters
    ----------
    run
        A run read by :func:`mascot.run.read.load_run`.
    n
        Number of panels (at least 1).

    Returns
    -------
    tuple of float
        Times in seconds, increasing.
    """
    if n < 1:
        raise ValueError(f"snapshot_times: need `n` >= 1, got {n}")
    horizon = run.summary.horizon
    if run.scenario.get("name") == CASE_STUDY_NAME and horizon == SNAPSHOT_TIMES[-1]:
        return SNAPSHOT_TIMES
    t0, t1 = run.t_start, run.t_end
    times = [round(t0 + (t1 - t0) * k / n, 1) for k in range(1, n + 1)]
    times[-1] = round(t1, 3)
    return tuple(dict.fromkeys(times))  # a very short run: no repeated panel


def parse_snapshot_times(text: str) -> tuple[float, ...]:
    """Read the value of ``--snapshots``: times in seconds separated by commas.

    Parameters
    ----------
    text
        For example ``"5,10,30"``.

    Returns
    -------
    tuple of float
        The times, in the order given.

    Raises
    ------
    ScenarioError
        One line naming ``--snapshots`` and what is wrong (not a number, negative, not
        finite, none given, more than :data:`MAX_SNAPSHOTS`).
    """
    parts = [p.strip() for p in text.split(",")]
    if not any(parts):
        raise ScenarioError("--snapshots", "", "give times in seconds, e.g. --snapshots 5,10,30")
    out = []
    for p in parts:
        try:
            t = float(p)
        except ValueError:
            raise ScenarioError(
                "--snapshots", "", f"{p!r} is not a time in seconds (e.g. --snapshots 5,10,30)"
            ) from None
        if not math.isfinite(t) or t < 0:
            raise ScenarioError("--snapshots", "", f"{p!r}: times must be finite and >= 0")
        out.append(t)
    if len(out) > MAX_SNAPSHOTS:
        raise ScenarioError(
            "--snapshots", "", f"{len(out)} times given, at most {MAX_SNAPSHOTS} panels"
        )
    return tuple(out)


def trail_window(run: RunRecord) -> float:
    """How many seconds of each trail are drawn solid (the rest is faded).

    An eighth of the run, at least 5 s: the case study's 20 s keep 5 s, a 300 s run 37.5 s.

    Parameters
    ----------
    run
        The run.
    """
    return max(5.0, (run.t_end - run.t_start) / 8)


def clamp_time(run: RunRecord, t: float) -> float:
    """``t`` clamped to the logged interval ``[run.t_start, run.t_end]``.

    Parameters
    ----------
    run
        The run.
    t
        Time (s).
    """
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


def legend_handles(window: float) -> list[Artist]:
    """Proxy artists explaining the markers of a snapshot (and the animation).

    Parameters
    ----------
    window
        The trail window (s), quoted in the legend.
    """
    grey = "0.3"
    return [
        Line2D([], [], ls="", marker="x", color=grey, ms=6, label="start"),
        Line2D([], [], ls="", marker="o", mfc="0.75", mec="k", ms=7, label="navigating (nav)"),
        Line2D([], [], ls="", marker="s", mfc="0.75", mec="k", ms=7, label="in formation (form)"),
        Line2D([], [], ls="--", color="k", lw=1.0, label="formation: leader - follower"),
        Line2D([], [], ls="-", color=grey, lw=1.6, label=f"trail: last {round(window, 1):g} s"),
        Line2D([], [], ls="-", color=grey, lw=1.0, alpha=_TRAIL_ALPHA, label="earlier trail"),
    ]


_SUBSCRIPT = str.maketrans(
    "0123456789,", "\u2080\u2081\u2082\u2083\u2084\u2085\u2086\u2087\u2088\u2089,"
)


def _short_label(e: Engagement) -> str:
    """``S₁₂`` with Unicode subscripts: no mathtext to parse on every frame."""
    letter = "S" if e.kind == "service" else "F"
    i, j = e.requester, e.server
    sub = f"{i}{j}" if len(i) == 1 and len(j) == 1 else f"{i},{j}"
    if sub.replace(",", "").isdigit():
        return letter + sub.translate(_SUBSCRIPT)
    return f"{letter}_{sub}"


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
    window
        Seconds of trail drawn solid (:func:`trail_window` when omitted).
    time_format
        Format of the time in the title, e.g. ``"{:.1f}"`` (default: as
        :func:`~mascot.viz.common.format_time`, up to 3 decimals).
    place_regions
        Move each region's name (above, below, right or left of its disk) to keep it clear
        of the agents at each :meth:`update`. The animation keeps them fixed above the disks,
        since it draws them once.

    Notes
    -----
    Labels never cover each other or a marker where there is room: at each :meth:`update`
    the region names (when ``place_regions``) and then the agent ids, in scenario order,
    take the first clear place of :mod:`mascot.viz.labels`.
    """

    def __init__(
        self,
        ax: Axes,
        run: RunRecord,
        items: list[Engagement] | None = None,
        *,
        fontsize: float = 8,
        window: float | None = None,
        time_format: str | None = None,
        place_regions: bool = False,
    ) -> None:
        self.ax = ax
        self.place_regions = place_regions
        self.time_format = time_format
        self.run = run
        self.items = engagements(run) if items is None else items
        self.window = trail_window(run) if window is None else float(window)
        self.colors = colors = agent_colors(run.agents)
        draw_workspace(ax, run, fontsize=fontsize)
        self._workspace = workspace_of(run)
        self._regions = [(c, r) for _, c, r in self._workspace[2]]
        region_labels = {t.get_gid(): t for t in ax.texts}
        self.region_labels: list[Annotation] = [
            t
            for name, _, _ in workspace_of(run)[2]
            if isinstance(t := region_labels.get(f"region_label:{name}"), Annotation)
        ]
        self.history: dict[str, Line2D] = {}
        self.trails: dict[str, Line2D] = {}
        self.markers: dict[str, Line2D] = {}
        self.labels: dict[str, Annotation] = {}
        self.headings: dict[str, Line2D] = {}
        outline = [patheffects.withStroke(linewidth=2.5, foreground="white")]
        for a, tr in run.trajectories.items():
            if tr.theta is not None:  # a unicycle: a short line along its heading
                (self.headings[a],) = ax.plot(
                    [], [], "-", color="k", lw=1.4, gid=f"heading:{a}", zorder=6
                )
            c = colors[a]
            ax.plot([tr.x[0]], [tr.y[0]], "x", color=c, ms=5, gid=f"start:{a}")
            (self.history[a],) = ax.plot(
                [], [], "-", color=c, lw=1.0, alpha=_TRAIL_ALPHA, gid=f"trajectory:{a}"
            )
            (self.trails[a],) = ax.plot(
                [], [], "-", color=c, lw=1.6, gid=f"trail:{a}", label=f"agent {a}"
            )
            (self.markers[a],) = ax.plot(
                [], [], "o", color=c, ms=7, mec="k", mew=0.6, gid=f"agent:{a}", zorder=5
            )
            self.labels[a] = ax.annotate(
                a,
                (float(tr.x[0]), float(tr.y[0])),
                xytext=(0.75 * _LABEL_GAP, 0.75 * _LABEL_GAP),
                textcoords="offset points",
                fontsize=fontsize + 1,
                fontweight="bold",
                color=c,
                zorder=6,
                gid=f"label:{a}",
                path_effects=outline,
                annotation_clip=False,
                in_layout=False,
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
        self.active: Text = ax.text(
            0.015,
            0.985,
            "",
            transform=ax.transAxes,
            ha="left",
            va="top",
            fontsize=fontsize,
            gid="active",
            zorder=7,
            bbox={"boxstyle": "round,pad=0.25", "fc": "white", "ec": "0.7", "alpha": 0.85},
        )
        self.title = ax.set_title("", fontsize=fontsize + 2)
        # a label's size never changes: measure each once (points, so any dpi can use it)
        renderer = ax.figure.canvas.get_renderer()  # type: ignore[attr-defined]
        to_pt = 72.0 / ax.figure.dpi
        self._sizes: dict[Text, tuple[float, float]] = {}
        for text in (*self.labels.values(), *self.region_labels):
            ext = text.get_window_extent(renderer)
            self._sizes[text] = (ext.width * to_pt, ext.height * to_pt)

    def moving_artists(self) -> list[Artist]:
        """The artists :meth:`update` changes (trails, agents, labels, links, lists, title)."""
        return [
            *self.history.values(),
            *self.trails.values(),
            *self.links.values(),
            *self.markers.values(),
            *self.labels.values(),
            self.active,
            *self.headings.values(),
            self.title,
        ]

    def active_at(self, t: float) -> list[Engagement]:
        """The request rounds being carried out at ``t`` (confirmed, not yet finished).

        Parameters
        ----------
        t
            Time (s).
        """
        return [e for e in self.items if e.start <= t + TIME_EPS and t <= e.end + TIME_EPS]

    def update(self, t: float) -> None:
        """Show the run at time ``t``: trails up to ``t``, agents and requests at ``t``.

        Parameters
        ----------
        t
            Time (s).
        """
        pos = {}
        for a, tr in self.run.trajectories.items():
            k = tr.index_at(t) if tr.t[0] <= t + TIME_EPS else -1
            self.history[a].set_data(tr.x[: k + 1], tr.y[: k + 1])
            k0 = int(np.searchsorted(tr.t, t - self.window - TIME_EPS, side="left"))
            k0 = min(k0, max(k, 0))
            self.trails[a].set_data(tr.x[k0 : k + 1], tr.y[k0 : k + 1])
            kk = max(k, 0)
            pos[a] = (float(tr.x[kk]), float(tr.y[kk]))
            self.markers[a].set_data([pos[a][0]], [pos[a][1]])
            self.markers[a].set_marker("s" if tr.mode[kk] == "form" else "o")
            if a in self.headings and tr.theta is not None:
                th = float(tr.theta[kk])
                if th == th:  # not NaN
                    x0, y0 = pos[a]
                    self.headings[a].set_data(
                        [x0, x0 + 0.15 * math.cos(th)], [y0, y0 + 0.15 * math.sin(th)]
                    )
        active = self.active_at(t)
        for e, line in self.links.items():
            on = e in active and e.requester in pos and e.server in pos
            line.set_visible(on)
            if on:
                (xl, yl), (xf, yf) = pos[e.requester], pos[e.server]
                line.set_data([xl, xf], [yl, yf])
        names = [_short_label(e) for e in active]
        shown = names[: _ACTIVE_PER_ROW * _ACTIVE_ROWS]
        rows = [
            " ".join(shown[k : k + _ACTIVE_PER_ROW]) for k in range(0, len(shown), _ACTIVE_PER_ROW)
        ]
        if len(names) > len(shown):
            rows[-1] += f" +{len(names) - len(shown)} more"
        self.active.set_text("active: " + ("\n".join(rows) if rows else "none"))
        self._place_labels(pos)
        if self.time_format is None:
            self.title.set_text(format_time(t))
        else:
            self.title.set_text(f"t = {self.time_format.format(t)} s")

    def _place_labels(self, pos: dict[str, tuple[float, float]]) -> None:
        """Region names (when they move), then agent ids: each at its first clear place."""
        ax = self.ax
        scale = ax.figure.dpi / 72.0
        bounds: Box = tuple(ax.bbox.extents)  # type: ignore[assignment]
        agents = list(pos)
        px = ax.transData.transform(np.array([pos[a] for a in agents], dtype=float).reshape(-1, 2))
        half = (_MARKER_PT / 2 + 1.0) * scale  # the marker, its edge and a pixel of air
        obstacles: list[Box] = [(x - half, y - half, x + half, y + half) for x, y in px]
        renderer = ax.figure.canvas.get_renderer()  # type: ignore[attr-defined]
        pad = (0.25 * float(self.active.get_fontsize()) + 1.5) * scale  # the box drawn around it
        a0, b0, a1, b1 = self.active.get_window_extent(renderer).extents
        obstacles.append((a0 - pad, b0 - pad, a1 + pad, b1 + pad))
        obstacles += self._link_boxes(scale)
        obstacles += self._boundary_boxes(scale)
        to_data = ax.transData.inverted()
        for (c, r), label in zip(self._regions, self.region_labels, strict=False):
            size = self._size_px(label, scale)
            centre = ax.transData.transform(c)
            radius = float(ax.transData.transform((c[0] + r, c[1]))[0] - centre[0])
            places = around_disk((float(centre[0]), float(centre[1])), radius, REGION_LABEL_GAP)
            if not self.place_regions:
                places = places[:1]  # fixed above the disk
            k, box = place(size, places, obstacles, bounds, scale)
            if self.place_regions:
                anchor, cand = places[k]
                self._put(label, tuple(to_data.transform(anchor)), cand)
            obstacles.append(box)
        spots = around_point(_LABEL_GAP)
        for n, a in enumerate(agents):
            label = self.labels[a]
            size = self._size_px(label, scale)
            anchor = (float(px[n][0]), float(px[n][1]))
            k, box = place(size, [(anchor, c) for c in spots], obstacles, bounds, scale)
            self._put(label, pos[a], spots[k])
            obstacles.append(box)

    def _link_boxes(self, scale: float) -> list[Box]:
        """Small boxes along every formation line drawn, so no label sits on a line."""
        out: list[Box] = []
        half = 1.0 * scale
        for line in self.links.values():
            if not line.get_visible():
                continue
            ends = self.ax.transData.transform(
                np.column_stack((line.get_xdata(), line.get_ydata())).astype(float)
            )
            (x0, y0), (x1, y1) = ends[0], ends[-1]
            n = max(2, int(math.hypot(x1 - x0, y1 - y0) / (2 * half)) + 1)
            for u in np.linspace(0.0, 1.0, n):
                x, y = x0 + u * (x1 - x0), y0 + u * (y1 - y0)
                out.append((x - half, y - half, x + half, y + half))
        return out

    def _boundary_boxes(self, scale: float) -> list[Box]:
        """Small boxes along the workspace's circle, so no name is struck through by it."""
        (cx, cy), radius, _ = self._workspace
        centre = self.ax.transData.transform((cx, cy))
        r_px = float(self.ax.transData.transform((cx + radius, cy))[0] - centre[0])
        half = 1.0 * scale
        n = max(8, int(2 * math.pi * r_px / (2 * half)))
        u = np.linspace(0.0, 2 * math.pi, n, endpoint=False)
        xs, ys = centre[0] + r_px * np.cos(u), centre[1] + r_px * np.sin(u)
        return [(x - half, y - half, x + half, y + half) for x, y in zip(xs, ys, strict=True)]

    def _size_px(self, text: Text, scale: float) -> tuple[float, float]:
        w, h = self._sizes[text]
        return w * scale, h * scale

    @staticmethod
    def _put(label: Annotation, xy: tuple[float, float], c: Candidate) -> None:
        label.xy = xy
        label.set_position((c.dx, c.dy))
        label.set_horizontalalignment(c.ha)
        label.set_verticalalignment(c.va)


def _grid(n: int) -> tuple[int, int]:
    cols = n if n <= 2 else (2 if n == 4 else 3)
    return math.ceil(n / cols), cols


def snapshot_panels(
    run: RunRecord,
    times: Sequence[float] | None = None,
    path: str | Path | None = None,
    *,
    dpi: float = 150,
) -> Figure:
    """Panels of the run at the given times (the paper's Figure 3).

    Parameters
    ----------
    run
        A run read by :func:`mascot.run.read.load_run`.
    times
        Panel times (s); :func:`snapshot_times` when omitted (the paper's times for the case
        study, times spread over the run otherwise). Times beyond the run's end (or before
        its start) are clamped to it.
    path
        When given, the figure is written there (atomically; format from the extension).
    dpi
        Resolution of the written file.

    Returns
    -------
    Figure
        One axes per time, in order; see the module docstring for the artists' ``gid``.
    """
    if times is None:
        times = snapshot_times(run)
    if not times:
        raise ValueError("snapshot_panels: `times` is empty")
    rows, cols = _grid(len(times))
    agent_cols = 1 if len(run.agents) <= 12 else 2
    fig = new_figure((3.8 * cols + 0.9 * agent_cols, 3.8 * rows + 0.6), layout="constrained")
    axes = fig.subplots(rows, cols, squeeze=False).ravel()
    items = engagements(run)
    scenes = [Scene(ax, run, items, place_regions=True) for ax, t in zip(axes, times, strict=False)]
    scene = scenes[-1] if scenes else None
    for sc, t in zip(scenes, times, strict=False):
        sc.update(clamp_time(run, t))
    for ax in axes[len(times) :]:
        ax.set_visible(False)
    if scene is not None:
        handles: list[Artist] = list(scene.trails.values())
        fig.legend(
            handles=handles,
            loc="outside right upper",
            ncols=agent_cols,
            fontsize=8,
            frameon=False,
        )
        fig.legend(
            handles=legend_handles(scene.window),
            loc="outside lower center",
            ncols=3,
            fontsize=8,
            frameon=False,
        )
    # Labels are placed in pixels: lay the figure out first (the labels take no part in
    # the layout), then place them again where the panels finally are.
    fig.draw_without_rendering()
    for sc, t in zip(scenes, times, strict=False):
        sc.update(clamp_time(run, t))
    if path is not None:
        save_figure(fig, path, dpi=dpi)
    return fig

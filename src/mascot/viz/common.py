"""Shared plotting pieces: figures on the Agg canvas, agent colours, the workspace.

Figures are built with the object-oriented API (:class:`matplotlib.figure.Figure` on a
:class:`~matplotlib.backends.backend_agg.FigureCanvasAgg`), never through pyplot, so they
render headless, leave no global figure registry behind and do not switch the backend of
a host program (a notebook keeps its own).
"""

from __future__ import annotations

import io
import logging
from collections.abc import Sequence
from pathlib import Path
from typing import Any

from matplotlib import patheffects
from matplotlib.axes import Axes
from matplotlib.backends.backend_agg import FigureCanvasAgg
from matplotlib.colors import hsv_to_rgb, to_hex
from matplotlib.figure import Figure
from matplotlib.patches import Circle

from ..run.record import RunRecord
from ..run.write import atomic_write_bytes

__all__ = [
    "PALETTE",
    "REGION_LABEL_GAP",
    "X_LABEL",
    "Y_LABEL",
    "new_figure",
    "save_figure",
    "agent_colors",
    "workspace_of",
    "draw_workspace",
    "format_time",
]

log = logging.getLogger(__name__)

# matplotlib's tab10 without grey, so region fills (grey) never look like an agent; then nine
# more chosen greedily for the largest CIELAB distance to every colour before them (and to
# white, the region grey and black), so up to 18 agents get colours at least as far apart as
# tab10's own closest pair. Beyond 18, evenly spaced hues (see agent_colors).
PALETTE = (
    "#1f77b4",
    "#d62728",
    "#2ca02c",
    "#ff7f0e",
    "#9467bd",
    "#8c564b",
    "#e377c2",
    "#bcbd22",
    "#17becf",
    "#ff00ff",
    "#7fff00",
    "#000080",
    "#556b2f",
    "#00ff7f",
    "#ff1493",
    "#8b008b",
    "#f4a460",
    "#1e90ff",
)

#: Points between a region's disk and its name (drawn above the disk).
REGION_LABEL_GAP = 4.5

#: Axis labels of the workspace plots: positions are metres in the workspace frame.
X_LABEL = "x (m)"
Y_LABEL = "y (m)"


def new_figure(figsize: tuple[float, float], **kw: Any) -> Figure:
    """A figure attached to an Agg canvas.

    Parameters
    ----------
    figsize
        Width and height (inches).
    """
    fig = Figure(figsize=figsize, **kw)
    FigureCanvasAgg(fig)
    return fig


def save_figure(fig: Figure, path: str | Path, *, dpi: float = 150) -> Path:
    """Render ``fig`` to bytes and write them atomically to ``path``.

    The format follows the file's extension (``.png``, ``.pdf``, ``.svg``, ...; PNG when
    there is none).

    Parameters
    ----------
    fig
        The figure.
    path
        The file written; its extension picks the format.
    dpi
        Resolution of raster formats (dots per inch).
    """
    fmt = Path(path).suffix.lstrip(".").lower() or "png"
    buf = io.BytesIO()
    fig.savefig(buf, format=fmt, dpi=dpi)
    out = atomic_write_bytes(path, buf.getvalue())
    log.info("wrote %s", out)
    return out


def agent_colors(agents: Sequence[str]) -> dict[str, str]:
    """One colour per agent, by position in scenario order (the same in every figure).

    Parameters
    ----------
    agents
        Agent ids in scenario order.

    Returns
    -------
    dict
        ``agent -> colour``. The first 18 agents take :data:`PALETTE` in order; when there
        are more, every agent gets a distinct hue, spaced evenly around the colour wheel and
        alternating between two lightnesses, so no two agents share a colour.
    """
    n = len(agents)
    if n <= len(PALETTE):
        return {a: PALETTE[k] for k, a in enumerate(agents)}
    out = {}
    for k, a in enumerate(agents):
        hue = (k * 0.618033988749895) % 1.0  # golden-ratio steps: neighbours far apart
        value = 0.85 if k % 2 == 0 else 0.55
        r, g, b = (float(v) for v in hsv_to_rgb((hue, 0.9, value)))
        out[a] = to_hex((r, g, b))
    return out


def workspace_of(
    run: RunRecord,
) -> tuple[tuple[float, float], float, list[tuple[str, tuple[float, float], float]]]:
    """The bounding disk ``(center, radius)`` and regions ``(name, center, radius)``.

    Read from summary.json's scenario; without a workspace there, the disk enclosing the
    trajectories is used.

    Parameters
    ----------
    run
        The run files, read.
    """
    sc = run.scenario
    regions = []
    for r in sc.get("regions", []) or []:
        try:
            regions.append(
                (str(r["name"]), (float(r["center"][0]), float(r["center"][1])), float(r["radius"]))
            )
        except (KeyError, TypeError, IndexError, ValueError):
            log.warning("summary.json: skipping a region without name, center and radius")
    ws: Any = sc.get("workspace")
    try:
        center = (float(ws["center"][0]), float(ws["center"][1]))
        radius = float(ws["radius"])
    except (KeyError, TypeError, IndexError, ValueError):
        xs = [v for tr in run.trajectories.values() for v in (tr.x.min(), tr.x.max())]
        ys = [v for tr in run.trajectories.values() for v in (tr.y.min(), tr.y.max())]
        center = ((min(xs) + max(xs)) / 2, (min(ys) + max(ys)) / 2)
        radius = max(max(xs) - min(xs), max(ys) - min(ys)) / 2 * 1.1 + 0.1
    return center, radius, regions


def draw_workspace(ax: Axes, run: RunRecord, *, fontsize: float = 8) -> None:
    """Draw the workspace circle and the regions as grey disks labelled above; fix the limits.

    Parameters
    ----------
    ax
        The axes.
    run
        The run (its summary's workspace and regions).
    fontsize
        Font size of the region labels and axis labels (ticks one point smaller).
    """
    center, radius, regions = workspace_of(run)
    ax.add_patch(Circle(center, radius, fill=False, lw=1.5, ec="0.25", gid="workspace"))
    for name, c, r in regions:
        ax.add_patch(Circle(c, r, fc="0.88", ec="0.45", lw=0.8, gid=f"region:{name}"))
        # above the disk, not at its centre, where agents stop and would hide it
        ax.annotate(
            name,
            (c[0], c[1] + r),
            xytext=(0, REGION_LABEL_GAP),  # clear of a marker (7 points wide) at the centre
            textcoords="offset points",
            ha="center",
            va="bottom",
            fontsize=fontsize,
            color="0.3",
            gid=f"region_label:{name}",
            in_layout=False,
            path_effects=[patheffects.withStroke(linewidth=2.0, foreground="white")],
        )
    pad = radius * 1.04
    ax.set_xlim(center[0] - pad, center[0] + pad)
    ax.set_ylim(center[1] - pad, center[1] + pad)
    ax.set_aspect("equal")
    ax.tick_params(labelsize=fontsize - 1)
    ax.set_xlabel(X_LABEL, fontsize=fontsize)
    ax.set_ylabel(Y_LABEL, fontsize=fontsize)


def format_time(t: float) -> str:
    """``"t = 4.2 s"``: the panel title of Figure 3.

    Parameters
    ----------
    t
        The time (s).
    """
    return f"t = {round(t, 3):g} s"

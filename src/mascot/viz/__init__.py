"""Figures of a run: the paper's Figures 3 and 4, and an animation (docs/figures.md).

Every function takes a :class:`~mascot.run.record.RunRecord` (from
:func:`~mascot.run.read.load_run`) and never simulates. matplotlib is imported only inside
this package, and only through the Agg canvas (no pyplot, no global backend switch).
"""

from __future__ import annotations

from .animation import animate, ffmpeg_exe, frame_times
from .common import agent_colors
from .engagement import engagement_chart, engagement_label, request_label
from .formation import formation_error
from .intervals import Engagement, engagements
from .render import FIGURES_DIR, render_all
from .snapshots import (
    SNAPSHOT_TIMES,
    Scene,
    parse_snapshot_times,
    snapshot_panels,
    snapshot_times,
)

__all__ = [
    "SNAPSHOT_TIMES",
    "FIGURES_DIR",
    "snapshot_panels",
    "snapshot_times",
    "parse_snapshot_times",
    "engagement_chart",
    "engagement_label",
    "request_label",
    "formation_error",
    "animate",
    "frame_times",
    "ffmpeg_exe",
    "render_all",
    "agent_colors",
    "Engagement",
    "engagements",
    "Scene",
]

"""Every figure of a run into ``RUN_DIR/figures/`` (what ``mascot figures RUN_DIR`` does)."""

from __future__ import annotations

import logging
import re
from collections.abc import Sequence
from pathlib import Path

from ..run.record import RunRecord
from .animation import animate
from .engagement import engagement_chart
from .formation import formation_error
from .snapshots import snapshot_panels, snapshot_times

__all__ = ["render_all", "FIGURES_DIR"]

log = logging.getLogger(__name__)

FIGURES_DIR = "figures"


def _safe(name: str) -> str:
    return re.sub(r"[^A-Za-z0-9_.-]", "_", name)


def render_all(
    run: RunRecord,
    out_dir: str | Path,
    times: Sequence[float] | None = None,
    animation: bool = True,
    *,
    max_frames: int = 200,
    progress: bool = True,
    dpi: float = 150,
) -> list[Path]:
    """Write all figures of ``run`` into ``out_dir/figures/`` (each file atomically).

    Files: ``snapshots.png`` (Figure 3), ``engagement.png`` (Figure 4 left),
    ``formation_<request>.png`` for every formation request with rows in formation.csv
    (Figure 4 right), and with ``animation``, ``animation.gif`` and ``animation.mp4`` (the
    MP4 through imageio-ffmpeg's ffmpeg; skipped with a warning when there is none).

    Parameters
    ----------
    run
        A run read by :func:`mascot.run.read.load_run`.
    out_dir
        The run directory (figures go to its ``figures/`` subdirectory).
    times
        Snapshot times (s); by default the paper's 4.2, 10.5, 17 and 20 s for the case study
        and times spread over the run otherwise (:func:`~mascot.viz.snapshots.snapshot_times`).
    animation
        Also write the animation.
    max_frames
        Upper bound on the animation's frames (see :func:`~mascot.viz.animation.animate`).
    progress
        Show a progress bar on a terminal while the animation renders.
    dpi
        Resolution of the PNG figures (the animation keeps its own, 100 dpi).

    Returns
    -------
    list of Path
        The files written, in the order above.
    """
    fig_dir = Path(out_dir) / FIGURES_DIR
    fig_dir.mkdir(parents=True, exist_ok=True)
    out = [fig_dir / "snapshots.png", fig_dir / "engagement.png"]
    snapshot_panels(run, snapshot_times(run) if times is None else times, out[0], dpi=dpi)
    engagement_chart(run, out[1], dpi=dpi)
    for name, trace in run.formations.items():
        if len(trace):
            p = fig_dir / f"formation_{_safe(name)}.png"
            formation_error(run, name, p, dpi=dpi)
            out.append(p)
    if animation:
        out += animate(
            run,
            fig_dir / "animation.gif",
            fig_dir / "animation.mp4",
            max_frames=max_frames,
            progress=progress,
        )
    log.info("figures of %s: %d files in %s", run.run_dir, len(out), fig_dir)
    return out
